"""The first ``sstopt reproduce`` after an install against a warm one, side by side.

Each round runs, one after the other (with ``--old-src`` the trees alternating:
``cold``, ``cold-old``, ``second``, ``second-old``, ``warm``, ``warm-old``), fresh
processes of ``sstopt reproduce --jobs J --quiet``:

``cold``
    an empty compile cache (``SSTOPT_CACHE_DIR`` a new folder, the default
    ``async`` mode): what a newcomer's first run costs;
``second``
    the cache that this round's ``cold`` run left (what its background compiler built
    while the run lasted): a newcomer's second run;
``warm``
    a cache holding what the default mode compiles in the background
    (filled once beforehand with ``SSTOPT_COMPILE=fill``, or ``--warm-cache
    DIR``): every later run;
``cold-old``, ``second-old``, ``warm-old``
    with ``--old-src DIR``, the same three runs of another source tree (e.g. a
    worktree of main before a change: ``DIR/src``), in the same rounds.  A tree
    without the ``fill`` mode gets its warm cache from ``SSTOPT_COMPILE=sync``
    (everything compiled, the large NLPs too), or ``--old-warm-cache DIR``.

While a run lasts, the processes whose environment names its cache directory
are sampled every 0.25 s (``/proc``): the background compilers.  Their CPU
seconds (``bg CPU``, themselves and their waited-for compilers, as last seen)
are reported beside the run's, not in it: they run at the idle scheduling class,
on CPU no solve wanted.  After each run the compilers still alive are counted
(``left``) and stopped, so that no run competes with the previous one's.  The
table gives medians over ``--rounds`` (>= 3) of wall seconds and of CPU seconds
of the process and its waited-for workers, and the ratio of the cold median to
the warm one in both (the target: at most 1.5).  On a machine that other work
loads, read the CPU seconds.

Run: ``python benchmarks/bench_first_run.py [--rounds 3] [--jobs 2] [--old-src DIR]
[--warm-cache DIR] [--old-warm-cache DIR] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import os
import resource
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import bytecode_as_installed, finish

SRC = str(Path(__file__).resolve().parents[1] / "src")
TICK = os.sysconf("SC_CLK_TCK")

#: The modules the background compilers run (``python -m ...``).
WORKER_MODULES = {b"sstopt.solvers.compiled", b"sstopt.solvers.indirect.native"}


def _cache_processes(cache: str) -> list[int]:
    """The processes (other than this one) whose environment names ``cache`` as the cache."""
    out = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit() or int(proc.name) == os.getpid():
            continue
        try:
            env = (proc / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if f"SSTOPT_CACHE_DIR={cache}".encode() in env:
            out.append(int(proc.name))
    return out


def _cpu_of(pid: int) -> float | None:
    """CPU seconds of ``pid`` and its waited-for children so far (None when gone)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return sum(int(f) for f in fields[11:15]) / TICK      # utime stime cutime cstime


def _run(env: dict, jobs: int) -> tuple[float, float, float]:
    """Wall and CPU seconds of one ``reproduce`` (its process and waited-for workers), and
    the CPU seconds seen in the background compilers of its cache meanwhile."""
    cache = env["SSTOPT_CACHE_DIR"]
    seen: dict[int, float] = {}
    own: set[int] = set()
    with tempfile.TemporaryDirectory(prefix="bench_first_out_") as out:
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "sstopt", "reproduce", "--out", out,
                                 "--jobs", str(jobs), "--quiet"], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        own.add(proc.pid)
        background: set[int] = set()
        while proc.poll() is None:
            for pid in sorted(_cache_processes(cache)):     # parents before their children
                if pid in own:
                    continue
                try:      # the run's pool workers are its children: counted in its CPU
                    ppid = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
                    argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
                except (OSError, IndexError, ValueError):
                    continue
                # a background compiler is started by a pool worker but never waited for:
                # its CPU (and its compilers') is not in the run's, whoever its parent is
                if ppid in own and pid not in background and not WORKER_MODULES & set(argv):
                    own.add(pid)
                    continue
                background.add(pid)
                cpu = _cpu_of(pid)
                if cpu is not None:
                    seen[pid] = max(cpu, seen.get(pid, 0.0))
            time.sleep(0.25)
        wall = time.perf_counter() - t0
        err = proc.stderr.read().decode(errors="replace")
        proc.stderr.close()
        if proc.returncode != 0:
            raise SystemExit(f"reproduce failed ({proc.returncode}): {err[-2000:]}")
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime, sum(seen.values())


def _stop_workers(cache: str) -> int:
    """Stop every process whose environment names ``cache`` as its cache; how many there were."""
    found = _cache_processes(cache)
    for pid in found:
        try:
            os.killpg(pid, signal.SIGKILL)
        except OSError:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
    return len(found)


def _has_fill_mode(src: str) -> bool:
    text = (Path(src) / "sstopt" / "solvers" / "compiled.py").read_text()
    return '"fill"' in text


def _fill(src: str, cache: str, jobs: int, base: dict) -> None:
    mode = "fill" if _has_fill_mode(src) else "sync"
    t0 = time.perf_counter()
    _run({**base, "PYTHONPATH": src, "SSTOPT_CACHE_DIR": cache, "SSTOPT_COMPILE": mode}, jobs)
    _stop_workers(cache)
    print(f"warm cache of {src} filled ({mode}) in {time.perf_counter() - t0:.1f} s",
          flush=True)


def main() -> None:
    bytecode_as_installed()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--old-src", help="source tree of the old code (its runs are added)")
    ap.add_argument("--warm-cache", help="an already filled cache folder (default: fill one)")
    ap.add_argument("--old-warm-cache", help="the same for --old-src")
    ap.add_argument("--json", help="write the figures to this file")
    args = ap.parse_args()
    rounds = max(3, args.rounds)
    base = {k: v for k, v in os.environ.items() if k not in ("SSTOPT_COMPILE", "PYTHONPATH")}
    print(f"load average at the start {os.getloadavg()[0]:.2f}", flush=True)
    with tempfile.TemporaryDirectory(prefix="bench_first_") as tmp:
        trees = {"": (SRC, args.warm_cache)}
        if args.old_src:
            trees["-old"] = (str(Path(args.old_src).resolve()), args.old_warm_cache)
        warm_of = {}
        for suffix, (src, warm) in trees.items():
            if warm is None:
                warm = str(Path(tmp) / f"warm{suffix}")
                _fill(src, warm, args.jobs, base)
            warm_of[suffix] = warm
        # the trees alternate within a round (cold, cold-old, second, ...): the machine's
        # speed drifts, and each pair of runs to compare then shares its state
        kinds: dict[str, tuple[str, str | None]] = {}
        for kind in ("cold", "second", "warm"):
            for suffix, (src, _warm) in trees.items():
                cache = {"cold": None, "second": "cold", "warm": warm_of[suffix]}[kind]
                kinds[f"{kind}{suffix}"] = (src, cache)     # second: the cache cold left
        res: dict[str, dict[str, list[float]]] = {
            k: {"wall": [], "cpu": [], "bg_cpu": [], "left": [], "load": []} for k in kinds}
        for r in range(rounds):
            left_by: dict[str, str] = {}
            for kind, (src, cache) in kinds.items():
                suffix = kind.removeprefix("cold").removeprefix("second").removeprefix("warm")
                if cache == "cold":
                    cache = left_by[suffix]
                cache = cache or tempfile.mkdtemp(prefix=f"cache_{kind}_{r}_", dir=tmp)
                if kind.startswith("cold"):
                    left_by[suffix] = cache
                env = {**base, "PYTHONPATH": src, "SSTOPT_CACHE_DIR": cache,
                       "SSTOPT_COMPILE": "async"}
                load = os.getloadavg()[0]
                wall, cpu, bg = _run(env, args.jobs)
                time.sleep(1.0)               # a compiler that stops with its owner has gone
                left = _stop_workers(cache)
                for k, v in (("wall", wall), ("cpu", cpu), ("bg_cpu", bg), ("left", left),
                             ("load", load)):
                    res[kind][k].append(v)
                print(f"round {r + 1} {kind:9s} {wall:7.1f} s wall {cpu:7.1f} s CPU "
                      f"(+{bg:.1f} s in background compilers), {left} compiler(s) left, "
                      f"load {load:.1f}", flush=True)
    med = {k: {m: statistics.median(v[m]) for m in ("wall", "cpu", "bg_cpu")}
           for k, v in res.items()}
    print(f"\nsstopt reproduce --jobs {args.jobs}, medians of {rounds} rounds")
    print(f"{'run':9s} {'wall s':>8s} {'CPU s':>8s} {'bg CPU s':>9s} {'left':>5s} "
          f"{'load':>10s}")
    for k, v in med.items():
        loads = res[k]["load"]
        print(f"{k:9s} {v['wall']:8.1f} {v['cpu']:8.1f} {v['bg_cpu']:9.1f} "
              f"{sum(res[k]['left']):5d} {min(loads):4.1f}-{max(loads):4.1f}")
    ratios = {}
    for suffix in trees:
        w = med[f"warm{suffix}"]
        for first in ("cold", "second"):
            c = med[f"{first}{suffix}"]
            ratios[f"{first}{suffix or '-new'}"] = {"wall": c["wall"] / w["wall"],
                                                     "cpu": c["cpu"] / w["cpu"]}
            print(f"{first}{suffix} / warm{suffix}: {c['cpu'] / w['cpu']:.2f} (CPU), "
                  f"{c['wall'] / w['wall']:.2f} (wall)")
    finish({"rounds": rounds, "jobs": args.jobs, "runs": res, "medians": med,
            "cold_over_warm": ratios}, args.json, "first run")


if __name__ == "__main__":
    main()

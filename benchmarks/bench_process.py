"""Benchmark of the whole-process ``sstopt solve --json`` and its parts (medians of >= 5 runs).

Rows (wall and CPU seconds of fresh processes, the variants alternating A B A B ...
so that they share the machine's load):

- ``sstopt solve --json`` (method auto, baseline), compiled functions off, and
  with the compiled NLP and shooting functions in a filled private cache;
- imports: ``python -c "import <the modules solve --json loads>"``;
- import time by package, from ``python -X importtime -m sstopt solve --json``
  (sum of the modules' own times: sstopt, numpy, casadi, the rest);
- the indirect polish alone, in a process whose direct solution is solved, off
  and compiled (``sstopt.solvers.indirect.polish``);
- the interpreter alone (``python -c pass``: start-up and ``site``).

The children run with bytecode caching on, as an installed package has it:
``PYTHONDONTWRITEBYTECODE`` is removed from their environment and the cache-filling
runs write the ``.pyc`` files first (with it set and no ``.pyc`` beside the sources,
every process compiles the package from source: 0.14 s of CPU per ``solve --json``,
measured on the development machine).

Run: ``python benchmarks/bench_process.py [--runs N] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time

from _common import bytecode_as_installed, finish, stats

IMPORTS = ("import sstopt.cli, sstopt.config.loader, sstopt.solvers.driver, "
           "sstopt.solvers.direct, sstopt.solvers.indirect, sstopt.report.export, "
           "sstopt.ascent.problem")

POLISH = r"""
import json, time
from sstopt.ascent import case_of
from sstopt.config.loader import load_case
from sstopt.solvers.driver import solve
from sstopt.solvers.indirect import polish
d = solve(load_case("baseline"), method="direct")
w, c = time.perf_counter(), time.process_time()
p = polish(d.problem, d)
print(json.dumps({"wall": time.perf_counter() - w, "cpu": time.process_time() - c,
                  "status": p.status, "W": float(p.x[3, -1] / case_of(p).vehicle.W0_lb)}))
"""


def _child(cmd: list[str], env: dict) -> tuple[float, float, str, str]:
    """Wall and CPU seconds of one child process, its stdout and stderr."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    if out.returncode not in (0, 1):
        raise RuntimeError(f"{' '.join(cmd)} failed: {out.stderr[-500:]}")
    return wall, cpu, out.stdout, out.stderr


def _solve(env: dict) -> dict:
    wall, cpu, stdout, _ = _child([sys.executable, "-m", "sstopt", "solve", "--json"], env)
    data = json.loads(stdout)
    return {"wall": wall, "cpu": cpu, "status": data["status"], "W": data["W_ratio"],
            "polished": "Polished" in data["message"]}


def _imports(env: dict) -> dict:
    wall, cpu, _, _ = _child([sys.executable, "-c", IMPORTS], env)
    return {"wall": wall, "cpu": cpu}


def _interpreter(env: dict) -> dict:
    wall, cpu, _, _ = _child([sys.executable, "-c", "pass"], env)
    return {"wall": wall, "cpu": cpu}


def _polish(env: dict) -> dict:
    _, _, stdout, stderr = _child([sys.executable, "-c", POLISH], env)
    if not stdout.strip():
        raise RuntimeError(f"the polish script printed nothing: {stderr[-500:]}")
    return json.loads(stdout.strip().splitlines()[-1])


def _importtime(env: dict) -> dict:
    """Own import time (s) by package in one ``sstopt solve --json``."""
    _, _, _, stderr = _child([sys.executable, "-X", "importtime", "-m", "sstopt", "solve",
                              "--json"], env)
    groups: dict[str, float] = {}
    for line in stderr.splitlines():
        m = re.match(r"import time:\s+(\d+) \|\s+\d+ \| \s*(\S+)", line)
        if m:
            top = m.group(2).split(".")[0]
            key = top if top in ("sstopt", "numpy", "casadi", "scipy", "matplotlib") else "other"
            groups[key] = groups.get(key, 0.0) + int(m.group(1)) * 1e-6
    groups["total"] = sum(groups.values())
    return groups


def main() -> None:
    bytecode_as_installed()                          # as installed: .pyc files written
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--json", help="write the figures to this file")
    args = ap.parse_args()
    runs = max(5, args.runs)
    rows: dict[str, list] = {}
    with tempfile.TemporaryDirectory(prefix="bench_process_") as cache:
        base = {**os.environ, "SSTOPT_CACHE_DIR": cache,
                "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}
        off = {**base, "SSTOPT_COMPILE": "off"}
        cached = {**base, "SSTOPT_COMPILE": "cached"}
        _solve({**base, "SSTOPT_COMPILE": "sync"})            # fill the cache
        _polish({**base, "SSTOPT_COMPILE": "sync"})
        variants = {
            "sstopt solve --json, compile off": (_solve, off),
            "sstopt solve --json, compiled": (_solve, cached),
            "imports of solve --json": (_imports, off),
            "indirect polish in-process, off": (_polish, off),
            "indirect polish in-process, compiled": (_polish, cached),
            "interpreter alone (python -c pass)": (_interpreter, off),
        }
        for _ in range(runs):
            for name, (fn, env) in variants.items():
                rows.setdefault(name, []).append(fn(env))
        imptime = [_importtime(off) for _ in range(runs)]

    print(f"{'case':40s} {'median s':>9s} {'min s':>7s} {'max s':>7s} {'cpu s':>7s}  status  "
          f"W(tf)/W0")
    report: dict = {}
    for name, rs in rows.items():
        walls = [r["wall"] for r in rs]
        cpus = [r["cpu"] for r in rs]
        st = ",".join(sorted({str(r.get("status", "-")) for r in rs}))
        w = rs[-1].get("W")
        print(f"{name:40s} {statistics.median(walls):9.3f} {min(walls):7.3f} "
              f"{max(walls):7.3f} {statistics.median(cpus):7.3f}  {st}  "
              f"{'' if w is None else f'{w:.12f}'}")
        report[name] = {"wall": stats(walls), "cpu": stats(cpus), "status": st, "runs": rs}
    keys = sorted({k for r in imptime for k in r})
    med = {k: statistics.median(r.get(k, 0.0) for r in imptime) for k in keys}
    print("import time of solve --json (own time of the modules, median s): "
          + ", ".join(f"{k} {v:.3f}" for k, v in med.items()))
    report["importtime_s"] = med
    finish(report, args.json, f"{runs} runs each; timings are comparable only on an idle "
           f"machine; the CPU column is steadier under load")


if __name__ == "__main__":
    main()

"""Compiled NLP functions: CasADi code generation, the system C compiler, a disk cache.

:func:`nlpsol` is a drop-in for ``casadi.nlpsol(name, "ipopt", oracle, options)``.
When a compiled object of the NLP is in the cache it returns an IPOPT solver
whose functions (objective, constraints, their gradient and Jacobian, the
Hessian of the Lagrangian) run as machine code instead of CasADi's virtual
machine; otherwise it returns the symbolic solver and, depending on the mode,
queues the NLP for compilation so that a later solve (in this process or the
next) finds it.  The symbolic path is the fallback wherever no C compiler
exists, and the two give identical iterates (the same expression graph).

Cache key
    ``sha256`` of the serialized oracle (the complete expression graph of
    ``f`` and ``g`` in ``x`` and ``p``: structure, scales, mesh), the CasADi
    version, the compiler's identity (``cc --version``), the compiler flags
    and :data:`FORMAT`.  The generated C source is a deterministic function
    of those (CasADi derives and prints every derivative function from the
    graph), so an object whose key matches was compiled from exactly this
    NLP: a stale object is never used.  The SHA-256 of the generated C source
    is recorded beside each object (``<key>.json``).  Hashing the graph, not
    the C text, avoids generating the C (0.1-0.4 s) in the foreground.

Modes (``SSTOPT_COMPILE`` or the ``mode`` argument)
    ``"off"``: symbolic only.  ``"cached"``: use compiled objects, never
    compile.  ``"async"`` (default): use compiled objects; a miss no larger
    than :data:`COMPILE_MAX_BYTES` is queued and compiled by one background
    process at a time (the solve in hand uses the symbolic functions).
    ``"sync"``: a miss is compiled before the solve, whatever its size (for
    tests and benchmarks).  ``"fill"``: what "async" would queue is compiled
    before the solve instead (the cache that a user's runs build in the
    background, filled at once: the "warm" state of the benchmarks).

The background compiler
    It runs at the idle scheduling class (:func:`lower_priority`: it gets a
    core only when no solve wants it, so it never slows the run that asked),
    takes the queued jobs oldest first, and compiles a job only while one of
    the processes that asked for it (its *owners*, ``<key>.<pid>.owner`` in
    the queue) is alive: a job whose owners have all gone is dropped (its
    compiler is stopped), and the worker exits when no job with a live owner
    is left.  A later process that needs the NLP asks again.

Environment
    ``SSTOPT_CACHE_DIR`` (default ``$XDG_CACHE_HOME/sstopt`` or
    ``~/.cache/sstopt``), ``SSTOPT_CC`` (default ``cc``), ``SSTOPT_COMPILE``.
    Deleting the cache directory is always safe.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import signal
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import casadi as ca

from ..io import atomic_write_text

#: Version of the cache layout and key recipe; bump to invalidate every object.
FORMAT = "1"

#: Compiler flags.  -O1: 1.4 s to compile a 24-interval NLP (1.5 MB of C) and 45 %
#: less IPOPT CPU time than the symbolic functions; -O2 compiles 2.5x slower and
#: runs no faster, -O0 compiles 40 % faster and runs 40 % slower (measured on
#: the baseline ascent, one loaded machine, CPU seconds; benchmarks/bench_scaling.py --compiled).
CFLAGS = ("-O1", "-fPIC", "-shared")

#: Modes accepted by :func:`nlpsol` and ``SSTOPT_COMPILE``.
MODES = ("off", "cached", "async", "sync", "fill")

#: A background compile lock older than this is taken as left by a dead process, s.
STALE_LOCK_S = 900.0

#: Largest serialized NLP graph (``casadi.Function.serialize()``, characters) that
#: "async" mode queues for compilation.  Compiling costs about 1.5 s of CPU plus 6 s per
#: million characters (2 s up to 200 k, 5.6 s at 680 k, 17 s and 660 MB of compiler
#: memory at 2.7 M) and saves 0.015-0.035 s per warm-started solve, so it pays only for
#: an NLP solved about a hundred times: the small meshes that every solve of a sweep or
#: a study goes through (up to about 64 intervals of degree 5 on the ascent, at most
#: 3 s to compile), not the fine meshes of one case's refinement
#: (benchmarks/bench_compile_pays.py).
COMPILE_MAX_BYTES = 400_000

#: How often a background compile checks that an owner of its job is still alive, s.
OWNER_POLL_S = 0.2


class Abandoned(Exception):
    """Every process that asked for a background job has gone: the job is dropped."""


def cache_dir() -> Path:
    """The cache directory: ``$SSTOPT_CACHE_DIR``, else ``$XDG_CACHE_HOME/sstopt``."""
    env = os.environ.get("SSTOPT_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "sstopt"


def default_mode() -> str:
    """The mode ``SSTOPT_COMPILE`` asks for: "async" when unset, "off" for "0" or unknown words."""
    mode = os.environ.get("SSTOPT_COMPILE", "async").strip().lower()
    return mode if mode in MODES else "off"


def compiler() -> str:
    """The C compiler command (``$SSTOPT_CC``, default ``cc``)."""
    return os.environ.get("SSTOPT_CC", "cc")


@functools.lru_cache(maxsize=8)
def compiler_identity(cc: str) -> str | None:
    """First line of ``cc --version``, or None when there is no working compiler.

    The answer is remembered in the cache directory (``compilers.json``) under the
    stamp of the compiler's file (:func:`_compiler_stamp`: path, resolved path,
    device, inode, size, modification and change times), so that a fresh process
    does not start ``cc --version`` (8 ms of wall time) to key its cached objects.
    ``--version`` prints what the driver binary itself holds, so any change to what
    it would print changes the stamp too: the key stays as strict as running it.
    """
    path = shutil.which(cc)
    if path is None:
        return None
    stamp = _compiler_stamp(path)
    known = _read_identities()
    if stamp is not None and isinstance(known.get(stamp), str):
        return known[stamp]
    import subprocess  # noqa: PLC0415  (only to run the compiler: not on a solve's path)

    try:
        out = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0 or not out.stdout:
        return None
    identity = f"{path}: {out.stdout.splitlines()[0]}"
    if stamp is not None:
        _write_identities({**known, stamp: identity})
    return identity


#: File in the cache directory that remembers :func:`compiler_identity` by compiler stamp.
IDENTITIES_FILE = "compilers.json"


def _compiler_stamp(path: str) -> str | None:
    """What identifies the compiler file at ``path`` (None if it cannot be read)."""
    try:
        real = os.path.realpath(path)
        st = os.stat(real)
    except OSError:
        return None
    return (f"{path}\0{real}\0{st.st_dev}\0{st.st_ino}\0{st.st_size}\0{st.st_mtime_ns}"
            f"\0{st.st_ctime_ns}")


def _read_identities() -> dict:
    """The remembered compiler identities (empty when absent or unreadable)."""
    try:
        data = json.loads((cache_dir() / IDENTITIES_FILE).read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _write_identities(data: dict) -> None:
    """Write the identities atomically; a cache that cannot be written is left as it is."""
    root = cache_dir()
    try:
        root.mkdir(parents=True, exist_ok=True)
        atomic_write_text(root / IDENTITIES_FILE, json.dumps(data, indent=1))
    except OSError:
        pass


def cache_key(oracle_serialized: str, cc_identity: str) -> str:
    """The object's key: SHA-256 of the graph, CasADi version, compiler and flags."""
    h = hashlib.sha256()
    for part in (FORMAT, ca.__version__, cc_identity, " ".join(CFLAGS), oracle_serialized):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


def object_path(key: str, root: Path | None = None) -> Path:
    """Where the compiled object of ``key`` lives."""
    return (root or cache_dir()) / "nlp" / f"{key}.so"


def nlpsol(name: str, oracle: ca.Function, options: dict, *, mode: str | None = None):
    """An IPOPT solver of ``oracle`` (inputs x, p; outputs f, g), compiled when cached.

    Returns ``(solver, info)``; ``info`` says ``compiled`` (bool), ``key``,
    ``mode`` and, on a miss, ``queued`` or ``compile_s`` (sync mode).
    """
    info = prepare(oracle, mode=mode)
    return variant(name, oracle, info, options), info


def prepare(oracle: ca.Function, *, mode: str | None = None) -> dict:
    """What :func:`nlpsol` finds in the cache for ``oracle``, without building a solver.

    Returns ``info`` as :func:`nlpsol` (``compiled`` says the object exists); a miss is
    compiled now ("sync") or queued ("async").  :func:`variant` then builds solvers.
    """
    mode = mode or default_mode()
    info: dict = {"compiled": False, "mode": mode}
    cc_id = compiler_identity(compiler()) if mode != "off" else None
    if cc_id is None:
        info["reason"] = "compilation off" if mode == "off" else "no C compiler"
        return info
    serialized = oracle.serialize()
    key = cache_key(serialized, cc_id)
    info["key"] = key
    info["size"] = len(serialized)
    so = object_path(key)
    small = len(serialized) <= COMPILE_MAX_BYTES
    if not so.exists() and (mode == "sync" or (mode == "fill" and small)):
        import subprocess  # noqa: PLC0415  (only to run the compiler: not on a solve's path)

        t0 = time.perf_counter()
        try:
            _compile_one(serialized, so)
        except (OSError, subprocess.SubprocessError) as exc:
            info["reason"] = f"compilation failed: {exc}"
        info["compile_s"] = time.perf_counter() - t0
    if so.exists():
        info["compiled"] = True
    elif mode in ("async", "fill") and not small:
        info["reason"] = (f"not compiled: {len(serialized)} characters of graph exceed "
                          f"{COMPILE_MAX_BYTES} (compiling would not pay)")
    elif mode == "async" and not so.with_suffix(".failed").exists():
        info["queued"] = _enqueue(key, serialized)
    return info


def variant(name: str, oracle: ca.Function, info: dict, options: dict):
    """An IPOPT solver of the NLP that :func:`prepare` looked up (``info``), with ``options``.

    Compiled when its object is in the cache, else symbolic; nothing is compiled or
    queued here.  An object that cannot be loaded is dropped (``info`` says why).
    """
    if info.get("compiled"):
        so = object_path(info["key"])
        try:
            return ca.nlpsol(name, "ipopt", str(so), options)
        except RuntimeError as exc:      # unreadable object: drop it, stay symbolic
            info.update(compiled=False,
                        reason=f"could not load {so.name}: {str(exc).splitlines()[0]}")
            so.unlink(missing_ok=True)
    return ca.nlpsol(name, "ipopt", oracle, options)


def upgrade(info: dict) -> bool:
    """True (and ``info["compiled"]`` set) when a queued NLP's object now exists.

    Lets a long-running process (a sweep worker) switch to the compiled
    functions as soon as the background compiler has published them.
    """
    if info.get("compiled") or not info.get("queued"):
        return False
    if not object_path(info["key"]).exists():
        return False
    info.update(compiled=True, queued=False)
    return True


# ----------------------------------------------------------------------
def cc_command(c_file: Path, out: Path) -> list[str]:
    """The command that compiles ``c_file`` into the shared object ``out`` (:data:`CFLAGS`)."""
    return [shutil.which(compiler()) or compiler(), *CFLAGS, str(c_file), "-o", str(out), "-lm"]


def run_compiler(cmd: list[str], alive: Callable[[], bool] | None = None,
                 timeout: float = 3600.0) -> None:
    """Run the compiler ``cmd``; stop it and raise :class:`Abandoned` once ``alive()`` fails.

    Parameters
    ----------
    cmd : list of str
        The command (:func:`cc_command`).
    alive : callable, optional
        Polled every :data:`OWNER_POLL_S` while the compiler runs (the background
        worker's "does any owner of this job live"); None: run to the end.
    timeout : float
        Wall seconds before the compiler is stopped (``subprocess.TimeoutExpired``).

    Raises
    ------
    subprocess.CalledProcessError
        The compiler failed.
    """
    import subprocess  # noqa: PLC0415  (only to run the compiler: not on a solve's path)

    if alive is None:
        subprocess.run(cmd, check=True, capture_output=True, timeout=timeout)
        return
    # its own process group: the driver's children (cc1, as, ld) are stopped with it (killing
    # the driver alone left cc1 compiling, orphaned, after its owners had gone)
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    t_end = time.monotonic() + timeout
    try:
        while proc.poll() is None:
            if not alive():
                raise Abandoned(" ".join(cmd))
            if time.monotonic() > t_end:
                raise subprocess.TimeoutExpired(cmd, timeout)
            time.sleep(OWNER_POLL_S)
    finally:
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                proc.kill()
            proc.wait()
    if proc.returncode:
        raise subprocess.CalledProcessError(proc.returncode, cmd)


def _compile_one(serialized: str, so: Path, alive: Callable[[], bool] | None = None) -> None:
    """Generate the C of the NLP's functions, compile it, publish ``so`` atomically.

    ``alive`` as :func:`run_compiler` (checked again between generating and compiling).
    """
    so.parent.mkdir(parents=True, exist_ok=True)
    oracle = ca.Function.deserialize(serialized)
    gen = ca.nlpsol("nlp", "ipopt", oracle, {})
    with tempfile.TemporaryDirectory(dir=so.parent, prefix=".build-") as tmp:
        c_file = Path(tmp) / "nlp.c"
        cwd = os.getcwd()
        os.chdir(tmp)                        # generate_dependencies writes in the cwd
        try:
            gen.generate_dependencies(c_file.name)
        finally:
            os.chdir(cwd)
        out = Path(tmp) / "nlp.so"
        if alive is not None and not alive():
            raise Abandoned(so.name)
        run_compiler(cc_command(c_file, out), alive)
        meta = {"c_source_sha256": hashlib.sha256(c_file.read_bytes()).hexdigest(),
                "casadi": ca.__version__, "compiler": compiler_identity(compiler()),
                "flags": list(CFLAGS), "format": FORMAT,
                "c_source_bytes": c_file.stat().st_size}
        so.with_suffix(".json").write_text(json.dumps(meta, indent=1))
        os.replace(out, so)


def _enqueue(key: str, serialized: str) -> bool:
    """Queue the oracle for the background compiler; start it unless one runs."""
    root = cache_dir()
    return enqueue(root / "queue", root / "compiling.lock", key, serialized, __name__)


def enqueue(queue: Path, lock: Path, key: str, serialized: str, worker: str) -> bool:
    """Queue a serialized function as job ``key``; start the background worker unless one runs.

    Parameters
    ----------
    queue : Path
        Folder of the jobs (``<key>.casadi``, written atomically).
    lock : Path
        The worker's lock file: one younger than :data:`STALE_LOCK_S` means a
        worker runs and will take the job.
    key : str
        The job's name (its object's cache key).
    serialized : str
        ``casadi.Function.serialize()`` of the function to compile.
    worker : str
        The module the worker runs (``python -m worker``, niced, detached, with
        this process's cache directory); it calls :func:`drain`.

    Returns
    -------
    bool
        False when the cache cannot be written or the worker cannot start (the
        caller then stays symbolic).

    Notes
    -----
    This process is recorded as an owner of the job (``<key>.<pid>.owner``,
    holding the process's start time, so that a reused pid is not taken for
    it) before the job is written: the worker compiles a job only while an
    owner lives (:func:`drain`).
    """
    try:
        queue.mkdir(parents=True, exist_ok=True)
        pid = os.getpid()
        atomic_write_text(queue / f"{key}.{pid}.owner", _start_time(pid) or "")
        job = queue / f"{key}.casadi"
        if not job.exists():
            atomic_write_text(job, serialized)
        if lock.exists() and time.time() - lock.stat().st_mtime < STALE_LOCK_S:
            return True
        lock.unlink(missing_ok=True)
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return True                           # another process just started a worker
    except OSError:
        return False                          # read-only or full cache: stay symbolic
    os.close(fd)
    try:
        _spawn_worker(worker)
    except OSError:
        lock.unlink(missing_ok=True)
        return False
    return True


def _spawn_worker(module: str) -> None:
    """Start ``python -m module`` niced and detached (it stops when its jobs' owners have gone)."""
    import subprocess  # noqa: PLC0415  (only to start the compiler: not on a solve's path)

    cmd = [sys.executable, "-m", module]
    if shutil.which("nice"):
        cmd = ["nice", "-n", "19", *cmd]     # leave the cores to the solves
    subprocess.Popen(cmd, env={**os.environ, "SSTOPT_CACHE_DIR": str(cache_dir())},
                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                     stderr=subprocess.DEVNULL, start_new_session=True, close_fds=True)


def lower_priority() -> None:
    """Put this process (and the compilers it starts) in the idle scheduling class.

    ``SCHED_IDLE`` (Linux) runs it only on a core no other process wants, so a
    background compile never takes CPU from a solve; elsewhere ``nice 19``.
    """
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        try:
            os.nice(19)
        except OSError:
            pass


def _start_time(pid: int) -> str | None:
    """Start time of process ``pid`` (``/proc/<pid>/stat`` field 22); None if gone or a zombie."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return None if fields[0] in ("Z", "X") else fields[19]


def _alive(pid: int, start: str) -> bool:
    """Whether process ``pid`` runs and is the one that started at ``start`` ("" : not known)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass                                  # exists, owned by another user
    if not Path("/proc/self/stat").exists():
        return True                           # no /proc: the pid's existence is all we know
    now = _start_time(pid)
    return now is not None and (not start or now == start)


def live_owners(queue: Path, key: str) -> int:
    """How many owners of job ``key`` are alive; the files of dead owners are removed."""
    n = 0
    for f in queue.glob(f"{key}.*.owner"):
        try:
            pid, start = int(f.name.split(".")[1]), f.read_text().strip()
        except (ValueError, OSError):
            pid, start = 0, ""
        if pid > 0 and _alive(pid, start):
            n += 1
        else:
            f.unlink(missing_ok=True)
    return n


def _forget(queue: Path, job: Path) -> None:
    """Remove ``job`` and its owner files."""
    job.unlink(missing_ok=True)
    for f in queue.glob(f"{job.stem}.*.owner"):
        f.unlink(missing_ok=True)


def drain(queue: Path, lock: Path, run_job: Callable[[Path, Callable[[], bool]], None]) -> None:
    """The background worker's loop: ``run_job(job, alive)`` for every owned job, oldest first.

    A job none of whose owners lives is dropped unrun; ``run_job`` compiles one
    job (or marks it failed) and raises :class:`Abandoned` when ``alive()``
    (some owner of the job lives) turns false meanwhile.  The job file is then
    removed, the lock kept fresh (and holding this process's pid) while jobs
    remain, and removed at the end: the worker exits when no owned job is left.
    """
    try:
        lock.write_text(f"{os.getpid()}\n")
        while True:
            jobs = sorted(queue.glob("*.casadi"), key=lambda p: p.stat().st_mtime)
            job = next((j for j in jobs if live_owners(queue, j.stem)), None)
            for orphan in jobs[:jobs.index(job) if job else len(jobs)]:
                _forget(queue, orphan)           # every owner gone: nobody waits for it
            if job is None:
                break
            lock.touch()
            try:
                run_job(job, lambda job=job: live_owners(queue, job.stem) > 0)
            except Abandoned:
                pass
            _forget(queue, job)
    finally:
        lock.unlink(missing_ok=True)


def _compile_job(job: Path, alive: Callable[[], bool]) -> None:
    """Compile one queued NLP oracle unless its object exists; a failure leaves ``.failed``."""
    so = object_path(job.stem, cache_dir())
    try:
        if not so.exists():
            _compile_one(job.read_text(), so, alive)
    except Abandoned:
        raise
    except Exception:                         # noqa: BLE001 - a failed compile stays symbolic
        so.parent.mkdir(parents=True, exist_ok=True)
        so.with_suffix(".failed").write_text("compile failed\n")


def _drain_queue() -> None:
    """Background compiler: compile every queued NLP, one at a time, then exit."""
    root = cache_dir()
    drain(root / "queue", root / "compiling.lock", _compile_job)


if __name__ == "__main__":
    lower_priority()
    _drain_queue()

"""The background compiler: a queue of functions to compile, its workers and their priority.

A process that meets a function without a compiled object (an NLP of
:mod:`sstopt.solvers.compiled`, a shooting function of
:mod:`sstopt.solvers.indirect.native`) queues it (:func:`enqueue`) and goes on
with the symbolic function; a detached worker process compiles the queued jobs
one at a time (:func:`drain`), for the next solve in this process or the next.

Ownership
    The asking process is recorded as an *owner* of its job
    (``<key>.<pid>.owner``).  A job is compiled only while one of its owners
    lives: a job whose owners have all gone is dropped (its compiler is
    stopped), and a worker exits when no job with a live owner is left.

Priority: compile what pays
    Compiling costs CPU (:func:`compile_cost_s`); the compiled function saves
    a fraction of each later evaluation.  A job starts at the idle scheduling
    class (:func:`lower_priority`): its worker gets a core only when no solve
    wants one, so that it never slows the run that asked.  Once an owner has
    spent, in the symbolic evaluations of a job, enough CPU that the compiled
    function would already have saved the cost of compiling it
    (:func:`note_use`: the rule of renting until the rent paid equals the price),
    the job is *promoted* (``<key>.pays``) and compiled next by a second worker
    at the normal priority: a sweep's NLPs, solved hundreds of times, are then
    compiled while the sweep runs, and a run that solves each of its NLPs a few
    times leaves the cores to its solves.  The savings add up over processes
    (``<key>.saved`` beside the job): the NLPs of a study run again and again are
    promoted in a later run, once the earlier ones have paid for them.

Detachment
    The workers and their compilers run in process groups of their own, in the
    caller's session (:data:`DETACH`).
"""

from __future__ import annotations

import os
import shutil
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path

from ..io import atomic_write_text

#: A background compile lock older than this is taken as left by a dead process, s.
STALE_LOCK_S = 900.0

#: How often a background compile checks that an owner of its job is still alive, s.
OWNER_POLL_S = 0.2

#: How the background workers and their compilers are detached (``subprocess.Popen``
#: keywords): a process group of their own, so that a Ctrl-C at the terminal (sent to the
#: foreground group) does not reach them and a compiler's children are stopped with it
#: (``os.killpg``), but the caller's session.  A new session (``start_new_session``) is a
#: new scheduling autogroup on Linux (``/proc/sys/kernel/sched_autogroup_enabled``), which
#: the scheduler weighs like the user's whole session, whatever its nice value or
#: ``SCHED_IDLE``: the idle compiler then took about half of the two cores from the solves
#: it was meant to leave alone (benchmarks/bench_first_run.py; README, Performance).
DETACH = {"process_group": 0}

#: CPU seconds of compiling a function, estimated from the characters of its serialized
#: graph: a fixed part and a part per character (``1.5 s + 6 s`` per million characters,
#: measured on the ascent's NLPs: 2 s up to 200 k characters, 5.6 s at 680 k, 17 s at
#: 2.7 M; benchmarks/bench_compile_pays.py).  The shooting Jacobians compile faster than
#: this says (9-12 s at 4-5 M characters): the estimate errs on the side of not compiling.
COMPILE_S_FIXED = 1.5
COMPILE_S_PER_CHAR = 6e-6

#: Suffix of the marker that promotes a queued job to the normal-priority worker.
PAYS = ".pays"


class Abandoned(Exception):
    """Every process that asked for a background job has gone: the job is dropped."""


def compile_cost_s(size: int) -> float:
    """Estimated CPU seconds of compiling a function of ``size`` serialized characters."""
    return COMPILE_S_FIXED + COMPILE_S_PER_CHAR * max(0, int(size))


# ----------------------------------------------------------------------
# the owners' side: queue, account, promote
_JOBS: dict[str, tuple[Path, Path, str]] = {}      # key -> (queue, lock, worker module)
_PRIOR: dict[str, float] = {}      # key -> what the earlier processes' evaluations would have saved
_OWN: dict[str, float] = {}        # key -> what this process's would have saved, CPU s

#: Suffix of the file that keeps, across processes, the CPU seconds a queued job's compiled
#: function would have saved so far (:func:`note_use`; removed once the job is compiled).
SAVED = ".saved"

#: How much a job's savings in this process grow, as a fraction of its compile cost, between
#: two looks of :func:`note_use` at the queue (its owners counted, ``<key>.saved`` written):
#: a look costs about 0.5 ms (a directory scan and a file written), a symbolic shooting
#: residual about 5 ms, so every evaluation's look would have cost a tenth of it.
LOOK_STEP = 1.0 / 32
_LOOKED: dict[str, tuple[float, int]] = {}   # key -> (this process's savings, owners) then


def enqueue(queue: Path, lock: Path, key: str, serialized: str, worker: str) -> bool:
    """Queue a serialized function as job ``key``; start the background worker unless one runs.

    Parameters
    ----------
    queue : Path
        Folder of the jobs (``<key>.casadi``, written atomically).
    lock : Path
        The idle worker's lock file: one younger than :data:`STALE_LOCK_S` means
        a worker runs and will take the job (the promoted jobs' worker has
        :func:`pays_lock`).
    key : str
        The job's name (its object's cache key).
    serialized : str
        The job's text, read back by ``worker``: ``casadi.Function.serialize()`` of
        the function to compile (after a line naming it, for the shooting's).
    worker : str
        The module the worker runs (``python -m worker [--pays]``, detached); it
        calls :func:`worker_main`.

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
        # a queue is a cache: its files need no flush to the disk (a crash loses a job)
        atomic_write_text(queue / f"{key}.{pid}.owner", _start_time(pid) or "", durable=False)
        job = queue / f"{key}.casadi"
        if not job.exists():
            (queue / f"{key}{PAYS}").unlink(missing_ok=True)    # a stale promotion
            atomic_write_text(job, serialized, durable=False)
    except OSError:
        return False                          # read-only or full cache: stay symbolic
    _JOBS[key] = (queue, lock, worker)
    _PRIOR.setdefault(key, _read_saved(queue, key))
    return _start_worker(lock, worker)


def reset_accounting() -> None:
    """Forget this process's queued jobs and their savings (a process that changes its cache)."""
    _JOBS.clear()
    _PRIOR.clear()
    _OWN.clear()
    _LOOKED.clear()


def _read_saved(queue: Path, key: str) -> float:
    """What the earlier processes' symbolic evaluations of job ``key`` would have saved, s."""
    try:
        value = float((queue / f"{key}{SAVED}").read_text())
    except (OSError, ValueError):
        return 0.0
    return value if value >= 0.0 else 0.0


def pays_lock(lock: Path) -> Path:
    """The lock file of the worker of promoted jobs, beside the idle worker's ``lock``."""
    return lock.with_name(f"{lock.stem}-pays{lock.suffix}")


def note_use(info: dict, cpu_s: float, saved_fraction: float) -> bool:
    """Account ``cpu_s`` of symbolic evaluation of a queued job; promote it once compiling pays.

    Parameters
    ----------
    info : dict
        The lookup's record of the function (``key``, ``size``, ``queued``,
        ``compiled``); ``promoted`` is set in it when the job is promoted.
    cpu_s : float
        CPU seconds this process just spent evaluating the symbolic function.
    saved_fraction : float
        The fraction of that time the compiled function would have saved.

    Returns
    -------
    bool
        True when this call promoted the job (:data:`PAYS` marker written and the
        normal-priority worker started): the savings have reached
        :func:`compile_cost_s`: those of the earlier processes (kept in ``<key>.saved``
        beside the job) and this process's (over every lookup of the job) times the
        number of processes that own the job (a sweep's workers use it alike).  The
        owners are counted, and ``<key>.saved`` written, on the first call and then
        each time this process's savings have grown by :data:`LOOK_STEP` of the cost.
    """
    key = info.get("key")
    job = _JOBS.get(key)
    if info.get("compiled") or not info.get("queued") or info.get("promoted") or job is None:
        return False
    queue, lock, worker = job
    _OWN[key] = own = _OWN.get(key, 0.0) + saved_fraction * max(0.0, cpu_s)
    cost = compile_cost_s(info.get("size", 0))
    looked = _LOOKED.get(key)
    look = looked is None or own - looked[0] >= LOOK_STEP * cost
    if look:
        # the processes that use the job at once (a sweep's workers) are taken to use it alike
        _LOOKED[key] = (own, max(1, sum(1 for _ in queue.glob(f"{key}.*.owner"))))
    saved = _PRIOR.get(key, 0.0) + _LOOKED[key][1] * own
    if saved < cost:
        if look:
            try:                              # for the next processes (two at once may
                atomic_write_text(queue / f"{key}{SAVED}", repr(saved),  # lose one)
                                  durable=False)
            except OSError:
                pass
        return False
    try:
        atomic_write_text(queue / f"{key}{PAYS}", "", durable=False)
    except OSError:
        return False
    info["promoted"] = _start_worker(pays_lock(lock), worker, "--pays")
    return info["promoted"]


def _start_worker(lock: Path, worker: str, *args: str) -> bool:
    """Start ``python -m worker *args`` unless the worker of ``lock`` runs; False if it cannot."""
    try:
        if lock.exists() and time.time() - lock.stat().st_mtime < STALE_LOCK_S:
            return True
        lock.unlink(missing_ok=True)
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return True                           # another process just started a worker
    except OSError:
        return False
    os.close(fd)
    try:
        _spawn_worker(worker, *args)
    except OSError:
        lock.unlink(missing_ok=True)
        return False
    return True


def _spawn_worker(module: str, *args: str) -> None:
    """Start ``python -m module *args`` detached (it stops when its jobs' owners have gone).

    The idle worker is also started under ``nice 19`` (where ``SCHED_IDLE`` does not
    exist); the worker of promoted jobs (``--pays``) at the caller's priority.
    """
    import subprocess  # noqa: PLC0415  (only to start the compiler: not on a solve's path)

    cmd = [sys.executable, "-m", module, *args]
    if "--pays" not in args and shutil.which("nice"):
        cmd = ["nice", "-n", "19", *cmd]     # leave the cores to the solves
    subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                     stderr=subprocess.DEVNULL, close_fds=True, **DETACH)


# ----------------------------------------------------------------------
# the workers' side
def worker_main(argv: list[str], drain_kind: Callable[[bool], None]) -> None:
    """A worker's body: ``drain_kind(pays)``, at idle priority unless ``--pays`` is in ``argv``.

    ``drain_kind`` runs :func:`drain` on its queue for the promoted jobs (True)
    or the others (False).
    """
    pays = "--pays" in argv
    if not pays:
        lower_priority()
    drain_kind(pays)


def lower_priority() -> None:
    """Put this process (and the compilers it starts) in the idle scheduling class.

    ``SCHED_IDLE`` (Linux) runs it only on a core no other process of its
    scheduling group wants (:data:`DETACH`), so a background compile never takes
    CPU from a solve; elsewhere ``nice 19``.
    """
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        try:
            os.nice(19)
        except OSError:
            pass


def run_compiler(cmd: list[str], alive: Callable[[], bool] | None = None,
                 timeout: float = 3600.0) -> None:
    """Run the compiler ``cmd``; stop it and raise :class:`Abandoned` once ``alive()`` fails.

    Parameters
    ----------
    cmd : list of str
        The command (:func:`sstopt.solvers.compiled.cc_command`).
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
    # the driver alone left cc1 compiling, orphaned, after its owners had gone); a group, not
    # a session: see DETACH
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, **DETACH)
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


def promoted(queue: Path, key: str) -> bool:
    """Whether job ``key`` has been promoted to the normal-priority worker (:func:`note_use`)."""
    return (queue / f"{key}{PAYS}").exists()


def _forget(queue: Path, job: Path) -> None:
    """Remove ``job``, its owner files and its promotion marker."""
    job.unlink(missing_ok=True)
    (queue / f"{job.stem}{PAYS}").unlink(missing_ok=True)
    for f in queue.glob(f"{job.stem}.*.owner"):
        f.unlink(missing_ok=True)


def drain(queue: Path, lock: Path, run_job: Callable[[Path, Callable[[], bool]], None], *,
          pays: bool = False) -> None:
    """A worker's loop: ``run_job(job, alive)`` for every owned job of its kind, oldest first.

    ``lock`` is the idle worker's lock file, as :func:`enqueue` takes it.  The idle
    worker (``pays=False``) takes the jobs that are not promoted, the other one
    (holding :func:`pays_lock`) only the promoted jobs.  A job none of whose owners lives is
    dropped unrun; ``run_job`` compiles one job (or marks it failed) and raises
    :class:`Abandoned` when ``alive()`` turns false meanwhile: no owner of the
    job lives, or (for the idle worker) the job has been promoted, which the
    other worker then compiles.  A finished or dropped job's files are removed,
    the lock kept fresh (and holding this process's pid) while jobs remain, and
    removed at the end: the worker exits when no owned job of its kind is left.
    """
    def mine(job: Path) -> bool:
        return promoted(queue, job.stem) == pays

    if pays:
        lock = pays_lock(lock)
    try:
        lock.write_text(f"{os.getpid()}\n")
        while True:
            jobs = [j for j in sorted(queue.glob("*.casadi"), key=_mtime) if mine(j)]
            job = next((j for j in jobs if live_owners(queue, j.stem)), None)
            for orphan in jobs[:jobs.index(job) if job else len(jobs)]:
                _forget(queue, orphan)           # every owner gone: nobody waits for it
            if job is None:
                break
            lock.touch()
            try:
                run_job(job, lambda job=job: live_owners(queue, job.stem) > 0 and mine(job))
            except Abandoned:
                pass
            else:                                # compiled (or failed): nothing more to count
                (queue / f"{job.stem}{SAVED}").unlink(missing_ok=True)
            if mine(job):                        # else promoted meanwhile: the other's now
                _forget(queue, job)
    finally:
        lock.unlink(missing_ok=True)


def _mtime(path: Path) -> float:
    """Modification time of ``path`` (0 when it has just been removed)."""
    try:
        return path.stat().st_mtime
    except OSError:
        return 0.0

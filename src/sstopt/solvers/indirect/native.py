"""Compiled shooting functions: CasADi C code, the system C compiler, a disk cache.

A :class:`~.shooter.Shooter` evaluates three functions: the residuals ``r``,
the residuals with their Jacobian ``rJ`` (forward AD through the whole RK4
integration, one sweep in ``n_z + 1`` directions) and the trajectory ``traj``.
In CasADi's virtual machine the Jacobian of the 600-step baseline costs about
nine residual evaluations; as machine code the three run 4-6x faster, with the
same numbers (the same expression graph, no fast-math).  Building the symbolic
Jacobian also costs a few hundredths of a second per process, which a cache hit
skips.

Cache key
    ``sha256`` of :data:`FORMAT`, the CasADi version, the compiler's identity
    and flags (:mod:`sstopt.solvers.compiled`), the sources of :mod:`.shooter`,
    :mod:`.layout` and :mod:`.jacobian` and the shooter's ``key_material``: the
    serialized RK4 step function (canonical system and control law included), the
    start-control function, the Hamiltonian and terminal functions that the
    residuals use, and the layout.  The shooter's graph is built from exactly
    these by :mod:`.shooter`'s code, and ``r``, ``rJ`` and ``traj`` from the
    graph by that code and CasADi's AD, all in the key, so an object whose key
    matches was compiled from exactly these functions: a stale object is
    never used.  On a hit the graph itself is never built.

Queued jobs
    A job holds the serialized function, or for ``rJ`` the residual function ``r``,
    from which the worker derives the Jacobian (:data:`SOURCES`); the graph is the
    one without compiled kernels (:meth:`.shooter.Shooter._plain`).

Modes
    Those of :func:`sstopt.solvers.compiled.default_mode` (``SSTOPT_COMPILE``):
    "off" (symbolic only), "cached" (use objects, never compile), "async"
    (default: a miss queues the serialized function and a detached, niced
    worker generates its C and compiles it for the next run; this run stays
    symbolic), "sync" and "fill" (a miss is compiled before use, for
    benchmarks and tests).  Each function has its own object, compiled when first used
    (the step-halving check's shooter needs only ``r``).  Without a C
    compiler everything stays symbolic.  Objects live in
    ``<cache_dir>/shoot/``; deleting them is always safe.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import time
from pathlib import Path

import casadi as ca

from .. import background, compiled
from .jacobian import jacobian_function

__all__ = ["FORMAT", "NAMES", "compile_sync", "lookup", "object_key", "shooter_key"]

#: Version of this cache's layout and key recipe; bump to invalidate every object.
FORMAT = "2"

#: The shooter functions, by their short names (one object each, compiled when first used).
NAMES = ("r", "rJ", "traj")

#: The function a queued job holds for each name: the Jacobian's job holds the residual
#: function, from which the worker derives it (:func:`.jacobian.jacobian_function`): a
#: fifth of the serialization, and the process that queues it builds no derivative.
SOURCES = {"r": "r", "rJ": "r", "traj": "traj"}

#: The sources the shooting graph is built by (hashed into every key).
_SHOOTER_SOURCES = tuple(Path(__file__).with_name(f) for f in ("shooter.py", "layout.py",
                                                               "jacobian.py"))


def _root() -> Path:
    return compiled.cache_dir() / "shoot"


def shooter_key(material: str, cc_identity: str) -> str:
    """The shooter's key from its ``key_material`` (see the module docstring)."""
    h = hashlib.sha256()
    for part in (FORMAT, ca.__version__, cc_identity, " ".join(compiled.CFLAGS),
                 *(f.read_text() for f in _SHOOTER_SOURCES), material):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


def object_key(shooter_key_: str, name: str) -> str:
    """The key of one function's object (one object per function, compiled on demand)."""
    return hashlib.sha256(f"{shooter_key_}\0{name}".encode()).hexdigest()


def lookup(name: str, material: str, build, *, key: str | None = None,
           mode: str | None = None) -> tuple[ca.Function | None, dict]:
    """The compiled function ``name`` of a shooter, or None (then ``info`` says why).

    Parameters
    ----------
    name : str
        One of :data:`NAMES`.
    material : str
        The shooter's :attr:`~.shooter.Shooter.key_material`.
    build : callable
        ``name -> casadi.Function``: the symbolic function, for the C source on a miss
        (asked for ``SOURCES[name]``: ``r`` for the Jacobian).
    key : str, optional
        :func:`shooter_key`, when already computed for this shooter.
    mode : str, optional
        Default ``$SSTOPT_COMPILE`` (see :mod:`sstopt.solvers.compiled`).

    Returns
    -------
    (function or None, info)
        ``info`` has ``compiled``, ``mode``, ``shooter_key`` and, on a miss,
        ``queued``, ``compile_s`` or ``reason``.
    """
    mode = mode or compiled.default_mode()
    info: dict = {"compiled": False, "mode": mode}
    cc_id = compiled.compiler_identity(compiled.compiler()) if mode != "off" else None
    if cc_id is None:
        info["reason"] = "compilation off" if mode == "off" else "no C compiler"
        return None, info
    info["shooter_key"] = key = key or shooter_key(material, cc_id)
    okey = object_key(key, name)
    so = _root() / f"{okey}.so"
    if (not so.exists() and mode in ("async", "sync", "fill")
            and not so.with_suffix(".failed").exists()):
        import subprocess  # noqa: PLC0415  (only to run the compiler: not on a solve's path)

        try:
            if mode in ("sync", "fill"):      # "fill": what "async" queues (all of them)
                t0 = time.perf_counter()
                compile_sync(okey, _derived(name, build(SOURCES[name])))
                info["compile_s"] = time.perf_counter() - t0
            else:
                info["queued"] = _compile_async(okey, name, build(SOURCES[name]), info)
        except (OSError, subprocess.SubprocessError, RuntimeError) as exc:
            # a cache that cannot compile never stops the solve: it stays symbolic
            info["reason"] = f"compilation failed: {str(exc).splitlines()[0]}"
    if so.exists():
        try:
            fn = ca.external(f"shoot_{name}", str(so))
        except RuntimeError:              # unreadable object: drop it, stay symbolic
            so.unlink(missing_ok=True)
            info["reason"] = f"could not load {so.name}"
        else:
            info["compiled"] = True
            return fn, info
    return None, info


def _write_source(key: str, fn: ca.Function, directory: Path) -> Path:
    """Generate the C of ``fn`` into ``directory/shoot_<key>.c``."""
    directory.mkdir(parents=True, exist_ok=True)
    gen = ca.CodeGenerator(f"shoot_{key}")
    gen.add(fn)
    gen.generate(str(directory) + os.sep)
    return directory / f"shoot_{key}.c"


def compile_sync(key: str, fn: ca.Function, alive=None) -> Path:
    """Compile ``fn`` (object key ``key``) now; the object is published atomically.

    ``alive`` as :func:`sstopt.solvers.background.run_compiler` (the background worker's).
    """
    root = _root()
    root.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=root, prefix=".build-", ignore_cleanup_errors=True) as tmp:
        c_file = _write_source(key, fn, Path(tmp))
        obj = Path(tmp) / f"{key}.so"
        background.run_compiler(compiled.cc_command(c_file, obj), alive)
        os.replace(obj, root / f"{key}.so")
    return root / f"{key}.so"


def _derived(name: str, fn: ca.Function) -> ca.Function:
    """The function ``name`` compiled from ``fn``, the function ``SOURCES[name]``."""
    return fn if SOURCES[name] == name else jacobian_function(fn)


def _compile_async(key: str, name: str, fn: ca.Function, info: dict) -> bool:
    """Queue the function ``name`` for the background worker (``fn``, its source
    :data:`SOURCES`, serialized); start the worker unless one runs.

    The worker (``python -m sstopt.solvers.indirect.native``, at idle priority, one
    at a time; :func:`sstopt.solvers.background.enqueue`) derives and generates the C
    of every queued function and compiles it, so that the solve in hand pays only the
    serialization.  ``info`` gets the job's ``key`` and ``size`` (for :func:`note_use`:
    the source's size, which underestimates a Jacobian's compile).
    """
    root = _root()
    serialized = fn.serialize()
    info.update(key=key, size=len(serialized))
    return background.enqueue(root, root / "compiling.lock", key, f"{name}\n{serialized}",
                              __name__)


#: Fraction of a symbolic shooting function's CPU that its compiled object saves (the
#: compiled functions run 4-6x faster: the module docstring), and of one evaluated around
#: compiled kernels (:mod:`..kernels`): the ascent's compiled Jacobian takes 10 ms against
#: 20 ms around kernels (``benchmarks/bench_shooting_jacobian.py --compiled --kernels``).
SAVED_FRACTION = 0.75
KERNEL_SAVED_FRACTION = 0.5


def note_use(info: dict, cpu_s: float, kernels: bool = False) -> bool:
    """Account ``cpu_s`` of a symbolic evaluation of the function :func:`lookup` queued
    (around compiled kernels when ``kernels``).

    Its compilation moves to the normal priority once the compiled function would have
    saved, over this process's evaluations, what compiling it costs
    (:func:`sstopt.solvers.background.note_use`); True when this call did that.
    """
    return background.note_use(info, cpu_s, KERNEL_SAVED_FRACTION if kernels else SAVED_FRACTION)


def upgrade(name: str, info: dict) -> ca.Function | None:
    """The compiled function ``name`` once a queued object has been published, else None."""
    key = info.get("key")
    if info.get("compiled") or not info.get("queued") or key is None:
        return None
    so = _root() / f"{key}.so"
    if not so.exists():
        return None
    try:
        fn = ca.external(f"shoot_{name}", str(so))
    except RuntimeError:
        return None
    info.update(compiled=True, queued=False)
    return fn


def _compile_job(job: Path, alive) -> None:
    """Compile one queued shooting function unless its object exists; else mark it failed."""
    root = _root()
    key = job.stem
    try:
        if not (root / f"{key}.so").exists():
            name, _, serialized = job.read_text().partition("\n")
            compile_sync(key, _derived(name, ca.Function.deserialize(serialized)), alive)
    except background.Abandoned:
        raise
    except Exception:                         # noqa: BLE001 - a failed compile stays symbolic
        (root / f"{key}.failed").write_text("compile failed\n")


def _worker(pays: bool = False) -> None:
    """Compile every queued function of one kind (promoted or not), oldest first, then return."""
    root = _root()
    background.drain(root, root / "compiling.lock", _compile_job, pays=pays)


if __name__ == "__main__":
    import sys

    background.worker_main(sys.argv[1:], _worker)

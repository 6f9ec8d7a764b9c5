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
    :mod:`sstopt.solvers.background`: the queued NLPs are compiled at the idle
    scheduling class (never slowing the run that asked), oldest first, and only
    while a process that asked for them lives; an NLP whose symbolic solves in
    one process have cost what compiling it would have saved
    (:func:`note_use`, called by each solve) is compiled next at the normal
    priority.  A later process that needs the NLP asks again.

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
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import casadi as ca

from ..io import atomic_write_text
from . import background
from .background import Abandoned

#: Version of the cache layout and key recipe; bump to invalidate every object.
FORMAT = "1"

#: Compiler flags.  -O1: 1.4 s to compile a 24-interval NLP (1.5 MB of C) and 45 %
#: less IPOPT CPU time than the symbolic functions; -O2 compiles 2.5x slower and
#: runs no faster, -O0 compiles 40 % faster and runs 40 % slower (measured on
#: the baseline ascent, one loaded machine, CPU seconds; benchmarks/bench_scaling.py --compiled).
CFLAGS = ("-O1", "-fPIC", "-shared")

#: Modes accepted by :func:`nlpsol` and ``SSTOPT_COMPILE``.
MODES = ("off", "cached", "async", "sync", "fill")

#: Largest serialized NLP graph (``casadi.Function.serialize()``, characters) that
#: "async" mode queues for compilation.  Compiling costs about 1.5 s of CPU plus 6 s per
#: million characters (2 s up to 200 k, 5.6 s at 680 k, 17 s and 660 MB of compiler
#: memory at 2.7 M) and saves 0.015-0.035 s per warm-started solve, so it pays only for
#: an NLP solved about a hundred times: the small meshes that every solve of a sweep or
#: a study goes through (up to about 64 intervals of degree 5 on the ascent, at most
#: 3 s to compile), not the fine meshes of one case's refinement
#: (benchmarks/bench_compile_pays.py).
COMPILE_MAX_BYTES = 400_000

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


#: The derivative functions a symbolic IPOPT solver builds from its oracle (``nlpsol``
#: options: the function names in the solver), which :func:`variant` hands to the next
#: symbolic solver of the same NLP instead of deriving them again.
DERIVATIVES = {"hess_lag": "nlp_hess_l", "jac_g": "nlp_jac_g", "grad_f": "nlp_grad_f"}


def variant(name: str, oracle: ca.Function, info: dict, options: dict,
            derivatives: dict | None = None,
            symbolic: Callable[[str, dict], tuple | None] | None = None):
    """An IPOPT solver of the NLP that :func:`prepare` looked up (``info``), with ``options``.

    Compiled when its object is in the cache, else symbolic; nothing is compiled or
    queued here.  An object that cannot be loaded is dropped (``info`` says why).
    ``derivatives``, a dict the caller keeps for this NLP: the first symbolic solver
    fills it with its derivative functions (:data:`DERIVATIVES`) and the later ones are
    built with them (the same functions: the same iterates, without deriving the
    Hessian of the Lagrangian and the Jacobian again).  ``symbolic(name, options)``,
    when given, returns ``(solver, oracle)``, a symbolic solver of the same NLP around
    compiled kernels and its oracle (:func:`.kernels.nlp_solver`), or None; the later
    symbolic solvers are then built on that oracle (``info["kernels"]`` says so).
    """
    if info.get("compiled"):
        so = object_path(info["key"])
        try:
            return ca.nlpsol(name, "ipopt", str(so), options)
        except RuntimeError as exc:      # unreadable object: drop it, stay symbolic
            info.update(compiled=False,
                        reason=f"could not load {so.name}: {str(exc).splitlines()[0]}")
            so.unlink(missing_ok=True)
    if derivatives:
        functions = {k: v for k, v in derivatives.items() if k != ORACLE}
        return ca.nlpsol(name, "ipopt", derivatives.get(ORACLE, oracle),
                         {**options, **functions})
    found = symbolic(name, options) if symbolic is not None else None
    if found is not None:
        solver, with_kernels = found
        info["kernels"] = True
        if derivatives is not None:
            derivatives[ORACLE] = with_kernels
    else:
        solver = ca.nlpsol(name, "ipopt", oracle, options)
    if derivatives is not None:
        try:
            derivatives.update({o: solver.get_function(f) for o, f in DERIVATIVES.items()})
        except RuntimeError:             # a solver without one of them: derive each time
            derivatives.clear()
    return solver


#: Key of ``derivatives`` (:func:`variant`) that holds the oracle its functions came from.
ORACLE = "oracle"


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


def _compile_one(serialized: str, so: Path, alive: Callable[[], bool] | None = None) -> None:
    """Generate the C of the NLP's functions, compile it, publish ``so`` atomically.

    ``alive`` as :func:`~.background.run_compiler` (checked again between generating and compiling).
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
        background.run_compiler(cc_command(c_file, out), alive)
        meta = {"c_source_sha256": hashlib.sha256(c_file.read_bytes()).hexdigest(),
                "casadi": ca.__version__, "compiler": compiler_identity(compiler()),
                "flags": list(CFLAGS), "format": FORMAT,
                "c_source_bytes": c_file.stat().st_size}
        so.with_suffix(".json").write_text(json.dumps(meta, indent=1))
        os.replace(out, so)


def _enqueue(key: str, serialized: str) -> bool:
    """Queue the oracle for the background compiler; start it unless one runs."""
    root = cache_dir()
    return background.enqueue(root / "queue", root / "compiling.lock", key, serialized,
                              __name__)


#: Fraction of the CPU of a symbolic IPOPT solve that the compiled functions save (45 %
#: less IPOPT CPU: :data:`CFLAGS`); :func:`note_use` promotes an NLP's compilation with it.
SAVED_FRACTION = 0.45


#: The same fraction for a symbolic solve around compiled kernels (:mod:`.kernels`), whose
#: functions already run mostly as machine code: the compiled NLP saved -0.40 to 0.33 of
#: the kernels' cold-solve CPU, about nothing on the median, over 8 to 64 intervals in
#: both orders (benchmarks/bench_kernels.py); what it does save is building the solver
#: (about 30 ms per NLP), which this small fraction stands for.
KERNEL_SAVED_FRACTION = 0.05


def note_use(info: dict, cpu_s: float) -> bool:
    """Account a symbolic solve of ``cpu_s`` CPU seconds of the NLP :func:`prepare` queued.

    Once the compiled functions would have saved, over this process's solves of the
    NLP, what compiling them costs, its compilation moves to the normal priority
    (:func:`sstopt.solvers.background.note_use`); True when this solve did that.
    """
    fraction = KERNEL_SAVED_FRACTION if info.get("kernels") else SAVED_FRACTION
    return background.note_use(info, cpu_s, fraction)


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


def _drain_queue(pays: bool = False) -> None:
    """Compile every queued NLP of one kind, one at a time, then return.

    ``pays``: the promoted NLPs (:func:`note_use`), else the others; the body of the
    background workers (:func:`sstopt.solvers.background.worker_main`).
    """
    root = cache_dir()
    background.drain(root / "queue", root / "compiling.lock", _compile_job, pays=pays)


if __name__ == "__main__":
    background.worker_main(sys.argv[1:], _drain_queue)

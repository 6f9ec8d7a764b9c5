"""Compiled kernels: the small scalar functions at the leaves of a symbolic graph, as machine code.

A symbolic NLP (:mod:`.collocation`, :mod:`.multiphase`) is an ``MX`` graph around a
few small ``SX`` functions that it maps over the mesh: the scaled dynamics, path and
running cost at one collocation point (:func:`.layout.phase_block`).  CasADi's virtual
machine spends most of a symbolic solve inside those functions and their
derivatives.  :func:`kernel` returns a copy of such a function that CasADi compiles
(its ``jit``, with the ``shell`` importer); the derivative functions that the NLP's
Hessian and Jacobian ask of it are compiled in turn, when first asked for.  The copy
computes with the same operations in the same order, and the graph around it is
unchanged: the same iterates, bit for bit.

Where the whole NLP's compiled object is not in the cache (:mod:`.compiled`), this
makes a symbolic solve run at about the compiled NLP's speed: the ascent's kernels
cost about 2 s of compiler CPU once per machine, whatever the mesh, against 2-17 s
for compiling each mesh's NLP (benchmarks/bench_kernels.py, README Performance).
The indirect shooting (:mod:`.indirect.shooter`) runs around its RK4 step as a kernel,
whose derivative is asked for one direction at a time (``max_num_dir``): one small
derivative object instead of the 450 kB source of every shooting direction at once,
which took 4-7 s to compile.

The objects are cached on disk (``<cache>/kernels``) by the SHA-256 of their C
source, the compiler's identity and flags (the compiler command is
``kernel_cc.sh``, a POSIX shell script), so each kernel compiles once per
machine, by one process at a time; CasADi writes its sources and libraries into a
directory of this process, removed at exit.

Kernels are used in the modes that compile (``SSTOPT_COMPILE`` "async", "sync",
"fill") when a C compiler works; never in "off" or "cached".  A kernel that fails to
compile turns them off for the process (:func:`failed`), and the symbolic functions
serve instead.
"""

from __future__ import annotations

import atexit
import hashlib
import os
import shlex
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import casadi as ca

from . import compiled

#: The compiler command's script (POSIX shell) and the markers it leaves when it was
#: interrupted, or found another process compiling the same object.
SCRIPT = Path(__file__).with_name("kernel_cc.sh")
INTERRUPTED = "interrupted"
BUSY = "busy"

#: Compiler flags of the kernels (as :data:`.compiled.CFLAGS`: -O1).
KERNEL_FLAGS = ("-O1",)

#: Largest kernel compiled, in ``SX`` instructions (``Function.n_instructions``): a
#: larger function (a user's deck of thousands of operations) stays symbolic, so that
#: its derivatives never take the compiler minutes.  The ascent's scaled dynamics have
#: 137 instructions; they and the four derivatives its NLP asks for are 7-79 kB of C,
#: 2.0-2.2 s of compiler CPU in all (benchmarks/bench_kernels.py): the limit, about 7
#: times that, bounds the one compile to some 15 s.
KERNEL_MAX_INSTRUCTIONS = 1_000

#: The process's kernels by the SHA-256 of the serialized function (and its options), and
#: those whose ``.ready`` file this process has written.
_MEMO: dict[str, ca.Function] = {}
_MARKED: set[str] = set()

#: Symbolic CPU seconds (NLP solves and shooting evaluations without kernels) after which
#: the default mode compiles kernels: what compiling the ascent's NLP kernels costs
#: (2.0-2.2 s of compiler CPU, benchmarks/bench_kernels.py), which they then save within
#: a few seconds of symbolic solving (they halve it; a shooting Jacobian takes a fifth).
KERNEL_PAYS_S = 2.0

#: This process's symbolic CPU seconds without kernels (:func:`note_symbolic`), and the
#: number of kernels handed out (:func:`kernel`).
_SYMBOLIC_S: list[float] = [0.0]
_HANDED: list[int] = [0]

#: Why kernels are off in this process (empty while they are on).
_OFF: list[str] = []

#: The cache's lock directories that were held when a kernel of this process was busy
#: (another process compiling it): no NLP is built around kernels while one of them is
#: still held, younger than :data:`LOCK_STALE_S` (:func:`_busy`).
_WAITING: set[str] = set()

#: Age of a lock left over from a killed process (``kernel_cc.sh``'s LOCK_STALE_MIN), s.
LOCK_STALE_S = 120.0

#: This process's jit directory (created on first use, removed at exit) and its pid (a
#: forked worker makes its own).
_WORKDIR: list[str] = []
_WORKDIR_PID: list[int] = []


def enabled(mode: str | None = None) -> bool:
    """True when :func:`kernel` compiles: a compiling ``mode`` and a working C compiler."""
    if _OFF or (mode or compiled.default_mode()) not in ("async", "sync", "fill"):
        return False
    return compiled.compiler_identity(compiled.compiler()) is not None


def off_reason() -> str | None:
    """Why kernels were turned off in this process (None while they are on)."""
    return _OFF[0] if _OFF else None


def kernel(fn: ca.Function, options: dict | None = None, *, mode: str | None = None,
           max_instructions: int | None = None) -> ca.Function:
    """The compiled copy of the ``SX`` function ``fn``, or ``fn`` itself.

    Parameters
    ----------
    fn : casadi.Function
        An ``SX`` function (anything else is returned as it is).
    options : dict, optional
        The options ``fn`` was built with (``cse``, ``der_options``...), kept.
    mode : str, optional
        The compile mode (default ``$SSTOPT_COMPILE``); see :func:`enabled`.
    max_instructions : int, optional
        The largest ``fn`` compiled (default :data:`KERNEL_MAX_INSTRUCTIONS`); a caller
        whose derivatives stay small (a bounded number of directions,
        ``max_num_dir``) may allow more.

    Returns
    -------
    casadi.Function
        The copy, with the same inputs, outputs and names, compiled on construction;
        ``fn`` when kernels are off, ``fn`` is not ``SX`` or is larger than
        ``max_instructions``, compiling it has not paid yet ("async":
        :func:`note_symbolic`), or compiling failed (:func:`failed`).

    Raises
    ------
    KeyboardInterrupt
        The compiler was interrupted.
    """
    if not enabled(mode) or not fn.is_a("SXFunction") \
            or fn.n_instructions() > (max_instructions or KERNEL_MAX_INSTRUCTIONS):
        return fn
    options = dict(options or {})
    key = hashlib.sha256((fn.serialize() + repr(sorted(options.items()))).encode()).hexdigest()
    hit = _MEMO.get(key)
    if hit is None:
        mode = mode or compiled.default_mode()
        if mode == "async" and _SYMBOLIC_S[0] < KERNEL_PAYS_S and not _ready(key).exists():
            return fn                      # not paid for yet (:func:`note_symbolic`)
        xin = fn.sx_in()
        try:
            hit = ca.Function(fn.name(), xin, fn.call(xin), fn.name_in(), fn.name_out(),
                              {**options, **jit_options()})
        except RuntimeError as exc:
            failed(exc)
            return fn
        _MEMO[key] = hit
    _HANDED[0] += 1
    return hit


def note_symbolic(cpu_s: float) -> None:
    """Account ``cpu_s`` CPU seconds of a symbolic NLP solve or shooting evaluation without
    kernels (:mod:`.collocation`, :mod:`.indirect.shooter`).

    In the default mode ("async") a kernel is compiled only once this process's
    symbolic solves have cost :data:`KERNEL_PAYS_S` (or another process has compiled
    it: its ``.ready`` file): a single solve does not pay for its kernels' compilation,
    a study or a sweep does, within its first seconds.
    """
    _SYMBOLIC_S[0] += cpu_s


def expect_many_solves() -> None:
    """Say that this process (and the workers it forks) will solve many NLPs: kernels are
    compiled on first need, as if the symbolic solves had already paid for them (a
    study of dozens of NLPs, where waiting for :data:`KERNEL_PAYS_S` only delays them)."""
    _SYMBOLIC_S[0] = max(_SYMBOLIC_S[0], KERNEL_PAYS_S)


def _may_pay(mode: str | None) -> bool:
    """Whether :func:`kernel` may hand out a kernel now (False: it would not, in "async",
    before the symbolic solves have paid and while no kernel of the cache is ready)."""
    if (mode or compiled.default_mode()) != "async" or _SYMBOLIC_S[0] >= KERNEL_PAYS_S:
        return True
    try:
        return any(e.name.endswith(".ready")
                   for e in os.scandir(_cache()))
    except OSError:
        return False


def _cache() -> Path:
    """The kernels' folder of the compile cache: their objects, ``.ready`` files and locks."""
    return compiled.cache_dir() / "kernels"


def _ready(key: str) -> Path:
    """The file that says the kernel ``key`` and its derivatives are in the cache."""
    return _cache() / f"{key}.ready"


def _mark_ready() -> None:
    """Every kernel of the process has served a solver (its derivatives compiled); each
    is marked once per process (:data:`_MARKED`), not looked at again by every solver."""
    for key in _MEMO.keys() - _MARKED:
        path = _ready(key)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.touch()
        except OSError:
            return
        _MARKED.add(key)


def nlp_solver(build: Callable[[], ca.Function], mode: str | None = None
               ) -> Callable[[str, dict], tuple | None]:
    """The ``symbolic`` hook of :func:`.compiled.variant` for an NLP whose oracle around
    kernels ``build()`` returns (built only when a symbolic solver is wanted).

    The hook returns ``(solver, oracle)``, an IPOPT solver of that oracle with the
    options it is given, or None when kernels are off (``mode``, :func:`enabled`) or one
    of the derivatives its solver asks for does not compile (:func:`failed`).
    """
    def solver(name: str, options: dict) -> tuple | None:
        if not enabled(mode):
            return None
        if not _may_pay(mode) or _busy():
            return None                      # no kernel could be handed: no graph built
        handed = _HANDED[0]
        try:
            oracle = build()
            if _HANDED[0] == handed:         # no kernel in it (not paid for yet)
                return None
            solver = ca.nlpsol(name, "ipopt", oracle, options)
        except RuntimeError as exc:
            failed(exc)                      # KeyboardInterrupt if it was interrupted
            return None
        _mark_ready()
        return solver, oracle
    return solver


def failed(exc: BaseException) -> None:
    """A kernel (or a derivative of one) did not compile: kernels off for the process.

    Unless another process was compiling the same object (the script's lock): then this
    one goes on with the symbolic function and asks again next time.

    Raises
    ------
    KeyboardInterrupt
        When the cause was the user's interrupt reaching the compiler (the process
        itself ignores it while CasADi waits for the compiler: ``system(3)``).
    """
    here = Path(_WORKDIR[0]) if _WORKDIR_PID == [os.getpid()] else None
    if here is not None and (here / INTERRUPTED).exists():
        (here / INTERRUPTED).unlink(missing_ok=True)
        raise KeyboardInterrupt("the kernel compiler was interrupted")
    if here is not None and (here / BUSY).exists():
        (here / BUSY).unlink(missing_ok=True)           # another process compiles it
        _WAITING.update(_locks())
        return
    if not _OFF:
        _OFF.append(f"a kernel did not compile: {str(exc).splitlines()[0] if str(exc) else exc}")


def _locks() -> set[str]:
    """The lock directories of the kernel cache younger than :data:`LOCK_STALE_S`."""
    now = time.time()
    try:
        return {e.name for e in os.scandir(_cache())
                if e.name.endswith(".lock") and now - e.stat().st_mtime < LOCK_STALE_S}
    except OSError:
        return set()


def _busy() -> bool:
    """Whether another process still compiles an object that was busy for this one.

    Then an NLP's solver is built symbolic at once: around kernels, building it would
    stop at the same busy object (a tenth of a second spent for nothing) and be built
    again without them.  Locks taken since do not count: a process compiling another
    kernel (the shooting's) does not keep the NLPs from the kernels already cached.
    """
    if _WAITING:
        _WAITING.intersection_update(_locks())
    return bool(_WAITING)


def jit_options() -> dict:
    """CasADi's options that compile a function with the caching compiler command."""
    cc = shutil.which(compiler_name := compiled.compiler()) or compiler_name
    stamp = compiled.compiler_identity(compiler_name) or cc
    command = " ".join(shlex.quote(a) for a in (
        "sh", str(SCRIPT), str(_cache()), stamp, cc))
    # CasADi's own clean-up would run after the directory is gone (at the interpreter's
    # exit) and warn: the directory goes whole at exit instead
    return {"jit": True, "compiler": "shell", "jit_cleanup": False,
            "jit_options": {"compiler": command, "flags": list(KERNEL_FLAGS),
                            # the compiler step makes the shared object itself (cached
                            # whole: a hit runs no compiler); the link step only copies it
                            "compiler_setup": "-fPIC -shared", "linker": "cp",
                            "linker_output_flag": "", "linker_setup": "",
                            "directory": _workdir() + os.sep,
                            "cleanup": False, "verbose": False}}


def _workdir() -> str:
    """This process's directory for CasADi's jit sources and libraries."""
    if _WORKDIR_PID != [os.getpid()]:
        path = tempfile.mkdtemp(prefix="sstopt-kernels-")
        _WORKDIR[:], _WORKDIR_PID[:] = [path], [os.getpid()]
        atexit.register(_remove, path, os.getpid())
    return _WORKDIR[0]


def _remove(path: str, pid: int) -> None:
    """Remove the jit directory ``path`` at exit of the process ``pid`` that made it."""
    if os.getpid() == pid:
        shutil.rmtree(path, ignore_errors=True)


def reset() -> None:
    """Forget the process's kernels and turn them on again (tests)."""
    _MEMO.clear()
    _MARKED.clear()
    _OFF.clear()
    _WAITING.clear()
    _SYMBOLIC_S[0] = 0.0


__all__ = ["KERNEL_FLAGS", "KERNEL_MAX_INSTRUCTIONS", "KERNEL_PAYS_S", "enabled", "failed",
           "expect_many_solves", "jit_options", "kernel", "nlp_solver", "note_symbolic",
           "off_reason", "reset"]

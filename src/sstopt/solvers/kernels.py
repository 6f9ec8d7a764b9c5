"""Compiled kernels: the small scalar functions at the leaves of a symbolic graph, as machine code.

A symbolic NLP (:mod:`.collocation`, :mod:`.multiphase`) or shooting function
(:mod:`.indirect.shooter`) is an ``MX`` graph around a few small ``SX`` functions that
it maps over the mesh or accumulates over the steps: the scaled dynamics, path and
running cost at one collocation point, one integration step.  CasADi's virtual
machine spends most of a symbolic solve inside those functions and their
derivatives.  :func:`kernel` returns a copy of such a function that CasADi compiles
(its ``jit``, with the ``shell`` importer); the derivative functions that the NLP's
Hessian and Jacobian, or the shooting Jacobian, ask of it are compiled in turn, when
first asked for.  The copy computes with the same operations in the same order, and
the graph around it is unchanged.

Where the whole NLP's compiled object is not in the cache (:mod:`.compiled`), this
makes a symbolic solve run at about the compiled speed: a kernel family costs about
a second of compiler time once, whatever the mesh, against the several seconds that
compiling each mesh's NLP costs (README, Performance).

The objects are cached on disk (``<cache>/kernels``) by the SHA-256 of their C
source, the compiler's identity and flags (the compiler command is
``kernel_cc.sh``, a POSIX shell script), so each kernel compiles once per
machine; CasADi writes its sources and libraries into a directory of this process,
removed at exit.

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
#: no derivative of it takes the compiler minutes.  The ascent's dynamics have about
#: 500, its integration step about 10,000.
KERNEL_MAX_INSTRUCTIONS = 100_000

#: The process's kernels by the SHA-256 of the serialized function (and its options).
_MEMO: dict[str, ca.Function] = {}

#: Why kernels are off in this process (empty while they are on).
_OFF: list[str] = []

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


def kernel(fn: ca.Function, options: dict | None = None, *, mode: str | None = None
           ) -> ca.Function:
    """The compiled copy of the ``SX`` function ``fn``, or ``fn`` itself.

    Parameters
    ----------
    fn : casadi.Function
        An ``SX`` function (anything else is returned as it is).
    options : dict, optional
        The options ``fn`` was built with (``cse``, ``der_options``...), kept.
    mode : str, optional
        The compile mode (default ``$SSTOPT_COMPILE``); see :func:`enabled`.

    Returns
    -------
    casadi.Function
        The copy, with the same inputs, outputs and names, compiled on construction;
        ``fn`` when kernels are off, ``fn`` is not ``SX`` or is larger than
        :data:`KERNEL_MAX_INSTRUCTIONS`, or compiling failed (:func:`failed`).

    Raises
    ------
    KeyboardInterrupt
        The compiler was interrupted.
    """
    if not enabled(mode) or not fn.is_a("SXFunction") \
            or fn.n_instructions() > KERNEL_MAX_INSTRUCTIONS:
        return fn
    options = dict(options or {})
    key = hashlib.sha256((fn.serialize() + repr(sorted(options.items()))).encode()).hexdigest()
    hit = _MEMO.get(key)
    if hit is None:
        xin = fn.sx_in()
        try:
            hit = ca.Function(fn.name(), xin, fn.call(xin), fn.name_in(), fn.name_out(),
                              {**options, **jit_options()})
        except RuntimeError as exc:
            failed(exc)
            return fn
        _MEMO[key] = hit
    return hit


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
        try:
            oracle = build()
            return ca.nlpsol(name, "ipopt", oracle, options), oracle
        except RuntimeError as exc:
            failed(exc)                      # KeyboardInterrupt if it was interrupted
            return None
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
        return
    if not _OFF:
        _OFF.append(f"a kernel did not compile: {str(exc).splitlines()[0] if str(exc) else exc}")


def jit_options() -> dict:
    """CasADi's options that compile a function with the caching compiler command."""
    cc = shutil.which(compiler_name := compiled.compiler()) or compiler_name
    stamp = compiled.compiler_identity(compiler_name) or cc
    command = " ".join(shlex.quote(a) for a in (
        "sh", str(SCRIPT), str(compiled.cache_dir() / "kernels"), stamp, cc))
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
    _OFF.clear()


__all__ = ["KERNEL_FLAGS", "KERNEL_MAX_INSTRUCTIONS", "enabled", "failed", "jit_options",
           "kernel", "nlp_solver", "off_reason", "reset"]

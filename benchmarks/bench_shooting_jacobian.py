"""The shooting Jacobian ``rJ`` of the seed's heat-limited polish: two constructions side by side.

``forward``
    what :class:`sstopt.solvers.indirect.shooter.Shooter` builds
    (:func:`sstopt.solvers.indirect.jacobian.forward_jacobian`): the forward
    derivative of the residual function in ``n_z + 1`` directions, one sweep;
``jacobian``
    the construction before it: ``ca.jacobian`` of the residuals' graph in
    ``z`` and in ``L``.

For each: the CPU seconds to build the function, and of one evaluation in
CasADi's virtual machine (what a run without compiled objects computes: the
lambda_Q search evaluates it about 60 times), as medians of ``--rounds`` rounds
(the two alternating) of ``--calls`` calls, at the point of the polish's first
Jacobian; the largest difference between the two answers.  With
``--compiled`` also the generated C's size, the compile's wall seconds
(``cc -O1``) and one evaluation as machine code.  With ``--kernels`` also the
``forward`` construction around compiled kernels (:mod:`sstopt.solvers.kernels`: the
RK4 step and its derivative in ``d`` directions, ``max_num_dir``; the Jacobian's
directions padded to a multiple of ``d`` as the shooter does) for ``d`` = 1, 2, 3 and
all of them: the wall seconds of building it on an empty kernel cache (the compiles),
one evaluation, and the largest difference from the virtual machine's answer.

Run: ``python benchmarks/bench_shooting_jacobian.py [--rounds 5] [--calls 5] [--compiled]
[--kernels] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import tempfile
import time

import casadi as ca
import numpy as np
from _common import finish

os.environ["SSTOPT_COMPILE"] = "off"      # the symbolic functions, before sstopt is imported


def _captured_point():
    """The shooter and the arguments of the first Jacobian of the heat-limited polish."""
    import sstopt.solvers.indirect.shooter as sh
    from sstopt.studies import reproduce as rp

    seen: dict = {}
    call = sh.Shooter._call

    def spy(self, name, *args):
        if name == "rJ" and "args" not in seen:
            seen.update(shooter=self, args=args)
        return call(self, name, *args)

    sh.Shooter._call = spy
    try:
        base = rp._task_cold(rp.config_case("baseline", "constrained"))
        rp._task_polish(base)
    finally:
        sh.Shooter._call = call
    return seen["shooter"], seen["args"]


def _cpu(fn) -> tuple[float, object]:
    c0 = time.process_time()
    out = fn()
    return time.process_time() - c0, out


def _compiled(fn: ca.Function, name: str) -> tuple[ca.Function, float, int]:
    """``fn`` as machine code, the compile's wall seconds and the C file's size (bytes)."""
    from sstopt.solvers import compiled

    tmp = tempfile.mkdtemp(prefix="bench_rj_")
    gen = ca.CodeGenerator(f"{name}.c")
    gen.add(fn)
    gen.generate(tmp + os.sep)
    c_file, so = os.path.join(tmp, f"{name}.c"), os.path.join(tmp, f"{name}.so")
    t0 = time.perf_counter()
    subprocess.run(compiled.cc_command(c_file, so), check=True, capture_output=True)
    return ca.external(fn.name(), so), time.perf_counter() - t0, os.path.getsize(c_file)


def _around_kernels(sh, point, calls: int, rounds: int) -> dict:
    """The shooter's ``rJ`` around kernels, for several derivative directions ``d``."""
    import copy

    from sstopt.solvers import kernels
    from sstopt.solvers.indirect import shooter as shooter_module

    ref = sh._symbolic("rJ")(*point)
    out = {}
    nd = sh.layout.n_z + 1
    for d in (1, 2, 3, nd):
        os.environ["SSTOPT_CACHE_DIR"] = tempfile.mkdtemp(prefix="bench_rj_kernels_")
        os.environ["SSTOPT_COMPILE"] = "sync"
        kernels.reset()
        shooter_module.KERNEL_DIRECTIONS = d
        twin = copy.copy(sh)
        twin._exprs, twin._symbolic_functions, twin._kernels = None, {}, True
        t0 = time.perf_counter()
        fn = twin._symbolic("rJ")
        build_s = time.perf_counter() - t0
        got = fn(*point)
        evals = []
        for _ in range(max(1, rounds)):
            c, _ = _cpu(lambda fn=fn: [fn(*point) for _ in range(calls)])
            evals.append(c / calls)
        diff = max(float(np.max(np.abs(np.array(x) - np.array(y))))
                   for x, y in zip(got, ref, strict=True))
        out[str(d)] = {"build_wall_s": build_s, "eval_cpu_s": statistics.median(evals),
                       "max_abs_difference": diff, "kernel_graph": twin._kernel_graph}
        print(f"kernels, {d} directions: built (compiles included) in {build_s:.2f} s, "
              f"{out[str(d)]['eval_cpu_s']:.4f} s per evaluation, difference {diff:.1e}")
    os.environ["SSTOPT_COMPILE"] = "off"
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--calls", type=int, default=5)
    ap.add_argument("--compiled", action="store_true")
    ap.add_argument("--kernels", action="store_true")
    ap.add_argument("--json")
    args = ap.parse_args()
    sh, point = _captured_point()
    e = sh._graph()
    z, L = sh._inputs[0], sh._inputs[4]
    build = {}
    from sstopt.solvers.indirect.jacobian import forward_jacobian

    r_fn = sh._symbolic("r")
    build["forward"], fwd = _cpu(lambda: ca.Function(
        "rj_forward", sh._inputs, [e["r"], *forward_jacobian(r_fn, sh._inputs, e["r"])]))
    build["jacobian"], jac = _cpu(lambda: ca.Function(
        "rj_jacobian", sh._inputs, [e["r"], ca.jacobian(e["r"], z), ca.jacobian(e["r"], L)]))
    fns = {"forward": fwd, "jacobian": jac}
    evals: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(max(1, args.rounds)):
        for k, f in fns.items():
            f(*point)
            c, _ = _cpu(lambda f=f: [f(*point) for _ in range(args.calls)])
            evals[k].append(c / args.calls)
    a, b = fwd(*point), jac(*point)
    diff = max(float(np.max(np.abs(np.array(x) - np.array(y)))) for x, y in zip(a, b, strict=True))
    report: dict = {"build_cpu_s": build, "eval_cpu_s": {k: statistics.median(v)
                                                         for k, v in evals.items()},
                    "max_abs_difference": diff}
    print("construction   build CPU s   one evaluation CPU s (median)")
    for k in fns:
        print(f"{k:12s} {build[k]:12.3f} {report['eval_cpu_s'][k]:14.4f}")
    print(f"largest difference between the two answers: {diff:.1e}")
    if args.compiled:
        report["compiled"] = {}
        for k, f in fns.items():
            ext, cc_s, size = _compiled(f, f"rj_{k}")
            ext(*point)
            c, _ = _cpu(lambda ext=ext: [ext(*point) for _ in range(20)])
            report["compiled"][k] = {"compile_wall_s": cc_s, "c_bytes": size,
                                     "eval_cpu_s": c / 20}
            print(f"{k:12s} compiled: {size:,} bytes of C, {cc_s:.1f} s to compile, "
                  f"{c / 20:.4f} s per evaluation")
    if args.kernels:
        report["kernels"] = _around_kernels(sh, point, args.calls, args.rounds)
    finish(report, args.json, "shooting Jacobian")


if __name__ == "__main__":
    main()

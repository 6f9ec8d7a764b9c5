"""Compiled kernels against the symbolic and the compiled NLP, mesh by mesh.

For each uniform mesh (degree 5) the baseline NLP is solved from its energy-state
guess (``cold``) and from its own optimum with its multipliers (``pd``: a refined
level's or a sweep's warm start) three ways, in one process:

``symbolic``
    CasADi's virtual machine for everything (``SSTOPT_COMPILE=off``);
``kernels``
    the symbolic NLP around compiled kernels (:mod:`sstopt.solvers.kernels`): what a
    process runs while an NLP's compiled object does not exist (the default mode,
    here without queueing the NLP for the background compiler);
``compiled``
    the whole NLP compiled (``sync``).

CPU seconds of this process, medians of ``--runs`` (>= 5) solves after one that
builds the solver; ``saved`` is the fraction of the kernels' cold-solve CPU that the
compiled NLP saves (what :data:`sstopt.solvers.compiled.KERNEL_SAVED_FRACTION`
estimates).  Before the table: the kernels' first compilation (an empty cache: CPU of
the compiler processes) and their set-up in a fresh process once cached.  Run:
``python benchmarks/bench_kernels.py [--runs 5] [--meshes 8 16 32 64 128] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

MESHES = (8, 16, 32, 64, 128)

#: The three ways, in the order they run on each mesh (``--reverse``: the other way round).
ORDER = [("symbolic", "off"), ("kernels", "async"), ("compiled", "sync")]

_SETUP = """
import time, resource
from sstopt.config.loader import load_case
from sstopt.ascent import ascent_problem
from sstopt.solvers.collocation import RadauMesh, transcribe
from sstopt.solvers import compiled
compiled._enqueue = lambda key, serialized: False
pr = ascent_problem(load_case("baseline"))
c0 = time.process_time()
tr = transcribe(pr, RadauMesh.uniform(16, 5), compile_mode="async")
tr.solver
ch = resource.getrusage(resource.RUSAGE_CHILDREN)
print(time.process_time() - c0, ch.ru_utime + ch.ru_stime)
"""


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _setup_in_fresh_process() -> tuple[float, float]:
    """(own CPU, compiler CPU) of building a 16-interval NLP's kernel solver."""
    out = subprocess.run([sys.executable, "-c", _SETUP], capture_output=True, text=True,
                         check=True, env=os.environ)
    own, cc = map(float, out.stdout.split())
    return own, cc


def table(runs: int, meshes, caches: tuple[str, str]) -> dict:
    import numpy as np

    from sstopt.ascent import ascent_problem
    from sstopt.config.loader import load_case
    from sstopt.solvers import compiled, kernels
    from sstopt.solvers.collocation import RadauMesh, clear_cache, transcribe

    compiled._enqueue = lambda key, serialized: False      # noqa: ARG005 - no worker
    pr = ascent_problem(load_case("baseline"))
    guess = pr.initial_guess()
    first_own, first_cc = _setup_in_fresh_process()          # empty cache: compiles
    cached_own, cached_cc = _setup_in_fresh_process()        # cached kernels
    print(f"kernels (16 intervals, fresh process): first compile {first_own:.2f} s own + "
          f"{first_cc:.2f} s compiler CPU; cached {cached_own:.2f} s + {cached_cc:.2f} s")
    rows = []
    print(f"{'intervals':>9s} {'iter':>5s} {'symbolic':>9s} {'kernels':>9s} {'compiled':>9s} "
          f"{'saved':>6s} {'pd sym':>8s} {'pd kern':>8s} {'pd comp':>8s}  cold CPU s per solve")
    for K in meshes:
        mesh = RadauMesh.uniform(K, 5)
        row = {"intervals": K}
        ref = None
        for name, mode in ORDER:
            clear_cache()
            # the compiled NLPs in a cache of their own: the kernels' row never finds them
            os.environ["SSTOPT_CACHE_DIR"] = caches[mode == "sync"]
            tr = transcribe(pr, mesh, compile_mode=mode)
            w0 = tr.pack(guess)
            first = tr.solve(w0)                          # builds the solver
            cold = []
            for _ in range(runs):
                c = time.process_time()
                res = tr.solve(w0)
                cold.append(time.process_time() - c)
            pd = []
            for _ in range(runs):
                c = time.process_time()
                tr.solve(first.w, start="primal-dual", lam_w0=first.lam_w, lam_g0=first.lam_g)
                pd.append(time.process_time() - c)
            if ref is None:
                ref = res          # the first way's optimum: the others' differences from it
            row[name] = statistics.median(cold)
            row[f"pd_{name}"] = statistics.median(pd)
            row[f"{name}_w_difference"] = float(np.max(np.abs(res.w - ref.w)))
            row["iterations"] = res.iterations
            if mode == "async":
                row["kernels_used"] = bool(tr.stats["compile"].get("kernels"))
        row["saved"] = 1.0 - row["compiled"] / row["kernels"]
        rows.append(row)
        print(f"{K:9d} {row['iterations']:5d} {row['symbolic']:9.3f} {row['kernels']:9.3f} "
              f"{row['compiled']:9.3f} {row['saved']:6.2f} {row['pd_symbolic']:8.4f} "
              f"{row['pd_kernels']:8.4f} {row['pd_compiled']:8.4f}", flush=True)
    print(f"kernels on: {all(r.get('kernels_used') for r in rows)} ({kernels.off_reason()}); "
          f"largest |w| difference from the first way: kernels "
          f"{max(r['kernels_w_difference'] for r in rows):.1e}, compiled "
          f"{max(r['compiled_w_difference'] for r in rows):.1e}")
    return {"runs": runs, "first": [first_own, first_cc], "cached": [cached_own, cached_cc],
            "meshes": rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--meshes", type=int, nargs="*", default=list(MESHES))
    ap.add_argument("--json", help="write the table to this file")
    ap.add_argument("--reverse", action="store_true",
                    help="run compiled, kernels, symbolic on each mesh (the machine drifts)")
    args = ap.parse_args()
    if args.reverse:
        ORDER.reverse()
    with tempfile.TemporaryDirectory(prefix="bench_kernels_") as tmp:
        os.environ["SSTOPT_CACHE_DIR"] = tmp        # never touch the user's cache
        out = table(max(5, args.runs), args.meshes, (tmp, os.path.join(tmp, "compiled")))
    print(f"load average {os.getloadavg()[0]:.2f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()

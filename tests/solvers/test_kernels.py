"""Compiled kernels: the same numbers as the symbolic functions, a disk cache, failures."""

from __future__ import annotations

import os
import stat
import time

import casadi as ca
import numpy as np
import pytest

from sstopt.ascent import ascent_problem
from sstopt.config.loader import load_case
from sstopt.solvers import background, compiled, kernels
from sstopt.solvers.collocation import RadauMesh, _graph, clear_cache, transcribe
from sstopt.solvers.layout import PhaseLayout

pytestmark = pytest.mark.skipif(compiled.compiler_identity(compiled.compiler()) is None,
                                reason="no C compiler")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private cache directory; the process's kernels forgotten around the test."""
    monkeypatch.setenv("SSTOPT_CACHE_DIR", str(tmp_path / "cache"))
    kernels.reset()
    clear_cache()
    background.reset_accounting()
    yield tmp_path / "cache"
    kernels.reset()
    clear_cache()


def _function(name: str = "f") -> ca.Function:
    x, u = ca.SX.sym("x", 3), ca.SX.sym("u")
    out = ca.vertcat(ca.sin(x[0]) * u, ca.exp(x[1] * x[2]) / (1 + u ** 2),
                     ca.sqrt(x[0] ** 2 + 1) * ca.atan2(x[2], u))
    return ca.Function(name, [x, u], [out], ["x", "u"], ["o"])


def _compiler(tmp_path, body: str) -> str:
    """A compiler command (a shell script) that logs each call to ``calls`` and then runs
    ``body``; ``--version`` is answered by the real compiler."""
    real = compiled.compiler()
    path = tmp_path / "cc.sh"
    path.write_text(f'#!/bin/sh\nif [ "$1" = "--version" ]; then exec {real} --version; fi\n'
                    f'echo "$@" >> {tmp_path}/calls\n{body}\n')
    path.chmod(path.stat().st_mode | stat.S_IEXEC)
    return str(path)


def _calls(tmp_path) -> int:
    log = tmp_path / "calls"
    return len(log.read_text().splitlines()) if log.exists() else 0


def test_a_kernel_computes_the_same_numbers_and_derivatives(cache):
    f = _function()
    k = kernels.kernel(f, mode="sync")
    assert k is not f and kernels.off_reason() is None
    assert k.name_in() == f.name_in() and k.name_out() == f.name_out()
    assert len(list((cache / "kernels").glob("*.so"))) == 1
    X, U = ca.MX.sym("x", 3), ca.MX.sym("u")
    z = ca.vertcat(X, U)

    def derivatives(fn):
        y = fn(X, U)
        lam = ca.DM([0.3, -1.2, 0.7])
        return ca.Function("d", [X, U], [y, ca.jacobian(y, z), ca.hessian(ca.dot(lam, y), z)[0]])

    d_f, d_k = derivatives(f), derivatives(k)
    rng = np.random.default_rng(1)
    for _ in range(5):
        x, u = rng.normal(size=3), float(rng.normal())
        for a, b in zip(d_f(x, u), d_k(x, u), strict=True):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert len(list((cache / "kernels").glob("*.so"))) > 1     # its derivatives compiled too


def test_kernels_are_off_where_nothing_may_compile(cache, monkeypatch):
    f = _function()
    assert kernels.kernel(f, mode="off") is f
    assert kernels.kernel(f, mode="cached") is f
    X = ca.MX.sym("x")
    mx = ca.Function("m", [X], [2 * X])
    assert kernels.kernel(mx, mode="sync") is mx                # not an SX function
    monkeypatch.setattr(kernels, "KERNEL_MAX_INSTRUCTIONS", 3)
    assert kernels.kernel(f, mode="sync") is f                  # too large to compile
    monkeypatch.setenv("SSTOPT_CC", "no-such-compiler-sstopt")
    monkeypatch.setattr(kernels, "KERNEL_MAX_INSTRUCTIONS", 10 ** 6)
    assert kernels.kernel(f, mode="sync") is f                  # no compiler
    assert not (cache / "kernels").exists()


def test_a_kernel_compiles_once_per_machine(cache, tmp_path, monkeypatch):
    monkeypatch.setenv("SSTOPT_CC", _compiler(tmp_path, f'exec {compiled.compiler()} "$@"'))
    a = kernels.kernel(_function(), mode="sync")
    assert _calls(tmp_path) == 1 and a(1.0, 2.0).shape == (3, 1)
    kernels.reset()                       # what another process sees: only the disk cache
    b = kernels.kernel(_function(), mode="sync")
    assert b is not a and _calls(tmp_path) == 1
    np.testing.assert_array_equal(np.asarray(a(0.5, -1.0)), np.asarray(b(0.5, -1.0)))
    kernels.reset()
    kernels.kernel(_function("g"), mode="sync")            # another function: compiled
    assert _calls(tmp_path) == 2


def test_a_kernel_that_does_not_compile_turns_them_off(cache, tmp_path, monkeypatch):
    monkeypatch.setenv("SSTOPT_CC", _compiler(tmp_path, "exit 1"))
    f = _function()
    assert kernels.kernel(f, mode="sync") is f
    assert "did not compile" in kernels.off_reason()
    assert not kernels.enabled("sync")
    assert kernels.kernel(_function("g"), mode="sync").name() == "g"
    assert _calls(tmp_path) == 1                       # not tried again in this process


def test_an_interrupted_compiler_raises_the_interrupt(cache, tmp_path, monkeypatch):
    monkeypatch.setenv("SSTOPT_CC", _compiler(tmp_path, "kill -INT $$; sleep 5"))
    with pytest.raises(KeyboardInterrupt):
        kernels.kernel(_function(), mode="sync")
    assert not list((cache / "kernels").glob("*.so"))
    assert kernels.off_reason() is None                # an interrupt is not a failure


_OTHER = """
import sys
from sstopt.solvers import kernels
sys.path.insert(0, sys.argv[1])
from test_kernels import _function
assert kernels.kernel(_function(), mode="sync") is not None
"""


def test_a_kernel_another_process_compiles_is_not_waited_for(cache, tmp_path, monkeypatch):
    import subprocess
    import sys
    import time

    slow = _compiler(tmp_path, f'sleep 3; exec {compiled.compiler()} "$@"')
    monkeypatch.setenv("SSTOPT_CC", slow)
    other = subprocess.Popen([sys.executable, "-c", _OTHER, os.path.dirname(__file__)],
                             env=os.environ)
    try:
        deadline = time.monotonic() + 20
        while not list((cache / "kernels").glob("*.lock")) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert list((cache / "kernels").glob("*.lock")), "the other process never compiled"
        f = _function()
        t0 = time.monotonic()
        assert kernels.kernel(f, mode="sync") is f          # busy: the symbolic function
        assert time.monotonic() - t0 < 2.0
        assert kernels.off_reason() is None and kernels.enabled("sync")
        # while that lock is held, an NLP's solver is symbolic at once: no graph built
        assert kernels.nlp_solver(lambda: pytest.fail("built"), "sync")("s", {}) is None
    finally:
        assert other.wait(timeout=60) == 0
    assert not kernels._busy()                              # the lock is gone
    assert _calls(tmp_path) == 1                            # the other process's compile
    k = kernels.kernel(f, mode="sync")                      # now the cached object
    assert k is not f and _calls(tmp_path) == 1
    assert not list((cache / "kernels").glob("*.lock"))


def test_the_workdir_is_per_process_and_goes_at_exit(cache):
    kernels.kernel(_function(), mode="sync")
    path = kernels._workdir()
    assert os.path.isdir(path) and kernels._workdir() == path
    kernels._remove(path, os.getpid() + 1)             # another process's exit: kept
    assert os.path.isdir(path)


def test_an_nlp_around_kernels_iterates_as_the_symbolic_one(cache):
    """The symbolic solvers of an NLP whose object is not compiled use the kernels and
    take the same iterates as the plain symbolic functions."""
    pr = ascent_problem(load_case("baseline"))
    mesh = RadauMesh.uniform(8, 5)
    tr = transcribe(pr, mesh, compile_mode="off")
    w0 = tr.pack(pr.initial_guess())
    plain = tr.solve(w0)
    lay = PhaseLayout.single(pr, mesh)
    def with_kernels():
        w, p, J, g, *_ = _graph(pr, mesh, lay, "MX", kernel_mode="sync")
        return ca.Function("nlp", [w, p], [J, g], ["x", "p"], ["f", "g"])

    info = {"compiled": False, "mode": "sync"}
    derivatives: dict = {}
    solver = compiled.variant("k", tr.stats["oracle"], info, tr.stats["ipopt_options"],
                              derivatives, symbolic=kernels.nlp_solver(with_kernels, "sync"))
    assert info["kernels"] and derivatives[compiled.ORACLE] is not tr.stats["oracle"]
    lbx, ubx, lbg, ubg = tr.bounds()
    out = solver(x0=np.clip(w0, lbx, ubx), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg,
                 p=pr.parameter_values)
    assert solver.stats()["iter_count"] == plain.iterations > 0
    np.testing.assert_array_equal(np.asarray(out["x"]).ravel(), plain.w)
    np.testing.assert_array_equal(np.asarray(out["lam_g"]).ravel(), plain.lam_g)
    again = compiled.variant("k2", tr.stats["oracle"], info, tr.stats["ipopt_options"],
                             derivatives, symbolic=lambda *_: pytest.fail("built twice"))
    assert again.name() == "k2"


def test_the_default_mode_solves_with_kernels(cache, monkeypatch):
    """``transcribe`` in a compiling mode: a miss solves symbolically around the kernels."""
    monkeypatch.setattr(compiled, "_enqueue", lambda key, serialized: False)   # no worker
    monkeypatch.setattr(kernels, "KERNEL_PAYS_S", 0.0)         # paid for at once
    pr = ascent_problem(load_case("baseline"))
    mesh = RadauMesh.uniform(8, 5)
    tr = transcribe(pr, mesh, compile_mode="async")
    res = tr.solve(tr.pack(pr.initial_guess()))
    assert res.success
    assert not tr.stats["compile"]["compiled"] and tr.stats["compile"]["kernels"]
    clear_cache()
    off = transcribe(pr, mesh, compile_mode="off")
    ref = off.solve(off.pack(pr.initial_guess()))
    assert "kernels" not in off.stats["compile"]
    np.testing.assert_array_equal(res.w, ref.w)


def test_a_multiphase_nlp_solves_around_kernels_with_the_same_answer(cache, monkeypatch):
    import sstopt
    from sstopt.problem.brachistochrone import brachistochrone_problem
    from sstopt.problem.library.phased import split

    monkeypatch.setattr(compiled, "_enqueue", lambda key, serialized: False)
    monkeypatch.setattr(kernels, "KERNEL_PAYS_S", 0.0)
    problem = split(brachistochrone_problem(), 0, 5.0, time_cost=True)
    monkeypatch.setenv("SSTOPT_COMPILE", "off")
    ref = sstopt.solve(problem)
    assert not (cache / "kernels").exists()
    clear_cache()
    monkeypatch.setenv("SSTOPT_COMPILE", "async")
    sol = sstopt.solve(problem)
    assert sol.success and ref.success
    assert list((cache / "kernels").glob("*.so"))            # the phases' kernels
    assert sol.objective == ref.objective
    np.testing.assert_array_equal(sol.x, ref.x)


def test_a_solve_around_kernels_counts_what_compiling_would_still_save(monkeypatch):
    seen = []
    monkeypatch.setattr(background, "note_use", lambda info, cpu, fraction: seen.append(fraction))
    compiled.note_use({"kernels": True}, 1.0)
    compiled.note_use({}, 1.0)
    assert seen == [compiled.KERNEL_SAVED_FRACTION, compiled.SAVED_FRACTION]
    assert compiled.KERNEL_SAVED_FRACTION < compiled.SAVED_FRACTION


def test_the_default_mode_compiles_kernels_once_they_pay(cache):
    """"async": no kernel until the process's symbolic solves have cost KERNEL_PAYS_S, or
    another process has compiled it (its .ready file)."""
    f = _function()
    assert kernels.kernel(f, mode="async") is f                # nothing spent yet
    kernels.note_symbolic(0.5 * kernels.KERNEL_PAYS_S)
    assert kernels.kernel(f, mode="async") is f
    w, p = ca.MX.sym("w", 4), ca.MX.sym("p", 0)

    def build():
        k = kernels.kernel(f, mode="async")
        return ca.Function("nlp", [w, p], [ca.sumsqr(k(w[:3], w[3])), w[0]],
                           ["x", "p"], ["f", "g"])

    options = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}
    assert kernels.nlp_solver(build, "async")("s", options) is None    # no kernel in it
    kernels.note_symbolic(0.5 * kernels.KERNEL_PAYS_S)
    solver, oracle = kernels.nlp_solver(build, "async")("s", options)
    assert solver.name() == "s"
    x0 = [1.0, 0.5, 0.2, 2.0]
    assert float(oracle(x0, [])[0]) == float(ca.sumsqr(f(x0[:3], x0[3])))
    assert list((cache / "kernels").glob("*.ready"))
    kernels.reset()                                           # a new process: nothing spent
    assert kernels.kernel(f, mode="async") is not f           # ready: compiled elsewhere
    kernels.reset()
    g = _function("g")
    assert kernels.kernel(g, mode="async") is g
    kernels.expect_many_solves()                              # a study: paid for at once
    assert kernels.kernel(g, mode="async") is not g


def test_a_lock_left_by_a_killed_process_keeps_nothing_symbolic(cache):
    lock = cache / "kernels" / "k.lock"
    lock.mkdir(parents=True)
    kernels._WAITING.add(lock.name)
    assert kernels._busy()                                  # held by a live compiler
    old = time.time() - kernels.LOCK_STALE_S - 1
    os.utime(lock, (old, old))
    assert not kernels._busy()                              # stale: not waited on

"""Compiled shooting functions (sstopt.solvers.indirect.native): keys, fallbacks, same numbers.

The reference is the same shooter evaluated in CasADi's virtual machine
(compilation off): the machine code must give the same residuals, Jacobian
and trajectory.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from sstopt.problem.brachistochrone import brachistochrone_problem
from sstopt.solvers import background, compiled
from sstopt.solvers.indirect import IndirectOptions, make_setup, native, solve_indirect
from sstopt.solvers.indirect.shooter import clear_cache

pytestmark = pytest.mark.skipif(compiled.compiler_identity(compiled.compiler()) is None,
                                reason="no C compiler")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private cache directory; the in-process shooter cache is emptied around."""
    monkeypatch.setenv("SSTOPT_CACHE_DIR", str(tmp_path))
    clear_cache()
    background.reset_accounting()    # the jobs of another cache
    yield tmp_path / "shoot"
    clear_cache()


def _setup(steps: int = 16):
    return make_setup(brachistochrone_problem(), IndirectOptions(steps=steps))


def _evaluate(setup):
    z = np.array([-0.3, -0.1, 0.05, 1.0])[:setup.layout.n_z]
    r, J, JL = setup.residual_jacobian(z)
    # the residual elsewhere: at z it is the kept answer of the Jacobian call
    return r, J, JL, setup.residual(z + 1e-3), setup.trajectory(z)["x"]


def test_compiled_functions_give_the_symbolic_numbers(cache, monkeypatch):
    monkeypatch.setenv("SSTOPT_COMPILE", "off")
    ref = _evaluate(_setup())
    clear_cache()
    monkeypatch.setenv("SSTOPT_COMPILE", "sync")
    setup = _setup()
    got = _evaluate(setup)
    info = setup.shooter.native_info
    assert set(info) == {"r", "rJ", "traj"}
    assert all(i["compiled"] for i in info.values()), info
    assert len(list(cache.glob("*.so"))) == 3
    for a, b in zip(got, ref, strict=True):
        np.testing.assert_array_equal(a, b)
    # a later process: the objects are found without building the symbolic graph
    clear_cache()
    monkeypatch.setenv("SSTOPT_COMPILE", "cached")
    setup = _setup()
    again = _evaluate(setup)
    assert all(i["compiled"] for i in setup.shooter.native_info.values())
    assert setup.shooter._exprs is None
    for a, b in zip(again, ref, strict=True):
        np.testing.assert_array_equal(a, b)


def test_key_is_deterministic_and_follows_the_structure(cache, monkeypatch):
    monkeypatch.setenv("SSTOPT_COMPILE", "cached")
    cc = compiled.compiler_identity(compiled.compiler())
    k = native.shooter_key(_setup().shooter.key_material, cc)
    clear_cache()
    assert native.shooter_key(_setup().shooter.key_material, cc) == k
    assert native.shooter_key(_setup(steps=32).shooter.key_material, cc) != k
    other = make_setup(brachistochrone_problem(), IndirectOptions(steps=16, newton_start=20))
    assert native.shooter_key(other.shooter.key_material, cc) != k      # another step law
    assert native.object_key(k, "r") != native.object_key(k, "rJ")


def test_cached_mode_never_compiles_and_a_bad_object_is_dropped(cache, monkeypatch):
    monkeypatch.setenv("SSTOPT_COMPILE", "cached")
    setup = _setup()
    _evaluate(setup)
    assert not any(i["compiled"] for i in setup.shooter.native_info.values())
    assert not cache.exists() or not list(cache.iterdir())
    # an unreadable object in the cache: dropped, the symbolic function is used
    key = setup.shooter.native_info["r"]["shooter_key"]
    cache.mkdir(parents=True, exist_ok=True)
    bad = cache / f"{native.object_key(key, 'r')}.so"
    bad.write_text("not an object")
    clear_cache()
    setup = _setup()
    r = setup.residual(np.array([-0.3, -0.1, 0.05, 1.0])[:setup.layout.n_z])
    assert np.all(np.isfinite(r))
    assert not setup.shooter.native_info["r"]["compiled"]
    assert not bad.exists()


def test_async_mode_compiles_in_the_background(cache, monkeypatch):
    monkeypatch.setenv("SSTOPT_COMPILE", "async")
    setup = _setup(steps=8)
    setup.residual(np.array([-0.3, -0.1, 0.05, 1.0])[:setup.layout.n_z])
    info = setup.shooter.native_info["r"]
    assert info["queued"] and not info["compiled"]
    so = cache / f"{native.object_key(info['shooter_key'], 'r')}.so"
    deadline = time.monotonic() + 120
    while not so.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert so.exists()
    clear_cache()
    setup = _setup(steps=8)
    setup.residual(np.array([-0.3, -0.1, 0.05, 1.0])[:setup.layout.n_z])
    assert setup.shooter.native_info["r"]["compiled"]


def test_compiled_indirect_solve_matches_the_analytic_time(cache, monkeypatch):
    """Brachistochrone from scratch with compiled shooting: the cycloid's time (analytic)."""
    monkeypatch.setenv("SSTOPT_COMPILE", "sync")
    pr = brachistochrone_problem()
    s = solve_indirect(pr, options=IndirectOptions(steps=100))
    assert s.status == "optimal", s.message
    assert abs(s.tf - pr.meta["analytic_tf"]) < 1e-8


def test_a_repeated_point_is_answered_from_the_last_call(cache, monkeypatch):
    """The last Jacobian call is kept: the same z and inputs again integrate nothing."""
    monkeypatch.setenv("SSTOPT_COMPILE", "off")
    setup = _setup()
    sh = setup.shooter
    z = np.array([-0.3, -0.1, 0.05, 1.0])[:setup.layout.n_z]
    first = setup.residual_jacobian(z)
    calls = []
    for name in ("r", "rJ"):
        fn = sh._function(name)
        sh._functions[name] = lambda *a, _f=fn, _n=name: calls.append(_n) or _f(*a)
    again = setup.residual_jacobian(z.copy())
    np.testing.assert_array_equal(setup.residual(z), first[0])
    assert calls == []
    for a, b in zip(again, first, strict=True):
        np.testing.assert_array_equal(a, b)
    again[1][:] = 0.0                       # a caller's change does not reach the kept one
    np.testing.assert_array_equal(setup.residual_jacobian(z)[1], first[1])
    # another point, or the same point with another input, is evaluated
    setup.residual_jacobian(z + 1e-6)
    moved = setup.with_inputs(L=setup.L_given * 1.01) if not setup.layout.L_free else \
        setup.with_inputs(x0=np.asarray(setup.arg("x0")) + 1e-6)
    moved.residual(z)
    assert calls == ["rJ", "r"]


def test_an_object_published_meanwhile_is_taken_up_by_the_running_shooter(cache, monkeypatch):
    """A queued function switches to its compiled object once it exists, with the same numbers;
    its symbolic calls are accounted, and promote the job once they have cost its compilation."""
    started = []
    monkeypatch.setattr(background, "_spawn_worker", lambda *a: started.append(a))
    monkeypatch.setenv("SSTOPT_COMPILE", "async")
    setup = _setup(steps=8)
    z = np.array([-0.3, -0.1, 0.05, 1.0])[:setup.layout.n_z]
    r_symbolic = setup.residual(z)
    r_other = setup.residual(z + 2e-3)
    info = setup.shooter.native_info["r"]
    assert info["queued"] and not info["compiled"] and info["size"] > 0
    assert started == [("sstopt.solvers.indirect.native",)]
    monkeypatch.setattr(background, "COMPILE_S_FIXED", 0.0)
    monkeypatch.setattr(background, "COMPILE_S_PER_CHAR", 0.0)
    np.testing.assert_array_equal(setup.residual(z + 1e-3), setup.residual(z + 1e-3))
    assert info["promoted"] and started[-1] == ("sstopt.solvers.indirect.native", "--pays")
    native._worker(pays=True)                 # what the promoted jobs' worker runs
    assert (cache / f"{info['key']}.so").exists() and not list(cache.glob("*.casadi"))
    np.testing.assert_array_equal(setup.residual(z), r_symbolic)   # taken up after this call
    assert info["compiled"] and not info["queued"]
    assert setup.shooter._functions["r"] is not setup.shooter._symbolic("r")
    np.testing.assert_array_equal(setup.residual(z + 2e-3), r_other)   # compiled, same numbers


def test_a_queued_jacobian_is_compiled_from_the_residual_function(cache, monkeypatch):
    """The Jacobian's job holds the residual function (a fifth of the text); the worker
    derives the Jacobian from it, with the symbolic numbers."""
    monkeypatch.setenv("SSTOPT_COMPILE", "off")
    ref = _evaluate(_setup())
    clear_cache()
    monkeypatch.setenv("SSTOPT_COMPILE", "async")
    jobs = []
    monkeypatch.setattr(background, "enqueue",
                        lambda queue, lock, key, text, worker: jobs.append((queue, key, text))
                        or True)
    _evaluate(_setup())
    by_name = {text.partition("\n")[0]: (queue, key, text) for queue, key, text in jobs}
    assert set(by_name) == set(native.NAMES)
    assert by_name["rJ"][2].partition("\n")[2] == by_name["r"][2].partition("\n")[2]
    for queue, key, text in by_name.values():            # what the worker does
        queue.mkdir(parents=True, exist_ok=True)
        job = queue / f"{key}.casadi"
        job.write_text(text)
        native._compile_job(job, lambda: True)
    assert len(list(cache.glob("*.so"))) == 3 and not list(cache.glob("*.failed"))
    clear_cache()
    monkeypatch.setenv("SSTOPT_COMPILE", "cached")
    setup = _setup()
    got = _evaluate(setup)
    assert all(i["compiled"] for i in setup.shooter.native_info.values())
    for a, b in zip(got, ref, strict=True):
        np.testing.assert_array_equal(a, b)

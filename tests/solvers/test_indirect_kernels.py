"""The indirect shooting around compiled kernels: the same numbers, one small derivative."""

from __future__ import annotations

import stat

import numpy as np
import pytest

from sstopt.problem.brachistochrone import brachistochrone_problem
from sstopt.solvers import background, compiled, kernels
from sstopt.solvers.indirect import IndirectOptions, make_setup, native
from sstopt.solvers.indirect import shooter as shooter_module
from sstopt.solvers.indirect.shooter import clear_cache as clear_shooters

pytestmark = pytest.mark.skipif(compiled.compiler_identity(compiled.compiler()) is None,
                                reason="no C compiler")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private cache, no background compiler, the process's kernels forgotten."""
    monkeypatch.setenv("SSTOPT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(background, "enqueue", lambda *a, **k: False)
    kernels.reset()
    clear_shooters()
    background.reset_accounting()
    yield tmp_path / "cache"
    kernels.reset()
    clear_shooters()


def _evaluate():
    setup = make_setup(brachistochrone_problem(), IndirectOptions(steps=16))
    z = np.array([-0.3, -0.1, 0.05, 1.0])[:setup.layout.n_z]
    return setup, [*setup.residual_jacobian(z), setup.residual(z + 1e-3),
                   setup.trajectory(z)["x"]]


def _reference(monkeypatch):
    monkeypatch.setenv("SSTOPT_COMPILE", "off")
    clear_shooters()
    _, ref = _evaluate()
    clear_shooters()
    monkeypatch.setenv("SSTOPT_COMPILE", "async")
    return ref


@pytest.mark.parametrize("directions", [None, 2])
def test_a_shooter_around_kernels_gives_the_symbolic_numbers(cache, monkeypatch, directions):
    if directions is not None:
        monkeypatch.setattr(shooter_module, "KERNEL_DIRECTIONS", directions)
    ref = _reference(monkeypatch)
    kernels.expect_many_solves()
    setup, got = _evaluate()
    sh = setup.shooter
    assert sh._kernel_graph and kernels.off_reason() is None
    for a, b in zip(got, ref, strict=True):
        np.testing.assert_array_equal(a, b)
    # the step and its derivative in KERNEL_DIRECTIONS directions, nothing else (with 2,
    # the Jacobian's n_z + 1 directions are padded to a multiple of them)
    assert directions is None or (sh.layout.n_z + 1) % directions != 0
    assert len(list((cache / "kernels").glob("*.so"))) == 2
    # what the compiled object would be generated from: the graph without kernels
    monkeypatch.setattr(shooter_module, "kernel",
                        lambda *a, **k: pytest.fail("the plain graph asked for a kernel"))
    plain = sh._plain("rJ")
    assert plain is not sh._symbolic("rJ") and plain.name() == "shoot_rJ"
    assert sh._plain("r") is sh._twin._symbolic("r")          # one twin per shooter


def test_the_shooting_waits_until_kernels_pay_and_counts_its_symbolic_cpu(cache, monkeypatch):
    monkeypatch.setenv("SSTOPT_COMPILE", "async")
    setup, _ = _evaluate()                         # a single solve: nothing spent yet
    assert not setup.shooter._kernel_graph
    assert kernels._SYMBOLIC_S[0] > 0.0            # its symbolic evaluations counted
    assert not list((cache / "kernels").glob("*.so"))


def test_a_step_above_the_limit_stays_symbolic(cache, monkeypatch):
    monkeypatch.setattr(shooter_module, "KERNEL_MAX_INSTRUCTIONS", 10)
    ref = _reference(monkeypatch)
    kernels.expect_many_solves()
    setup, got = _evaluate()
    assert not setup.shooter._kernel_graph
    for a, b in zip(got, ref, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_kernel_that_does_not_compile_leaves_the_shooting_symbolic(cache, tmp_path,
                                                                     monkeypatch):
    ref = _reference(monkeypatch)
    real = compiled.compiler()
    cc = tmp_path / "cc.sh"
    cc.write_text(f'#!/bin/sh\nif [ "$1" = "--version" ]; then exec {real} --version; fi\n'
                  'exit 1\n')
    cc.chmod(cc.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("SSTOPT_CC", str(cc))
    kernels.expect_many_solves()
    setup, got = _evaluate()
    assert not setup.shooter._kernel_graph and kernels.off_reason()
    for a, b in zip(got, ref, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_queued_shooting_counts_what_its_object_would_save_over_kernels(monkeypatch):
    seen = []
    monkeypatch.setattr(background, "note_use", lambda info, cpu, fraction: seen.append(fraction))
    native.note_use({}, 1.0, kernels=True)
    native.note_use({}, 1.0)
    assert seen == [native.KERNEL_SAVED_FRACTION, native.SAVED_FRACTION]
    assert native.KERNEL_SAVED_FRACTION < native.SAVED_FRACTION

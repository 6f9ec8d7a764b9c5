"""Shared, module-independent solutions (each solved once per test session)."""

from __future__ import annotations

import os

import pytest

from sstopt.config.loader import load_case
from sstopt.solvers import solve

# No background compilation of NLPs during the tests (it would compete for the cores and
# write into the user's cache); tests/solvers/test_compiled.py turns it on with its own
# cache directory.
os.environ.setdefault("SSTOPT_COMPILE", "off")
# OpenMDAO writes HTML reports into <script>_out/ in the working directory by default; the
# tests (and the example run by a slow test) must leave nothing in the checkout.
os.environ.setdefault("OPENMDAO_REPORTS", "0")


@pytest.fixture(autouse=True, scope="session")
def _openmdao_outputs_in_tmp(tmp_path_factory):
    """Point OpenMDAO's output folder (``OPENMDAO_WORKDIR``) at a temporary directory."""
    os.environ.setdefault("OPENMDAO_WORKDIR", str(tmp_path_factory.mktemp("openmdao")))
    yield

HEAT_LIMIT = 2.48e5  # BTU/ft^2, the seed's heat-constrained cases


@pytest.fixture(scope="session")
def baseline_solution():
    """The heat-unconstrained baseline, direct collocation from a cold start."""
    return solve(load_case("baseline"))


@pytest.fixture(scope="session")
def heat_limited_solution():
    """The baseline with Q(tf) <= 2.48e5 BTU/ft^2."""
    return solve(load_case("baseline", [f"mission.heat_load_max_BTU_ft2={HEAT_LIMIT}"]))


@pytest.fixture(scope="session")
def to_orbit_solution():
    """The to-orbit preset (air-breathing ascent, rocket burn, coast, insertion), direct."""
    return solve(load_case("to-orbit"))

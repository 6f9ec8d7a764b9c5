"""Property tests: every model function is finite and physically signed over the envelope.

Envelope: Mach 1.5-30, h from -40,000 to 260,000 ft, alpha from -30 to 30 deg,
for each preset configuration.
"""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sstopt.config.loader import load_case, preset_names

CASES = {name: load_case(name) for name in preset_names()}

mach = st.floats(1.5, 30.0)
altitude = st.floats(-40_000.0, 260_000.0)
alpha_deg = st.floats(-30.0, 30.0)
gamma_deg = st.floats(-60.0, 60.0)
weight = st.floats(1e4, 3e5)
config = st.sampled_from(sorted(CASES))


@settings(max_examples=300, deadline=None)
@given(config=config, M=mach, h=altitude, a_deg=alpha_deg, g_deg=gamma_deg, W=weight)
def test_flight_state_is_finite_and_signed(config, M, h, a_deg, g_deg, W):
    case = CASES[config]
    eom = case.eom
    V = M * case.atmosphere.sound_speed_fps
    x = [eom.energy_height(h, V), h, math.radians(g_deg), W, 10.0]
    alpha = math.radians(a_deg)
    fs = eom.evaluate(x, alpha)
    values = {k: getattr(fs, k) for k in ("V", "mach", "p", "rho", "density_ratio", "q", "CL",
                                          "CD", "L", "D", "T", "Wf", "heat_rate", "R")}
    for k, v in values.items():
        assert math.isfinite(v), (k, v)
    for r in fs.rates:
        assert math.isfinite(r)
    for k in ("V", "mach", "p", "rho", "density_ratio", "q", "T", "Wf", "heat_rate", "R"):
        assert values[k] > 0, (k, values[k])
    CD0 = case.vehicle.aero.CD0
    assert fs.CD >= CD0
    if CD0 > 0:  # only the idealised high-L/D plate (C_D0 = 0) has zero drag, at theta = 0
        assert fs.CD > 0 and fs.D > 0
    else:
        assert fs.D >= 0
    theta = alpha + math.radians(case.vehicle.aero.alpha_n_deg)
    assert fs.CL * theta >= 0  # lift has the sign of the incidence of the forebody
    assert np.isclose(fs.V, V, rtol=1e-9)
    sfc = case.vehicle.propulsion.sfc(M, case.atmosphere.sound_speed_fps)
    assert math.isfinite(sfc) and sfc > 0
    assert fs.rates[3] < 0 and fs.rates[4] > 0  # burns fuel, gains heat load


@settings(max_examples=100, deadline=None)
@given(config=config, h=altitude, M=mach)
def test_atmosphere_and_engine_are_monotone(config, h, M):
    case = CASES[config]
    atm, eng = case.atmosphere, case.vehicle.propulsion
    assert atm.pressure(h + 100.0) < atm.pressure(h)
    assert atm.density(h + 100.0) < atm.density(h)
    assert eng.thrust_coefficient(M) > 0
    assert eng.fuel_flow_coefficient(M) > 0
    assert 0 < eng.area_ratio(M) <= 1

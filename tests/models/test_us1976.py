"""The U.S. Standard Atmosphere 1976 (docs/model.md section 1.2) against the published values.

Source: *U.S. Standard Atmosphere, 1976*, NOAA/NASA/USAF, NASA-TM-X-74335 (October 1976).
The layer bases of the standard are at geopotential altitudes 0, 11, 20, 32, 47, 51 and
71 km'; the values below are the standard's published base values there (temperature T_b,
Table 4; pressure P_b and density at the bases, as tabulated in section 1.3 and the
tables): they are compared at the geometric altitude ``Z = r0 H / (r0 - H)`` of each base,
``r0 = 6,356,766 m``.
"""

import math

import casadi as ca
import numpy as np
import pytest

from sstopt.models import US1976Atmosphere
from sstopt.models import us1976_upper as upper
from sstopt.models.us1976 import (
    FT,
    PSF_PER_PA,
    SLUG_FT3_PER_KG_M3,
    layer_state,
    upper_layer_state,
)

R0 = 6_356_766.0

#: geopotential km': (T K, p Pa, rho kg/m^3), NASA-TM-X-74335.
PUBLISHED = {
    0.0: (288.15, 1.01325e5, 1.2250),
    11.0: (216.65, 2.2632e4, 3.6392e-1),
    20.0: (216.65, 5.4748e3, 8.8035e-2),
    32.0: (228.65, 8.6801e2, 1.3225e-2),
    47.0: (270.65, 1.1090e2, 1.4275e-3),
    51.0: (270.65, 6.6938e1, 8.6160e-4),
    71.0: (214.65, 3.9564e0, 6.4211e-5),
}

ATM = US1976Atmosphere()


def _published_260kft():
    """260,000 ft geometric from the standard's defining equations (layer 71-84.852 km').

    No printed table value was at hand for this altitude, so it is computed here, apart
    from the package's code, from the standard's hydrostatic equation for a layer with
    gradient L = -2.0 K/km' above the published base H_b = 71 km', T_b = 214.65 K,
    P_b = 3.9564 Pa, with g0 = 9.80665 m/s^2, M0 = 28.9644 kg/kmol, R* = 8314.32 J/(kmol K).
    """
    z = 260_000 * 0.3048
    H = R0 * z / (R0 + z) / 1000.0
    T = 214.65 - 2.0 * (H - 71.0)
    lapse = -2.0e-3  # K/m'
    p = 3.9564 * (214.65 / T) ** (9.80665 * 28.9644 / (8314.32 * lapse))
    return T, p, p * 28.9644 / (8314.32 * T)


def _check(h_ft, T_ref, p_ref, rho_ref):
    p, rho, a = ATM.state(h_ft)
    T = float(ATM.temperature_K(h_ft))
    assert T == pytest.approx(T_ref, rel=1e-3)
    assert p / PSF_PER_PA == pytest.approx(p_ref, rel=1e-3)
    assert rho / SLUG_FT3_PER_KG_M3 == pytest.approx(rho_ref, rel=1e-3)
    assert a * FT == pytest.approx(math.sqrt(1.4 * 8314.32 / 28.9644 * T_ref), rel=1e-3)


@pytest.mark.parametrize("H_km", sorted(PUBLISHED))
def test_published_layer_bases_within_0p1_percent(H_km):
    z_m = R0 * H_km * 1000.0 / (R0 - H_km * 1000.0)
    _check(z_m / FT, *PUBLISHED[H_km])


def test_260000_ft_within_0p1_percent():
    _check(260_000.0, *_published_260kft())


def test_spline_between_nodes_close_to_the_layer_formulas_and_reaches_280000_ft():
    lo, hi = ATM.h_range_ft
    assert lo <= -16_000 and hi >= 280_000
    h = np.linspace(-16_000, 280_000, 3001)
    T, p, rho = layer_state(h * FT)
    p_s, rho_s, _ = ATM.state(h)
    assert np.max(np.abs(p_s / PSF_PER_PA / p - 1)) < 1e-4
    assert np.max(np.abs(rho_s / SLUG_FT3_PER_KG_M3 / rho - 1)) < 1e-3
    assert np.max(np.abs(ATM.temperature_K(h) / T - 1)) < 1e-3


def test_smooth_to_second_derivatives_across_a_layer_base():
    # d^2 ln p / dh^2 = -(g/R) d(1/T)/dh jumps from its full value to 0 at the base of the
    # isothermal layer (11 km'); the spline's is continuous.
    hs = ca.SX.sym("h")
    d2 = ca.Function("d2", [hs], [ca.hessian(ca.log(ATM.pressure(hs)), hs)[0]])
    z11 = R0 * 11_000.0 / (R0 - 11_000.0) / FT
    left, right = float(d2(z11 - 1e-3)), float(d2(z11 + 1e-3))
    assert abs(left - right) < 1e-4 * abs(left)
    # numbers and symbols use one interpolant
    assert float(ca.Function("p", [hs], [ATM.pressure(hs)])(123_456.0)) == pytest.approx(
        ATM.pressure(123_456.0), rel=1e-14)


# --- above 86 km: the standard's thermosphere (models/us1976_upper.py) ---------------------
UPPER_Z_KM = np.array([86.5, 88, 90, 95, 100, 105, 110, 115, 120, 130, 150, 180, 185, 200,
                       250, 300, 400, 499])


def test_thermosphere_agrees_with_the_independent_ussa1976_package():
    # ussa1976 (Rayference) integrates the standard's section 1.3 on its own grid, with
    # atomic hydrogen; left out here, hydrogen has < 2.5e-4 of the density below 500 km
    ussa1976 = pytest.importorskip("ussa1976")
    ref = ussa1976.compute(z=UPPER_Z_KM * 1000.0, variables=["t", "p", "rho"])
    T, p, rho, _ = upper.state(UPPER_Z_KM)
    assert np.max(np.abs(T / ref.t.values - 1)) < 1e-3
    assert np.max(np.abs(rho / ref.rho.values - 1)) < 1e-3
    assert np.max(np.abs(p / ref.p.values - 1)) < 4e-3


def test_thermosphere_temperature_is_the_standards_closed_form():
    T, dT = upper.temperature(np.array([86.0, 91.0, 110.0, 120.0, 500.0]))  # T11 at 500 km
    np.testing.assert_allclose(T, [186.8673, 186.8673, 240.0, 360.0, 999.2356], atol=2e-3)
    # the layers join with a continuous gradient (12 K/km at 110 and 120 km)
    z = np.array([110.0 - 1e-6, 110.0 + 1e-6, 120.0 - 1e-6, 120.0 + 1e-6])
    np.testing.assert_allclose(upper.temperature(z)[1], 12.0, rtol=1e-3)


def test_one_spline_from_the_ground_to_500_km_meets_both_parts():
    lo, hi = ATM.h_range_ft
    assert hi == pytest.approx(500_000.0 / FT)
    # at 86 km the lower layers and the thermosphere agree
    T_lo, p_lo, _ = layer_state(np.array([86_000.0]))
    T_up, p_up = upper_layer_state(np.array([86_000.0]))
    assert abs(T_up[0] / T_lo[0] - 1) < 1e-5 and abs(p_up[0] / p_lo[0] - 1) < 1e-4
    # the spline between its nodes: rho = p / (R T_M) is the mixture's density
    z = np.linspace(86_100.0, 499_000.0, 997)
    _, p_ref, rho_ref, _ = upper.state(z / 1000.0)
    p_s, rho_s, a_s = ATM.state(z / FT)
    assert np.max(np.abs(np.log(np.asarray(p_s, float) / PSF_PER_PA / p_ref))) < 3e-4
    assert np.max(np.abs(np.asarray(rho_s, float) / SLUG_FT3_PER_KG_M3 / rho_ref - 1)) < 1e-3
    assert np.all(np.diff(np.asarray(rho_s, float)) < 0)

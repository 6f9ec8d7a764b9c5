"""The U.S. Standard Atmosphere 1976 to 500 km, smooth to second derivatives (docs/model.md 1.2).

The standard (NOAA/NASA/USAF, *U.S. Standard Atmosphere, 1976*, NASA-TM-X-74335) defines
temperature as piecewise linear in geopotential altitude ``H = r0 Z / (r0 + Z)`` (``Z``
geometric), with seven layers from the surface to ``H = 84.852 km'`` (``Z = 86 km``), and
pressure by the hydrostatic equation with a constant molecular weight.  The layer formulas
have kinks in ``T`` (and so jumps in ``d^2 p / dh^2``), which an NLP with exact Hessians
dislikes.  This module evaluates the exact layer formulas (:func:`layer_state`, numpy) on a
fine grid of geometric altitude and represents ``ln p`` and ``T`` by cubic B-spline
interpolants through those points (CasADi's ``bspline`` interpolant, continuous to second
derivatives; the same interpolant serves numbers and symbols).  ``rho = p / (R T)`` and
``a = sqrt(gamma R T)`` follow from the two splines.  The nodes include every layer base, so
the spline equals the standard there.  Between nodes, next to the layer bases where ``T``
has its kinks, the largest error with nodes every 250 m is 5.7e-4 (0.057 %) in ``T`` and
``rho`` and 9e-6 in ``p`` (measured; tests/models/test_us1976.py checks 0.1 %).  Denser
nodes are closer to the kinks but curve sharply there: with 50 m (errors 1e-4) the
collocation of the baseline did not re-simulate within 1e-4 at 192 intervals (mesh
doubling), with 250 m it certifies (docs/model.md sections 1.2 and 7.4).

Above 86 km the same two splines continue through the thermosphere of
:mod:`sstopt.models.us1976_upper` (the standard's section 1.3, to 500 km), with ``T`` the
molecular-scale temperature there, so one interpolant serves the ascent and the flight to
orbit; at 86 km the two parts meet within 1e-5 in ``T`` and ``p`` (measured).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from . import us1976_upper as upper
from .backend import ops
from .tables import evaluate_interpolant

#: Constants of the 1976 standard (NASA-TM-X-74335, Table 2 and section 1.2).
G0_M_S2 = 9.80665            #: standard gravity, m/s^2
R_STAR = 8.31432e3           #: universal gas constant of the standard, J/(kmol K)
M0_KG_KMOL = 28.9644         #: sea-level mean molecular weight, kg/kmol
R0_M = 6_356_766.0           #: effective Earth radius of the geopotential, m
GAMMA = 1.4                  #: ratio of specific heats (speed of sound, eq. 50)
T0_K = 288.15                #: sea-level temperature, K
P0_PA = 101_325.0            #: sea-level pressure, Pa
R_AIR = R_STAR / M0_KG_KMOL  #: specific gas constant, J/(kg K) (287.053)

#: Layer bases in geopotential altitude, km', and the molecular-scale temperature
#: gradients above them, K/km' (NASA-TM-X-74335, Table 4).
LAYER_BASES_KM = (0.0, 11.0, 20.0, 32.0, 47.0, 51.0, 71.0, 84.852)
LAPSE_K_PER_KM = (-6.5, 0.0, 1.0, 2.8, 0.0, -2.8, -2.0)

FT = 0.3048                  #: m per ft
PSF_PER_PA = 1.0 / 47.88025898
SLUG_FT3_PER_KG_M3 = 1.0 / 515.3788184


def _layer_bases():
    """Base temperatures (K) and pressures (Pa) of the layers, from the hydrostatic equation."""
    T, p = [T0_K], [P0_PA]
    for i, lapse in enumerate(LAPSE_K_PER_KM[:-1]):
        dH = (LAYER_BASES_KM[i + 1] - LAYER_BASES_KM[i]) * 1000.0
        T.append(T[-1] + lapse * dH / 1000.0)
        p.append(_hydrostatic(p[-1], T[-2], lapse / 1000.0, dH))
    return np.array(T), np.array(p)


def _hydrostatic(p_b, T_b, lapse_per_m, dH):
    """Pressure ``dH`` m' above a base at ``(p_b, T_b)`` with gradient ``lapse_per_m`` (K/m')."""
    k = G0_M_S2 / R_AIR
    if lapse_per_m == 0.0:
        return p_b * np.exp(-k * dH / T_b)
    return p_b * ((T_b + lapse_per_m * dH) / T_b) ** (-k / lapse_per_m)


def layer_state(z_m):
    """The exact layer formulas: ``(T K, p Pa, rho kg/m^3)`` at geometric altitude ``z_m`` (m).

    Valid from -5 km to 86 km geometric; the lowest layer's gradient extends below sea level
    as in the standard's tables.
    """
    z = np.asarray(z_m, float)
    H = R0_M * z / (R0_M + z)
    Tb, pb = _layer_bases()
    i = np.clip(np.searchsorted(np.array(LAYER_BASES_KM) * 1000.0, H, side="right") - 1,
                0, len(LAPSE_K_PER_KM) - 1)
    lapse = np.array(LAPSE_K_PER_KM)[i] / 1000.0
    dH = H - np.array(LAYER_BASES_KM)[i] * 1000.0
    T = Tb[i] + lapse * dH
    k = G0_M_S2 / R_AIR
    with np.errstate(divide="ignore", invalid="ignore"):
        p_grad = pb[i] * (T / Tb[i]) ** (-k / np.where(lapse == 0.0, 1.0, lapse))
    p = np.where(lapse == 0.0, pb[i] * np.exp(-k * dH / Tb[i]), p_grad)
    return T, p, p / (R_AIR * T)


#: Spacing of the spline nodes above 86 km, m: every 500 m to 150 km (the temperature's
#: ellipse and its bend at 120 km), 2.5 km above.  The spline's largest errors against
#: :mod:`~sstopt.models.us1976_upper` are next to the standard's own kinks: 6e-4 in ``T_M``
#: at 86.2 km (the lower layers' gradient meets the isothermal 86-91 km layer) and 2e-4 in
#: ``ln p`` at 99.8 km (where the standard's N2 equation changes its molecular weight);
#: measured, tests/models/test_us1976.py.  250 m below 150 km halves them (606 nodes
#: against 268).
UPPER_NODES_M = ((150_000.0, 500.0), (upper.TOP_KM * 1000.0, 2500.0))


def upper_nodes() -> np.ndarray:
    """Spline nodes above 86 km, m geometric (:data:`UPPER_NODES_M`)."""
    z, lo = [], upper.BOTTOM_KM * 1000.0
    for top, step in UPPER_NODES_M:
        z.append(np.arange(lo + step, top + 0.5 * step, step))
        lo = top
    return np.concatenate(z)


def upper_layer_state(z_m):
    """``(T_M K, p Pa)`` above 86 km: the molecular-scale temperature ``T M0 / M`` (``T``
    kinetic, ``M`` the mean molecular weight) and the pressure of
    :mod:`~sstopt.models.us1976_upper`, so that ``rho = p / (R_air T_M)`` and ``a =
    sqrt(gamma R_air T_M)`` (the speed of sound of the local mixture) hold as below."""
    T, p, _, M = upper.state(np.asarray(z_m, float) / 1000.0)
    return T * M0_KG_KMOL / M, p


@functools.lru_cache(maxsize=4)
def _splines(step_m: float):
    """B-spline interpolants of ``ln p`` (p in psf) and ``T`` (K; the molecular-scale
    temperature above 86 km) over geometric altitude (ft)."""
    z_lo, z_hi = -5000.0, 86_000.0
    # nodes: a uniform grid plus every layer base (geometric), so the spline is exact there
    bases = [R0_M * h * 1000.0 / (R0_M - h * 1000.0) for h in LAYER_BASES_KM]
    z = np.unique(np.concatenate([np.arange(z_lo, z_hi + 0.5 * step_m, step_m),
                                  [b for b in bases if z_lo < b < z_hi]]))
    z = z[np.concatenate([[True], np.diff(z) > 0.2 * step_m])]  # drop near-duplicates
    z[-1] = z_hi
    T, p, _ = layer_state(z)
    zu = upper_nodes()
    Tu, pu = upper_layer_state(zu)
    h_ft = np.concatenate([z, zu]) / FT
    data = np.column_stack([np.log(np.concatenate([p, pu]) * PSF_PER_PA),
                            np.concatenate([T, Tu])]).ravel()
    return ca.interpolant("us1976", "bspline", [h_ft], data), (float(h_ft[0]), float(h_ft[-1]))


@dataclass(frozen=True)
class US1976Atmosphere:
    """U.S. Standard Atmosphere 1976 in working units (ft, psf, slug/ft^3, ft/s).

    ``h`` is geometric altitude above sea level, ft, valid from -16,404 ft (-5 km) to
    1,640,420 ft (500 km; above 86 km the thermosphere of
    :mod:`~sstopt.models.us1976_upper`).  Outside that range :attr:`h_range_ft` bounds the
    NLP's altitude.

    Parameters
    ----------
    node_spacing_m : float
        Spacing of the spline nodes, m (250 m; the layer bases are nodes too).
    """

    node_spacing_m: float = 250.0

    model: ClassVar[str] = "us1976"

    @property
    def h_range_ft(self) -> tuple[float, float]:
        """Altitudes (ft) where the model is defined: -5 km to 500 km geometric."""
        return _splines(self.node_spacing_m)[1]

    def state(self, h):
        """``(p lb/ft^2, rho slug/ft^3, a ft/s)`` at geometric altitude ``h`` (ft)."""
        f = _splines(self.node_spacing_m)[0]
        out = evaluate_interpolant(f, (h,))
        ln_p, T = out[0], out[1]
        m = ops(ln_p, T)
        p = m.exp(ln_p)
        rho = p / (R_AIR * T) * (1.0 / PSF_PER_PA) * SLUG_FT3_PER_KG_M3
        a = m.sqrt(GAMMA * R_AIR * T) / FT
        return p, rho, a

    def temperature_K(self, h):
        """Temperature, K, at geometric altitude ``h`` (ft): kinetic to 80 km, the
        molecular-scale ``T M0 / M`` above (within 0.04 % of the kinetic at 86 km)."""
        return evaluate_interpolant(_splines(self.node_spacing_m)[0], (h,))[1]

    def pressure(self, h):
        """Static pressure, lb/ft^2."""
        return self.state(h)[0]

    def density(self, h):
        """Density, slug/ft^3."""
        return self.state(h)[1]

    def sound_speed(self, h):
        """Speed of sound ``sqrt(gamma R T)``, ft/s."""
        return self.state(h)[2]


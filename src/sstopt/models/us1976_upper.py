"""The U.S. Standard Atmosphere 1976 above 86 km: the thermosphere to :data:`TOP_KM`
(docs/model.md 1.2 and 10.4; numpy only, evaluated once on a grid).

Above 86 km the standard (NASA-TM-X-74335, part 1, section 1.3 "86 to 1000 km") is no
longer the hydrostatic atmosphere of constant composition of :mod:`sstopt.models.us1976`:
the kinetic temperature is given in geometric altitude ``Z`` by four closed forms
(isothermal 86-91 km, an ellipse 91-110 km, linear 110-120 km, and an exponential approach
to the exospheric 1,000 K above), and the air is a mixture of N2, O, O2, Ar and He, each
with its own number density from the standard's diffusion equation (its eqs. 33-37:
molecular diffusion against eddy mixing below 115 km, diffusive equilibrium above, the
vertical-transport terms of O, O2, Ar and He below 150 km).  This module integrates those
equations (:func:`number_densities`) and returns ``p = n k T`` and ``rho = sum n_i m_i``.

Atomic hydrogen (the standard's flux equation above 150 km) is left out, and so the module
stops at :data:`TOP_KM`: hydrogen's share of the mass density is below 2.5e-4 up to there
(measured with the independent ``ussa1976`` package, which computes hydrogen too; against it
this module's density agrees within 6e-4 and its pressure within 3.1e-3 from 86 to 500 km,
``tests/models/test_us1976.py``).

Every constant is the standard's (section 1.3 and its Tables 6-9, in SI units as printed
there, the per-km^3 transport constants converted to per m^3).
"""

from __future__ import annotations

import functools

import numpy as np

#: Bottom and top of this module's atmosphere, km geometric.  The top: atomic hydrogen, left
#: out, has under 2.5e-4 of the mass density below it (module docstring).
BOTTOM_KM, TOP_KM = 86.0, 500.0

#: Constants of the standard (NASA-TM-X-74335 section 1.2-1.3).
K_BOLTZMANN = 1.380622e-23   #: J/K
N_AVOGADRO = 6.022169e26     #: 1/kmol
R_STAR = 8.31432e3           #: J/(kmol K)
G0 = 9.80665                 #: m/s^2
R0_KM = 6356.766             #: effective Earth radius, km
M0 = 28.9644                 #: sea-level mean molecular weight, kg/kmol

#: Molecular weights, kg/kmol (Table 3).
MOLAR_MASS = {"N2": 28.0134, "O": 15.9994, "O2": 31.9988, "Ar": 39.948, "He": 4.0026}

#: Number densities at 86 km, 1/m^3 (Table 9 at 86 km; He as corrected in the standard's
#: errata, 7.5817e14).
N_86 = {"N2": 1.129794e20, "O": 8.6e16, "O2": 3.030898e19, "Ar": 1.351400e18,
        "He": 7.5817e14}

#: Thermal-diffusion factor alpha_i (Table 6).
ALPHA = {"N2": 0.0, "O": 0.0, "O2": 0.0, "Ar": 0.0, "He": -0.40}

#: Molecular-diffusion constants ``D_i = a_i / n_b (T / 273.15)^b_i`` (Table 6): a_i in
#: 1/(m s), b_i dimensionless.
DIFF_A = {"O": 6.986e20, "O2": 4.863e20, "Ar": 4.487e20, "He": 1.700e21}
DIFF_B = {"O": 0.750, "O2": 0.750, "Ar": 0.870, "He": 0.691}

#: Vertical-transport constants of eq. 37 (Table 7), per species ``(Q, U, W)`` with Q and W
#: in 1/km^3 and U in km (applied below 150 km), and atomic oxygen's second term
#: ``(q, u, w)`` (below 97 km).
TRANSPORT = {"O": (-5.809644e-4, 56.90311, 2.706240e-5), "O2": (1.366212e-4, 86.0, 8.333333e-5),
             "Ar": (9.434079e-5, 86.0, 8.333333e-5), "He": (-2.457369e-4, 86.0, 6.666667e-4)}
TRANSPORT_O_HUMP = (-3.416248e-3, 97.0, 5.008765e-4)

#: Eddy diffusion coefficient at 86-95 km, m^2/s (eq. 31), zero above 115 km.
K_EDDY = 1.2e2

#: Temperature profile (eqs. 27-32): the isothermal layer's temperature, K; the ellipse's
#: centre Tc, amplitude A (K) and half-axis a (km); the linear layer's base and gradient;
#: the exospheric temperature and the exponential's rate lambda (1/km).
T_86 = 186.8673
T_C, A_ELLIPSE, A_AXIS_KM = 263.1905, -76.3232, -19.9429
T_110, LAPSE_110 = 240.0, 12.0
T_120, T_INF, LAMBDA_PER_KM = 360.0, 1000.0, 0.01875


def temperature(z_km):
    """Kinetic temperature, K, and its gradient, K/km, at geometric altitude ``z_km`` (km,
    86 to 1,000)."""
    z = np.asarray(z_km, float)
    u = np.clip((z - 91.0) / A_AXIS_KM, -1.0, 1.0)
    root = np.sqrt(np.maximum(1.0 - u**2, 1e-300))
    xi = (z - 120.0) * (R0_KM + 120.0) / (R0_KM + z)
    e = np.exp(-LAMBDA_PER_KM * xi)
    T = np.select([z <= 91.0, z <= 110.0, z <= 120.0],
                  [np.full_like(z, T_86), T_C + A_ELLIPSE * root, T_110 + LAPSE_110 * (z - 110.0)],
                  T_INF - (T_INF - T_120) * e)
    dT = np.select([z <= 91.0, z <= 110.0, z <= 120.0],
                   [np.zeros_like(z), -A_ELLIPSE * u / (A_AXIS_KM * root),
                    np.full_like(z, LAPSE_110)],
                   LAMBDA_PER_KM * (T_INF - T_120) * ((R0_KM + 120.0) / (R0_KM + z))**2 * e)
    return T, dT


def _cumtrapz(y, x):
    """Cumulative trapezoid integral of ``y`` over ``x``, starting at 0 (scipy's
    ``cumulative_trapezoid``, which the solve path does not import: tests/test_imports.py)."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(x))])


def _transport(species: str, z):
    """The transport term ``v_i / (D_i + K)`` of eq. 37, 1/km."""
    Q, U, W = TRANSPORT[species]
    v = np.where(z <= 150.0, Q * (z - U)**2 * np.exp(-W * (z - U)**3), 0.0)
    if species == "O":
        q, u, w = TRANSPORT_O_HUMP
        d = np.where(z <= u, u - z, 0.0)          # zero above u: no term there
        v = v + q * d**2 * np.exp(-w * d**3)
    return v


@functools.lru_cache(maxsize=2)
def number_densities(step_km: float = 0.02) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``(z_km, {species: n 1/m^3})`` on a grid of ``step_km`` from 86 km to :data:`TOP_KM`.

    Each species is ``n_i = n_i(86) (T_86 / T) exp(-int y_i dZ)`` with (eqs. 33-37) ``y =
    g M / (R* T)`` for N2 (``M = M0`` up to 100 km, ``M_N2`` above) and for the others, below
    115 km, ``y = g D / ((D + K) R* T) (M_i + M K / D + alpha_i R* T' / g) + transport``
    (``D`` on the background of N2 for O and O2, of N2 + O + O2 for Ar and He; ``M =
    M_N2`` for O), above 115 km the diffusive equilibrium ``y = (g M_i + alpha_i R* T') /
    (R* T)``; integrated by the trapezoid rule in km.
    """
    z = np.linspace(BOTTOM_KM, TOP_KM, int(round((TOP_KM - BOTTOM_KM) / step_km)) + 1)
    T, dT = temperature(z)
    g = G0 * (R0_KM / (R0_KM + z))**2 * 1000.0        # m/s^2, times 1000 m/km: y in 1/km
    M_mean = np.where(z <= 100.0, M0, MOLAR_MASS["N2"])
    K = np.where(z < 95.0, K_EDDY,
                 K_EDDY * np.exp(1.0 - 400.0 / np.maximum(400.0 - (z - 95.0)**2, 1e-300)))
    K = np.where(z < 115.0, K, 0.0)
    y_n2 = g * M_mean / (R_STAR * T)
    n = {"N2": N_86["N2"] * (T_86 / T) * np.exp(-_cumtrapz(y_n2, z))}
    for s in ("O", "O2", "Ar", "He"):
        nb = n["N2"] if s in ("O", "O2") else n["N2"] + n["O"] + n["O2"]
        D = DIFF_A[s] / nb * (T / 273.15)**DIFF_B[s]
        M = MOLAR_MASS["N2"] if s == "O" else M_mean
        # g and dT are both per km here, so R* T' / g is a molecular weight as it should be
        mixed = g * D / ((D + K) * R_STAR * T) * (MOLAR_MASS[s] + M * K / D
                                                   + ALPHA[s] * R_STAR * dT / g)
        free = (g * MOLAR_MASS[s] + ALPHA[s] * R_STAR * dT) / (R_STAR * T)
        y = np.where(z < 115.0, mixed, free) + _transport(s, z)
        n[s] = N_86[s] * (T_86 / T) * np.exp(-_cumtrapz(y, z))
    return z, n


def state(z_km, step_km: float = 0.02):
    """``(T K, p Pa, rho kg/m^3, M kg/kmol)`` at geometric altitude ``z_km`` (86 km to
    :data:`TOP_KM`), log-linear between the points of :func:`number_densities`."""
    zg, n = number_densities(step_km)
    z = np.asarray(z_km, float)
    dens = {s: np.exp(np.interp(z, zg, np.log(v))) for s, v in n.items()}
    total = sum(dens.values())
    rho = sum(dens[s] * MOLAR_MASS[s] for s in dens) / N_AVOGADRO
    T = temperature(z)[0]
    return T, total * K_BOLTZMANN * T, rho, rho * N_AVOGADRO / total

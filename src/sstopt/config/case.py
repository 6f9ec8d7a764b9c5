"""A case: vehicle + mission + environment + solver options (plain dataclasses).

Units are in the field names (ft, lb, s, deg, psf, BTU/ft^2).  Validation of
user input happens in :mod:`sstopt.config.loader`; the numerical core trusts
these objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..models import (
    Atmosphere,
    EnergyStateEOM,
    Planet,
    StagnationHeating,
    Vehicle,
)
from .solver_keys import case_default, solver_options

#: What a mission flies to (``mission.target``): the seed's fixed end point (``hf_ft``,
#: ``machf``), or an orbit (the to-orbit mission: an air-breathing phase to a switch point,
#: rocket phases and insertion, docs/model.md section 10).
TARGETS: tuple[str, ...] = ("point", "orbit")

#: Circular orbit altitude of the to-orbit mission by default, ft: 100 nautical miles
#: (100 x 6,076.115 ft = 607,611.5 ft), the customary reference orbit of launch-vehicle
#: performance figures.
ORBIT_ALTITUDE_FT = 607_611.5


@dataclass(frozen=True)
class Switch:
    """Where the air-breathing phase may hand over to the rocket (``mission.switch.*``).

    Parameters
    ----------
    mach_min, mach_max : float
        Bounds on the Mach number at the switch (equal: a forced switch Mach).
    h_min_ft, h_max_ft : float or None
        Bounds on the altitude at the switch, ft; None = free (within the ascent's box).
    """

    mach_min: float = 8.0
    mach_max: float = 25.0
    h_min_ft: float | None = None
    h_max_ft: float | None = None


@dataclass(frozen=True)
class Orbit:
    """The orbit of the to-orbit mission (``mission.orbit.*``).

    Parameters
    ----------
    altitude_ft : float
        Altitude of the circular target orbit, ft (100 nmi); unused when the
        perigee and apogee are given.
    perigee_ft, apogee_ft : float or None
        An elliptical target orbit (altitudes, ft), entered at perigee; both or neither.
    coast : bool
        Burn, coast and burn: the rocket phase ends on a transfer orbit, a coast phase
        follows, and a circularisation burn inserts (False: one burn to insertion).
    """

    altitude_ft: float = ORBIT_ALTITUDE_FT
    perigee_ft: float | None = None
    apogee_ft: float | None = None
    coast: bool = False


#: What an ascent can optimise (``mission.objective``): the seed's maximum final weight
#: (minimum fuel), or the minimum total heat load that still reaches the target.
#: ``"max-payload"`` (to-orbit only) maximises the payload in orbit of the structure keys.
OBJECTIVES: tuple[str, ...] = ("max-final-weight", "min-heat-load", "max-payload")


@dataclass(frozen=True)
class Mission:
    """The ascent: initial and final conditions and optional limits (docs/model.md section 7).

    Parameters
    ----------
    h0_ft : float
        Initial altitude, ft, relative to the model's reference (0; see docs/model.md).
    mach0 : float
        Initial Mach number (2.5).
    gamma0_deg : float
        Initial flight-path angle, deg (0).
    hf_ft : float
        Final altitude, ft (200,000).
    machf : float
        Final Mach number (25).
    heat_load_max_BTU_ft2 : float or None
        Upper limit on the total heat load, BTU/ft^2 (``Q(tf) <= C_Q``); None = unconstrained.
    q_max_psf : float or None
        Path limit on dynamic pressure, lb/ft^2; None = no limit.
    h_min_ft : float or None
        Altitude floor, ft; None = none.
    gammaf_deg : float or None
        Fixed final flight-path angle, deg; None = free (the seed's formulation).
    tf_max_s : float or None
        Upper limit on the final time, s; None = free final time.
    heat_rate_max_BTU_ft2_s : float or None
        Path limit on the heating rate ``K_Q dQ/dt``, BTU/ft^2/s; None = no limit.
    load_factor_max_g : float or None
        Path limit on the aerodynamic normal load factor ``(L cos alpha + D sin alpha) / W``,
        g; None = no limit.
    objective : str
        What the ascent optimises: ``"max-final-weight"`` (the seed's minimum-fuel
        problem, the default) or ``"min-heat-load"`` (the smallest total heat load
        that still reaches the target, the frontier of the payload-heat trade);
        see :data:`OBJECTIVES`.
    target : str
        ``"point"`` (the seed's end point) or ``"orbit"`` (the to-orbit mission;
        :data:`TARGETS`).
    switch : Switch
        The switch bounds of the to-orbit mission.
    orbit : Orbit
        The target orbit of the to-orbit mission.
    """

    h0_ft: float = 0.0
    mach0: float = 2.5
    gamma0_deg: float = 0.0
    hf_ft: float = 200_000.0
    machf: float = 25.0
    heat_load_max_BTU_ft2: float | None = None
    q_max_psf: float | None = None
    h_min_ft: float | None = None
    gammaf_deg: float | None = None
    tf_max_s: float | None = None
    heat_rate_max_BTU_ft2_s: float | None = None
    load_factor_max_g: float | None = None
    objective: str = "max-final-weight"
    target: str = "point"
    switch: Switch = field(default_factory=Switch)
    orbit: Orbit = field(default_factory=Orbit)


@dataclass(frozen=True)
class SolverOptions:
    """The case's ``solver`` section: the angle-of-attack bounds and the numerical options.

    The numerical defaults are read from
    :class:`sstopt.solvers.options.DirectOptions` (one source); the mapping
    of these keys onto the solvers' options dataclasses is
    :data:`sstopt.config.solver_keys.CASE_KEYS`.

    Parameters
    ----------
    alpha_min_deg, alpha_max_deg : float
        Bounds on the angle of attack, deg.
    screen_intervals : int
        Collocation intervals of the mesh on which a cold start screens its
        guesses (also 1.5 times that); the refinement then splits the intervals
        where the error estimate asks (:mod:`sstopt.solvers.mesh`).
    collocation_degree : int
        Radau collocation points per interval.
    mesh_tol : float
        Mesh refinement stops when W(tf)/W0 changes by less than this.
    max_refinements : int
        Maximum number of mesh refinements after the first mesh.
    nlp_tol : float
        IPOPT convergence tolerance (scaled problem).
    max_iter : int
        IPOPT iteration limit per solve.
    resim_tol : float
        Largest accepted relative re-simulation error in h and V at tf.
    time_limit_s : float
        Wall-time budget of one direct solve, s: past it the solve ends
        ``not_converged`` with the best answer found and the reason.
    max_nodes : int
        Node budget: the refinement builds no mesh of more collocation points per
        phase (it ends ``not_converged`` with the last level's answer and the reason).
    memory_limit_mb : float
        Memory budget of one NLP, MB: no mesh is built whose NLP the memory estimate
        puts above it.
    """

    alpha_min_deg: float = -15.0
    alpha_max_deg: float = 20.0
    screen_intervals: int = case_default("screen_intervals")
    collocation_degree: int = case_default("collocation_degree")
    mesh_tol: float = case_default("mesh_tol")
    max_refinements: int = case_default("max_refinements")
    nlp_tol: float = case_default("nlp_tol")
    max_iter: int = case_default("max_iter")
    resim_tol: float = case_default("resim_tol")
    time_limit_s: float = case_default("time_limit_s")
    max_nodes: int = case_default("max_nodes")
    memory_limit_mb: float = case_default("memory_limit_mb")


@dataclass(frozen=True)
class Case:
    """Everything that defines one ascent problem."""

    vehicle: Vehicle = field(default_factory=Vehicle)
    mission: Mission = field(default_factory=Mission)
    planet: Planet = field(default_factory=Planet)
    atmosphere: Atmosphere = field(default_factory=Atmosphere)
    heating: StagnationHeating = field(default_factory=StagnationHeating)
    solver: SolverOptions = field(default_factory=SolverOptions)
    name: str = "baseline"

    def to_problem(self):
        """The problem of this case: the ascent (:func:`sstopt.ascent.problem.ascent_problem`),
        or for ``mission.target = "orbit"`` the to-orbit mission
        (:func:`sstopt.orbit.mission.orbit_problem`).

        What :func:`sstopt.solve` calls on a case; the generic solvers import
        no configuration.
        """
        if self.mission.target == "orbit":
            from ..orbit.mission import orbit_problem  # noqa: PLC0415  (numerical: on demand)

            return orbit_problem(self)
        from ..ascent.problem import ascent_problem  # noqa: PLC0415  (numerical: on demand)

        return ascent_problem(self)

    def solver_options(self, options_class: type):
        """The options of ``options_class`` this case's ``solver`` section asks for.

        What :func:`sstopt.solve` calls for its default options
        (:func:`sstopt.config.solver_keys.solver_options`).
        """
        return solver_options(options_class, self.solver)

    @property
    def eom(self) -> EnergyStateEOM:
        """The equations of motion built from this case's components."""
        return EnergyStateEOM(self.vehicle, self.atmosphere, self.planet, self.heating)

    # -- boundary values in working units ---------------------------------
    @property
    def V0_fps(self) -> float:
        """Initial speed, ft/s."""
        return self.mission.mach0 * self.atmosphere.sound_speed(self.mission.h0_ft)

    @property
    def Vf_fps(self) -> float:
        """Final speed, ft/s."""
        return self.mission.machf * self.atmosphere.sound_speed(self.mission.hf_ft)

    @property
    def E0_ft(self) -> float:
        """Initial energy height, ft."""
        return self.eom.energy_height(self.mission.h0_ft, self.V0_fps)

    @property
    def Ef_ft(self) -> float:
        """Final energy height, ft."""
        return self.eom.energy_height(self.mission.hf_ft, self.Vf_fps)

    @property
    def initial_state(self) -> tuple[float, float, float, float, float]:
        """``(E, h, gamma, W, Q)`` at t0 in ft, ft, rad, lb, 1."""
        m = self.mission
        return (self.E0_ft, m.h0_ft, math.radians(m.gamma0_deg), self.vehicle.W0_lb, 0.0)

    @property
    def C_Q(self) -> float | None:
        """Non-dimensional heat-load limit, or None when unconstrained."""
        lim = self.mission.heat_load_max_BTU_ft2
        return None if lim is None else self.heating.from_BTU_ft2(lim)

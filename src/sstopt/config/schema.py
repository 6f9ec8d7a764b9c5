"""The configuration schema: every user key with its type, unit, range and description.

:data:`CONFIG_KEYS` maps each dotted key (mirroring the nesting of
:class:`~sstopt.config.case.Case`) to its :class:`KeySpec`, which checks a
value and, when it is refused, raises :class:`ConfigError` with one line
naming the key, the value and the allowed range.  Reading files and
``--set`` overrides, and the checks between keys, are in
:mod:`sstopt.config.loader`, which re-exports every public name here.
"""

from __future__ import annotations

import dataclasses
import json
import math
import typing
from collections.abc import Iterable
from dataclasses import dataclass
from types import NoneType, UnionType
from typing import Any

from .case import OBJECTIVES, TARGETS, Case

__all__ = ["CONFIG_KEYS", "ConfigError", "KeySpec"]

_INF = math.inf

_DERIVED_KEYS: dict[str, str] = {
    "atmosphere.g_fps2": "planet.g_fps2",
}
"""Fields that are not user keys, and the key they follow."""

#: Keys of release 0.1.0 that were renamed, and their new names.  They are unknown keys
#: like any other (refused, one line); the error names the new key, which the spelling
#: alone would not find (``max_mesh_iterations`` is closest to ``max_iter``).
_RENAMED_KEYS: dict[str, str] = {
    "solver.mesh_intervals": "solver.screen_intervals",
    "solver.max_mesh_iterations": "solver.max_refinements",
}



class ConfigError(ValueError):
    """A configuration value, key or file was refused.

    ``str(err)`` is one line naming the key, the value and the allowed range.
    The parts are also available as attributes ``key``, ``value`` and
    ``allowed`` (None when not applicable).
    """

    def __init__(self, message: str, *, key: str | None = None, value: Any = None,
                 allowed: str | None = None):
        super().__init__(" ".join(str(message).split()))
        self.key = key
        self.value = value
        self.allowed = allowed


# ---------------------------------------------------------------------------
# schema
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class KeySpec:
    """One configuration key.

    Attributes
    ----------
    key : str
        Dotted key, e.g. ``"vehicle.aero.S_ft2"``.
    kind : type
        ``float``, ``int``, ``bool`` or ``str``.  Integers are accepted for
        ``float`` keys and converted.
    unit : str
        Unit of the value (``"1"`` for non-dimensional).
    doc : str
        One-line description.
    lo, hi : float
        Allowed range (numbers only); ``lo_open``/``hi_open`` make the bound strict.
    optional : bool
        The value may be absent (None); absent by default.
    choices : tuple of str
        For a string key, the allowed words (empty: any string).
    """

    key: str
    kind: type
    unit: str
    doc: str
    lo: float = -_INF
    hi: float = _INF
    lo_open: bool = False
    hi_open: bool = False
    optional: bool = False
    choices: tuple[str, ...] = ()

    @property
    def range_text(self) -> str:
        """The allowed values as text, e.g. ``"(0, inf) ft^2"``."""
        if self.kind is str:
            return " or ".join(json.dumps(c) for c in self.choices) if self.choices else "a string"
        if self.kind is bool:
            return "true or false"
        lo_b = "(" if (self.lo_open or self.lo == -_INF) else "["
        hi_b = ")" if (self.hi_open or self.hi == _INF) else "]"
        unit = "" if self.unit in ("", "1") else f" {self.unit}"
        text = f"{lo_b}{_fmt_num(self.lo)}, {_fmt_num(self.hi)}{hi_b}{unit}"
        if self.kind is int:
            text = f"an integer in {text}"
        return text

    @property
    def finite_range_text(self) -> str:
        """The allowed numbers without the infinite bounds: ``"a finite number > 0 ft^2"``.

        For a value that is not finite (``inf``, ``nan``), where ``"(0, inf)"``
        would seem to allow ``inf`` itself.
        """
        if self.kind not in (int, float) or (math.isfinite(self.lo) and math.isfinite(self.hi)):
            return self.range_text
        unit = "" if self.unit in ("", "1") else f" {self.unit}"
        parts = []
        if math.isfinite(self.lo):
            parts.append(f"{'>' if self.lo_open else '>='} {_fmt_num(self.lo)}")
        if math.isfinite(self.hi):
            parts.append(f"{'<' if self.hi_open else '<='} {_fmt_num(self.hi)}")
        noun = "a finite integer" if self.kind is int else "a finite number"
        return f"{noun} {' and '.join(parts)}{unit}" if parts else f"any {noun[2:]}{unit}"

    def coerce(self, value: Any) -> Any:
        """Check ``value`` against type and range; return it converted to ``kind``."""
        if value is None:
            if self.optional:
                return None
            raise self._error(value, "may not be absent")
        kind = self.kind
        if kind is str:
            if not isinstance(value, str):
                raise self._error(value, "has the wrong type: expected a string")
            if self.choices and value not in self.choices:
                raise self._error(value, "is not one of the choices")
            return value
        if kind is bool:
            if not isinstance(value, bool):
                raise self._error(value, "has the wrong type: expected true or false")
            return value
        if isinstance(value, bool) or not isinstance(value, int | float):
            expected = "an integer" if kind is int else "a number"
            raise self._error(value, f"has the wrong type: expected {expected}")
        if kind is int and not isinstance(value, int):
            raise self._error(value, "has the wrong type: expected an integer")
        num = kind(value)
        if isinstance(num, float) and not math.isfinite(num):
            raise self._error(value, "is not a finite number", self.finite_range_text)
        too_low = num <= self.lo if self.lo_open else num < self.lo
        too_high = num >= self.hi if self.hi_open else num > self.hi
        if too_low or too_high:
            raise self._error(value, "is out of range")
        return num

    def _error(self, value: Any, what: str, allowed: str | None = None) -> ConfigError:
        allowed = self.range_text if allowed is None else allowed
        return ConfigError(f"{self.key} = {_fmt_value(value)} {what}; allowed: {allowed}"
                           f" ({self.doc})", key=self.key, value=value, allowed=allowed)


def _fmt_num(x: float) -> str:
    if x == _INF:
        return "inf"
    if x == -_INF:
        return "-inf"
    return f"{x:g}"


def _fmt_value(value: Any) -> str:
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "(absent)"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, dict):
        return "(a table)"
    if isinstance(value, list):
        return "(an array)"
    return str(value)


def _spec(key, kind, unit, doc, lo=-_INF, hi=_INF, *, lo_open=False, hi_open=False,
          optional=False, choices=()) -> KeySpec:
    return KeySpec(key, kind, unit, doc, lo, hi, lo_open, hi_open, optional, tuple(choices))


F, I, S, B = float, int, str, bool
_OPEN = {"lo_open": True}
_EXPLICIT: tuple[KeySpec, ...] = (
    _spec("name", S, "", "name of the case, used in output file names and reports"),
    # vehicle
    _spec("vehicle.W0_lb", F, "lb", "gross weight at the start of the ascent", 1.0, 1e8),
    _spec("vehicle.aero.S_ft2", F, "ft^2", "aerodynamic reference area S = L_n W_e "
          "[reconstructed]", 1.0, 1e6),
    _spec("vehicle.aero.alpha_n_deg", F, "deg", "forebody nose angle; (L/D) at alpha = 0 and "
          "C_D0 = 0 is cot(alpha_n) [reconstructed]", 0, 90, hi_open=True),
    _spec("vehicle.aero.CD0", F, "1", "profile drag coefficient", 0, 10),
    _spec("vehicle.propulsion.C1", F, "1", "scramjet exit-momentum constant", 0, 100, **_OPEN),
    _spec("vehicle.propulsion.C2", F, "1", "scramjet ram-drag constant", 0, 100),
    _spec("vehicle.propulsion.C3_per_ft", F, "1/ft", "scramjet fuel-flow constant", 1e-15, 1e-5),
    _spec("vehicle.propulsion.C4", F, "1", "exit-area decay with Mach, Ae = Ae0 exp(-C4 (M-1))",
          0, 10),
    _spec("vehicle.propulsion.Ae0_ft2", F, "ft^2", "engine exit area at Mach 1", 1e-3, 1e6),
    _spec("vehicle.propulsion.k", F, "1", "ratio of specific heats", 1, 5.0 / 3.0, **_OPEN),
    _spec("vehicle.propulsion.thrust_axis_deg", F, "deg", "thrust line above the body axis "
          "[reconstructed: 0]", -90, 90),
    _spec("vehicle.aero.model", S, "", "aerodynamic model: \"newtonian\" (the seed's forebody) "
          "or \"table\" (the deck vehicle.aero.table)"),
    _spec("vehicle.aero.table", S, "", "aerodynamic deck, a CSV of mach, alpha_deg, CL, CD on a "
          "full grid (path relative to the case file); for vehicle.aero.model = \"table\"",
          optional=True),
    _spec("vehicle.propulsion.model", S, "", "engine model: \"scramjet\" (the seed's) or "
          "\"table\" (the deck vehicle.propulsion.table)"),
    _spec("vehicle.propulsion.table", S, "", "engine deck, a CSV of mach, h_ft, thrust_lb, "
          "fuel_flow_lb_s at full throttle on a full grid (path relative to the case file); "
          "for vehicle.propulsion.model = \"table\"", optional=True),
    _spec("vehicle.propulsion.throttle_min", F, "1", "lowest throttle; when set the throttle "
          "in [throttle_min, 1] is a second control scaling thrust and fuel flow; absent = "
          "full throttle (the seed's)", 0, 1, optional=True),
    # vehicle.structure: the empty-weight model of sizing (sstopt.models.structure)
    _spec("vehicle.structure.W_fixed_lb", F, "lb", "empty weight that does not scale with the "
          "design [assumption]", 0, 1e8),
    _spec("vehicle.structure.gross_fraction", F, "1", "structure per lb of gross weight W0 "
          "[assumption]", 0, 1, hi_open=True),
    _spec("vehicle.structure.area_lb_ft2", F, "lb/ft^2", "body and wing structure per ft^2 of "
          "the reference area S [assumption]", 0, 1e4),
    _spec("vehicle.structure.engine_lb_ft2", F, "lb/ft^2", "engine weight per ft^2 of the exit "
          "area Ae0 [assumption]", 0, 1e4),
    _spec("vehicle.structure.tps_lb_per_BTU", F, "lb/BTU", "thermal protection per ft^2 of S "
          "per BTU/ft^2 of the heat-load limit [assumption]", 0, 1.0),
    _spec("vehicle.structure.tank_fraction", F, "1", "tank weight per lb of fuel burned "
          "[assumption]", 0, 1, hi_open=True),
    _spec("vehicle.structure.rocket_engine_lb_per_lb", F, "lb/lb", "rocket engine weight per "
          "lb of its vacuum thrust (the RS-25: 0.0149) [assumption]", 0, 1),
    _spec("vehicle.structure.rocket_tank_fraction", F, "1", "tank weight per lb of rocket "
          "propellant burned [assumption]", 0, 1, hi_open=True),
    # vehicle.rocket: the rocket phases of the to-orbit mission (sstopt.models.rocket)
    _spec("vehicle.rocket.thrust_vac_lb", F, "lb", "rocket vacuum thrust at full throttle "
          "(default: one RS-25 at 100 %)", 0, 1e9, **_OPEN),
    _spec("vehicle.rocket.isp_vac_s", F, "s", "rocket vacuum specific impulse (with the "
          "model's g0)", 1, 1e5),
    _spec("vehicle.rocket.exit_area_ft2", F, "ft^2", "rocket nozzle exit area (thrust = "
          "eta thrust_vac - p exit_area)", 0, 1e5),
    _spec("vehicle.rocket.throttle_min", F, "1", "lowest rocket throttle (fraction of the "
          "full-throttle flow)", 0, 1),
    # mission
    _spec("mission.h0_ft", F, "ft", "initial altitude relative to the model's reference",
          -100_000, 1_000_000),
    _spec("mission.mach0", F, "1", "initial Mach number", 0, 50, **_OPEN),
    _spec("mission.gamma0_deg", F, "deg", "initial flight-path angle", -90, 90,
          lo_open=True, hi_open=True),
    _spec("mission.hf_ft", F, "ft", "final altitude (must exceed mission.h0_ft)",
          -100_000, 1_000_000),
    _spec("mission.machf", F, "1", "final Mach number (must exceed mission.mach0)", 0, 50,
          **_OPEN),
    _spec("mission.heat_load_max_BTU_ft2", F, "BTU/ft^2", "limit on the total heat load; "
          "absent = unconstrained", 0, lo_open=True, optional=True),
    _spec("mission.q_max_psf", F, "psf", "dynamic-pressure path limit (lb/ft^2, at least the "
          "initial dynamic pressure); absent = no limit", 0, lo_open=True, optional=True),
    _spec("mission.h_min_ft", F, "ft", "altitude floor (at most mission.h0_ft); absent = none",
          -1_000_000, 1_000_000, optional=True),
    _spec("mission.gammaf_deg", F, "deg", "fixed final flight-path angle; absent = free "
          "(the seed's formulation)", -90, 90, lo_open=True, hi_open=True, optional=True),
    _spec("mission.heat_rate_max_BTU_ft2_s", F, "BTU/ft^2/s", "path limit on the heating "
          "rate K_Q dQ/dt; absent = no limit", 0, lo_open=True, optional=True),
    _spec("mission.load_factor_max_g", F, "g", "path limit on the aerodynamic normal load "
          "factor (L cos alpha + D sin alpha)/W; absent = no limit", 0, lo_open=True,
          optional=True),
    _spec("mission.tf_max_s", F, "s", "upper limit on the final time; absent = free final time",
          0, lo_open=True, optional=True),
    _spec("mission.objective", S, "", "what the ascent optimises: max-final-weight (minimum "
          "fuel, the seed's problem) or min-heat-load (smallest total heat load that reaches "
          "the target) or max-payload (to-orbit only: payload in orbit of the structure keys)",
          choices=OBJECTIVES),
    _spec("mission.target", S, "", "what the mission flies to: \"point\" (mission.hf_ft, "
          "mission.machf: the seed's) or \"orbit\" (air-breathing phase, switch, rocket "
          "phases, insertion: the to-orbit mission)", choices=TARGETS),
    _spec("mission.switch.mach_min", F, "1", "lowest Mach number of the switch to the rocket "
          "(to-orbit)", 0, 50, **_OPEN),
    _spec("mission.switch.mach_max", F, "1", "highest Mach number of the switch to the rocket "
          "(to-orbit; equal to mach_min: a forced switch)", 0, 50, **_OPEN),
    _spec("mission.switch.h_min_ft", F, "ft", "lowest altitude of the switch (to-orbit); "
          "absent = free", -100_000, 1_000_000, optional=True),
    _spec("mission.switch.h_max_ft", F, "ft", "highest altitude of the switch (to-orbit); "
          "absent = free", -100_000, 1_000_000, optional=True),
    _spec("mission.orbit.altitude_ft", F, "ft", "altitude of the circular target orbit "
          "(to-orbit; default 100 nmi)", 0, 1e8, **_OPEN),
    _spec("mission.orbit.perigee_ft", F, "ft", "perigee altitude of an elliptical target "
          "orbit, entered at perigee (with mission.orbit.apogee_ft)", 0, 1e8, **_OPEN,
          optional=True),
    _spec("mission.orbit.apogee_ft", F, "ft", "apogee altitude of an elliptical target orbit "
          "(with mission.orbit.perigee_ft)", 0, 1e8, **_OPEN, optional=True),
    _spec("mission.orbit.coast", B, "", "burn-coast-burn: a coast phase and a "
          "circularisation burn after the first rocket burn (false: one burn)"),
    # planet
    _spec("planet.R_e_ft", F, "ft", "Earth radius [reconstructed: the scan's 4.8e7 ft is not "
          "Earth's radius]", 1e5, 1e9),
    _spec("planet.g_fps2", F, "ft/s^2", "gravitational acceleration, constant with altitude "
          "(also used by the atmosphere's hydrostatic relation)", 0.1, 1000),
    _spec("planet.omega_rad_s", F, "rad/s", "Earth's rotation rate", -0.01, 0.01),
    _spec("planet.gravity", S, "", "gravity field: \"constant\" (g0, the seed's) or "
          "\"inverse-square\" (g0 (R_e/(R_e+h))^2)"),
    _spec("planet.centrifugal", B, "", "keep the centrifugal terms omega^2 R sin(gamma) in "
          "dV/dt and omega^2 R cos(gamma)/V in dgamma/dt (false: the seed's equations)"),
    # atmosphere
    _spec("atmosphere.h_ref_ft", F, "ft", "reference altitude of the exponential atmosphere",
          -1_000_000, 1_000_000),
    _spec("atmosphere.p_ref_psf", F, "psf", "static pressure at h_ref (lb/ft^2)", 1e-6, 1e6),
    _spec("atmosphere.rho_ref_slug_ft3", F, "slug/ft^3", "density at h_ref", 1e-12, 1.0),
    _spec("atmosphere.sound_speed_fps", F, "ft/s", "constant speed of sound", 10, 1e5),
    _spec("atmosphere.model", S, "", "atmosphere: \"exponential\" (the seed's) or \"us1976\" "
          "(U.S. Standard Atmosphere 1976 to 500 km; h is then geometric altitude above sea "
          "level)"),
    # heating
    _spec("heating.V_ref_fps", F, "ft/s", "reference speed of the heating rate", 1, 1e7),
    _spec("heating.velocity_exponent", F, "1", "exponent of V/V_ref in the heating rate",
          0, 10, **_OPEN),
    _spec("heating.density_exponent", F, "1", "exponent of rho/rho_ref in the heating rate",
          0, 10, **_OPEN),
    _spec("heating.K_Q_BTU_ft2", F, "BTU/ft^2", "heat load per unit of the non-dimensional Q "
          "[reconstructed]", 0, 1e12, **_OPEN),
    # solver
    _spec("solver.alpha_min_deg", F, "deg", "lower bound on the angle of attack "
          "(below solver.alpha_max_deg)", -90, 90),
    _spec("solver.alpha_max_deg", F, "deg", "upper bound on the angle of attack", -90, 90),
    _spec("solver.screen_intervals", I, "1", "collocation intervals of the first mesh, on "
          "which a cold start screens its guesses (also on 1.5 times that; the transcription "
          "must also fit in memory)", 1, 2000),
    _spec("solver.collocation_degree", I, "1", "Radau collocation points per interval", 1, 20),
    _spec("solver.mesh_tol", F, "1", "mesh refinement stops when W(tf)/W0 changes by less",
          0, 1, **_OPEN),
    _spec("solver.max_refinements", I, "1", "maximum number of mesh refinements after the "
          "first mesh", 0, 1000),
    _spec("solver.nlp_tol", F, "1", "IPOPT convergence tolerance (scaled problem)", 1e-14, 1),
    _spec("solver.max_iter", I, "1", "IPOPT iteration limit per solve", 1, 10_000_000),
    _spec("solver.resim_tol", F, "1", "largest accepted relative re-simulation error at tf",
          0, 1, **_OPEN),
    _spec("solver.time_limit_s", F, "s", "wall-time budget of one direct solve: past it the "
          "solve ends not_converged with the best answer found and the reason", 0, 1e7,
          **_OPEN),
    _spec("solver.max_nodes", I, "1", "node budget: the refinement builds no mesh of more "
          "collocation points (per phase); reaching it ends the solve not_converged with the "
          "reason", 1, 10_000_000),
    _spec("solver.memory_limit_mb", F, "MB", "memory budget of one NLP: no mesh is built "
          "whose NLP the memory estimate puts above it", 0, 1e9, **_OPEN),
)


def _unwrap_optional(tp: Any) -> tuple[Any, bool]:
    if isinstance(tp, UnionType) or typing.get_origin(tp) is typing.Union:
        args = [a for a in typing.get_args(tp) if a is not NoneType]
        if len(args) == 1:
            return args[0], True
    return tp, False


def _walk(cls: type, prefix: str = "") -> Iterable[tuple[str, Any, bool]]:
    """Yield ``(dotted key, leaf type, optional)`` for every leaf field of a dataclass."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp, optional = _unwrap_optional(hints[f.name])
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(tp):
            yield from _walk(tp, key + ".")
        else:
            yield key, tp, optional


def _build_schema() -> dict[str, KeySpec]:
    explicit = {s.key: s for s in _EXPLICIT}
    schema: dict[str, KeySpec] = {}
    for key, tp, optional in _walk(Case):
        if key in _DERIVED_KEYS:
            continue
        if key in explicit:
            schema[key] = explicit[key]
            continue
        # A field added to the dataclasses after this schema was written: derive a
        # permissive spec from its annotation so that it is still settable and shown.
        kind = tp if tp in (float, int, bool, str) else str
        lo = 0 if kind is int else -_INF
        schema[key] = KeySpec(key, kind, "", "(undocumented field)", lo, _INF, optional=optional)
    stale = set(explicit) - set(schema)
    if stale:  # pragma: no cover - guards against a renamed dataclass field
        raise RuntimeError(f"config schema names fields that do not exist: {sorted(stale)}")
    return schema


CONFIG_KEYS: dict[str, KeySpec] = _build_schema()
"""Every user key (dotted) -> its :class:`KeySpec`, in the order of the dataclasses."""

_TABLES: frozenset[str] = frozenset(
    ".".join(k.split(".")[:i]) for k in CONFIG_KEYS for i in range(1, k.count(".") + 1))


def _unknown_key(key: str, value: Any) -> ConfigError:
    if key in _DERIVED_KEYS:
        follows = _DERIVED_KEYS[key]
        return ConfigError(f"{key} = {_fmt_value(value)} is not a user key: it always equals "
                           f"{follows}; set {follows} instead", key=key, value=value)
    if key in _TABLES:
        return ConfigError(f"{key} = {_fmt_value(value)} is a table of keys, not a value; "
                           f"allowed: {key}.<key> = value", key=key, value=value)
    if key in _RENAMED_KEYS:
        new_key = _RENAMED_KEYS[key]
        return ConfigError(f"unknown key {key} = {_fmt_value(value)}; did you mean {new_key}? "
                           f"(renamed)", key=key, value=value, allowed=new_key)
    import difflib  # noqa: PLC0415  (a misspelt key only: not on a valid run's path)

    close = difflib.get_close_matches(key, list(CONFIG_KEYS) + list(_DERIVED_KEYS), n=1,
                                      cutoff=0.6)
    if not close:  # try on the last component only (e.g. "mach_0" or "initial.mach_0")
        leaf = key.rsplit(".", 1)[-1]
        by_leaf = {k.rsplit(".", 1)[-1]: k for k in CONFIG_KEYS}
        leaves = difflib.get_close_matches(leaf, list(by_leaf), n=1, cutoff=0.6)
        close = [by_leaf[leaves[0]]] if leaves else []
    hint = f"did you mean {close[0]}?" if close else "see `sstopt config keys`"
    return ConfigError(f"unknown key {key} = {_fmt_value(value)}; {hint}", key=key, value=value,
                       allowed=close[0] if close else None)

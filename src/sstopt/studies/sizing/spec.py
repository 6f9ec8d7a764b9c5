"""Sizing files: a base case and the design variables with their ranges (``sstopt size``).

A sizing file is TOML, in the style of the sweep files::

    [size]
    name = "engine-heat"           # optional label (default: the file's stem)
    max_iter = 40                  # optional: outer (SLSQP) iterations
    kkt_tol = 1e-5                 # optional: accepted KKT residual (see below)

    [base]
    config = "baseline"            # preset name or case TOML (relative to this file)
    [base.set]                     # optional dotted overrides of the base case
    "mission.heat_load_max_BTU_ft2" = 2.48e5

    [design]                       # the keys of DESIGN_KEYS, each a range
    "vehicle.propulsion.Ae0_ft2" = { min = 600, max = 1000 }
    "mission.heat_load_max_BTU_ft2" = { min = 2.1e5, max = 2.8e5, start = 2.48e5 }

``start`` defaults to the base case's value (clipped into the range).  With
``mission.target = "orbit"`` (the to-orbit mission, e.g. ``config = "to-orbit"``) the
payload is the payload in orbit and the trajectory of every design maximises it
(``mission.objective`` is set to ``"max-payload"``: the payload depends on the switch
weight as well as on the weight in orbit, so only the payload-optimal trajectory gives its
gradient from the multipliers); the rocket's keys (:data:`ROCKET_DESIGN_KEYS`) are then
design keys too.  :func:`default_sizing` is the design of ``sstopt size --config X``
(no sizing file).  The
KKT residual is measured on the design scaled to [0, 1] over each range, in
units of the base gross weight ``W0``: ``kkt_tol = 1e-5`` accepts a
projected payload gradient of 3 lb per full range on the baseline.

Everything is checked by :func:`load_sizing` before any work: a key that is
not a design key, a bad range, a bound outside the key's physical range (by
the configuration validation of :mod:`sstopt.config.loader`) raises
:class:`SizingError`, one line naming the key.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ...ascent import VEHICLE_PARAMETERS
from ...config.case import Case
from ...config.loader import CONFIG_KEYS, ConfigError, case_with, load_case, parse_override
from ...dotted import get_dotted
from ...io import read_input_text
from ...orbit.mission import ROCKET_PARAMETERS

__all__ = ["DEFAULT_SPANS", "DESIGN_KEYS", "ROCKET_DESIGN_KEYS", "DesignVariable",
           "SizingError", "SizingSpec", "default_sizing", "load_sizing", "needs_flown_heat",
           "parse_sizing", "sizing_case"]

#: Keys a design may vary: the vehicle constants that stay symbolic in the NLP
#: (gradient from the parametric multipliers), the gross weight (gradient from
#: the initial-weight multiplier) and the heat-load limit (gradient from the
#: terminal heat-load multiplier).
HEAT_KEY = "mission.heat_load_max_BTU_ft2"
W0_KEY = "vehicle.W0_lb"
#: The rocket's keys, symbolic in the to-orbit NLP: design keys of the to-orbit mission only.
ROCKET_DESIGN_KEYS: tuple[str, ...] = ROCKET_PARAMETERS
DESIGN_KEYS: tuple[str, ...] = (*VEHICLE_PARAMETERS, *ROCKET_DESIGN_KEYS, W0_KEY, HEAT_KEY)

#: The design of ``sstopt size --config X`` (:func:`default_sizing`): key -> range as
#: multiples ``(min, max)`` of the case's value, by mission target.  The heat-load limit is
#: added when the thermal protection is sized for it (``tps_lb_per_BTU > 0``), over
#: :data:`HEAT_SPAN` times the case's limit (or, without one, the heat load its own optimum
#: flies).
DEFAULT_SPANS: dict[str, dict[str, tuple[float, float]]] = {
    "point": {"vehicle.propulsion.Ae0_ft2": (0.75, 1.25)},
    "orbit": {"vehicle.rocket.thrust_vac_lb": (0.5, 1.5),
              "vehicle.propulsion.Ae0_ft2": (0.75, 1.25)},
}
HEAT_SPAN: tuple[float, float] = (0.7, 1.25)

_TOP = ("size", "base", "design")
_SIZE_KEYS = ("name", "max_iter", "kkt_tol")
_BASE_KEYS = ("config", "set")
_RANGE_KEYS = ("min", "max", "start")


class SizingError(ConfigError):
    """A sizing file was refused; ``str(err)`` is one line naming the key."""


@dataclass(frozen=True)
class DesignVariable:
    """One design key with its range and starting value (units of the key)."""

    key: str
    lo: float
    hi: float
    start: float

    def to_unit(self, value: float) -> float:
        """``value`` scaled to [0, 1] over the range."""
        return (float(value) - self.lo) / (self.hi - self.lo)

    def from_unit(self, u: float) -> float:
        """Inverse of :meth:`to_unit`, clipped into the range."""
        return float(min(max(self.lo + float(u) * (self.hi - self.lo), self.lo), self.hi))


@dataclass(frozen=True)
class SizingSpec:
    """A validated sizing problem: base case, design variables and outer-loop options."""

    name: str
    base: Case
    variables: tuple[DesignVariable, ...]
    max_iter: int = 40
    kkt_tol: float = 1e-5
    source_path: str = ""

    @property
    def keys(self) -> list[str]:
        """The design keys, in file order."""
        return [v.key for v in self.variables]


def load_sizing(path: str | Path, overrides=()) -> SizingSpec:
    """Read and validate a sizing file (see the module docstring; ``overrides`` as
    :func:`parse_sizing`'s); raises :class:`SizingError`."""
    p = Path(path)
    text = read_input_text(p, "sizing file", SizingError)
    return parse_sizing(text, source_path=str(p), base_dir=p.parent, default_name=p.stem,
                        overrides=overrides)


def parse_sizing(text: str, *, source_path: str = "", base_dir: str | Path | None = None,
                 default_name: str = "size", overrides=()) -> SizingSpec:
    """Validate the TOML ``text`` of a sizing file; raises :class:`SizingError`.

    ``overrides`` (``KEY=VALUE`` strings, as ``--set``) apply to the base case after its
    ``[base.set]``.
    """
    where = f"sizing file {source_path!r}" if source_path else "sizing file"

    def fail(key: str, msg: str) -> SizingError:
        # "key = value must be ..." reads without a colon; other messages follow "key: "
        sep = " " if msg.startswith("= ") else ": "
        return SizingError(f"{where}: {key}{sep}{msg}", key=key)

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SizingError(f"{where}: not valid TOML ({exc})", key=source_path) from None
    _check_keys(data, _TOP, "", fail)
    st = data.get("size", {})
    if not isinstance(st, dict):
        raise fail("size", "must be a table")
    _check_keys(st, _SIZE_KEYS, "size.", fail)
    name = st.get("name", default_name)
    if not isinstance(name, str) or not name.strip():
        raise fail("size.name", "must be a non-empty string")
    max_iter = st.get("max_iter", 40)
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or not 1 <= max_iter <= 1000:
        raise fail("size.max_iter", f"= {max_iter!r} must be an integer in [1, 1000]")
    kkt_tol = st.get("kkt_tol", 1e-5)
    if (isinstance(kkt_tol, bool) or not isinstance(kkt_tol, int | float)
            or not 0 < kkt_tol < 1):
        raise fail("size.kkt_tol", f"= {kkt_tol!r} must be a number in (0, 1)")
    base = _base_case(data.get("base", {}), base_dir, fail)
    if overrides:                    # ConfigError: one line naming the key
        base = case_with(base, dict(parse_override(t) for t in overrides))
    base = sizing_case(base, fail)
    design = data.get("design")
    if not isinstance(design, dict) or not design:
        raise fail("design", "needs at least one design key = { min = ..., max = ... }; "
                             f"design keys: {', '.join(DESIGN_KEYS)}")
    flat = _flatten_ranges(design)
    variables = tuple(_variable(k, v, base, fail) for k, v in flat.items())
    _check_heat_sizing(base, [v.key for v in variables], fail)
    return SizingSpec(name=name.strip(), base=base, variables=variables, max_iter=max_iter,
                      kkt_tol=float(kkt_tol), source_path=source_path)


def sizing_case(base: Case, fail=None) -> Case:
    """The base case with the objective the sizing's trajectories fly (see the module
    docstring): the to-orbit mission maximises the payload in orbit, a point target the
    final weight (any other objective is refused: :class:`SizingError`, or ``fail(key,
    message)``'s error)."""
    if fail is None:
        def fail(key: str, msg: str) -> SizingError:
            return SizingError(f"{key} {msg}", key=key)
    if base.mission.target == "orbit":
        return case_with(base, {"mission.objective": "max-payload"})
    objective = base.mission.objective
    if objective != "max-final-weight":
        raise fail("base.set.mission.objective", f"= {objective!r}: sizing maximises the "
                   f"payload, whose gradient comes from the maximum-final-weight ascent; "
                   f"use mission.objective = \"max-final-weight\"")
    return base


def needs_flown_heat(case: Case) -> bool:
    """True when :func:`default_sizing` needs the heat load ``case``'s optimum flies: the
    thermal protection is sized for a heat-load limit that the case does not set."""
    return (case.vehicle.structure.tps_lb_per_BTU > 0
            and case.mission.heat_load_max_BTU_ft2 is None)


def default_sizing(case: Case, name: str, flown_heat_BTU_ft2: float | None = None
                   ) -> SizingSpec:
    """The sizing of ``sstopt size --config X``: the keys of :data:`DEFAULT_SPANS` for the
    case's mission target over those multiples of the case's values (start: the case's),
    and the heat-load limit when the thermal protection is sized for it.

    Parameters
    ----------
    case : Case
        The validated base case.
    name : str
        The sizing's label.
    flown_heat_BTU_ft2 : float, optional
        The heat load the case's optimum flies, BTU/ft^2: the centre of the heat-load
        range when :func:`needs_flown_heat` (required then).
    """
    def fail(key: str, msg: str) -> SizingError:
        return SizingError(f"sstopt size --config {name}: {key}: {msg}", key=key)

    base = sizing_case(case, fail)
    spans = dict(DEFAULT_SPANS[base.mission.target])
    centre = {k: float(get_dotted(base, k)) for k in spans}
    if base.vehicle.structure.tps_lb_per_BTU > 0:
        limit = base.mission.heat_load_max_BTU_ft2
        if limit is None:
            if flown_heat_BTU_ft2 is None:
                raise ValueError("default_sizing: the case sets no heat-load limit: pass the "
                                 "heat load its optimum flies (needs_flown_heat)")
            limit = float(flown_heat_BTU_ft2)
            base = case_with(base, {HEAT_KEY: limit})
        spans[HEAT_KEY] = HEAT_SPAN
        centre[HEAT_KEY] = float(limit)
    variables = tuple(
        _variable(k, {"min": lo * centre[k], "max": hi * centre[k], "start": centre[k]},
                  base, fail) for k, (lo, hi) in spans.items())
    return SizingSpec(name=name, base=base, variables=variables)


def _check_keys(table: Mapping[str, Any], allowed, prefix: str, fail) -> None:
    for k in table:
        if k not in allowed:
            raise fail(f"{prefix}{k}", f"unknown entry; allowed: {', '.join(allowed)}")


def _base_case(bt: Any, base_dir, fail) -> Case:
    if not isinstance(bt, dict):
        raise fail("base", "must be a table")
    _check_keys(bt, _BASE_KEYS, "base.", fail)
    config = bt.get("config", "baseline")
    if not isinstance(config, str) or not config.strip():
        raise fail("base.config", "must be a preset name or the path of a case TOML file")
    raw = bt.get("set", {})
    if not isinstance(raw, dict):
        raise fail("base.set", "must be a table of dotted keys")
    config_arg: str | Path = config
    if config.endswith(".toml") or "/" in config:
        cp = Path(config)
        config_arg = Path(base_dir) / cp if (not cp.is_absolute() and base_dir) else cp
    try:
        base = load_case(config_arg)
    except ConfigError as exc:
        raise fail("base.config", str(exc)) from None
    try:
        return case_with(base, _flatten_values(raw))
    except ConfigError as exc:
        raise fail(f"base.set.{exc.key}" if exc.key else "base.set", str(exc)) from None


def _flatten_values(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and key not in CONFIG_KEYS:
            out.update(_flatten_values(v, key + "."))
        else:
            out[key] = v
    return out


def _flatten_ranges(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``[design]`` entries as dotted key -> range table (nested tables allowed)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and key not in CONFIG_KEYS and not set(v) & set(_RANGE_KEYS):
            out.update(_flatten_ranges(v, key + "."))
        else:
            out[key] = v
    return out


def _variable(key: str, rng: Any, base: Case, fail) -> DesignVariable:
    pkey = f"design.{key}"
    if key not in DESIGN_KEYS:
        what = "is a configuration key but not a design key" if key in CONFIG_KEYS else \
            "is not a configuration key"
        raise fail(pkey, f"{what}; design keys: {', '.join(DESIGN_KEYS)}")
    if key in ROCKET_DESIGN_KEYS and base.mission.target != "orbit":
        raise fail(pkey, "is a key of the rocket phases: a design key of the to-orbit "
                         "mission only (mission.target = \"orbit\", e.g. base.config = "
                         "\"to-orbit\")")
    if not isinstance(rng, dict):
        raise fail(pkey, "must be a range { min = ..., max = ... }")
    _check_keys(rng, _RANGE_KEYS, f"{pkey}.", fail)
    if "min" not in rng or "max" not in rng:
        raise fail(pkey, "needs both min and max")
    vals = {}
    for part in ("min", "max", "start"):
        if part not in rng:
            continue
        v = rng[part]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise fail(f"{pkey}.{part}", f"= {v!r} must be a finite number")
        try:
            case_with(base, {key: v})
        except ConfigError as exc:
            raise fail(f"{pkey}.{part}", str(exc)) from None
        vals[part] = float(v)
    lo, hi = vals["min"], vals["max"]
    if not lo < hi:
        raise fail(pkey, f"min = {lo:g} must be below max = {hi:g}")
    if "start" in vals:
        start = vals["start"]
        if not lo <= start <= hi:
            raise fail(f"{pkey}.start", f"= {start:g} is outside [{lo:g}, {hi:g}]")
    else:
        b = get_dotted(base, key)
        start = min(max(float(b), lo), hi) if b is not None else 0.5 * (lo + hi)
    return DesignVariable(key, lo, hi, start)


def _check_heat_sizing(base: Case, keys: list[str], fail) -> None:
    """The thermal protection is sized for the heat-load limit: it must exist."""
    if (base.vehicle.structure.tps_lb_per_BTU > 0 and HEAT_KEY not in keys
            and base.mission.heat_load_max_BTU_ft2 is None):
        raise fail(HEAT_KEY, "is absent, but the thermal protection "
                             "(vehicle.structure.tps_lb_per_BTU > 0) is sized for it: set it "
                             "in [base.set], make it a design key, or set "
                             "vehicle.structure.tps_lb_per_BTU = 0")

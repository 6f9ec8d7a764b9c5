"""Validation of the model choices, the decks and the limits that depend on them.

Called by :func:`sstopt.config.loader.validate_case` after every key has passed its own
type and range check.  A bad choice, a missing or malformed deck, or a mission outside a
deck's grid or the atmosphere's range is a :class:`~sstopt.config.loader.ConfigError` (one
line; a deck error names the file and the line), before any work is done.
"""

from __future__ import annotations

import math

from ..models import (
    AERO_MODELS,
    ATMOSPHERE_MODELS,
    GRAVITY_MODELS,
    PROPULSION_MODELS,
    DeckError,
)
from .case import Case
from .schema import ConfigError


def _choice(key: str, value: str, choices) -> None:
    if value not in choices:
        allowed = " or ".join(f'"{c}"' for c in choices)
        raise ConfigError(f'{key} = "{value}" is not a model; allowed: {allowed}', key=key,
                          value=value, allowed=allowed)


def _table(prefix: str, model: str, table: str | None) -> None:
    if model == "table" and not table:
        raise ConfigError(f'{prefix}.model = "table" needs {prefix}.table, the path of the '
                          f"deck", key=f"{prefix}.table", value=table)
    if model != "table" and table:
        raise ConfigError(f'{prefix}.table = "{table}" is given but {prefix}.model = '
                          f'"{model}"; set {prefix}.model = "table" to fly the deck, or remove '
                          f"{prefix}.table", key=f"{prefix}.table", value=table)


def _component(key: str, build):
    try:
        return build()
    except DeckError as exc:
        raise ConfigError(f"{key}: bad deck: {exc}", key=key, value=exc.path) from None


def _inside(key: str, value: float, lo: float, hi: float, what: str) -> None:
    if not lo <= value <= hi:
        raise ConfigError(f"{key} = {value:g} is outside {what} ({lo:g} to {hi:g}); the "
                          f"trajectory may not leave it", key=key, value=value,
                          allowed=f"[{lo:g}, {hi:g}]")


def validate_models(case: Case) -> None:
    """Check model choices, load the decks, and check the mission against their ranges.

    Raises
    ------
    ConfigError
        On the first problem.
    """
    veh, m = case.vehicle, case.mission
    _choice("vehicle.aero.model", veh.aero.model, AERO_MODELS)
    _choice("vehicle.propulsion.model", veh.propulsion.model, PROPULSION_MODELS)
    _choice("atmosphere.model", case.atmosphere.model, ATMOSPHERE_MODELS)
    _choice("planet.gravity", case.planet.gravity, GRAVITY_MODELS)
    _table("vehicle.aero", veh.aero.model, veh.aero.table)
    _table("vehicle.propulsion", veh.propulsion.model, veh.propulsion.table)
    aero = _component("vehicle.aero.table", lambda: veh.aero.component)
    engine = _component("vehicle.propulsion.table", lambda: veh.propulsion.component)
    lo, hi = case.atmosphere.h_range_ft
    for key in ("mission.h0_ft", "mission.hf_ft"):
        _inside(key, float(getattr(m, key.split(".")[1])), lo, hi,
                f'the altitudes of atmosphere.model = "{case.atmosphere.model}" (ft)')
    if veh.propulsion.model == "table":
        h_lo, h_hi = engine.h_range_ft
        for key in ("mission.h0_ft", "mission.hf_ft"):
            _inside(key, float(getattr(m, key.split(".")[1])), h_lo, h_hi,
                    f"the altitudes of the deck {veh.propulsion.table} (ft)")
    for deck_model, table in ((aero, veh.aero.table), (engine, veh.propulsion.table)):
        if getattr(deck_model, "model", None) != "table":
            continue
        M_lo, M_hi = deck_model.mach_range
        for key in ("mission.mach0", "mission.machf"):
            _inside(key, float(getattr(m, key.split(".")[1])), M_lo, M_hi,
                    f"the Mach numbers of the deck {table}")
    if veh.aero.model == "table":
        a_lo, a_hi = (math.degrees(v) for v in aero.alpha_range_rad)
        s = case.solver
        if max(a_lo, s.alpha_min_deg) >= min(a_hi, s.alpha_max_deg):
            raise ConfigError(f"solver.alpha_min_deg = {s.alpha_min_deg:g} to alpha_max_deg = "
                              f"{s.alpha_max_deg:g} does not overlap the angles of attack of the "
                              f"deck {veh.aero.table} ({a_lo:g} to {a_hi:g} deg)",
                              key="solver.alpha_min_deg", value=s.alpha_min_deg)
    if m.heat_rate_max_BTU_ft2_s is not None:
        # the heating rate depends on the state only, and both end states are fixed
        ends = (("initial", case.initial_state),
                ("final", (case.Ef_ft, m.hf_ft, 0.0, veh.W0_lb, 0.0)))
        for which, x in ends:
            fs = case.eom.evaluate(x, 0.0)
            r = float(case.heating.heat_rate_BTU_ft2_s(fs.density_ratio, fs.V))
            if not m.heat_rate_max_BTU_ft2_s >= r:
                raise ConfigError(
                    f"mission.heat_rate_max_BTU_ft2_s = {m.heat_rate_max_BTU_ft2_s:g} is below "
                    f"the heating rate at the {which} condition, {r:.6g} BTU/ft^2/s; allowed: "
                    f"[{r:.6g}, inf)", key="mission.heat_rate_max_BTU_ft2_s",
                    value=m.heat_rate_max_BTU_ft2_s)

"""Validation of the to-orbit mission's keys (``mission.target = "orbit"``, docs/model.md 10).

Called by :func:`sstopt.config.loader.validate_case` after every key has passed its own
type and range check; each refusal is one :class:`~sstopt.config.schema.ConfigError` line
naming the key, the value and what is allowed.
"""

from __future__ import annotations

from ..orbit.plan import insertion_altitude_ft
from .case import Case
from .schema import ConfigError


def _refuse(key: str, value, why: str, allowed: str) -> ConfigError:
    return ConfigError(f"{key} = {value} {why}; allowed: {allowed}", key=key, value=value,
                       allowed=allowed)


def validate_orbit(case: Case) -> None:
    """Check the switch, orbit and objective keys of a to-orbit case (nothing for a point).

    Raises
    ------
    ConfigError
        On the first problem: switch bounds out of order or not above the initial Mach
        number, one of perigee/apogee without the other, perigee above apogee, an
        elliptical orbit without inverse-square gravity, an orbit not above the switch
        altitudes, an atmosphere that ends below the orbit, or an objective the mission
        does not have.
    """
    m = case.mission
    if m.target != "orbit":
        if m.objective == "max-payload":
            raise _refuse("mission.objective", '"max-payload"', "needs the to-orbit mission",
                          'mission.target = "orbit", or "max-final-weight"/"min-heat-load"')
        return
    sw, orb = m.switch, m.orbit
    if m.objective == "min-heat-load":
        raise _refuse("mission.objective", '"min-heat-load"', "is not an objective of the "
                      "to-orbit mission", '"max-final-weight" (mass in orbit) or "max-payload"')
    if not sw.mach_min <= sw.mach_max:
        raise _refuse("mission.switch.mach_min", f"{sw.mach_min:g}", "is above "
                      f"mission.switch.mach_max = {sw.mach_max:g}", "mach_min <= mach_max")
    if not sw.mach_min > m.mach0:
        raise _refuse("mission.switch.mach_min", f"{sw.mach_min:g}", "is not above the initial "
                      f"Mach number mission.mach0 = {m.mach0:g}", f"> {m.mach0:g}")
    if sw.h_min_ft is not None and sw.h_max_ft is not None and not sw.h_min_ft <= sw.h_max_ft:
        raise _refuse("mission.switch.h_min_ft", f"{sw.h_min_ft:g}", "is above "
                      f"mission.switch.h_max_ft = {sw.h_max_ft:g}", "h_min_ft <= h_max_ft")
    if (orb.perigee_ft is None) != (orb.apogee_ft is None):
        given = "perigee_ft" if orb.perigee_ft is not None else "apogee_ft"
        raise _refuse(f"mission.orbit.{given}", f"{getattr(orb, given):g}", "is given alone",
                      "both mission.orbit.perigee_ft and mission.orbit.apogee_ft, or neither "
                      "(a circular orbit at mission.orbit.altitude_ft)")
    if orb.perigee_ft is not None:
        if not orb.perigee_ft <= orb.apogee_ft:
            raise _refuse("mission.orbit.perigee_ft", f"{orb.perigee_ft:g}", "is above "
                          f"mission.orbit.apogee_ft = {orb.apogee_ft:g}", "perigee <= apogee")
        if case.planet.gravity != "inverse-square":
            raise _refuse("planet.gravity", f'"{case.planet.gravity}"', "has no elliptical "
                          "orbits (mission.orbit.perigee_ft/apogee_ft)", '"inverse-square"')
    h_orbit = insertion_altitude_ft(case)
    floor = max(m.h0_ft, sw.h_max_ft if sw.h_max_ft is not None else m.h0_ft)
    if not h_orbit > floor:
        key = "mission.orbit.perigee_ft" if orb.perigee_ft is not None \
            else "mission.orbit.altitude_ft"
        raise _refuse(key, f"{h_orbit:g}", "is not above the initial and switch altitudes",
                      f"> {floor:g} ft")
    lo, hi = case.atmosphere.h_range_ft
    if h_orbit > hi:
        raise _refuse("atmosphere.model", f'"{case.atmosphere.model}"', f"is defined up to "
                      f"{hi:.0f} ft, below the orbit's {h_orbit:.1f} ft, so the rocket "
                      f"phases cannot fly in it (the U.S. 1976 atmosphere is implemented to "
                      f"500 km: above, the standard's atomic hydrogen, left out, matters)",
                      '"exponential" for an orbit above 500 km')

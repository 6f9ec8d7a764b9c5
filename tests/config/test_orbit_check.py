"""The to-orbit mission's keys: the preset, and one-line refusals (exit status 2)."""

import subprocess
import sys

import pytest

from sstopt.config.loader import ConfigError, load_case
from sstopt.config.orbit_check import insertion_altitude_ft


def test_preset_is_the_baseline_vehicle_flown_to_a_100_nmi_orbit():
    case, base = load_case("to-orbit"), load_case("baseline")
    assert case.mission.target == "orbit" and base.mission.target == "point"
    assert case.vehicle.aero == base.vehicle.aero
    assert case.vehicle.propulsion == base.vehicle.propulsion
    assert case.planet.gravity == "inverse-square" and case.planet.centrifugal
    assert insertion_altitude_ft(case) == pytest.approx(100 * 1852.0 / 0.3048, rel=1e-7)


@pytest.mark.parametrize(("overrides", "named"), [
    (["mission.switch.mach_min=26"], "mission.switch.mach_min"),
    (["mission.switch.mach_min=2.0"], "mission.switch.mach_min"),
    (["mission.switch.h_min_ft=2e5", "mission.switch.h_max_ft=1e5"], "mission.switch.h_min_ft"),
    (["mission.orbit.apogee_ft=1e6"], "mission.orbit.apogee_ft"),
    (["mission.orbit.perigee_ft=9e5", "mission.orbit.apogee_ft=7e5"],
     "mission.orbit.perigee_ft"),
    (["mission.orbit.perigee_ft=6e5", "mission.orbit.apogee_ft=7e5",
      'planet.gravity="constant"'], "planet.gravity"),
    (["mission.orbit.altitude_ft=1e5", "mission.switch.h_max_ft=2e5"],
     "mission.orbit.altitude_ft"),
    (['atmosphere.model="us1976"', "mission.orbit.altitude_ft=1.7e6"], "atmosphere.model"),
    (['mission.objective="min-heat-load"'], "mission.objective"),
    (["vehicle.structure.rocket_tank_fraction=1"], "vehicle.structure.rocket_tank_fraction"),
])
def test_bad_orbit_keys_are_refused_in_one_line(overrides, named):
    with pytest.raises(ConfigError) as err:
        load_case("to-orbit", overrides)
    assert named in str(err.value) and "\n" not in str(err.value)


def test_max_payload_needs_the_orbit_target():
    with pytest.raises(ConfigError, match='mission.objective = "max-payload"'):
        load_case("baseline", ['mission.objective="max-payload"'])


def test_cli_exits_2_on_a_bad_switch():
    proc = subprocess.run([sys.executable, "-m", "sstopt", "config", "show", "--config",
                           "to-orbit", "--set", "mission.switch.mach_max=1"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(proc.stderr.splitlines()) == 1 and "mission.switch" in proc.stderr


def test_the_1976_atmosphere_flies_to_a_100_nmi_orbit():
    case = load_case("to-orbit", ['atmosphere.model="us1976"'])
    assert case.atmosphere.h_range_ft[1] > case.mission.orbit.altitude_ft

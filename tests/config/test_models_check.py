"""The model keys (docs/interface.md): choices, decks, ranges, validated before any work."""

import pytest

from sstopt.config.loader import CONFIG_KEYS, ConfigError, load_case
from sstopt.studies.tabulate import TabulateGrid, tabulate_case

NEW_KEYS = ("vehicle.aero.model", "vehicle.aero.table", "vehicle.propulsion.model",
            "vehicle.propulsion.table", "vehicle.propulsion.throttle_min", "atmosphere.model",
            "planet.gravity", "mission.heat_rate_max_BTU_ft2_s", "mission.load_factor_max_g")


def test_the_new_keys_are_documented_with_the_seed_defaults():
    base = load_case()
    for key in NEW_KEYS:
        assert CONFIG_KEYS[key].doc != "(undocumented field)", key
    assert (base.vehicle.aero.model, base.vehicle.propulsion.model, base.atmosphere.model,
            base.planet.gravity) == ("newtonian", "scramjet", "exponential", "constant")
    assert base.vehicle.propulsion.throttle_min is None
    assert base.mission.heat_rate_max_BTU_ft2_s is None and base.mission.load_factor_max_g is None


@pytest.mark.parametrize("override, match", [
    ('atmosphere.model="us1962"', 'atmosphere.model = "us1962" is not a model'),
    ('planet.gravity="flat"', "planet.gravity"),
    ('vehicle.aero.model="cfd"', "vehicle.aero.model"),
    ('vehicle.aero.model="table"', "needs vehicle.aero.table"),
    ('vehicle.propulsion.table="x.csv"', 'vehicle.propulsion.model = "scramjet"'),
    ("vehicle.propulsion.throttle_min=1.5", "throttle_min"),
    ("vehicle.propulsion.throttle_min=-0.1", "throttle_min"),
    ("mission.heat_rate_max_BTU_ft2_s=0", "heat_rate_max"),
    ("mission.heat_rate_max_BTU_ft2_s=1", "below the heating rate at the initial condition"),
    ("mission.heat_rate_max_BTU_ft2_s=2000", "below the heating rate at the final condition"),
    ("mission.load_factor_max_g=-1", "load_factor_max_g"),
    ('atmosphere.model="us1976"\0mission.h0_ft=-30000', "outside the altitudes"),
])
def test_bad_model_keys_are_refused_in_one_line(override, match):
    with pytest.raises(ConfigError, match=match) as exc:
        load_case("baseline", override.split("\0"))
    assert "\n" not in str(exc.value)


def test_a_missing_deck_is_bad_input(tmp_path):
    with pytest.raises(ConfigError, match="no_such.csv"):
        load_case("baseline", ['vehicle.aero.model="table"',
                               f'vehicle.aero.table="{tmp_path / "no_such.csv"}"'])


def test_tables_resolve_relative_to_the_case_file_and_bound_the_mission(tmp_path):
    coarse = TabulateGrid(n_mach=8, alpha_step_deg=5.0, h_step_ft=40_000.0)
    files = tabulate_case(load_case(), tmp_path / "decks", coarse)
    case = load_case(str(files["case"]))
    assert case.vehicle.aero.table == str(tmp_path / "decks" / "aero.csv")
    with pytest.raises(ConfigError, match="mission.machf = 30 is outside the Mach numbers"):
        load_case(str(files["case"]), ["mission.machf=30"])
    with pytest.raises(ConfigError, match="mission.hf_ft = 300000 is outside the altitudes"):
        load_case(str(files["case"]), ["mission.hf_ft=300000"])
    with pytest.raises(ConfigError, match="does not overlap"):
        load_case(str(files["case"]), ["solver.alpha_min_deg=25", "solver.alpha_max_deg=30"])

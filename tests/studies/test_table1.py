"""Seed Table 1 from the model: (L/D)0, (T/W)0, SFC0 of the four presets."""

import pytest

from sstopt.config.loader import case_with, load_case
from sstopt.seed import seed_results, seed_table1
from sstopt.studies.table1 import format_table1, table1, table1_comparison

SEED = seed_table1()


def test_keys_are_the_contract():
    values = table1()
    assert list(values) == ["baseline", "high_LD", "high_TW", "low_SFC"]
    for row in values.values():
        assert list(row) == ["LD0", "TW0", "SFC0"]
        assert all(isinstance(v, float) for v in row.values())


def test_lift_to_drag_and_sfc_match_the_seed_to_three_decimals():
    values = table1()
    for cfg, row in values.items():
        assert round(row["LD0"], 3) == SEED[cfg]["LD0"], cfg
        assert round(row["SFC0"], 3) == SEED[cfg]["SFC0"], cfg
    assert round(values["baseline"]["LD0"], 3) == 2.206
    assert round(values["high_LD"]["LD0"], 3) == 3.732
    assert round(values["baseline"]["SFC0"], 3) == 0.196
    assert round(values["low_SFC"]["SFC0"], 3) == 0.177


def test_thrust_to_weight_within_4_percent_and_the_residual_is_stated():
    values = table1()
    assert values["baseline"]["TW0"] == pytest.approx(0.472, rel=0.04)
    assert values["high_TW"]["TW0"] == pytest.approx(0.519, rel=0.04)
    comparison = table1_comparison(values)
    row = comparison["rows"]["baseline"]["TW0"]
    assert row["seed"] == 0.472
    assert row["diff"] == pytest.approx(values["baseline"]["TW0"] - 0.472)
    assert row["rel_diff"] == pytest.approx(0.038, abs=0.001)
    note = " ".join(comparison["notes"])
    assert "0.490" in note and "0.472" in note and "3.7 %" in note
    text = format_table1(comparison)
    assert "Known residual" in text and "high_TW" in text


def test_custom_cases():
    cases = {"mine": case_with(load_case(), vehicle__aero__CD0=0.0)}
    values = table1(cases)
    assert round(values["mine"]["LD0"], 3) == 3.732
    rows = table1_comparison(values)["rows"]["mine"]
    assert rows["LD0"]["seed"] is None and rows["LD0"]["diff"] is None
    assert "mine" in format_table1(table1_comparison(values))


def test_seed_data_is_shipped_and_copied():
    data = seed_results()
    assert data["table1_efficiency_at_initial_condition"] == SEED
    data["table1_efficiency_at_initial_condition"]["baseline"]["LD0"] = 0
    assert seed_table1()["baseline"]["LD0"] == 2.206

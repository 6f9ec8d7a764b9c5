"""The SQLite store and the analyses on it, with synthetic results (no solver runs)."""

import json
import sqlite3

import numpy as np
import pandas as pd
import pytest

from sstopt.studies.sweep.analysis import export_sweep, format_sensitivity, plot_sweep, sensitivity
from sstopt.studies.sweep.runner import check_db_target
from sstopt.studies.sweep.spec import SweepError, parse_sweep
from sstopt.studies.sweep.store import (
    TRAJECTORY_POINTS,
    SweepStore,
    decode_trajectory,
    encode_trajectory,
)

CD0, C3, C1 = "vehicle.aero.CD0", "vehicle.propulsion.C3_per_ft", "vehicle.propulsion.C1"

GRID = f"""
[sweep]
name = "grid"
[parameters]
"{CD0}" = {{ min = 0.0228, max = 0.0252, levels = 4 }}
"{C3}" = {{ rel = 0.05, levels = 3 }}
"""


_T = np.linspace(0.0, 300.0, 200)
_BLOB = encode_trajectory(_T, np.vstack([_T * 1e4, _T * 600, 0 * _T, 3e5 - 400 * _T, _T / 3]),
                          np.vstack([0.01 * np.sin(_T / 50)]))


def fake_result(point, f, status="optimal"):
    """A result as solve_case returns it, with W_ratio = f(point)."""
    w = f(point)
    return {"status": status, "message": "fake",
            "summary": {"W_ratio": w, "fuel_lb": 3e5 * (1 - w), "tf_s": 300.0,
                        "final": {"h_ft": 2e5, "mach": 25.0, "gamma_deg": -0.5},
                        "checks": {"resim_max_rel_error": 1e-5}, "iterations": 10},
            "trajectory": _BLOB, "meshes": [32, 64], "solve_s": 0.2,
            "wall_s": 0.21, "worker": "test:1", "worker_rss_mb": 150.0}


def linear(point):
    return 0.9 - 4.0 * point[CD0] - 3.6e8 * point[C3]


def filled(tmp_path, text=GRID, f=linear, name="s.db"):
    spec = parse_sweep(text)
    db = tmp_path / name
    with SweepStore(db, readonly=False) as store:
        store.register(spec)
        for c in spec.cases:
            store.record(c.case_id, fake_result(c.point, f))
    return spec, db


def test_trajectory_blob_round_trips_and_is_decimated():
    t = np.linspace(0, 320, 289)
    x = np.vstack([np.sin(t), t ** 2, -t, 3e5 - t, t / 3])
    u = np.vstack([np.cos(t) * 0.1])
    blob = encode_trajectory(t, x, u)
    t2, x2, u2 = decode_trajectory(blob)
    assert t2.size == TRAJECTORY_POINTS and x2.shape == (5, TRAJECTORY_POINTS)
    assert u2.shape == (1, TRAJECTORY_POINTS)
    assert t2[0] == 0 and t2[-1] == pytest.approx(320, rel=1e-7)
    idx = np.searchsorted(t, t2 - 1e-4)
    assert np.allclose(x2, x[:, idx], rtol=1e-6, atol=1e-6)
    assert len(blob) < 0.5 * 289 * 7 * 8  # compact
    # a short trajectory is kept whole
    t3, _, _ = decode_trajectory(encode_trajectory(t[:50], x[:, :50], u[:, :50]))
    assert t3.size == 50


def test_register_is_idempotent_and_results_are_written_once(tmp_path):
    spec = parse_sweep(GRID)
    db = tmp_path / "s.db"
    with SweepStore(db, readonly=False) as store:
        assert store.register(spec) == 12
        assert store.register(spec) == 0
        assert store.con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        todo = store.todo(spec.sweep_id)
        assert [t[0] for t in todo] == [c.case_id for c in spec.cases]
        first = spec.cases[0]
        assert store.record(first.case_id, fake_result(first.point, linear))
        # a second result for a finished case is ignored
        assert not store.record(first.case_id, fake_result(first.point, lambda p: 0.1))
        assert len(store.todo(spec.sweep_id)) == 11
        # an error (a task that crashed) is retried by the next run
        second = spec.cases[1]
        assert store.record(second.case_id, {"status": "error", "message": "boom"})
        assert second.case_id in [t[0] for t in store.todo(spec.sweep_id)]
        assert store.record(second.case_id, fake_result(second.point, linear))
        assert store.counts(spec.sweep_id) == {"optimal": 2, "pending": 10}
        row = store.con.execute("SELECT W_ratio, attempts, status FROM cases WHERE case_id=?",
                                (first.case_id,)).fetchone()
        assert row[0] == pytest.approx(linear(first.point)) and row[1] == 1
        warm = store.warm_starts(spec.sweep_id)
        assert {w[0] for w in warm} == {first.case_id, second.case_id}
        assert warm[0][3] == [32, 64]
        t, x, u = store.trajectory(first.case_id)
        assert t[-1] == pytest.approx(300.0)
        with pytest.raises(KeyError):
            store.trajectory(spec.cases[5].case_id)
    # the swept keys are columns, the whole case is JSON
    con = sqlite3.connect(db)
    cols = [r[1] for r in con.execute("PRAGMA table_info(cases)")]
    assert CD0 in cols and C3 in cols and "inputs_json" in cols
    n = con.execute("SELECT COUNT(*) FROM cases").fetchone()[0]
    assert n == 12
    inputs = json.loads(con.execute("SELECT inputs_json FROM cases LIMIT 1").fetchone()[0])
    assert inputs["vehicle.W0_lb"] == 300000.0


def test_a_different_sweep_is_refused_unless_appended(tmp_path):
    spec, db = filled(tmp_path)
    other = parse_sweep(GRID.replace("levels = 4", "levels = 5"))
    assert check_db_target(db, spec, False) == "resume"
    before = db.read_bytes()
    with pytest.raises(SweepError, match="--append") as exc:
        check_db_target(db, other, False)
    assert "parameter ranges differ" in str(exc.value)
    assert db.read_bytes() == before
    assert check_db_target(db, other, True) == "append"
    with SweepStore(db, readonly=False) as store:
        # the shared points (CD0 ends and the C3 levels) are not planned again
        assert store.register(other) == 5 * 3 - 2 * 3
        assert len(store.sweeps()) == 2
        with pytest.raises(SweepError, match="--sweep"):
            store.sweep()
        with pytest.raises(SweepError, match="more than one"):
            store.sweep("grid")          # both are called "grid": choose by id
        assert store.sweep(other.sweep_id[:8]).sweep_id == other.sweep_id
        assert store.counts(other.sweep_id)["optimal"] == 6


def test_bad_database_paths_are_refused_without_writing(tmp_path):
    spec = parse_sweep(GRID)
    with pytest.raises(SweepError, match="no such file"):
        SweepStore(tmp_path / "missing.db")
    assert not (tmp_path / "missing.db").exists()
    junk = tmp_path / "junk.db"
    junk.write_text("not a database at all, but precious\n" * 100)
    before = junk.read_bytes()
    with pytest.raises(SweepError, match="not an sstopt sweep database"):
        check_db_target(junk, spec, False)
    assert junk.read_bytes() == before
    other = tmp_path / "other.db"
    sqlite3.connect(other).execute("CREATE TABLE t (a)").connection.close()
    with pytest.raises(SweepError, match="not an sstopt sweep database"):
        check_db_target(other, spec, False)
    with pytest.raises(SweepError, match="does not exist"):
        check_db_target(tmp_path / "no" / "dir.db", spec, False)
    assert check_db_target(tmp_path / "new.db", spec, False) == "new"
    assert not (tmp_path / "new.db").exists()


def test_one_run_at_a_time(tmp_path):
    spec, db = filled(tmp_path)
    a = SweepStore(db, readonly=False)
    a.lock()
    try:
        b = SweepStore(db, readonly=False)
        with pytest.raises(SweepError, match="in use"):
            b.lock()
        b.close()
    finally:
        a.close()
    c = SweepStore(db, readonly=False)
    c.lock()
    c.close()


def test_src_recovers_a_linear_response(tmp_path):
    spec, db = filled(tmp_path)
    with SweepStore(db) as store:
        res = sensitivity(store)
    pts = np.array([[c.point[CD0], c.point[C3]] for c in spec.cases])
    y = np.array([linear(c.point) for c in spec.cases])
    expect = np.array([-4.0, -3.6e8]) * pts.std(axis=0) / y.std()
    src = res["src"]
    assert src["available"] and src["R2"] == pytest.approx(1.0, abs=1e-9)
    assert [src["coefficients"][CD0], src["coefficients"][C3]] == pytest.approx(expect)
    assert not res["sobol"]["available"] and "saltelli" in res["sobol"]["reason"]
    assert res["n_used"] == 12 == res["n_cases"]
    json.dumps(res)
    text = format_sensitivity(res)
    assert CD0 in text and "R2 = 1.0000" in text


def test_sobol_indices_of_an_additive_function(tmp_path):
    text = f"""
[sweep]
name = "sal"
[parameters]
"{CD0}" = {{ min = 0.02, max = 0.03 }}
"{C3}" = {{ min = 7e-10, max = 9e-10 }}
"{C1}" = {{ min = 0.09, max = 0.11 }}
[sampling]
method = "saltelli"
n = 256
seed = 2
"""

    # y = a u1 + b u2 (+0 u3) on the unit cube: S1 = ST = a^2/(a^2+b^2), b^2/(...), 0
    def f(p):
        u1 = (p[CD0] - 0.02) / 0.01
        u2 = (p[C3] - 7e-10) / 2e-10
        return 2.0 * u1 + 1.0 * u2

    spec, db = filled(tmp_path, text, f)
    with SweepStore(db) as store:
        res = sensitivity(store)
    sob = res["sobol"]
    assert sob["available"]
    assert sob["S1"][CD0] == pytest.approx(0.8, abs=0.08)
    assert sob["S1"][C3] == pytest.approx(0.2, abs=0.05)
    assert abs(sob["S1"][C1]) < 0.03 and sob["ST"][C1] < 0.03
    assert sob["ST"][CD0] == pytest.approx(0.8, abs=0.08)
    assert res["src"]["coefficients"][C1] == pytest.approx(0.0, abs=0.02)
    # with one case missing the estimator is refused, with the reason
    with SweepStore(db, readonly=False) as store:
        store.con.execute("UPDATE cases SET status = 'not_converged' WHERE case_id = ?",
                          (spec.cases[3].case_id,))
    with SweepStore(db) as store:
        res = sensitivity(store)
    assert not res["sobol"]["available"] and "1 of" in res["sobol"]["reason"]
    assert res["src"]["available"]


def test_export_parquet_and_csv(tmp_path):
    spec, db = filled(tmp_path)
    with SweepStore(db) as store:
        p = export_sweep(store, tmp_path / "r.parquet")
        c = export_sweep(store, tmp_path / "r.csv")
        with pytest.raises(SweepError, match="--format"):
            export_sweep(store, tmp_path / "r.txt")
        with pytest.raises(SweepError, match="parquet"):
            export_sweep(store, tmp_path / "r2.csv", trajectories=True)
        t = export_sweep(store, tmp_path / "t.parquet", trajectories=True)
    dp, dc = pd.read_parquet(p), pd.read_csv(c)
    assert len(dp) == len(dc) == 12
    assert list(dp["idx"]) == list(range(12))
    assert dp["case_id"].is_unique
    assert np.allclose(dp["W_ratio"], [linear(c.point) for c in spec.cases])
    assert np.allclose(dc[CD0], dp[CD0])
    assert "trajectory" not in dp and "trajectory" in pd.read_parquet(t)
    assert not list(tmp_path.glob(".*.tmp"))


def test_plot_writes_a_png_from_the_store(tmp_path):
    _spec, db = filled(tmp_path)
    with SweepStore(db) as store:
        out = plot_sweep(store, CD0, C3, tmp_path / "c.png")
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        with pytest.raises(SweepError, match="--x"):
            plot_sweep(store, "vehicle.aero.S_ft2", C3, tmp_path / "x.png")
        with pytest.raises(SweepError, match="--z"):
            plot_sweep(store, CD0, C3, tmp_path / "x.png", z="colour")
        with pytest.raises(SweepError, match="--y"):
            plot_sweep(store, CD0, CD0, tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def test_plot_of_scattered_samples_and_fixed_levels(tmp_path):
    lhs = f"""
[sweep]
name = "lhs"
[parameters]
"{CD0}" = {{ min = 0.0228, max = 0.0252 }}
"{C3}" = {{ rel = 0.05 }}
"{C1}" = {{ rel = 0.05 }}
[sampling]
method = "lhs"
n = 20
"""
    _spec, db = filled(tmp_path, lhs, linear)
    with SweepStore(db) as store:
        assert plot_sweep(store, CD0, C3, tmp_path / "l.png").is_file()
        with pytest.raises(SweepError, match="grid"):
            plot_sweep(store, CD0, C3, tmp_path / "m.png", at=[f"{C1}=0.1"])
    grid3 = GRID + f'"{C1}" = {{ values = [0.1, 0.11] }}\n'
    _spec, db3 = filled(tmp_path, grid3, linear, name="g3.db")
    with SweepStore(db3) as store:
        assert plot_sweep(store, CD0, C3, tmp_path / "g.png", at=[f"{C1}=0.11"]).is_file()
        with pytest.raises(SweepError, match="matches no level"):
            plot_sweep(store, CD0, C3, tmp_path / "h.png", at=[f"{C1}=0.105"])
        assert plot_sweep(store, CD0, C3, tmp_path / "mean.png").is_file()

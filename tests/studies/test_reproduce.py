"""``sstopt reproduce``: schema, the seed's qualitative findings, adjoint vs finite differences."""

from __future__ import annotations

import html
import json
import math
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from sstopt.cli import main
from sstopt.studies.matrix import CONFIGS

#: The switch trade's points of the study run here (the full trade is a slow test).
TRADE_POINTS = (8, 22)

TOP_KEYS = ("table1", "table2", "sensitivities", "table3", "table4",
            "efficiency_sensitivities", "timing_s")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    import contextlib
    import io

    out = tmp_path_factory.mktemp("reproduce")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        # the switch trade's CLI path on two points, one of each chain of warm starts
        code = main(["reproduce", "--out", str(out), "--jobs", "2", "--quiet",
                     "--switch-trade-points", ",".join(map(str, TRADE_POINTS))])
    results = json.loads((out / "results.json").read_text())
    STDOUT[out] = printed.getvalue()
    return code, out, results


STDOUT: dict = {}


def test_reproduce_ends_with_the_headline(study):
    """The last lines printed: W(tf)/W0 of each configuration beside the seed's."""
    _code, out, r = study
    lines = STDOUT[out].splitlines()
    heads = [ln for ln in lines if ln.startswith("W(tf)/W0, ")]
    assert len(heads) == 2 and lines.index(heads[0]) >= len(lines) - 3
    W = r["table2"]["unconstrained"]["baseline"]["W_ratio"]
    assert f"Baseline {W:.5f} (seed 0.58900)" in heads[0]
    for name in ("High L/D", "High T/W", "Low SFC"):
        assert all(name in h for h in heads)


def test_report_opens_with_the_summary_and_explains_each_difference(study):
    from sstopt.report.summary import differences

    _code, out, r = study
    md = (out / "report.md").read_text()
    assert md.index("## Summary") < md.index("## Table 1")
    diffs = differences(r)
    assert {d.group for d in diffs} >= {"tf_s", "TW", "SFC", "S4", "S_hat"}
    for d in diffs:
        assert d.explanation != "unexplained", d
        assert f"{d.label} ({d.range_text}):" in md
    assert "-0.0 %" not in md


def test_exit_status_and_files(study):
    code, out, results = study
    assert code == 0
    for name in ("results.json", "report.md", "report.html"):
        assert (out / name).stat().st_size > 0
    figs = sorted(p.name for p in out.glob("fig*.png"))
    for n in (2, 3, 4, 5, 7, 8, 9, 10, 11, 12):
        assert any(f.startswith(f"fig{n:02d}_") for f in figs), (n, figs)
    assert not list(out.glob("*.tmp*"))


def test_results_schema(study):
    _, _, r = study
    for key in TOP_KEYS:
        assert key in r
    for cfg in CONFIGS:
        assert set(r["table1"][cfg]) == {"LD0", "TW0", "SFC0"}
        for heat in ("unconstrained", "constrained"):
            row = r["table2"][heat][cfg]
            assert set(row) >= {"tf_s", "range_ft", "heat_load_BTU_ft2", "W_ratio", "status"}
        for t in ("table3", "table4"):
            assert set(r[t][cfg]) == {"LD", "TW", "SFC", "dEdWf"}
    assert set(r["sensitivities"]["unconstrained"]) >= {"S1_LD", "S2_TW", "S3_SFC", "S4_Q"}
    assert set(r["sensitivities"]["constrained"]) >= {"S1_LD", "S2_TW", "S3_SFC"}
    assert all(isinstance(v, float) for v in r["timing_s"].values())
    assert {"baselines", "studies", "figures", "total"} <= set(r["timing_s"])


def test_every_solve_of_table2_is_optimal(study):
    _, _, r = study
    for heat in r["table2"].values():
        for row in heat.values():
            assert row["status"] == "optimal"


def test_high_efficiency_configurations_beat_the_baseline(study):
    _, _, r = study
    for heat in ("unconstrained", "constrained"):
        t2 = r["table2"][heat]
        for cfg in ("high_LD", "high_TW", "low_SFC"):
            assert t2[cfg]["W_ratio"] > t2["baseline"]["W_ratio"], (heat, cfg)


def test_heat_limit_costs_payload_everywhere(study):
    _, _, r = study
    for cfg in CONFIGS:
        unc = r["table2"]["unconstrained"][cfg]
        con = r["table2"]["constrained"][cfg]
        assert con["W_ratio"] < unc["W_ratio"], cfg
        assert con["heat_load_BTU_ft2"] == pytest.approx(2.48e5, rel=1e-6)
        # the seed: a heat limit costs little payload (about 0.3 %)
        assert (unc["W_ratio"] - con["W_ratio"]) / unc["W_ratio"] < 0.01


def test_sensitivities_keep_the_seed_ordering_and_signs(study):
    _, _, r = study
    for heat in ("unconstrained", "constrained"):
        s = r["sensitivities"][heat]
        assert s["S1_LD"] > 0 and s["S2_TW"] > 0 and s["S3_SFC"] > 0
        assert s["S3_SFC"] > 10 * s["S1_LD"] and s["S3_SFC"] > 10 * s["S2_TW"]
        e = r["efficiency_sensitivities"][heat]
        assert e["S3_SFC"] > e["S1_LD"] and e["S3_SFC"] > abs(e["S2_TW"])
    assert r["sensitivities"]["unconstrained"]["S4_Q"] > 0


def test_seed_payload_figures_within_tolerance(study):
    """W(tf)/W0 within 0.002 of the seed's Table 2 (the reconstruction's allowance)."""
    from sstopt.seed import seed_results

    seed = seed_results()["table2_final_values"]
    _, _, r = study
    for heat in ("unconstrained", "constrained"):
        for cfg in CONFIGS:
            assert r["table2"][heat][cfg]["W_ratio"] == pytest.approx(
                seed[heat][cfg]["W_ratio"], abs=0.002), (heat, cfg)


def test_adjoint_sensitivities_agree_with_finite_differences(study):
    _, _, r = study
    for heat, table in r["adjoint_sensitivities"].items():
        assert len(table) == 8
        for key, row in table.items():
            assert row["fd_status"] == "optimal,optimal", (heat, key)
            assert row["dW_dp_adjoint"] == pytest.approx(row["dW_dp_finite_difference"],
                                                         rel=0.05), (heat, key)


def test_heat_trade_curve(study):
    _, _, r = study
    assert all(p["status"] in ("optimal", "not_converged", "infeasible") for p in r["heat_trade"])
    pts = [p for p in r["heat_trade"] if p["status"] == "optimal"]
    assert len(pts) >= 20                                    # issue 10: 20 certified points
    assert pts[0]["kind"] == "unconstrained" and pts[0]["heat_load_limit_BTU_ft2"] is None
    assert pts[-1]["kind"] == "frontier"                     # ... down to the frontier
    front = r["heat_frontier"]
    assert front["status"] == "optimal"
    assert pts[-1]["heat_load_BTU_ft2"] == pytest.approx(front["heat_load_BTU_ft2"])
    assert all(p["heat_load_BTU_ft2"] >= front["heat_load_BTU_ft2"] * (1 - 1e-6) for p in pts)
    W = [p["W_ratio"] for p in pts]
    assert all(a >= b - 1e-7 for a, b in zip(W, W[1:], strict=False))  # payload falls


def test_carpet_grid_is_real(study):
    _, _, r = study
    for heat in ("unconstrained", "constrained"):
        rows = [c for c in r["carpet"][heat] if c["status"] == "optimal"]
        assert len({c["CD0"] for c in rows}) >= 4 and len({c["C3_factor"] for c in rows}) >= 4
        assert len(rows) >= 16


def test_report_states_seed_values_and_reconstructions(study):
    _, out, r = study
    md = (out / "report.md").read_text()
    assert "seed" in md and "diff" in md and "Reconstructions" in md
    assert "0.5890" in md or "0.589" in md
    page = (out / "report.html").read_text()
    imgs = re.findall(r"src='data:image/png;base64,([A-Za-z0-9+/=]+)'", page)
    assert len(imgs) == len(r["figures"]) >= 11


def test_bad_jobs_is_refused(tmp_path, capsys):
    code = main(["reproduce", "--out", str(tmp_path / "x"), "--jobs", "0"])
    assert code == 2
    assert not (tmp_path / "x").exists()
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


@pytest.mark.slow
def test_results_do_not_depend_on_jobs(study, tmp_path):
    _, _, r2 = study
    main(["reproduce", "--out", str(tmp_path), "--jobs", "1", "--quiet"])
    r1 = json.loads((tmp_path / "results.json").read_text())
    for key in ("table2", "sensitivities", "table3", "table4", "heat_trade", "carpet",
                "adjoint_sensitivities"):
        assert r1[key] == r2[key], key


@pytest.mark.slow
def test_report_html_renders_in_headless_chromium(study, tmp_path):
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.skip("chromium is not installed (apt-get install chromium)")
    _, out, r = study
    probe = tmp_path / "probe.html"
    page = (out / "report.html").read_text()
    # Count the images that actually decoded, after load, into the page title.
    script = ("<script>window.onload=function(){var n=0;for(const i of document.images)"
              "{if(i.complete&&i.naturalWidth>0)n++;}document.title='loaded:'+n+'/'"
              "+document.images.length;};</script>")
    probe.write_text(page.replace("</body>", script + "</body>"))
    shot = tmp_path / "shot.png"
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'profile'}"]
    subprocess.run([exe, *flags, f"--screenshot={shot}", "--window-size=1200,3000",
                    probe.as_uri()], check=True, timeout=120, capture_output=True)
    assert shot.stat().st_size > 10_000
    dom = subprocess.run([exe, *flags, "--dump-dom", "--virtual-time-budget=5000",
                          probe.as_uri()], check=True, timeout=120, capture_output=True,
                         text=True).stdout
    m = re.search(r"<title>loaded:(\d+)/(\d+)</title>", dom)
    assert m, dom[:300]
    assert int(m.group(1)) == int(m.group(2)) == len(r["figures"])
    assert not math.isnan(float(m.group(1)))


def test_switch_trade_is_in_the_results_report_and_figure(study):
    """`--switch-trade-points 8,22`: both forced points and the free optimum certified, each
    forced switch below the free optimum's mass in orbit, the sensitivities to every
    parameter of the to-orbit NLP, the table, the physical-sanity paragraph and fig15."""
    from sstopt.orbit.mission import ORBIT_PARAMETERS

    code, out, r = study
    assert code == 0
    trade = r["switch_trade"]
    assert [p["mach_forced"] for p in trade["points"]] == list(map(float, TRADE_POINTS))
    free = trade["free"]
    assert free["certified"] and all(p["certified"] for p in trade["points"])
    for p in trade["points"]:
        assert p["switch_mach"] == pytest.approx(p["mach_forced"], rel=1e-6)
        assert p["W_orbit_ratio"] < free["W_orbit_ratio"]
    assert trade["points"][0]["W_orbit_ratio"] < trade["points"][1]["W_orbit_ratio"]
    assert set(free["dW_orbit_dp"]) == set(ORBIT_PARAMETERS) == set(free["S_lb_per_percent"])
    md = (out / "report.md").read_text()
    assert "To orbit: the switch trade" in md and "Physical sanity" in md
    assert "fig15_switch_trade.png" in r["figures"]


def test_report_figure_files_exist(study):
    _, out, r = study
    for name in r["figures"]:
        assert (Path(out) / name).exists()


def test_every_figure_has_its_caption_in_both_reports(study):
    _, out, r = study
    md = (Path(out) / "report.md").read_text()
    page = (Path(out) / "report.html").read_text()
    for name in r["figures"]:
        caption = r["figure_captions"][name]
        assert len(caption) > 120, name
        assert f"![{name}]({name})\n\n*{name}*: {caption}" in md
        assert f"<figcaption><b>{name}</b>: {html.escape(caption)}</figcaption>" in page

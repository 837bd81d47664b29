"""gyroctl.studies.compare: the four conditions, the comparison table and its three formats.

Every run is short (0.3 time units on a 301-point grid) and the study of the benchmark
preset is computed once per module; what is checked is the study's bookkeeping (the
conditions differ exactly as documented, each row holds the metrics of its run, the
formats carry the same rows), not the controllers' performance.
"""

from __future__ import annotations

import csv
import io
import json
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gyroctl
from gyroctl import LowExcitationWarning, ParameterError, UncertaintySettings, load_scenario
from gyroctl.baseline import identify_from_result
from gyroctl.information import NO_BOUND, THETA_NAMES, cramer_rao_bound
from gyroctl.metrics import run_metrics
from gyroctl.plant import PARAMETER_NAMES
from gyroctl.report.figures import (
    COMPARISON_FIGURES,
    plot_omega_comparison,
    plot_parameter_error_comparison,
    plot_tracking_comparison,
)
from gyroctl.report.studies import comparison_csv, comparison_markdown, comparison_text
from gyroctl.studies.compare import COLUMNS, LEAST_SQUARES, compare
from gyroctl.studies.conditions import (
    CONDITIONS,
    PAPER_PSD,
    condition_overrides,
    parse_conditions,
)
from gyroctl.uncertainty import draw_true_plant

T = 0.3
STRING_COLUMNS = {"condition", "method", "data", "status", "note", "crb_note"}
# A sliding design with unstable poles: it leaves the divergence bound within 0.05 time
# units, while the adaptive controller of the same scenario is unaffected.
DIVERGING_SLIDING = {"sliding": {"poles": [50.0, 60.0, 70.0, 80.0]},
                     "simulation": {"divergence_bound": 100.0}}


PAPER = ("adaptive", "sliding")


def test_default_compares_every_registered_law(scenario):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LowExcitationWarning)
        study = compare(scenario, ["nominal"], t_final=0.05, baseline=False)
    assert study.controllers == gyroctl.controller_names()
    assert [r["method"] for r in study.rows()] == list(gyroctl.controller_names())


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("benchmark").with_overrides({"simulation": {"n_points": 301}})


@pytest.fixture(scope="module")
def study(scenario):
    with pytest.warns(LowExcitationWarning, match="8 of 8 runs"):  # 0.3 time units
        return compare(scenario, t_final=T, controllers=PAPER)


def parse_csv_value(column: str, text: str):
    """The inverse of comparison_csv's cell format."""
    if column in STRING_COLUMNS:
        return text or None
    if text == "":
        return None
    if text in ("true", "false"):
        return text == "true"
    return float(text)


def parse_markdown_table(text: str, heading: str) -> list[dict]:
    lines = text.split(f"## {heading}\n\n", 1)[1].split("\n\n", 1)[0].splitlines()
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    rows = []
    for line in lines[2:]:
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        rows.append(dict(zip(header, cells, strict=True)))
    return rows


# ------------------------------------------------------------------ conditions


def test_every_condition_and_controller_ran(study):
    assert study.conditions == CONDITIONS
    assert study.controllers == ("adaptive", "sliding")
    assert set(study.results) == {(c, k) for c in CONDITIONS for k in ("adaptive", "sliding")}
    assert study.divergences == {}
    for (cond, ctrl), r in study.results.items():
        assert r.controller == ctrl
        assert r.t[-1] == pytest.approx(T)
        assert r.scenario == study.scenarios[cond]


def test_conditions_differ_as_documented(study, scenario):
    nominal = scenario.plant.nondimensional()
    drawn = draw_true_plant(nominal, scenario.uncertainty)  # the preset's +-10 %, seed
    assert drawn != nominal
    for ctrl in ("adaptive", "sliding"):
        r = {c: study.results[(c, ctrl)] for c in CONDITIONS}
        # the true plant: nominal unless the condition is uncertain, then the preset's draw
        assert r["nominal"].truth == nominal and r["disturbed"].truth == nominal
        assert r["uncertain"].truth == drawn and r["both"].truth == drawn
        # the disturbance: none unless disturbed, then the preset's (same seed: same signal)
        assert r["nominal"].alpha_m == 0.0 == r["uncertain"].alpha_m
        assert r["disturbed"].alpha_m > 0.0
        assert r["both"].alpha_m == r["disturbed"].alpha_m
        assert all(x.alpha_u == 0.0 for x in r.values())  # the preset has no unmatched part
        # everything else is the scenario's: the same gains, reference and solver settings
        for c in CONDITIONS:
            for section in ("plant", "reference", "adaptive", "sliding"):
                assert r[c].scenario.to_dict()[section] == scenario.to_dict()[section]
            assert r[c].scenario.simulation.t_final == T
        # the conditions' runs really differ
        assert not np.array_equal(r["nominal"].X, r["disturbed"].X)
        assert not np.array_equal(r["nominal"].X, r["uncertain"].X)
    assert study.scenarios["disturbed"].disturbance == scenario.disturbance
    assert study.scenarios["both"].uncertainty == scenario.uncertainty


def test_condition_overrides_fill_in_the_paper_settings(scenario):
    bare = scenario.with_overrides({"uncertainty": {"enabled": False, "fraction": 0.0},
                                    "disturbance": {"matched_std": 0.0}})
    assert condition_overrides(bare, "uncertain") == {
        "uncertainty": {"enabled": True, "fraction": 0.1},
        "disturbance": {"matched_std": 0.0, "unmatched_std": 0.0}}
    assert condition_overrides(bare, "disturbed") == {
        "uncertainty": {"enabled": False}, "disturbance": {"matched_std": 1.0}}
    both = bare.with_overrides(condition_overrides(bare, "both"))
    assert both.uncertainty == UncertaintySettings(enabled=True, fraction=0.1,
                                                   seed=scenario.uncertainty.seed)
    assert both.disturbance.matched_std == 1.0
    # a scenario's own fraction and disturbance are kept
    assert condition_overrides(scenario, "both") == {"uncertainty": {"enabled": True}}


WHITE = {"disturbance": {"kind": "white", "matched_std": 0.0, "psd": 0.01, "hold": 0.01}}


def test_a_white_disturbance_survives_the_conditions(scenario):
    white = scenario.with_overrides(WHITE)
    for cond in CONDITIONS:  # every condition builds, and stays white
        d = white.with_overrides(condition_overrides(white, cond)).disturbance
        assert d.kind == "white" and d.matched_std == 0.0
        assert d.psd == (0.01 if cond in ("disturbed", "both") else 0.0)
    bare = white.with_overrides({"disturbance": {"psd": 0.0}})
    assert condition_overrides(bare, "disturbed")["disturbance"] == {"psd": PAPER_PSD}
    assert bare.with_overrides(condition_overrides(bare, "both")).disturbance.psd == 0.1


@pytest.mark.parametrize("text", ["", "nominal,bogus", "nominal,nominal", "Nominal"])
def test_bad_condition_lists_are_refused(text, raises_field):
    with raises_field(ParameterError, "--scenarios"):
        parse_conditions(text)


def test_parse_conditions_keeps_the_order():
    assert parse_conditions("both,nominal") == ("both", "nominal")
    assert parse_conditions(",".join(CONDITIONS)) == CONDITIONS


# ------------------------------------------------------------------ rows


def test_rows_hold_each_run_and_the_baseline(study):
    rows = study.rows()
    assert [list(r) for r in rows] == [list(COLUMNS)] * len(rows)
    expected = [(c, m, d) for c in CONDITIONS for m, d in (
        ("adaptive", "adaptive"), ("sliding", "sliding"),
        (LEAST_SQUARES, "adaptive"), (LEAST_SQUARES, "sliding"))]
    assert [(r["condition"], r["method"], r["data"]) for r in rows] == expected
    assert {r["status"] for r in rows} == {"ok"}
    for r in rows:
        run = study.results[(r["condition"], r["data"])]
        if r["method"] == LEAST_SQUARES:
            # the baseline identifies the same run's data: recomputed, it is the same
            est = identify_from_result(run)
            assert r["omega_z_estimate"] == est.estimates["omega_z"]
            rel = est.relative_errors(run.truth)
            assert all(r[f"final_rel_err_{p}"] == rel[p] for p in PARAMETER_NAMES)
            # estimates only: no tracking, control or settling columns
            for k in ("rms_e_x", "rms_e_norm", "rms_u_norm", "settle_5pct_omega_z"):
                assert r[k] is None
            assert r["ls_residual_rms"] > 0.0
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", LowExcitationWarning)
                flat = run_metrics(run).flat()
            for k in COLUMNS:
                if k in flat:
                    assert r[k] == flat[k], k
            assert r["omega_z_estimate"] == run.estimates["omega_z"][-1]
            assert r["alpha_m"] == run.alpha_m and r["wall_time_s"] == run.wall_time
            assert r["ls_residual_rms"] is None
        assert r["omega_z_truth"] == run.truth.omega_z


def test_rows_are_a_copy(study):
    rows = study.rows()
    rows[0]["status"] = "changed"
    assert study.rows()[0]["status"] == "ok"


def test_verdicts_pick_the_smaller_value(study):
    verdicts = study.verdicts()
    assert [(v["condition"], v["criterion"]) for v in verdicts] == [
        (c, k) for c in CONDITIONS for k in ("tracking", "omega_z")]
    rows = {(r["condition"], r["method"]): r for r in study.rows()}
    for v in verdicts:
        values = {c: rows[(v["condition"], c)][v["metric"]] for c in ("adaptive", "sliding")}
        assert v["values"] == values
        assert v["best"] == min(values, key=values.get)
        assert v["ratio"] == max(values.values()) / min(values.values())


# ------------------------------------------------------------------ formats


def test_csv_reads_back_as_the_rows(study):
    reader = csv.DictReader(io.StringIO(comparison_csv(study)))
    assert reader.fieldnames == list(COLUMNS)
    parsed = [{k: parse_csv_value(k, v) for k, v in row.items()} for row in reader]
    assert parsed == study.rows()  # exact: numbers are written with repr


def test_json_reads_back_as_the_rows(study):
    data = json.loads(study.to_json())
    assert data["rows"] == study.rows()
    assert data["verdicts"] == study.verdicts()
    assert list(data["conditions"]) == list(CONDITIONS)
    assert data["conditions"]["nominal"] == condition_overrides(
        load_scenario("benchmark"), "nominal")
    assert data["t_final"] == T
    assert data["truth"]["both"] == study.truth["both"].as_dict()


def test_markdown_table_holds_the_rows_to_four_digits(study):
    md = comparison_markdown(study)
    parsed = parse_markdown_table(md, "Results")
    rows = study.rows()
    assert len(parsed) == len(rows)
    for cells, row in zip(parsed, rows, strict=True):
        assert list(cells) == list(COLUMNS)
        for k, v in row.items():
            if v is None:
                assert cells[k] == "n/a", k
            elif isinstance(v, bool):
                assert cells[k] == str(v).lower()
            elif isinstance(v, float):
                # 4 significant digits: a relative rounding error of at most 5e-4
                assert float(cells[k]) == pytest.approx(v, rel=5e-4, abs=0.0), k
            else:
                assert cells[k] == v
    for c in CONDITIONS:
        assert f"| {c} |" in md.split("## Results")[0]
    assert len(parse_markdown_table(md, "Verdicts")) == len(study.verdicts())


def test_text_table_is_compact_and_complete(study):
    text = comparison_text(study)
    lines = text.splitlines()
    assert max(map(len, lines)) <= 100
    assert lines[0] == f"gyroctl compare: benchmark, t_final = {T:g}"
    table = [line.split() for line in lines[3:3 + len(study.rows())]]
    assert [(w[0], w[1]) for w in table] == [
        (r["condition"], r["method"] if r["method"] != LEAST_SQUARES else f"LS({r['data']})")
        for r in study.rows()]
    for w, r in zip(table, study.rows(), strict=True):  # err wz to 2 digits
        assert float(w[5]) == pytest.approx(r["final_rel_err_omega_z"], rel=0.05)


# ------------------------------------------------------------------ divergence


def test_a_diverging_controller_is_recorded_not_raised(scenario):
    sc = scenario.with_overrides(DIVERGING_SLIDING)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LowExcitationWarning)
        study = compare(sc, ["nominal", "disturbed"], t_final=T, controllers=PAPER)
    assert set(study.results) == {("nominal", "adaptive"), ("disturbed", "adaptive")}
    assert set(study.divergences) == {("nominal", "sliding"), ("disturbed", "sliding")}
    rows = {(r["condition"], r["method"], r["data"]): r for r in study.rows()}
    for cond in ("nominal", "disturbed"):
        diverged = rows[(cond, "sliding", "sliding")]
        assert diverged["status"] == "diverged"
        assert 0.0 < diverged["divergence_time"] < T
        assert "diverged" in diverged["note"] and diverged["rms_e_norm"] is None
        assert rows[(cond, LEAST_SQUARES, "sliding")]["status"] == "diverged"
        assert rows[(cond, "adaptive", "adaptive")]["status"] == "ok"
        assert rows[(cond, LEAST_SQUARES, "adaptive")]["status"] == "ok"
    for v in study.verdicts():
        assert v["best"] == "adaptive" and v["ratio"] is None
        assert v["values"]["sliding"] is None
    # the formats still read back
    assert json.loads(study.to_json())["rows"] == study.rows()
    assert "diverged at t = " in comparison_text(study)


def test_compare_validates_its_arguments(scenario, raises_field):
    with raises_field(ParameterError, "conditions"):
        compare(scenario, ["nominal", "sunny"])
    with raises_field(ParameterError, "controllers"):
        compare(scenario, controllers=["pid"])
    with raises_field(ParameterError, "t_final"):
        compare(scenario, t_final=-1.0)


# ------------------------------------------------------------------ figures


def test_overlay_figures_draw_every_controller(study):
    runs = [study.results[("both", c)] for c in ("adaptive", "sliding")]
    assert set(COMPARISON_FIGURES) == {"tracking_error", "omega_z", "parameter_errors"}
    fig = plot_tracking_comparison(runs, title="both")
    assert [len(a.lines) for a in fig.axes] == [2, 2]
    fig = plot_omega_comparison(runs)
    assert len(fig.axes[0].lines) == 3  # two estimates and the truth
    fig = plot_parameter_error_comparison(runs)
    assert [a.get_yscale() for a in fig.axes[:7]] == ["log"] * 7
    assert [len(a.lines) for a in fig.axes[:7]] == [2] * 7
    # the relative error is what is drawn
    x, y = fig.axes[6].lines[0].get_data()
    truth = runs[0].truth.omega_z
    np.testing.assert_array_equal(y, np.abs(runs[0].estimates["omega_z"] - truth) / truth)
    with pytest.raises(ValueError):
        plot_omega_comparison([])


# ------------------------------------------------------------------ information bound


def test_held_and_undisturbed_runs_report_no_bound(study):
    for r in study.rows():
        if r["status"] != "ok":
            continue
        held = r["condition"] in ("disturbed", "both")
        assert r["crb_note"] == NO_BOUND["held" if held else "undisturbed"]
        assert all(r[f"crb_{p}"] is None and r[f"crb_ratio_{p}"] is None for p in THETA_NAMES)
    text = comparison_text(study)
    assert "disturbed n/a: held disturbance, no finite bound" in text
    assert "nominal   n/a: no noise (undisturbed), no finite bound" in text


@pytest.fixture(scope="module")
def white_study(scenario):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LowExcitationWarning)  # 3 time units
        return compare(scenario.with_overrides(WHITE), ["nominal", "disturbed"], t_final=3.0,
                       controllers=["adaptive"])


def test_white_runs_report_the_bound_of_their_own_record(white_study):
    result = white_study.results[("disturbed", "adaptive")]
    bound = cramer_rao_bound(result.t, result.X, 0.01)
    metrics = white_study.metrics[("disturbed", "adaptive")]
    rows = {(r["condition"], r["method"]): r for r in white_study.rows()}
    law, ls = rows[("disturbed", "adaptive")], rows[("disturbed", LEAST_SQUARES)]
    truth = result.truth.as_dict()
    for p in THETA_NAMES:
        # both rows are measured against the bound of the one record they used
        assert law[f"crb_{p}"] == ls[f"crb_{p}"] == bound[p]
        assert law[f"crb_ratio_{p}"] == abs(metrics.final_error[p]) / bound[p]
    ls_error = ls["omega_z_estimate"] - truth["omega_z"]
    # the same numbers by another route: equal to round-off
    assert_allclose(ls["crb_ratio_omega_z"], abs(ls_error) / bound["omega_z"], rtol=1e-12)
    assert law["crb_note"] == "exact-state bound"
    assert rows[("nominal", "adaptive")]["crb_note"] == NO_BOUND["undisturbed"]
    text = comparison_text(white_study)
    assert f"disturbed adaptive      {bound['omega_z']:>10.3g}" in text
    assert "Cramer-Rao (exact state)" in comparison_markdown(white_study)

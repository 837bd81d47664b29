"""The datasheet: its conditions, rows, JSON shape, files and command line."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.signal import welch

import gyroctl
from gyroctl.allan import allan_deviation, rate_to_deg_per_h
from gyroctl.cli import EXIT_OK, EXIT_USAGE, main
from gyroctl.errors import HorizonError, ParameterError
from gyroctl.rate import model_rate_limit
from gyroctl.report.datasheet import (
    datasheet_files,
    datasheet_text,
    specification_table,
    write_datasheet,
)
from gyroctl.report.files import OutputError
from gyroctl.studies.datasheet import (
    ALLAN_ROWS,
    BASELINE,
    DATASHEET_SAMPLE_TIME,
    QUICK_PLAN,
    ROW_KEYS,
    ROWS,
    DatasheetPlan,
    _allan_rows,
    bandwidth_conditions,
    datasheet,
    datasheet_conditions,
)
from gyroctl.units import rate_to_deg_per_s, time_to_ms, white_density

# The smallest datasheet that still measures every row: one law, three rates, short
# runs, two test frequencies. Most of its cost is numba compiling the sampled walk.
TINY = DatasheetPlan(rates=3, settle=40.0, window=10.0, refine=0, turn_on_t_final=60.0,
                     allan_t_final=60.0, bandwidth_fractions=(0.3, 3.0))


@pytest.fixture(scope="module")
def identify():
    return gyroctl.load_scenario("benchmark-identify")


@pytest.fixture(scope="module")
def sheet(identify):
    return datasheet(identify, ["adaptive"], plan=TINY, workers=1)


# ------------------------------------------------------------------ conditions

def test_conditions_are_the_device_under_its_own_noise(identify):
    c = datasheet_conditions(identify)
    assert c.disturbance.temperature == 300.0
    assert not c.disturbance.active and not c.uncertainty.enabled
    assert c.controller.sample_time == DATASHEET_SAMPLE_TIME
    assert not c.rate.varies
    # Everything else is the scenario's: the device, the gains, the start.
    assert c.plant == identify.plant and c.reference == identify.reference
    assert c.to_dict()["adaptive"] == identify.to_dict()["adaptive"]
    assert c.simulation.k0_scale == identify.simulation.k0_scale


def test_conditions_keep_the_configured_sampling_and_pickoff(identify):
    s = identify.with_overrides({
        "controller": {"sample_time": 0.001},
        "sensing": {"position_density": 1e-12, "sample_time": 0.001},
        "rate": {"profile": "step", "step_to": 110.0, "step_time": 0.01}})
    c = datasheet_conditions(s, temperature=77.0)
    assert c.controller.sample_time == c.sensing.sample_time == 0.001
    assert c.sensing.position_density == 1e-12
    assert c.disturbance.temperature == 77.0
    assert not c.rate.varies
    # A density held on a continuous controller is sampled at the datasheet's rate.
    c = datasheet_conditions(identify.with_overrides({"sensing": {"position_density": 1e-12}}))
    assert c.controller.sample_time == c.sensing.sample_time == DATASHEET_SAMPLE_TIME


def test_conditions_refuse_a_bad_temperature(identify):
    with pytest.raises(ParameterError) as info:
        datasheet_conditions(identify, temperature=-1.0)
    assert info.value.field == "temperature"


def test_bandwidth_conditions_are_continuous_and_noise_free(identify):
    b = bandwidth_conditions(datasheet_conditions(
        identify.with_overrides({"sensing": {"position_density": 1e-12}})))
    assert b.controller.sample_time == 0.0
    assert b.disturbance.temperature == 0.0 and not b.sensing.active


def test_plan_is_checked():
    for kwargs, field in (({"rates": 4}, "rates"), ({"rates": 1}, "rates"),
                          ({"window": 0.0}, "window"), ({"refine": 11}, "refine"),
                          ({"bandwidth_fractions": (0.3, 0.31)}, "bandwidth_fractions")):
        with pytest.raises(ParameterError) as info:
            DatasheetPlan(**kwargs)
        assert info.value.field == field


# ------------------------------------------------------------------ one definition each

def test_units():
    assert rate_to_deg_per_s(math.pi) == pytest.approx(180.0, rel=1e-15)
    assert time_to_ms(5.0, 1000.0) == 5.0
    # deg/h of allan, deg/s of units: a factor 3600 apart, whichever is used.
    assert rate_to_deg_per_h(1e-3) == pytest.approx(3600 * rate_to_deg_per_s(1e-3), rel=1e-15)


def test_force_scale_is_the_plants_scaling(identify):
    p = identify.plant
    assert p.force_scale == pytest.approx(p.m * p.w0**2 * p.q0, rel=1e-15)


def test_model_rate_limit_is_the_rule_the_configuration_applies(identify):
    nd = identify.plant.nondimensional()
    limit = model_rate_limit(nd.wx2, nd.wy2) * identify.plant.w0  # rad/s
    step = {"profile": "step", "step_time": 0.01}
    identify.with_overrides({"rate": {**step, "step_to": 0.999 * limit}})
    with pytest.raises(HorizonError) as info:
        identify.with_overrides({"rate": {**step, "step_to": 1.001 * limit}})
    assert info.value.field == "rate.step_to"


def test_white_density_is_the_one_sided_density_of_the_allan_line():
    # White noise of one-sided density d, sampled at fs: variance d^2 fs / 2 per sample.
    # Its Allan -1/2 line gives N = d / sqrt(2), and white_density(N) gives d back, as
    # Welch's one-sided PSD does: both within the sampling error of 2^16 samples (the
    # ARW fit averages many taus: a few %; Welch's mean over ~500 bins: under 1 %).
    rng = np.random.default_rng(22)
    d, fs = 2e-3, 1e4
    x = d * math.sqrt(fs / 2) * rng.standard_normal(2**16)
    res = allan_deviation(x, fs)
    assert_allclose(white_density(res.arw_rad_per_sqrt_s), d, rtol=0.05)
    f, p = welch(x, fs=fs, nperseg=1024)
    assert_allclose(math.sqrt(np.mean(p[1:-1])), d, rtol=0.02)


def test_bias_instability_only_from_a_flat():
    # White noise: the minimum sits at the largest tau, no flat, no value; a flat
    # (white noise plus a constant-ish floor of random walk turning the curve up) gives one.
    rng = np.random.default_rng(1)
    white = allan_deviation(rng.standard_normal(4096), 100.0)
    walk = allan_deviation(rng.standard_normal(2**14) + np.cumsum(
        0.02 * rng.standard_normal(2**14)), 100.0)
    assert white.minimum_at_end and not walk.minimum_at_end
    allan = type("A", (), {"results": {"w": white, "f": walk}, "floors": {}})()
    for law, flicker, has in (("w", False, False), ("w", True, False), ("f", True, True),
                              ("f", False, False)):
        v, why = dict.fromkeys(ROW_KEYS), {}
        _allan_rows(allan, law, None, flicker, v, why)
        assert (v["bias_instability_deg_h"] is not None) == has
        assert ("bias_instability_deg_h" in why) != has
        if not flicker:
            assert "no flat" in why["bias_instability_deg_h"]


# ------------------------------------------------------------------ the datasheet

def test_json_has_the_shape_of_the_issue(sheet):
    data = sheet.to_dict()
    assert list(data) == ["conditions", "laws"]
    assert list(data["laws"]) == ["adaptive", BASELINE]
    for column, rows in data["laws"].items():
        assert list(rows) == [*ROW_KEYS, "reasons", "caveats"], column
        for key in ROW_KEYS:  # every null has its reason, every value none
            assert (rows[key] is None) == (key in rows["reasons"]), (column, key)
            assert rows[key] is not None or key not in rows["caveats"], (column, key)
        assert rows["caveats"] == {}, column  # a law that holds at its sample time
    json.dumps(data, allow_nan=False)  # strict JSON
    c = data["conditions"]
    assert c["temperature_k"] == 300.0 and c["paper_disturbance"] is False
    assert c["controller_sample_time_us"] == pytest.approx(1.5)


def test_rows_of_a_law(sheet, identify):
    v, why = sheet.values["adaptive"], sheet.reasons["adaptive"]
    nd = identify.plant.nondimensional()
    limit = rate_to_deg_per_s(model_rate_limit(nd.wx2, nd.wy2) * identify.plant.w0)
    # The adaptive law tracks up to the model's limit on this device.
    assert v["range_deg_s"] == pytest.approx(limit, rel=1e-6)
    assert sheet.ranges["adaptive"]["limited_by"] == "model"
    # The sampled law's scale factor is within 0.01 % of 1 (measured 7e-4 %, the forward
    # Euler step's O(Ts) error) and its line is straight to 1e-6 of full scale.
    assert abs(v["scale_factor_error_pct"]) < 1e-2
    assert v["scale_factor_nonlinearity_pct_fs"] < 1e-4
    # The bias is the zero-rate run's mean: noise over 10 ms of window, well under
    # 0.1 % of the base rate's 5730 deg/s (x 3600 in deg/h).
    assert abs(v["bias_deg_h"]) < 1e-3 * 5730 * 3600
    assert 100.0 < v["bandwidth_hz"] < 3000.0
    assert 0.0 < v["turn_on_time_ms"] < 60.0
    # The peak force is the power-on transient's: |u| of a few hundred units of
    # m w0^2 q0 = 1.8e-7 N (measured 730 units, 1.3e-4 N).
    assert 1e-5 < v["peak_control_force_n"] < 1e-3
    # The floor of the Allan run's own record (AllanStudy.floors): below the measured
    # ARW (no unbiased estimator beats it), so the efficiency is in (0, 1].
    if v["arw_deg_per_sqrt_h"] is not None:
        assert 0.0 < v["arw_floor_deg_per_sqrt_h"] <= v["arw_deg_per_sqrt_h"]
        assert v["arw_efficiency"] == pytest.approx(
            (v["arw_floor_deg_per_sqrt_h"] / v["arw_deg_per_sqrt_h"]) ** 2, rel=1e-12)
    assert "no flat" in why["bias_instability_deg_h"]
    if v["arw_deg_per_sqrt_h"] is not None:  # ARW and density: one line, one definition
        assert v["rate_noise_density_deg_s_per_sqrt_hz"] == pytest.approx(
            v["arw_deg_per_sqrt_h"] / 60 * math.sqrt(2), rel=1e-12)


def test_baseline_column(sheet):
    v, why = sheet.values[BASELINE], sheet.reasons[BASELINE]
    assert sheet.baseline_law == "adaptive"
    assert abs(v["scale_factor_error_pct"]) < 1e-2 and v["bias_deg_h"] is not None
    for key in ("range_deg_s", "bandwidth_hz", "arw_deg_per_sqrt_h", "turn_on_time_ms",
                "peak_control_force_n"):
        assert v[key] is None and why[key]


def test_scale_factor_rates_cover_the_range(sheet):
    sf = sheet.scale_factor["adaptive"]
    R = sf["range_rad_s"]
    assert_allclose(sf["rates_rad_s"], np.linspace(-R, R, TINY.rates), rtol=1e-12, atol=0)
    # The line fits the points it was fitted to (residuals are the fit's own).
    line = sf["slope"] * np.array(sf["rates_rad_s"]) + sf["intercept_rad_s"]
    assert_allclose(np.array(sf["estimates_rad_s"]) - line, sf["residuals_rad_s"], atol=1e-9)


def test_refuses_noise_free_conditions(identify):
    with pytest.raises(ParameterError) as info:
        datasheet(identify, ["adaptive"], plan=TINY, temperature=0.0, workers=1)
    assert info.value.field == "temperature"


@pytest.mark.filterwarnings("ignore::gyroctl.compiled.NotCompiledWarning",
                            "ignore::gyroctl.blocks.NumericalJacobianWarning")
def test_a_failing_law_is_recorded_row_by_row(tmp_path):
    # The faulty plug-in's update returns NaN from t = 0.3 on: every run of it fails,
    # and each of its rows says so; the datasheet and its files are still written.
    from gyroctl.controllers import registry

    plugin = Path(__file__).with_name("plugins") / "faulty_law.py"
    gyroctl.load_plugin(plugin)
    try:
        scenario = gyroctl.load_scenario("benchmark-identify",
                                         overrides={"faulty": {"fault": "nan_update"}})
        sheet = datasheet(scenario, ["faulty"], plan=TINY, workers=1)
        write_datasheet(tmp_path, sheet)
    finally:
        gyroctl.unregister_controller("faulty")
        registry._PLUGIN_FILES.remove(str(plugin.resolve()))
    v, why = sheet.values["faulty"], sheet.reasons["faulty"]
    assert all(v[k] is None for k in ROW_KEYS)
    assert why["range_deg_s"].startswith("tracking fails at every rate tried")
    for key in ("turn_on_time_ms", "bandwidth_hz", "arw_deg_per_sqrt_h"):
        assert "failed" in why[key] and "non-finite" in why[key], key
        # a law's own non-finite output is its fault, not the sample time's: no search
        assert "sample time" not in why[key], key
    assert json.loads((tmp_path / "datasheet.json").read_text())["laws"]["faulty"][
        "reasons"] == why


def test_a_law_whose_gains_do_not_hold_at_the_sample_time_says_so():
    # fei2012-identify's composite gains diverge at the datasheet's 1.5 us from
    # power-on (t = 0.036) in every sampled run (a genuine property of the gains:
    # tests/test_sampled_composite_independent.py). The rows whose runs diverged say
    # that the gains do not hold at this sample time, name [controller] sample_time
    # and where the turn-on run holds (0.973 us, measured); one sentence, the same in
    # each (gyroctl.studies.operation.sample_time_reason). The bandwidth (continuous
    # time) is measured.
    sheet = datasheet(gyroctl.load_scenario("fei2012-identify"), ["composite"], plan=TINY,
                      workers=1)
    v, why = sheet.values["composite"], sheet.reasons["composite"]
    assert v["turn_on_time_ms"] is None and v["range_deg_s"] is None
    assert v["bandwidth_hz"] is not None
    sentence = ("the composite law's gains do not hold at the controller's sample time of "
                "1.5 us (667 kHz, [controller] sample_time = 0.0015): the turn-on run, over "
                "its first 60 time units, holds at 0.973 us")
    assert why["turn_on_time_ms"].startswith("the turn-on run failed: simulation of the "
                                             "composite controller diverged at t = 0.036")
    for key in ("range_deg_s", "turn_on_time_ms", "peak_control_force_n"):
        assert "; " + sentence in why[key], key
    tails = {why[k][why[k].index(sentence):] for k in ("range_deg_s", "turn_on_time_ms",
                                                        "peak_control_force_n")}
    assert len(tails) == 1
    assert "sample time" not in why["scale_factor_error_pct"]  # no runs of its own
    # The Allan run starts on the reference with K(0) = K* and holds: its rows carry
    # numbers, each with the caveat that from power-on the gains do not hold.
    caveats = sheet.caveats["composite"]
    measured = [k for k in ALLAN_ROWS if v[k] is not None]
    assert measured and sorted(caveats) == sorted(measured)
    assert all(c.endswith(sentence + why["turn_on_time_ms"].split(sentence)[1])
               for c in caveats.values())
    header, rows, notes = specification_table(sheet)
    row = rows[ROW_KEYS.index(measured[0])]
    assert row[0] == ROWS[ROW_KEYS.index(measured[0])].name
    k = int(row[2].split("[")[1].rstrip("]"))
    assert notes[k - 1] == caveats[measured[0]]
    assert "(* : measured with a caveat" in datasheet_text(sheet)


# ------------------------------------------------------------------ the files

def test_files_are_written_all_or_nothing(sheet, tmp_path):
    out = tmp_path / "d"
    written = write_datasheet(out, sheet, command="gyroctl datasheet --out d")
    assert sorted(written) == sorted(datasheet_files(out))
    data = json.loads((out / "datasheet.json").read_text())
    assert list(data["laws"]["adaptive"]) == [*ROW_KEYS, "reasons", "caveats"]
    md = (out / "datasheet.md").read_text()
    for name in ("datasheet_allan.png", "datasheet_bode.png", "datasheet_scale_factor.png"):
        assert f"]({name})" in md
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "gyroctl datasheet --out d" in md
    # Without --force nothing is overwritten.
    before = (out / "datasheet.md").stat().st_mtime_ns
    with pytest.raises(OutputError):
        write_datasheet(out, sheet)
    assert (out / "datasheet.md").stat().st_mtime_ns == before
    write_datasheet(out, sheet, force=True)


def test_printed_table_keeps_its_columns(sheet):
    # Every row, the longest name included, starts its numbers at the same column.
    lines = datasheet_text(sheet).splitlines()[1:len(ROW_KEYS) + 2]
    assert len({len(line) for line in lines}) == 1, lines


def test_html_is_self_contained(sheet, tmp_path):
    write_datasheet(tmp_path, sheet)
    page = (tmp_path / "datasheet.html").read_text()
    sources = re.findall(r'(?:src|href)="([^"]*)"', page)
    assert len(sources) == 3 and all(s.startswith("data:image/png;base64,") for s in sources)
    assert "<link" not in page and "<script" not in page and "url(" not in page


def test_scenario_files_reload(sheet, tmp_path):
    write_datasheet(tmp_path, sheet)
    again = gyroctl.load_scenario("benchmark-identify", tmp_path / "datasheet_scenario.toml")
    assert again.controller.sample_time == sheet.scenario.controller.sample_time
    assert again.disturbance.temperature == 300.0


# ------------------------------------------------------------------ the command line

@pytest.mark.parametrize("argv, needle", [
    (["--workers", "0"], "--workers"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--workers"),
    (["--controller", "nope"], "--controller"),
    (["--preset", "nope"], "--preset"),
])
def test_cli_usage_errors(capsys, tmp_path, argv, needle):
    code = main(["datasheet", *argv, "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert code == EXIT_USAGE
    assert needle in err and "Traceback" not in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_cli_bad_config_names_the_key(capsys, tmp_path, write_config):
    path = write_config("[controller]\nsample_time = -1.0\n")
    code = main(["datasheet", "--preset", "benchmark-identify", "--config", str(path),
                 "--out", str(tmp_path / "x")])
    assert code == EXIT_USAGE
    assert "controller.sample_time" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_cli_refuses_existing_outputs_before_any_run(capsys, tmp_path):
    out = tmp_path / "d"
    out.mkdir()
    (out / "datasheet.md").write_text("mine")
    code = main(["datasheet", "--preset", "benchmark-identify", "--out", str(out)])
    assert code == EXIT_USAGE
    assert "--force" in capsys.readouterr().err
    assert (out / "datasheet.md").read_text() == "mine"


@pytest.mark.slow  # the whole --quick command, every law and a plug-in (minutes)
def test_cli_quick_datasheet_of_every_law(capsys, tmp_path):
    plugin = Path(__file__).resolve().parent.parent / "examples" / "custom_controller.py"
    out = tmp_path / "d"
    code = main(["--plugin", str(plugin), "datasheet", "--preset", "benchmark-identify",
                 "--quick", "--out", str(out)])
    assert code == EXIT_OK, capsys.readouterr().err
    data = json.loads((out / "datasheet.json").read_text())
    assert list(data["laws"]) == [*gyroctl.controller_names(), BASELINE]
    assert "normalised" in data["laws"]
    assert data["conditions"]["quick"] is True and data["conditions"]["plan"]["rates"] == \
        QUICK_PLAN.rates
    assert all(list(rows) == [*ROW_KEYS, "reasons", "caveats"] for rows in data["laws"].values())

"""The operation studies: rate bandwidth, Allan deviation, sample-time limit, and their CLI."""

from __future__ import annotations

import json
import math

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

import gyroctl
from gyroctl.bandwidth import sinusoid_response
from gyroctl.cli import EXIT_OK, EXIT_USAGE, main
from gyroctl.errors import ParameterError
from gyroctl.sensing import MAX_SAMPLES
from gyroctl.studies.operation import (
    SampleTimeLimit,
    allan_study,
    default_frequencies,
    holding_sample_time,
    rate_bandwidth,
    sample_time_limit,
    sample_time_reason,
)

W0 = 1000.0


@pytest.fixture(scope="module")
def bandwidth_study():
    s = gyroctl.load_scenario("benchmark-identify")
    return rate_bandwidth(s, ["adaptive", "sliding"], frequencies_hz=[10.0, 2000.0],
                          workers=1)


def test_bandwidth_study_returns_frequency_responses(bandwidth_study):
    for frd in bandwidth_study.responses.values():
        assert isinstance(frd, control.FrequencyResponseData)
        assert_allclose(frd.omega, 2 * np.pi * np.array([10.0, 2000.0]), rtol=1e-15)
    # A slow rate (10 Hz: a period of 100 time units, far slower than the laws
    # identify) is followed: gain 1 and no lag, to the 1 % and 1 degree that the
    # measured 1.0013 and -0.19 degrees (adaptive) sit well inside.
    for fit in (bandwidth_study.fits[law][0] for law in bandwidth_study.fits):
        assert fit.gain == pytest.approx(1.0, abs=0.01)
        assert abs(fit.phase_deg) < 1.0
    # Twice the drive frequency is beyond every law's bandwidth (measured 0.49, 0.41).
    for fit in (bandwidth_study.fits[law][1] for law in bandwidth_study.fits):
        assert fit.gain < 1 / math.sqrt(2)
    for bw in bandwidth_study.bandwidth.values():
        assert 10.0 < bw.hz < 2000.0


def test_bandwidth_study_fits_the_runs_it_made(bandwidth_study):
    # The study's gain at 10 Hz is the fit of that run, redone here from a fresh run.
    s = bandwidth_study.scenario
    period = W0 / 10.0
    T = 2 * period + 4 * period
    run = s.with_overrides({"rate": {"profile": "sine", "amplitude": 5.0, "frequency": 10.0},
                            "simulation": {"t_final": T, "n_points": 2001}})
    r = gyroctl.simulate(run, "adaptive")
    fit = sinusoid_response(r.t, r.estimates["omega_z"], r.omega_z_true, 10.0 / W0,
                            window=(T - 4 * period, T))
    assert fit.gain == pytest.approx(bandwidth_study.fits["adaptive"][0].gain, rel=1e-12)


def test_bandwidth_json_has_the_documented_shape(bandwidth_study):
    d = bandwidth_study.to_dict()
    assert set(d) == {"adaptive", "sliding"}
    for rec in d.values():
        assert {"bandwidth_hz", "frequencies_hz", "gain", "phase_deg"} <= set(rec)
        assert rec["frequencies_hz"] == [10.0, 2000.0]
    # The engine that ran, per law (the suite compiles first: GYROCTL_COMPILE=wait).
    assert bandwidth_study.metadata()["engines"] == {"adaptive": "compiled",
                                                     "sliding": "compiled"}


def test_default_frequencies_span_the_drive_frequency():
    s = gyroctl.load_scenario("benchmark")
    drive = 5.11 * W0 / (2 * math.pi)
    f = default_frequencies(s)
    assert f[0] == pytest.approx(0.01 * drive, rel=1e-3)
    assert f[-1] == pytest.approx(3 * drive, rel=1e-3)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"frequencies_hz": [10.0, -1.0]}, "frequencies_hz"),
    ({"frequencies_hz": [10.0, 10.0]}, "frequencies_hz"),
    ({"frequencies_hz": []}, "frequencies_hz"),
    ({"frequencies_hz": [1e-300]}, "frequencies_hz"),
    ({"frequencies_hz": [1e6]}, "frequencies_hz"),
    ({"amplitude_rad_s": 0.0}, "amplitude_rad_s"),
    ({"engine": "warp"}, "engine"),
    ({"condition": "stormy"}, "condition"),
    ({"workers": 0}, "workers"),
])
def test_bandwidth_bad_arguments(kwargs, field):
    with pytest.raises(ParameterError) as info:
        rate_bandwidth(gyroctl.load_scenario("benchmark"), "adaptive", **kwargs)
    assert info.value.field == field


def test_worker_processes_give_the_same_numbers(bandwidth_study):
    # Two worker processes (forked or spawned, as start_method says) against the
    # runs in this process: the same equations, the same bits.
    s = gyroctl.load_scenario("benchmark-identify")
    pooled = rate_bandwidth(s, ["adaptive", "sliding"], frequencies_hz=[10.0, 2000.0],
                            workers=2)
    for law in ("adaptive", "sliding"):
        assert [f.gain for f in pooled.fits[law]] == [f.gain for f in
                                                      bandwidth_study.fits[law]]
        assert [f.phase_deg for f in pooled.fits[law]] == [
            f.phase_deg for f in bandwidth_study.fits[law]]


def test_allan_study_needs_noise():
    s = gyroctl.load_scenario("benchmark").with_overrides(
        {"disturbance": {"matched_std": 0.0}})
    with pytest.raises(ParameterError) as info:
        allan_study(s, "adaptive", t_final=10.0)
    assert info.value.field == "disturbance"


def test_allan_study_on_a_short_noisy_run():
    s = gyroctl.load_scenario("benchmark-identify").with_overrides(
        {"disturbance": {"matched_std": 0.0, "kind": "white", "psd": 1e-4, "hold": 0.1}})
    study = allan_study(s, ["adaptive"], t_final=200.0, workers=1)
    r = study.results["adaptive"]
    assert r.sample_rate_hz == pytest.approx(W0 / 0.1)
    assert r.n_samples == 1801  # t >= 20 (10 % of 200) every 0.1
    d = study.to_dict()["adaptive"]
    assert {"tau_s", "adev_rad_s", "arw_deg_per_sqrt_h", "bias_instability_deg_per_h"} <= set(d)
    assert study.scenario.simulation.t_final == 200.0
    # no thermomechanical force: the floor's fields are null, with the reason
    assert d["arw_floor_deg_per_sqrt_h"] is None and d["arw_efficiency"] is None
    assert d["arw_floor_reason"].startswith("n/a: temperature = 0 K")
    assert d["least_squares"]["arw_efficiency"] is None
    assert d["engine"] == study.engines["adaptive"] == "compiled"


def test_physical_allan_reports_the_floor_of_its_own_record():
    # The streamed run's chunked Fisher information (trapezoid across the chunks' edges)
    # is the whole record's: the same floor as run_floor on the same run simulated whole
    # (its tables path, the same numbers to round-off) on the study's window.
    from gyroctl import sampled
    from gyroctl.allan import physical_overrides
    from gyroctl.information import run_floor
    from gyroctl.simulation import simulate

    base = gyroctl.load_scenario("benchmark-identify")
    s = base.with_overrides(physical_overrides(base))
    chunk, sampled._STREAM_CHUNK = sampled._STREAM_CHUNK, 20_000  # several chunks
    try:
        # the record every 67 samples of Ts = 0.0015: dt = 0.1005, 1200 of them
        study = allan_study(s, ["adaptive"], t_final=120.6, transient=20.1, workers=1)
    finally:
        sampled._STREAM_CHUNK = chunk
    d = study.to_dict()["adaptive"]
    whole = simulate(study.scenario.with_overrides({"simulation": {"n_points": 1201}}),
                     "adaptive")
    floor = run_floor(whole, (20.1, whole.t[-1]))
    assert d["arw_floor_deg_per_sqrt_h"] == pytest.approx(floor.arw_floor_deg_per_sqrt_h,
                                                          rel=1e-6)
    assert 0.0 < d["arw_efficiency"] <= 1.0  # no unbiased estimator beats the floor
    assert set(d["floor"]["parameter_floor_per_sqrt_s"]) == {
        "wx2", "dxx", "wxy", "dxy", "omega_z", "wy2", "dyy"}
    assert d["least_squares"]["arw_deg_per_sqrt_h"] > 0.0


@pytest.mark.parametrize("flicker", [False, True])
def test_allan_bias_instability_one_decision_in_json_table_and_datasheet(flicker):
    # Issue 22: an interior minimum is a bias instability only with a flicker source;
    # allan.json, the printed table and the datasheet say the same of it.
    from gyroctl.allan import allan_deviation
    from gyroctl.report.operation import allan_text
    from gyroctl.studies.datasheet import ROW_KEYS, _allan_rows
    from gyroctl.studies.operation import AllanStudy

    rng = np.random.default_rng(9)
    res = allan_deviation(1e-2 * rng.standard_normal(65536) + np.cumsum(
        rng.standard_normal(65536)) * 5.4e-4, 100.0)
    assert not res.minimum_at_end  # an interior minimum
    s = gyroctl.load_scenario("benchmark-identify")
    if flicker:
        s = s.with_overrides({"sensing": {"position_density": 1e-15, "flicker_corner": 10.0}})
    study = AllanStudy(scenario=s, transient=0.0, results={"adaptive": res},
                       mean_error_rad_s={"adaptive": 0.0}, run_seconds={"adaptive": 1.0})
    d = study.to_dict()["adaptive"]
    assert d["bias_instability_deg_per_h"] == res.bias_instability_deg_per_h  # kept
    assert d["bias_instability_kind"] == ("flat" if flicker else "upper_bound")
    row = next(line for line in allan_text(study).splitlines()
               if line.strip().startswith("adaptive"))
    shown = f"{res.bias_instability_deg_per_h:.4g}"
    assert (f"<{shown}" in row) != flicker and shown in row
    v, why = dict.fromkeys(ROW_KEYS), {}
    _allan_rows(study, "adaptive", None, flicker, v, why)
    if flicker:
        assert d["bias_instability_reason"] is None
        assert v["bias_instability_deg_h"] == res.bias_instability_deg_per_h
        assert "upper bound" not in allan_text(study)
    else:
        assert "no flat" in d["bias_instability_reason"]
        assert v["bias_instability_deg_h"] is None
        assert why["bias_instability_deg_h"] == d["bias_instability_reason"]
        assert "no flicker" in allan_text(study)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"t_final": -1.0}, "t_final"), ({"transient": 190.0}, "transient"),
    ({"t_final": 1e6}, "t_final"),
])
def test_allan_bad_arguments(kwargs, field):
    with pytest.raises(ParameterError) as info:
        allan_study(gyroctl.load_scenario("benchmark"), "adaptive",
                    **{"t_final": 200.0, **kwargs})
    assert info.value.field == field


@pytest.mark.slow  # a bisection of sampled runs, about 30 s
def test_sample_time_limit_brackets_the_limit():
    # Adaptive law on benchmark-identify over 20 time units: the limit lies between
    # the reported pass and failure, which the search tried.
    s = gyroctl.load_scenario("benchmark-identify").with_overrides(
        {"simulation": {"t_final": 20.0}, "adaptive": {"M": 300.0}})
    lim = sample_time_limit(s, "adaptive", tolerance=0.05, refine=1)
    assert lim.sample_time is not None and lim.failed_at > lim.sample_time
    tried = {ts: ok for ts, ok, _ in lim.tried}
    assert tried[lim.sample_time] and not tried[lim.failed_at]
    assert lim.failed_at / lim.sample_time == pytest.approx(math.sqrt(2.0))
    d = lim.to_dict()
    assert d["sample_rate_hz"] == pytest.approx(W0 / lim.sample_time)
    assert d["sample_time_us"] == pytest.approx(lim.sample_time * 1e3)


def test_sample_time_limit_plans_the_whole_search_before_its_first_run(monkeypatch):
    # The first runs of the search are short: judged alone they would send the law to
    # fused for the whole search, its long runs at the finest sample times included
    # (examples/sample_time_study.py took over 10 min so on an empty numba cache).
    from gyroctl import warmup
    from gyroctl.simulation import work_estimate
    from gyroctl.studies import operation

    seen = []
    monkeypatch.setattr(operation, "_sampled_verdict", lambda base, law, Ts, tol: (
        seen.append(dict(warmup._PLANNED)), (True, "stand-in"))[1])
    s = gyroctl.load_scenario("benchmark-identify").with_overrides(
        {"simulation": {"t_final": 0.1}})
    sample_time_limit(s, "composite", refine=0)
    finest = s.with_overrides({"controller": {"sample_time": 0.1 / MAX_SAMPLES}})
    assert seen and all(p.get("composite", 0.0) >= work_estimate(finest)[0] for p in seen)
    assert warmup._PLANNED == {}


def _power_on(preset: str, t_final: float):
    """The datasheet's noise-free power-on at its sample time, 1.5 us (the turn-on run)."""
    from gyroctl.studies.datasheet import datasheet_conditions, noise_free

    return noise_free(datasheet_conditions(gyroctl.load_scenario(preset))).with_overrides(
        {"simulation": {"t_final": t_final}})


def test_holding_sample_time_finds_where_a_diverged_run_holds():
    # fei2012-identify's composite gains diverge at 1.5 us from power-on (t = 0.036;
    # tests/test_sampled_composite_independent.py: a genuine property of the gains).
    # The search halves to 0.75 us (holds), then bisects: 1.06 us diverges, 0.89 and
    # 0.97 us hold (measured). The sentence names the sample time, its key and that.
    run = _power_on("fei2012-identify", 60.0)
    lim = holding_sample_time(run, "composite", t_final=30.0)
    assert lim.t_final == 30.0 and lim.condition == "as run"
    tried = {ts: (ok, why) for ts, ok, why in lim.tried}
    assert tried[0.00075][0] and tried[lim.sample_time][0]
    assert not tried[lim.failed_at][0] and "diverged" in tried[lim.failed_at][1]
    assert 0.00075 <= lim.sample_time < lim.failed_at <= 0.0015
    assert lim.failed_at / lim.sample_time == pytest.approx(2.0 ** 0.125)
    assert 0.9e-3 < lim.sample_time < 1.0e-3  # 0.973 us
    text = sample_time_reason(lim, 0.0015, "the turn-on run")
    assert text.startswith("the composite law's gains do not hold at the controller's "
                           "sample time of 1.5 us (667 kHz, [controller] sample_time = 0.0015)")
    assert f"holds at {lim.sample_time * 1e3:.3g} us" in text
    assert f"fails at {lim.failed_at * 1e3:.3g} us" in text
    with pytest.raises(ParameterError) as info:  # a continuous run has no sample time
        holding_sample_time(run.with_overrides({"controller": {"sample_time": 0.0}}),
                            "composite")
    assert info.value.field == "controller.sample_time"


def test_sample_time_reason_when_no_sample_time_holds():
    lim = SampleTimeLimit("faulty", "s", "as run", None, 1e-4,
                          ((7.5e-4, False, "diverged"), (1e-4, False, "diverged")),
                          1000.0, 112.1, 100.0)
    text = sample_time_reason(lim, 0.0015)
    assert text.startswith("the faulty law's sampled run diverges at the controller's "
                           "sample time of 1.5 us")
    assert "down to 0.1 us" in text and "continuous time" in text


def test_allan_study_says_at_which_sample_time_a_diverged_law_holds():
    # fei2012's literal gains (a feedback pole near -6000) leave the bound within 8
    # samples at 1.5 us; the Allan run's failure says so, with where it holds (0.344 us,
    # measured; 2/6000 = 0.33 us).
    from gyroctl.studies.datasheet import datasheet_conditions

    s = datasheet_conditions(gyroctl.load_scenario("fei2012"))
    study = allan_study(s, ["adaptive"], t_final=30.0, transient=3.0, workers=1)
    why = study.failures["adaptive"]
    assert why.startswith("simulation of the adaptive controller diverged at t = ")
    assert "; the adaptive law's gains do not hold at the controller's sample time of " \
        "1.5 us" in why and "the Allan run, over its first 30 time units, holds at 0.344 us" in why


# ------------------------------------------------------------------------------ CLI


def test_cli_bandwidth_writes_its_files(capsys, tmp_path):
    out = tmp_path / "bw"
    code = main(["bandwidth", "--preset", "benchmark-identify", "--controller", "adaptive",
                 "--frequencies", "50,2000", "--workers", "1", "--out", str(out)])
    text = capsys.readouterr().out
    assert code == EXIT_OK, text
    data = json.loads((out / "bandwidth.json").read_text())
    assert list(data) == ["adaptive"] and data["adaptive"]["frequencies_hz"] == [50.0, 2000.0]
    assert (out / "bandwidth_bode.png").stat().st_size > 0
    assert "-3 dB bandwidth" in text
    # A second run without --force leaves the files alone and exits 2.
    before = (out / "bandwidth.json").read_bytes()
    code = main(["bandwidth", "--preset", "benchmark-identify", "--controller", "adaptive",
                 "--frequencies", "50", "--out", str(out)])
    assert code == EXIT_USAGE and "exists" in capsys.readouterr().err
    assert (out / "bandwidth.json").read_bytes() == before


@pytest.mark.parametrize(("argv", "needle"), [
    (["bandwidth", "--frequencies", "1,x"], "--frequencies"),
    (["bandwidth", "--frequencies", "-5"], "--frequencies"),
    (["bandwidth", "--amplitude", "-1"], "--amplitude"),
    (["bandwidth", "--frequencies", "100", "--workers", "0"], "--workers"),
    (["allan", "--t-final", "0"], "--t-final"),
    (["allan", "--preset", "benchmark", "--t-final", "100", "--transient", "99"],
     "--transient"),
])
def test_cli_operation_usage_errors(capsys, tmp_path, argv, needle):
    code = main([*argv, "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert code == EXIT_USAGE
    assert needle in err and "Traceback" not in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(("option", "value", "key"), [
    ("--temperature", "-1", "temperature"),
    ("--temperature", "0", "disturbance"),  # no noise is left to analyse
    ("--temperature", "1e9", "disturbance.temperature"),
    ("--temperature", "nan", "temperature"),
    ("--sample-time", "-1", "sample_time"),
    ("--sample-time", "0", "sample_time"),
    ("--sample-time", "1e9", "controller.sample_time"),
    ("--sample-time", "nan", "sample_time"),
    ("--sample-time", "1e7", "controller.sample_time"),  # longer than the horizon
    ("--sample-time", "1e-9", "controller.sample_time"),  # too many samples
])
def test_cli_allan_physical_options_name_themselves(capsys, tmp_path, option, value, key):
    # The error names the option the user typed, never the configuration key it sets
    # (as --t-final does), and leaves no output behind.
    code = main(["allan", "--preset", "benchmark-identify", "--quick", option, value,
                 "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert code == EXIT_USAGE
    assert err.startswith(f"gyroctl: error: {option}: ") and err.count("\n") == 1, err
    assert f" {key}:" not in err and "Traceback" not in err
    if option == "--sample-time":  # the option has no continuous law: it never offers 0
        assert "0 for the continuous law" not in err and "0 <= v" not in err
    assert not (tmp_path / "x").exists()


def test_cli_allan_untyped_sample_time_still_blames_the_horizon(capsys, tmp_path):
    # The sample time the user did not type stays a key; the option is the horizon's.
    code = main(["allan", "--preset", "benchmark-identify", "--t-final", "1e7",
                 "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert code == EXIT_USAGE
    assert err.startswith("gyroctl: error: --t-final: 1e+07 with controller.sample_time: "), err


def test_cli_allan_without_noise_names_the_section(capsys, tmp_path, write_config):
    path = write_config("[disturbance]\nmatched_std = 0.0\n")
    code = main(["allan", "--preset", "benchmark", "--config", str(path), "--t-final", "50",
                 "--conditions", "paper", "--out", str(tmp_path / "a")])
    assert code == EXIT_USAGE
    assert "disturbance" in capsys.readouterr().err


def test_cli_allan_writes_its_files(capsys, tmp_path):
    out = tmp_path / "a"
    code = main(["allan", "--preset", "benchmark-identify", "--controller", "adaptive",
                 "--t-final", "100", "--workers", "1", "--conditions", "paper",
                 "--out", str(out)])
    assert code == EXIT_OK, capsys.readouterr()
    data = json.loads((out / "allan.json").read_text())
    assert list(data) == ["adaptive"]
    assert len(data["adaptive"]["tau_s"]) == len(data["adaptive"]["adev_rad_s"]) > 3
    assert (out / "allan.png").stat().st_size > 0

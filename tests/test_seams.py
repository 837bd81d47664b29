"""Issue 19: limits judged on the settings that run, errors naming what the user set,
unresolvable rate profiles refused, and the up-front work estimate."""

from __future__ import annotations

import pytest

from gyroctl import load_scenario
from gyroctl.cli import main
from gyroctl.errors import HorizonError, ParameterError


def _toml(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _error(capsys) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines and lines[-1].startswith("gyroctl: error: "), lines
    return lines[-1][len("gyroctl: error: "):]


# 1. Limits judged on the effective settings -------------------------------------------

def test_sample_time_judged_on_the_t_final_option(tmp_path, capsys):
    cfg = _toml(tmp_path, "[controller]\nsample_time = 1.5e-5\n")
    # 1.33e6 samples over the preset's t_final = 20, 667 over --t-final 0.01: it runs.
    assert main(["simulate", "--config", cfg, "--t-final", "0.01", "--controller",
                 "adaptive", "--out", str(tmp_path / "o"), "--no-plots"]) == 0
    assert main(["simulate", "--config", cfg, "--t-final", "100", "--controller",
                 "adaptive", "--out", str(tmp_path / "o2"), "--no-plots"]) == 2
    message = _error(capsys)
    assert message.startswith("--t-final: 100 with controller.sample_time: ")
    assert "6.67e+06 samples" in message


def test_allan_judges_limits_on_its_own_horizon(tmp_path, capsys):
    # 1.33e6 samples over the preset's t_final = 20 (which allan does not run), 2e5
    # over allan's --t-final 3: it runs; over its default 5000 it is refused, naming it.
    cfg = _toml(tmp_path, "[controller]\nsample_time = 1.5e-5\n"
                "[sensing]\nposition_noise = 1e-4\n")
    # The scenario's own noise (--conditions paper): the physical default replaces it.
    assert main(["allan", "--conditions", "paper", "--preset", "benchmark", "--config", cfg,
                 "--t-final", "3", "--controller", "adaptive", "--workers", "1",
                 "--out", str(tmp_path / "o")]) == 0
    assert main(["allan", "--conditions", "paper", "--preset", "benchmark", "--config", cfg,
                 "--controller", "adaptive", "--out", str(tmp_path / "o2")]) == 2
    assert _error(capsys).startswith("--t-final: (the default) with controller.sample_time")


def test_horizon_overrides_keep_the_studys_budget():
    from gyroctl.config import scenario_data
    from gyroctl.studies.operation import _budget, horizon_overrides

    data, _ = scenario_data("benchmark")
    base = load_scenario("benchmark")
    moved = load_scenario("benchmark", overrides=horizon_overrides(data, 5000.0))
    assert moved.simulation.t_final == 5000.0
    assert _budget(moved, 5000.0) == _budget(base, 5000.0) > base.simulation.max_evaluations
    assert horizon_overrides({"simulation": {"t_final": -1.0}}, 5000.0) == {}


def test_load_scenario_overrides_are_checked_together():
    with pytest.raises(HorizonError, match="controller.sample_time"):
        load_scenario("fei2012").with_overrides({"controller": {"sample_time": 1.5e-5}})
    s = load_scenario("fei2012", overrides={"controller": {"sample_time": 1.5e-5},
                                            "simulation": {"t_final": 1.0}})
    assert s.simulation.t_final == 1.0 and s.controller.sample_time == 1.5e-5


# 2. Every error names the key or option the user set --------------------------------

@pytest.mark.parametrize("argv, head", [
    (["simulate", "--t-final", "1e8"], "--t-final: 1e+08 with simulation.max_step: "),
    (["simulate", "--t-final", "1e-7"], "--t-final: 1e-07 is outside the admissible"),
    (["compare", "--t-final", "2e7"], "--t-final: 20000000.0 is outside the admissible"),
    (["monte-carlo", "--t-final", "1e7"], "--t-final: 1e+07 with disturbance.hold: "),
])
def test_horizon_errors_name_the_t_final_option(tmp_path, capsys, argv, head):
    assert main([*argv, "--controller", "adaptive", "--out", str(tmp_path / "o")]) == 2
    assert _error(capsys).startswith(head)


_NOISY = "[sensing]\nposition_noise = 1e-3\nsample_time = 0.1\n"


@pytest.mark.parametrize("extra, head", [
    (["--t-final", "1e-6"], "--t-final: t_final = 1e-06 after the transient"),
    (["--t-final", "0.3"], "--t-final: t_final = 0.3 after the transient"),
    (["--t-final", "3", "--transient", "2.5"], "--transient: t_final = 3 after"),
])
def test_allan_short_horizons_name_the_option(tmp_path, capsys, extra, head):
    cfg = _toml(tmp_path, _NOISY)
    assert main(["allan", "--config", cfg, *extra, "--controller", "adaptive",
                 "--workers", "1", "--out", str(tmp_path / "o")]) == 2
    message = _error(capsys)
    assert message.startswith(head) and "needs at least 16" in message


def test_bandwidth_amplitude_errors_name_the_amplitude(tmp_path, capsys):
    assert main(["bandwidth", "--amplitude", "1e9", "--frequencies", "100", "--controller",
                 "adaptive", "--workers", "1", "--out", str(tmp_path / "o")]) == 2
    assert _error(capsys).startswith("--amplitude: the rate reaches")


# 3. Rate profiles the run cannot resolve ---------------------------------------------

_SINE = '[rate]\nprofile = "sine"\namplitude = 1.0\nfrequency = {f}\n'


def test_sine_faster_than_the_output_grid_is_refused(tmp_path, capsys):
    cfg = _toml(tmp_path, _SINE.format(f=1e9))
    assert main(["simulate", "--config", cfg, "--controller", "adaptive", "--out",
                 str(tmp_path / "o")]) == 2
    message = _error(capsys)
    assert message.startswith("rate.frequency: 1e+09 Hz has a period of 1e-06 time units")
    assert "4 output intervals" in message and "at most 2.5e+04 Hz" in message
    # fei2012: w0 = 1000 rad/s, t_final / (n_points - 1) = 0.01: 25 kHz is the limit.
    load_scenario("fei2012", overrides={"rate": {"profile": "sine", "amplitude": 1.0,
                                                 "frequency": 2.5e4}})


def test_sine_above_half_the_controllers_nyquist_rate_is_refused():
    rate = {"profile": "sine", "amplitude": 1.0, "frequency": 1e3}  # period 1 time unit
    load_scenario("fei2012", overrides={"rate": rate, "controller": {"sample_time": 0.25}})
    with pytest.raises(ParameterError, match=r"rate.frequency: .*4 controller.sample_time "
                       r"of 0.3") as info:
        load_scenario("fei2012", overrides={"rate": rate,
                                            "controller": {"sample_time": 0.3}})
    assert not isinstance(info.value, HorizonError)  # the horizon does not set it


def test_a_longer_horizon_coarsens_the_grid_and_names_the_option(tmp_path, capsys):
    cfg = _toml(tmp_path, _SINE.format(f=2e4))
    assert main(["simulate", "--config", cfg, "--t-final", "40", "--controller",
                 "adaptive", "--out", str(tmp_path / "o")]) == 2
    assert _error(capsys).startswith("--t-final: 40 with rate.frequency: 20000 Hz")


# 4. The up-front work estimate --------------------------------------------------------

def test_work_estimate_and_its_judge():
    from gyroctl.simulation import WORK_CEILING, WORK_WARNING, check_work, work_estimate

    s = load_scenario("fei2012")  # 20 time units at max_step = 0.05, 10 Hz... holds
    steps, key = work_estimate(s)
    assert steps == pytest.approx(400 + 200) and key == "simulation.max_step"  # + holds
    assert work_estimate(s, 2000.0)[0] == pytest.approx(100 * steps)
    table = load_scenario("fei2012", overrides={"controller": {"sample_time": 0.001}})
    assert work_estimate(table) == (pytest.approx(400 + 200 + 20000),
                                    "controller.sample_time")
    assert check_work("--t-final", WORK_WARNING, "1 run") is None
    assert "may take very long" in check_work("--t-final", 2 * WORK_WARNING, "1 run")
    with pytest.raises(ParameterError, match=r"^--runs: 4 runs need an estimated 2e\+08 "):
        check_work("--runs", 2 * WORK_CEILING, "4 runs")


@pytest.mark.parametrize("argv, config, head", [
    (["bandwidth", "--frequencies", "0.01", "--workers", "1"],
     "[simulation]\nmax_step = 0.001\n", "--frequencies: 1 runs of 6e+05 time units"),
    (["allan", "--conditions", "paper", "--t-final", "99999", "--workers", "1"],
     _NOISY + "[simulation]\nmax_step = 0.001\n", "--t-final: 1 run(s) of 99999 time units"),
    (["monte-carlo", "--runs", "100000", "--t-final", "200"], "", "--runs: 100000 run(s)"),
    (["compare"], "[simulation]\nmax_step = 1e-7\n", "simulation.max_step: 4 run(s) of 20"),
    (["simulate"], "[simulation]\nmax_step = 1e-7\n", "simulation.max_step: 1 run(s) of 20"),
])
def test_work_past_the_ceiling_is_refused_up_front(tmp_path, capsys, argv, config, head):
    cfg = _toml(tmp_path, config or "\n")
    assert main([*argv, "--config", cfg, "--controller", "adaptive", "--out",
                 str(tmp_path / "o")]) == 2
    message = _error(capsys)
    assert message.startswith(head) and "beyond the ceiling of 1e+08" in message
    assert not (tmp_path / "o").exists()  # nothing ran


def test_table_rows_unchanged_by_the_estimate(tmp_path):
    # the estimate counts the table's breaks in the horizon (one restart each)
    from gyroctl.simulation import work_estimate

    rows = "\n".join(f"{i * 1e-5:.6g},{100 + i % 7}" for i in range(1000))
    (tmp_path / "r.csv").write_text(rows + "\n")
    cfg = _toml(tmp_path, '[rate]\nprofile = "table"\nfile = "r.csv"\n')
    s = load_scenario("fei2012", cfg)
    steps, _ = work_estimate(s)
    assert steps == pytest.approx(400 + 200 + 999)


@pytest.mark.parametrize(("argv", "head"), [
    (["--runs", "1.5"], "--runs: expected an integer, got '1.5'"),
    (["--runs", "9" * 40], "--runs: at most 100,000 runs"),
    (["--runs", "9" * 5000], "--runs: expected an integer, got one of 5000 digits"),
    (["--seed", "abc"], "--seed: expected an integer, got 'abc'"),
    (["--seed", "-1"], "--seed: must be an integer >= 0"),
])
def test_runs_and_seed_are_read_by_the_house_rule(tmp_path, capsys, argv, head):
    # argparse's int() said "argument --runs: invalid int value" (and overflowed).
    assert main(["monte-carlo", *argv, "--out", str(tmp_path / "o")]) == 2
    assert _error(capsys).startswith(head)


def test_a_dotted_toml_bomb_is_refused_before_parsing(tmp_path, capsys):
    # tomllib took 52 s on a header of 100,000 dotted parts (the hostile tour's bomb).
    import time

    for text in ("[" + ".".join(["a"] * 100_000) + "]\nb = 1\n", "a." * 100_000 + "b = 1\n"):
        cfg = _toml(tmp_path, text)
        start = time.perf_counter()
        assert main(["design-check", "--config", cfg]) == 2
        assert time.perf_counter() - start < 5.0  # far below: parsing never starts
        assert "more than 64 dotted parts" in _error(capsys)


def test_the_work_estimate_counts_the_coriolis_coupling():
    from gyroctl.simulation import work_estimate

    base = load_scenario("fei2012")
    fast = base.with_overrides({"plant": {"omega_z": 1e9}})  # 1e6 per time unit
    steps, key = work_estimate(fast, 0.5)
    assert key == "plant.omega_z"
    assert steps == pytest.approx(0.5 * 10 * 2e6 / (2 * 3.141592653589793)
                                  + work_estimate(base, 0.5)[0] - 0.5 / 0.05, rel=1e-6)
    assert work_estimate(base)[1] == "simulation.max_step"  # the paper's rate: negligible

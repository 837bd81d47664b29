"""The gyroscope in operation: a time-varying rate, sensing noise, a sampled controller,
white disturbance (issue 11's simulation side)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.integrate import solve_ivp
from test_simulation import (
    MODERATE_ADAPTIVE,
    MODERATE_SLIDING,
    NOMINAL,
    TIGHT,
    UNDISTURBED,
    HandLoop,
)

import gyroctl
from gyroctl.errors import ConfigError, DivergenceError, ParameterError
from gyroctl.rate import RateSettings, rate_profile
from gyroctl.simulation import build_closed_loop, simulate

W0 = 1000.0  # the presets' scaling frequency (rad/s): 1 time unit = 1 ms


def scenario(preset="benchmark", **sections):
    """``preset`` with ``sections`` merged (a law's poles replace its gains)."""
    return gyroctl.load_scenario(preset).with_overrides(sections)


# ------------------------------------------------------------------ profiles by hand


def test_step_profile_by_hand():
    p = rate_profile(RateSettings("step", step_to=150.0, step_time=0.004), 100.0, W0)
    t = np.array([0.0, 3.999, 4.0, 10.0])  # non-dimensional: the step is at w0 * 4 ms = 4
    assert_allclose(p.values(t), [0.1, 0.1, 0.15, 0.15], rtol=1e-15)
    assert_array_equal(p.boundaries(100.0), [4.0])


def test_ramp_profile_by_hand():
    # 1000 rad/s^2 from 2 ms to 6 ms: +4 rad/s in all, i.e. +0.004 non-dimensional.
    p = rate_profile(RateSettings("ramp", slope=1000.0, start=0.002, end=0.006), 100.0, W0)
    t = np.array([0.0, 2.0, 4.0, 6.0, 50.0])
    expected = 0.1 + np.array([0.0, 0.0, 0.002, 0.004, 0.004])
    assert_allclose(p.values(t), expected, rtol=1e-14)
    assert p.extremes(50.0) == pytest.approx((0.1, 0.104), rel=1e-14)


def test_sine_profile_by_hand():
    # 5 rad/s at 10 Hz: period 0.1 s = 100 time units.
    p = rate_profile(RateSettings("sine", amplitude=5.0, frequency=10.0), 100.0, W0)
    t = np.linspace(0.0, 200.0, 17)
    assert_allclose(p.values(t), 0.1 + 0.005 * np.sin(2 * np.pi * t / 100.0), rtol=1e-14)
    assert p.boundaries(200.0).size == 0


def test_table_profile_interpolates_and_holds(tmp_path):
    csv = tmp_path / "motion.csv"
    csv.write_text("time_s,rate_rad_s\n0.001,100\n0.003,120\n0.004,80\n", encoding="utf-8")
    p = rate_profile(RateSettings("table", file=str(csv)), 100.0, W0)
    t = np.array([0.0, 1.0, 2.0, 3.0, 3.5, 4.0, 9.0])
    assert_allclose(p.values(t), [0.1, 0.1, 0.11, 0.12, 0.1, 0.08, 0.08], rtol=1e-13)


def test_table_file_is_relative_to_the_config(tmp_path, monkeypatch):
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "rate.csv").write_text("0,100\n0.01,110\n", encoding="utf-8")
    (tmp_path / "d" / "s.toml").write_text('[rate]\nprofile = "table"\nfile = "rate.csv"\n',
                                           encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    s = gyroctl.load_scenario("benchmark", tmp_path / "d" / "s.toml")
    assert s.rate.table == ((0.0, 100.0), (0.01, 110.0))


def test_a_new_profile_drops_the_old_profiles_keys():
    s = gyroctl.load_scenario("benchmark").with_overrides(
        {"rate": {"profile": "sine", "amplitude": 1.0, "frequency": 2.0}})
    s2 = s.with_overrides({"rate": {"profile": "step", "step_to": 90.0, "step_time": 0.0}})
    assert s2.rate == RateSettings("step", step_to=90.0, step_time=0.0)


@pytest.mark.parametrize(("rate", "field"), [
    ({"profile": "wobble"}, "rate.profile"),
    ({"profile": "step", "step_to": 1.0}, "rate.step_time"),
    ({"profile": "sine", "amplitude": 1.0, "frequency": 1.0, "slope": 2.0}, "rate.slope"),
    ({"profile": "ramp", "slope": 1.0, "start": 0.5, "end": 0.2}, "rate.end"),
    ({"profile": "sine", "amplitude": 1.0, "frequency": 0.0}, "rate.frequency"),
    ({"profile": "table", "file": "/nonexistent/rate.csv"}, "rate.file"),
    # 0.1 sqrt(min(wx2, wy2)) of benchmark is 1.885 (non-dimensional): 2000 rad/s is 2.
    ({"profile": "step", "step_to": 2000.0, "step_time": 0.0}, "rate.step_to"),
    ({"profile": "sine", "amplitude": 1900.0, "frequency": 1.0}, "rate.amplitude"),
])
def test_bad_rate_settings_name_the_key(rate, field):
    with pytest.raises(ParameterError) as info:
        gyroctl.load_scenario("benchmark").with_overrides({"rate": rate})
    assert info.value.field == field


@pytest.mark.parametrize("text", ["0,1\n0,2\n", "0,1\n", "0,1,2\n1,2,3\n", "0,1\nx,y\n",
                                  "0,nan\n1,2\n"])
def test_malformed_rate_tables_are_refused(tmp_path, text):
    csv = tmp_path / "bad.csv"
    csv.write_text(text, encoding="utf-8")
    with pytest.raises(ParameterError) as info:
        RateSettings("table", file=str(csv))
    assert info.value.field == "rate.file"


def test_cli_bad_rate_exits_2_naming_the_key(capsys, write_config):
    from gyroctl.cli import EXIT_USAGE, main

    path = write_config('[rate]\nprofile = "step"\nstep_to = 1.0\n')
    code = main(["simulate", "--preset", "benchmark", "--config", str(path), "--out",
                 str(path.parent / "out")])
    err = capsys.readouterr().err
    assert code == EXIT_USAGE
    assert "rate.step_time" in err and "Traceback" not in err
    assert not (path.parent / "out").exists()


# ----------------------------------------------------- the plant under a varying rate


SINE = {"profile": "sine", "amplitude": 50.0, "frequency": 20.0}  # period 50 time units


class RateHandLoop(HandLoop):
    """:class:`HandLoop` whose plant turns at ``Omega_z(t)``, written out by hand."""

    def __init__(self, scenario, controller):
        super().__init__(scenario, controller)
        self.base = self.truth.omega_z

    def omega(self, t):
        # 50 rad/s at 20 Hz about the base rate, non-dimensional (t in units of 1/w0).
        return self.base + 0.05 * math.sin(2.0 * math.pi * 20.0 * t / W0)

    def rhs(self, t, q, fm, fu):
        dq = super().rhs(t, q, fm, fu)
        delta = self.omega(t) - self.base  # A carries -(dxy - 2 Omega), -(dxy + 2 Omega)
        dq[1] += 2.0 * delta * q[3]
        dq[3] -= 2.0 * delta * q[1]
        return dq


@pytest.fixture(scope="module")
def sine_run():
    s = scenario(adaptive=MODERATE_ADAPTIVE, disturbance=UNDISTURBED, uncertainty=NOMINAL,
                 rate=SINE, simulation={"t_final": 5.0, **TIGHT})
    hand = RateHandLoop(s, "adaptive")
    result = simulate(s, "adaptive")
    sol = solve_ivp(lambda t, q: hand.rhs(t, q, np.zeros(2), np.zeros(4)), (0.0, 5.0),
                    hand.q0, method="DOP853", t_eval=result.t, rtol=1e-12, atol=1e-14)
    return s, result, sol.y.T, hand


def test_varying_rate_matches_a_hand_written_loop(sine_run):
    s, result, Y, hand = sine_run
    # gyroctl at rtol 1e-9 against the hand loop at 1e-12: the agreement bound of
    # test_simulation (1e-6 of the signal range, there a 30x margin on the global error).
    assert_allclose(result.X, Y[:, :4], rtol=0, atol=1e-6 * np.max(np.abs(Y[:, :4])))
    dK_hand = Y[:, 4:12] - Y[0, 4:12]
    dK = result.K.reshape(-1, 8) - result.K.reshape(-1, 8)[0]
    assert_allclose(dK, dK_hand, rtol=0, atol=1e-6 * np.max(np.abs(dK_hand)))
    # The truth over time is the profile, at every output time.
    assert_allclose(result.omega_z_true, [hand.omega(t) for t in result.t], rtol=1e-14)


def test_constant_rate_model_is_far_from_the_varying_one(sine_run):
    # The comparison above can fail: the same loop at the constant base rate differs
    # by far more than its tolerance.
    s, result, Y, hand = sine_run
    const = simulate(s.with_overrides({"rate": {"profile": "constant"}}), "adaptive")
    assert np.max(np.abs(const.X - Y[:, :4])) > 100 * 1e-6 * np.max(np.abs(Y[:, :4]))


@pytest.mark.parametrize("engine", ["compiled", "interconnect"])
def test_engines_agree_under_a_varying_rate(sine_run, engine):
    s, result, Y, _ = sine_run
    other = simulate(s.with_overrides({"simulation": {"engine": engine}}), "adaptive")
    # The bounds of issue 12: final X within 1e-4 of max|X|, estimates 1e-4 relative.
    assert_allclose(other.X[-1], result.X[-1], rtol=0, atol=1e-4 * np.max(np.abs(result.X)))
    for p in ("omega_z", "wx2", "dxx"):
        assert other.estimates[p][-1] == pytest.approx(result.estimates[p][-1], rel=1e-4)


def test_step_rhs_uses_the_new_rate():
    s = scenario(disturbance=UNDISTURBED, uncertainty=NOMINAL,
                 rate={"profile": "step", "step_to": 130.0, "step_time": 0.001},
                 simulation={"t_final": 2.0})
    loop = build_closed_loop(s, "adaptive")
    q = np.random.default_rng(1).standard_normal(loop.fused.nstates)
    from handwritten import plant_matrix

    for t, omega in ((0.5, 0.1), (1.5, 0.13)):
        params = [p for a, b, p in loop.segments(np.linspace(0, 2, 5)) if a <= t < b][0]
        dq = loop.fused.rhs(t, q, params)
        u = loop.fused.outputs(t, q, params)[[loop.output_names.index(n) for n in ("ux", "uy")]]
        truth = loop.truth.__class__(**{**loop.truth.as_dict(), "omega_z": omega})
        expected = plant_matrix(truth) @ q[:4] + np.array([0, u[0], 0, u[1]])
        assert_allclose(dq[:4], expected, rtol=1e-13, atol=1e-12)


def test_identification_metrics_use_the_truth_at_each_time():
    s = scenario(disturbance=UNDISTURBED, uncertainty=NOMINAL,
                 rate={"profile": "step", "step_to": 110.0, "step_time": 0.001},
                 simulation={"t_final": 2.0})
    r = simulate(s, "adaptive")
    m = gyroctl.run_metrics(r, window=(0.0, 2.0))
    assert r.omega_z_true[-1] == pytest.approx(0.11)
    assert m.final_error["omega_z"] == pytest.approx(r.estimates["omega_z"][-1] - 0.11)
    assert r.estimate_history().relative_errors()["omega_z"] == pytest.approx(
        abs(r.estimates["omega_z"][-1] - 0.11) / 0.11)
    assert r.summary()["omega_z_true_final"] == pytest.approx(0.11)
    tracking = r.summary()["rate_tracking"]
    expected = gyroctl.metrics.rate_tracking_error(r.t, r.estimates["omega_z"],
                                                   r.omega_z_true, (1.0, 2.0))
    assert tracking["rms"] == expected.rms and tracking["peak"] == expected.peak
    assert simulate(s.with_overrides({"rate": {"profile": "constant"}}),
                    "adaptive").summary()["rate_tracking"] is None
    # K* follows the rate: the Coriolis entries move by -2 and +2 per unit of rate.
    dK = r.K_star_history[-1] - r.K_star
    assert_allclose(dK, [[0, 0, 0, -0.02], [0, 0.02, 0, 0]], atol=1e-12)


# The sine by default; the step and the table (each a whole simulate, ~8 s) with -m slow.
@pytest.mark.parametrize("profile", ["sine", pytest.param("step", marks=pytest.mark.slow),
                                     pytest.param("table", marks=pytest.mark.slow)])
def test_simulate_cli_writes_the_truth_and_the_figure(capsys, write_config, tmp_path,
                                                       profile):
    from gyroctl.cli import EXIT_OK, main

    (tmp_path / "motion.csv").write_text("0,100\n0.001,120\n0.002,90\n", encoding="utf-8")
    rate = {"sine": 'profile = "sine"\namplitude = 20.0\nfrequency = 50.0\n',
            "step": 'profile = "step"\nstep_to = 120.0\nstep_time = 0.001\n',
            "table": 'profile = "table"\nfile = "motion.csv"\n'}[profile]
    path = write_config(f"[rate]\n{rate}[simulation]\nt_final = 2.0\n")
    out = tmp_path / "run"
    code = main(["simulate", "--preset", "benchmark", "--config", str(path), "--controller",
                 "all", "--out", str(out)])
    capsys.readouterr()
    assert code == EXIT_OK
    for law in gyroctl.controller_names():
        data = np.load(out / f"{law}.npz")
        t = data["t"]
        expected = {  # the profiles by hand, non-dimensional (t in units of 1/w0)
            "sine": 0.1 + 0.02 * np.sin(2 * np.pi * 50 * t / W0),
            "step": np.where(t >= 1.0, 0.12, 0.1),
            "table": np.interp(t, [0.0, 1.0, 2.0], [0.1, 0.12, 0.09]),
        }[profile]
        assert_allclose(data["omega_z_true"], expected, rtol=1e-13)
        assert (out / f"{law}_omega_z.png").stat().st_size > 0


# ----------------------------------------------------------------------- sensing noise


def test_the_controller_sees_the_measured_state():
    s = scenario(disturbance=UNDISTURBED, uncertainty=NOMINAL,
                 sensing={"position_noise": 0.05, "velocity_noise": 0.1, "sample_time": 0.1,
                          "seed": 3}, simulation={"t_final": 1.0})
    loop = build_closed_loop(s, "adaptive")
    law = loop.blocks[-1]
    assert law.inputs[:4] == ("x_meas", "x_dot_meas", "y_meas", "y_dot_meas")
    q = np.random.default_rng(0).standard_normal(loop.fused.nstates)
    t, k = 0.55, 5
    params = {"hold_index": None, "noise_index": k}
    n = loop.noise.values[k]
    dq = loop.fused.rhs(t, q, params)
    # The law's derivative at the measured state; the plant's at the true one.
    expected_law = law.update(t, q[8:], np.concatenate([q[:4] + n, q[4:8]]), {})
    assert_allclose(dq[8:], expected_law, rtol=1e-14)
    r = simulate(s, "adaptive")
    # A sample boundary ends a solver segment: the value recorded there is the ending
    # sample's (as for the held disturbance), so t in (0.1 k, 0.1 (k + 1)] has sample k.
    k = np.maximum(np.ceil(np.round(r.t / 0.1, 9)) - 1, 0).astype(int)
    assert_allclose(r["x_meas"] - r["x"], loop.noise.values[k, 0], rtol=0, atol=1e-15)
    assert np.std(loop.noise.values[:, 0]) == pytest.approx(0.05, rel=0.25)  # 10 draws


def test_sensing_noise_is_seeded_and_changes_the_run():
    base = scenario(disturbance=UNDISTURBED, uncertainty=NOMINAL, simulation={"t_final": 1.0})
    noisy = base.with_overrides({"sensing": {"position_noise": 0.01, "seed": 4}})
    a, b = simulate(noisy, "sliding"), simulate(noisy, "sliding")
    assert_array_equal(a.X, b.X)
    assert np.max(np.abs(a.X - simulate(base, "sliding").X)) > 1e-6


def test_sensing_noise_runs_on_the_fused_engine_with_a_note(monkeypatch):
    from gyroctl import compiled

    monkeypatch.setattr(compiled, "_NOTED", set())  # the note is given once a process
    s = scenario(disturbance=UNDISTURBED, uncertainty=NOMINAL,
                 sensing={"position_noise": 0.01}, simulation={"t_final": 0.5,
                                                               "engine": "compiled"})
    from gyroctl.compiled import NotCompiledWarning

    with pytest.warns(NotCompiledWarning, match="sensing"):
        loop = build_closed_loop(s, "adaptive")
    assert loop.engine == "fused"


# --------------------------------------------------------------- sampled controller


def _sampled_errors(s, law, sample_times):
    cont = simulate(s, law)
    scale = np.max(np.abs(cont.X))
    return np.array([np.max(np.abs(simulate(
        s.with_overrides({"controller": {"sample_time": Ts}}), law).X - cont.X)) / scale
        for Ts in sample_times])


@pytest.mark.parametrize(("law", "settings"), [
    ("adaptive", MODERATE_ADAPTIVE),
    # The composite default gamma = 1 adapts its prediction error at gamma M = 100,
    # which forward Euler at these Ts does not keep stable; the presets' gamma = 0.03.
    ("composite", {**MODERATE_ADAPTIVE, "gamma": 0.03}),
])
def test_sampled_law_converges_to_the_continuous_one(law, settings):
    # Forward Euler with a zero-order hold is first order: halving Ts halves the
    # error. Measured ratios 2.03-2.2 (adaptive, T = 2); [1.7, 2.5] brackets the
    # asymptote 2 with that spread, while a zeroth-order (non-convergent) or wrong
    # discretisation gives ratios near 1.
    s = scenario(**{law: settings}, disturbance=UNDISTURBED, uncertainty=NOMINAL,
                 simulation={"t_final": 2.0, **TIGHT})
    errors = _sampled_errors(s, law, (2e-3, 1e-3, 5e-4))
    ratios = errors[:-1] / errors[1:]
    assert np.all((ratios > 1.7) & (ratios < 2.5)), (errors, ratios)
    assert errors[-1] < 0.05


def test_sampled_sliding_law_converges():
    # The sliding loop's transient is fast (u peaks near 900 at t = 0.08): its
    # asymptotic range starts below Ts = 1e-3; quartering Ts there quarters the error
    # (measured 4.57 and 4.14; [3.4, 5] brackets the asymptote 4).
    s = scenario(sliding=MODERATE_SLIDING, disturbance=UNDISTURBED, uncertainty=NOMINAL,
                 simulation={"t_final": 0.2, **TIGHT})
    errors = _sampled_errors(s, "sliding", (1e-3, 2.5e-4, 6.25e-5))
    ratios = errors[:-1] / errors[1:]
    assert np.all((ratios > 3.4) & (ratios < 5.0)), (errors, ratios)


def test_sampled_control_is_held_between_samples():
    s = scenario(adaptive=MODERATE_ADAPTIVE, disturbance=UNDISTURBED, uncertainty=NOMINAL,
                 controller={"sample_time": 0.01}, simulation={"t_final": 0.2,
                                                               "n_points": 201})
    r = simulate(s, "adaptive")
    # A sample time ends a segment and records the ending sample's output (as a
    # hold boundary does): t in (0.01 k, 0.01 (k + 1)] has sample k.
    k = np.maximum(np.ceil(np.round(r.t / 0.01, 9)) - 1, 0).astype(int)
    for j in np.unique(k)[:-1]:
        u = r.u[k == j]
        assert np.all(u == u[0])
    assert len(np.unique(r.u[:, 0])) >= 19  # one value per sample


def test_exact_and_solver_propagation_agree():
    from gyroctl.sampled import run_sampled

    s = scenario(adaptive=MODERATE_ADAPTIVE, uncertainty=NOMINAL,
                 controller={"sample_time": 0.003},
                 simulation={"t_final": 1.0, "rtol": 1e-10, "atol": 1e-13})
    a = run_sampled(build_closed_loop(s, "adaptive"), exact=True)
    b = run_sampled(build_closed_loop(s, "adaptive"), exact=False)
    # The matrix exponential is exact; the solver's global error at rtol 1e-10 was
    # 3.5e-7 of max|X| over 2 time units (benchmark-identify); 1e-5 leaves a margin.
    assert_allclose(a.X, b.X, rtol=0, atol=1e-5 * np.max(np.abs(a.X)))


@pytest.mark.slow  # the sampled loop of each law (compiled on an empty cache): ~10 s
def test_compiled_law_kernels_in_the_sampled_loop():
    s = scenario(adaptive=MODERATE_ADAPTIVE, uncertainty=NOMINAL,
                 controller={"sample_time": 0.005}, simulation={"t_final": 1.0})
    a = simulate(s, "adaptive")
    b = simulate(s.with_overrides({"simulation": {"engine": "compiled"}}), "adaptive")
    # The same equations, compiled: round-off only (the kernels' loops sum in another
    # order than BLAS), amplified along 200 samples.
    assert_allclose(b.X, a.X, rtol=0, atol=1e-9 * np.max(np.abs(a.X)))


def test_a_too_slow_controller_diverges_with_a_clear_error():
    s = scenario(adaptive=MODERATE_ADAPTIVE, disturbance=UNDISTURBED, uncertainty=NOMINAL,
                 controller={"sample_time": 0.2}, simulation={"t_final": 50.0})
    with pytest.raises(DivergenceError, match="adaptive"):
        simulate(s, "adaptive")


def test_sample_time_limits():
    with pytest.raises(ParameterError) as info:
        gyroctl.load_scenario("benchmark").with_overrides(
            {"controller": {"sample_time": 1e-6}})
    assert info.value.field == "controller.sample_time"
    with pytest.raises(ParameterError) as info:
        gyroctl.load_scenario("benchmark").with_overrides({"controller": {"sample_time": -1}})
    assert info.value.field == "controller.sample_time"


# ------------------------------------------------------------------ white disturbance


def test_white_disturbance_is_a_held_sequence_of_variance_psd_over_hold():
    d = gyroctl.DisturbanceSettings(kind="white", psd=0.02, hold=0.5, seed=7)
    assert d.matched_sigma == pytest.approx(0.2)
    held = gyroctl.held_disturbance(d, 20000.0)
    # Integrated over each hold, variance psd * hold exactly in distribution; with
    # 40000 intervals x 2 channels the sample variance is within 4 standard errors
    # (sqrt(2 / 80000) = 0.5 %) of it.
    impulses = held.matched * 0.5
    assert np.var(impulses) == pytest.approx(0.02 * 0.5, rel=4 * math.sqrt(2 / 80000))


@pytest.mark.parametrize(("settings", "field"), [
    ({"kind": "pink"}, "disturbance.kind"),
    ({"kind": "held", "psd": 1.0}, "disturbance.psd"),
    ({"kind": "white", "psd": 1.0}, "disturbance.matched_std"),  # the preset's std stays
])
def test_bad_disturbance_kinds_name_the_key(settings, field):
    with pytest.raises((ParameterError, ConfigError)) as info:
        gyroctl.load_scenario("benchmark").with_overrides({"disturbance": settings})
    assert info.value.field == field


def test_metrics_say_they_use_the_true_state():
    s = scenario(disturbance=UNDISTURBED, uncertainty=NOMINAL,
                 sensing={"position_noise": 0.01}, simulation={"t_final": 1.0})
    r = simulate(s, "adaptive")
    m = gyroctl.run_metrics(r, window=(0.0, 1.0))
    assert any("true state" in n for n in m.notes)
    # ... and they are: the tracking error is X - Xm, not the measured one.
    assert m.tracking_rms["x"] == pytest.approx(gyroctl.metrics.rms(
        r.t, r["x"] - r["xm"], (0.0, 1.0)), rel=1e-12)

"""Tests of :mod:`gyroctl.metrics`: the pure functions against analytic facts, then
:func:`~gyroctl.metrics.run_metrics` on a short simulation of the benchmark preset.
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import gyroctl
from gyroctl import ParameterError
from gyroctl.metrics import (
    LowExcitationWarning,
    RunMetrics,
    default_window,
    excitation_eigenvalues,
    excitation_gram,
    peak,
    relative_error,
    rms,
    rms_tracking_error,
    run_metrics,
    settling_time,
    total_variation_rate,
)
from gyroctl.plant import STATE_NAMES

PARAMS = gyroctl.PARAMETER_NAMES
# Trapezoid sums of O(1) terms over a few hundred samples: 1e-12 is far above their
# round-off and far below any wrong formula.
ROUNDOFF = 1e-12
T_FINAL = 1.0  # a whole period of neither reference axis, but both excite on [0, 1]


@pytest.fixture(scope="module")
def result(benchmark) -> gyroctl.SimulationResult:
    return gyroctl.simulate(benchmark, "adaptive", t_final=T_FINAL)


def nonuniform_grid(a: float, b: float, n: int, seed: int = 4) -> np.ndarray:
    """``n`` strictly increasing times from ``a`` to ``b`` with random spacing (seeded)."""
    steps = np.random.default_rng(seed).uniform(0.2, 1.8, n - 1)
    return a + (b - a) * np.concatenate([[0.0], np.cumsum(steps) / steps.sum()])


# ------------------------------------------------------------------------ rms


def test_rms_of_sin_over_whole_periods_is_exact():
    # The trapezoid rule is exact over a period for trigonometric polynomials of degree
    # below the number of intervals; sin^2 = (1 - cos 2t) / 2 has degree 2.
    t = np.linspace(0.0, 6 * np.pi, 301)
    assert_allclose(rms(t, np.sin(t)), 1 / math.sqrt(2), rtol=0, atol=ROUNDOFF)


def test_rms_of_sin_on_a_window_within_the_trapezoid_error():
    # A non-uniform grid and window edges between samples.
    t = nonuniform_grid(0.0, 10.0, 400)
    a, b = 0.3137, 7.1
    h = np.diff(t).max()
    mean_exact = 0.5 - (math.sin(2 * b) - math.sin(2 * a)) / (4 * (b - a))
    # Composite trapezoid on f = sin^2: |error| <= (b - a) h^2 max|f''| / 12 with
    # |f''| = |2 cos 2t| <= 2. Each edge value is sin interpolated linearly (error
    # <= h^2 / 8, so f off by <= 2 h^2 / 8), weighted by at most h: <= h^3 / 4 per edge.
    bound_mean = (h**2 / 6 + h**3 / 2 / (b - a))
    # |sqrt(m) - sqrt(m*)| = |m - m*| / (sqrt(m) + sqrt(m*)) <= |m - m*| / sqrt(m*).
    bound = bound_mean / math.sqrt(mean_exact)
    got = rms(t, np.sin(t), window=(a, b))
    assert abs(got - math.sqrt(mean_exact)) <= bound
    # ...and the bound is tight enough to mean something (h ~ 0.045 here).
    assert bound < 1e-3


def test_rms_columns_are_the_one_dimensional_values():
    t = nonuniform_grid(0.0, 3.0, 50)
    y = np.column_stack([np.sin(t), t**2, np.full_like(t, -2.0)])
    both = rms(t, y, window=(0.5, 2.5))
    # Equal up to the order of summation of 2-D and 1-D sums.
    assert_allclose(both, [rms(t, y[:, k], window=(0.5, 2.5)) for k in range(3)],
                    rtol=ROUNDOFF, atol=0)
    assert both[2] == 2.0  # a constant's RMS is its magnitude, exactly


def test_edges_between_samples_use_linear_interpolation():
    # On a linear signal the interpolated edge values are exact: the peak is y(b) and
    # the total variation per unit time is the slope, to round-off.
    t = nonuniform_grid(0.0, 1.0, 37)
    y = 3.0 * t - 1.0
    assert_allclose(peak(t, y, window=(0.12345, 0.8765)), 3 * 0.8765 - 1,
                    rtol=0, atol=ROUNDOFF)
    assert_allclose(total_variation_rate(t, y, window=(0.12345, 0.8765)), 3.0,
                    rtol=ROUNDOFF, atol=0)


def test_rms_norm_agrees_with_rms_tracking_error(result):
    # rms_tracking_error averages the n + 1 samples of the default window; the
    # trapezoid weights the two end samples by half: |mean - trapezoid mean| <=
    # 2 max(f) / n for f = ||e||^2 >= 0 (n intervals).
    m = run_metrics(result, window=(0.0, T_FINAL))
    window = default_window(result.t)
    f = np.sum(result.e**2, axis=1)[result.t >= window[0] - 1e-12]
    n = f.size - 1
    ours = rms(result.t, np.linalg.norm(result.e, axis=1), window)
    theirs = rms_tracking_error(result.t, result.e)
    assert abs(ours**2 - theirs**2) <= 2 * f.max() / n
    assert_allclose(m.tracking_rms["norm"],
                    rms(result.t, np.linalg.norm(result.e, axis=1), (0.0, T_FINAL)),
                    rtol=ROUNDOFF, atol=0)  # up to the order of summation


# ----------------------------------------------------------------- settling


@pytest.mark.parametrize("band", [0.01, 0.05])
def test_exponential_settles_at_log_one_over_band(band):
    # |y - 1| / 1 = exp(-t) <= band from t = ln(1/band) on: the first sample at or
    # after it, so within one grid step h of the exact time.
    t = np.linspace(0.0, 10.0, 2001)
    h = t[1] - t[0]
    got = settling_time(t, 1.0 + np.exp(-t), 1.0, band * 1.0)
    assert math.log(1 / band) <= got < math.log(1 / band) + h


def test_settling_from_below_and_relative_to_the_truth():
    t = np.linspace(0.0, 10.0, 2001)
    truth = -4.0  # the band is band * |truth|, also for a negative truth
    got = settling_time(t, truth * (1 - np.exp(-2 * t)), truth, 0.05 * abs(truth))
    assert math.log(20) / 2 <= got < math.log(20) / 2 + (t[1] - t[0])


def test_settling_must_stay_to_the_end():
    t = np.arange(6.0)
    # inside, outside, inside...: settles after the last excursion
    assert settling_time(t, [1, 1, 3, 1, 1, 1], 1.0, 0.5) == 3.0
    assert settling_time(t, [1, 1, 1, 1, 1, 1], 1.0, 0.5) == 0.0
    assert settling_time(t, [1, 1, 1, 1, 1, 3], 1.0, 0.5) is None
    assert settling_time(t, [3, 3, 3, 3, 3, 1], 1.0, 0.5) == 5.0
    assert settling_time(t, [1, 1, 1.5, 1, 1, 1], 1.0, 0.5) == 0.0  # the band is closed


def test_relative_error():
    assert relative_error(1.5, -2.0) == 1.75
    assert relative_error(0.3, 0.0) is None


# ------------------------------------------------------------- total variation


@pytest.mark.parametrize("periods", [1, 3])
def test_total_variation_of_sin_is_four_per_period(periods):
    # 100 intervals per quarter period put samples on every extremum, where the
    # sampled total variation equals the continuous one (4 per period).
    t = np.linspace(0.0, 2 * np.pi * periods, 400 * periods + 1)
    duration = 2 * np.pi * periods
    assert_allclose(total_variation_rate(t, np.sin(t)) * duration, 4 * periods,
                    rtol=0, atol=ROUNDOFF * periods)


def test_total_variation_of_sin_off_the_extrema():
    # Samples straddling an extremum lose at most 2 (1 - cos(h / 2)) <= h^2 / 4 of it;
    # 2 extrema per period.
    t = nonuniform_grid(0.0, 4 * np.pi, 333)
    h = np.diff(t).max()
    tv = total_variation_rate(t, np.sin(t)) * 4 * np.pi
    assert 8 - 4 * h**2 / 4 <= tv <= 8 + ROUNDOFF


def test_total_variation_per_column():
    t = np.linspace(0.0, 1.0, 11)
    y = np.column_stack([np.where(np.arange(11) % 2, 1.0, -1.0), np.zeros(11)])
    assert_array_equal(total_variation_rate(t, y), [20.0, 0.0])  # 10 jumps of 2 in 1


# --------------------------------------------------------------- excitation


def test_gram_of_harmonic_regressor():
    # Over a period the cross products integrate to 0 and the squares to half their
    # amplitude squared: G = diag(1/2, 1/2, 1/2, 2), exact (trigonometric degree 4 <
    # 400 intervals, see test_rms_of_sin_over_whole_periods_is_exact).
    t = np.linspace(0.0, 2 * np.pi, 401)
    X = np.column_stack([np.sin(t), np.cos(t), np.sin(2 * t), 2 * np.cos(2 * t)])
    assert_allclose(excitation_gram(t, X), np.diag([0.5, 0.5, 0.5, 2.0]), rtol=0,
                    atol=ROUNDOFF)
    assert_allclose(excitation_eigenvalues(t, X), [0.5, 0.5, 0.5, 2.0], rtol=0,
                    atol=ROUNDOFF)


def test_gram_of_constant_and_zero_regressors():
    t = np.linspace(0.0, 1.0, 11)
    c = np.array([1.0, 2.0, -1.0, 0.5])
    # X X^T = c c^T: rank one, its nonzero eigenvalue |c|^2.
    assert_allclose(excitation_eigenvalues(t, np.tile(c, (11, 1))), [0, 0, 0, c @ c],
                    rtol=0, atol=ROUNDOFF)
    assert_array_equal(excitation_eigenvalues(t, np.zeros((11, 4))), np.zeros(4))


# ---------------------------------------------------------------- run_metrics


def test_run_metrics_of_a_short_simulation(result):
    window = (0.0, T_FINAL)
    with warnings.catch_warnings():
        warnings.simplefilter("error", LowExcitationWarning)  # tracking excites [0, 1]
        m = run_metrics(result, window=window)
    assert isinstance(m, RunMetrics)
    assert m.controller == "adaptive" and m.window == window and m.bands == (0.01, 0.05)
    t, e, u = result.t, result.e, result.u
    # The fields are the pure functions applied to the result's arrays (up to the
    # order of summation of 2-D and 1-D sums; maxima are exact).
    def same(a, b):
        assert_allclose(a, b, rtol=ROUNDOFF, atol=0)

    for k, name in enumerate(gyroctl.STATE_NAMES):
        same(m.tracking_rms[name], rms(t, e[:, k], window))
        assert m.tracking_max[name] == peak(t, e[:, k], window)
    for k, name in enumerate(gyroctl.INPUT_NAMES):
        same(m.control_rms[name], rms(t, u[:, k], window))
        same(m.chattering[name], total_variation_rate(t, u[:, k], window))
    assert m.control_peak["norm"] == peak(t, np.linalg.norm(u, axis=1), window)
    eig = excitation_eigenvalues(t, result.X, window)
    assert (m.excitation_min, m.excitation_max) == (eig[0], eig[-1])
    assert m.excitation_ratio == eig[0] / eig[-1] and not m.low_excitation
    truth = result.truth.as_dict()
    summary = result.summary()["relative_estimate_error"]
    for p in PARAMS:
        assert m.final_error[p] == result.estimates[p][-1] - truth[p]
        assert m.final_relative_error[p] == summary[p]
        for band in m.bands:
            ts = m.settling_time[band][p]
            inside = np.abs(result.estimates[p] - truth[p]) <= band * abs(truth[p])
            if ts is None:
                assert not inside[-1]
            else:  # inside from ts on, and ts is the first such sample
                k = int(np.searchsorted(t, ts))
                assert t[k] == ts and inside[k:].all() and (k == 0 or not inside[k - 1])


def test_default_window_is_the_last_tenth(result):
    with pytest.warns(LowExcitationWarning):  # 0.1 time units: under a period
        m = run_metrics(result)
    assert default_window(result.t) == (0.9, 1.0)
    assert m.window[0] in result.t and m.window[1] == 1.0  # snapped onto a sample
    assert_allclose(m.window, (0.9, 1.0), rtol=0, atol=ROUNDOFF)
    assert m.low_excitation


def test_to_dict_is_json_and_flat_is_ordered(result):
    m = run_metrics(result, window=(0.0, T_FINAL))
    d = json.loads(json.dumps(m.to_dict(), allow_nan=False))
    assert d["excitation"]["low"] is False
    assert d["settling_time"]["0.01"]["omega_z"] == m.settling_time[0.01]["omega_z"]
    row = m.flat()
    expected = ["controller"]
    expected += [f"rms_e_{s}" for s in (*gyroctl.STATE_NAMES, "norm")]
    expected += [f"max_e_{s}" for s in (*gyroctl.STATE_NAMES, "norm")]
    expected += [f"rms_u_{s}" for s in ("ux", "uy", "norm")]
    expected += [f"peak_u_{s}" for s in ("ux", "uy", "norm")]
    expected += ["tv_rate_ux", "tv_rate_uy", "excitation_min", "excitation_max",
                 "excitation_ratio", "low_excitation"]
    for p in PARAMS:
        expected += [f"final_rel_err_{p}", f"final_err_{p}", f"settle_1pct_{p}",
                     f"settle_5pct_{p}"]
    assert list(row) == expected
    assert all(v is None or isinstance(v, (str, bool, float)) for v in row.values())
    assert row == run_metrics(result, window=(0.0, T_FINAL)).flat()  # deterministic


@pytest.mark.parametrize("X", [np.ones, np.zeros], ids=["constant", "zero"])
def test_low_excitation_warns_and_flags(result, X):
    poor = result.with_signals(**dict(zip(STATE_NAMES, X(result.X.shape).T, strict=True)))
    with pytest.warns(LowExcitationWarning, match="excites the parameters poorly"):
        m = run_metrics(poor, window=(0.0, T_FINAL))
    assert m.low_excitation and m.excitation_ratio <= ROUNDOFF
    assert m.to_dict()["excitation"]["low"] is True


def test_threshold_zero_never_warns(result):
    poor = result.with_signals(**dict.fromkeys(STATE_NAMES, np.zeros(len(result.t))))
    with warnings.catch_warnings():
        warnings.simplefilter("error", LowExcitationWarning)
        assert not run_metrics(poor, window=(0.0, T_FINAL), excitation_threshold=0.0)\
            .low_excitation


def test_zero_truth_has_no_relative_metrics(result):
    truth = result.truth.replace(dxy=0.0)
    m = run_metrics(dataclasses.replace(result, truth=truth), window=(0.0, T_FINAL))
    assert m.final_relative_error["dxy"] is None
    assert all(m.settling_time[b]["dxy"] is None for b in m.bands)
    assert m.final_error["dxy"] == result.estimates["dxy"][-1]
    assert any(n.startswith("dxy: the truth is 0") for n in m.notes)
    assert m.flat()["settle_1pct_dxy"] is None


# ---------------------------------------------------------------- validation


@pytest.mark.parametrize("window", [(0.5,), (0.6, 0.2), (0.2, 0.2), (-0.5, 0.5),
                                    (0.0, 2.0), (0.0, float("nan")), "ab", 3.0])
def test_bad_window(result, raises_field, window):
    with raises_field(ParameterError, "window"):
        run_metrics(result, window=window)
    with raises_field(ParameterError, "window"):
        rms(result.t, result.e, window=window)


@pytest.mark.parametrize("bands", [(), (0.0,), (1.0,), (0.01, 0.01), "0.01", 0.01])
def test_bad_bands(result, raises_field, bands):
    with raises_field(ParameterError, "bands"):
        run_metrics(result, bands=bands)


@pytest.mark.parametrize("threshold", [-1e-3, 1.5, float("inf")])
def test_bad_threshold(result, raises_field, threshold):
    with raises_field(ParameterError, "excitation_threshold"):
        run_metrics(result, excitation_threshold=threshold)


def test_bad_arrays(raises_field):
    with raises_field(ParameterError, "t"):
        rms([0.0, 1.0, 1.0], [1.0, 2.0, 3.0])
    with raises_field(ParameterError, "t"):
        rms([0.0], [1.0])
    with raises_field(ParameterError, "y"):
        rms([0.0, 1.0], [1.0, 2.0, 3.0])
    with raises_field(ParameterError, "y"):
        peak([0.0, 1.0], [1.0, float("inf")])
    with raises_field(ParameterError, "X"):
        excitation_gram([0.0, 1.0], [1.0, 2.0])
    with raises_field(ParameterError, "tolerance"):
        settling_time([0.0, 1.0], [1.0, 2.0], 1.0, -0.1)
    with raises_field(ParameterError, "fraction"):
        default_window([0.0, 1.0], 0.0)

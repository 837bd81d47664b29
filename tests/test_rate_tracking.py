"""Rate-tracking metrics (gyroctl.metrics.rate_tracking_error) on known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gyroctl import ParameterError
from gyroctl.metrics import RateTracking, correlation_delay, rate_tracking_error

DT = 0.01
# Parabolic interpolation of a sampled cosine peak errs by O((w dt)^2) samples
# (~1e-4 sample at w dt = 0.01); the resampling is exact on a uniform grid.
DELAY_ATOL = 1e-3 * DT


@pytest.mark.parametrize("d", [0.0, 0.3, 0.3037, -0.5, 2.0])
def test_sine_and_its_delayed_copy(d):
    t = np.linspace(0.0, 20 * np.pi, 6284)  # whole periods, dt ~ DT
    res = rate_tracking_error(t, np.sin(t - d), np.sin(t))
    assert isinstance(res, RateTracking)
    assert res.delay == pytest.approx(d, abs=DELAY_ATOL)
    # e = sin(t - d) - sin(t) = -2 sin(d/2) cos(t - d/2): over whole periods rms =
    # sqrt(2) |sin(d/2)|; the trapezoid rule is exact to round-off for it.
    assert res.rms == pytest.approx(math.sqrt(2) * abs(math.sin(d / 2)), rel=1e-6, abs=1e-12)
    assert res.peak == pytest.approx(2 * abs(math.sin(d / 2)), rel=1e-4, abs=1e-12)  # sampled peak


def test_a_delay_is_found_modulo_the_period_nearest_zero():
    t = np.arange(0.0, 20 * np.pi, DT)
    assert correlation_delay(t, np.sin(t - 2 * np.pi - 0.4), np.sin(t)) == pytest.approx(
        0.4, abs=DELAY_ATOL)
    assert correlation_delay(t, np.sin(t - 3.5), np.sin(t)) == pytest.approx(
        3.5 - 2 * np.pi, abs=DELAY_ATOL)


@pytest.mark.parametrize("w", [0.05, 0.5, 2.0, 5.0])
def test_first_order_lag_of_a_sine(w):
    # yhat' = (u - yhat) / tau in steady state: a sine delayed by atan(w tau) / w
    # (-> tau when slow, the ramp's lag), amplitude 1 / sqrt(1 + (w tau)^2).
    tau = 0.2
    t = np.arange(0.0, 8 * np.pi / min(w, 1.0) * 2, DT)
    est = (np.sin(w * t) - w * tau * np.cos(w * t)) / (1 + (w * tau) ** 2)
    assert correlation_delay(t, est, np.sin(w * t)) == pytest.approx(
        math.atan(w * tau) / w, abs=DELAY_ATOL)
    if w == 0.05:
        assert correlation_delay(t, est, np.sin(w * t)) == pytest.approx(tau, rel=1e-3)


@pytest.mark.parametrize("span", [100.0, 300.0])
def test_step_through_a_first_order_lag(span):
    # Its correlation with the step peaks at the median of the impulse response,
    # tau ln 2 (the step's autocorrelation is a tent; the tent's slope balances where
    # half of e^{-s/tau} / tau lies on either side), not at its mean tau (which a
    # slow sine measures, above). The window's finite length biases it towards zero
    # lag by about 1.8 tau / T relative (measured for T = 50 to 300 tau, any dt):
    # hence rtol 2 tau / T. The sampled step takes 1/2 at the step time so that its
    # linear interpolant is centred there (else it leads by dt / 2).
    tau, dt = 1.0, 0.02
    t = np.linspace(0.0, span, int(round(span / dt)) + 1)
    t0 = t[t.size // 2]
    step = np.where(t > t0, 1.0, np.where(t == t0, 0.5, 0.0))
    est = np.where(t >= t0, 1.0 - np.exp(-(t - t0) / tau), 0.0)
    assert correlation_delay(t, est, step) == pytest.approx(tau * math.log(2), rel=2 * tau / span)
    assert correlation_delay(t, step, est) == pytest.approx(-tau * math.log(2), rel=2 * tau / span)


def test_window_and_constants():
    t = np.linspace(0.0, 10.0, 1001)
    truth = np.where(t < 5.0, 0.0, 1.0)
    est = truth + np.where(t < 5.0, 3.0, 0.25)
    res = rate_tracking_error(t, est, truth, window=(6.0, 10.0))
    assert (res.rms, res.peak, res.delay, res.window) == (0.25, 0.25, None, (6.0, 10.0))
    assert res.to_dict() == {"rms": 0.25, "peak": 0.25, "delay": None, "window": [6.0, 10.0]}
    assert rate_tracking_error(t, est, truth).peak == 3.0  # default: the whole record


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"estimate": np.zeros((11, 2))}, "estimate"), ({"truth": np.zeros(10)}, "truth"),
    ({"estimate": np.full(11, np.nan)}, "estimate"), ({"t": np.zeros(11)}, "t"),
    ({"window": (0.0, 5.0)}, "window"),
])
def test_bad_input(kwargs, field):
    args = {"t": np.linspace(0.0, 1.0, 11), "estimate": np.ones(11), "truth": np.ones(11)}
    with pytest.raises(ParameterError) as info:
        rate_tracking_error(**(args | kwargs))
    assert info.value.field == field


def test_delay_agrees_with_the_sine_fit_phase_on_a_noisy_record():
    # Independent of the correlation: the lag implied by a least-squares phase fit.
    rng = np.random.default_rng(42)
    t = np.arange(0.0, 200.0, 0.05)
    w, d = 0.3, 1.7
    est = np.sin(w * (t - d)) + 0.05 * rng.standard_normal(t.size)
    A = np.column_stack([np.sin(w * t), np.cos(w * t)])
    a, b = np.linalg.lstsq(A, est, rcond=None)[0]
    fitted = -math.atan2(b, a) / w
    # noise 0.05 on 4000 samples: phase std ~ 0.05 / sqrt(2000) / w ~ 4e-3 per method
    assert_allclose(correlation_delay(t, est, np.sin(w * t)), fitted, atol=0.03)
    assert_allclose(fitted, d, atol=0.03)

"""Bandwidth analysis against a first-order estimator's exact frequency response."""

from __future__ import annotations

import csv
import io
import json
import math

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from gyroctl import ParameterError
from gyroctl.bandwidth import (
    HALF_POWER,
    bandwidth_hz,
    bandwidth_records,
    frequency_response,
    half_power_bandwidth,
    sinusoid_response,
)
from gyroctl.report.figures import bode_figure
from gyroctl.report.operation import bandwidth_csv

TAU = 1.0 / (2.0 * math.pi)  # corner at 1 cycle per unit of t
# fc itself is measured, and the lowest frequency is fc / 100 (gain 1 - 5e-5).
RATIOS = np.array([0.01, 0.1, 0.3, 0.6, 1.0, 1.5, 3.0])


def _first_order_run(f):
    """yhat' = (u - yhat) / tau, u = sin(2 pi f t), from yhat = 0; sampled after 20 tau."""
    omega = 2 * math.pi * f
    t_start = 20 * TAU  # transient e^{-20} ~ 2e-9
    t_end = t_start + 3 / f
    t = np.linspace(0.0, t_end, int(t_end / min(1 / (200 * f), TAU / 10)) + 1)
    sol = solve_ivp(lambda s, y: (math.sin(omega * s) - y) / TAU, (0.0, t_end), [0.0],
                    t_eval=t, rtol=1e-11, atol=1e-13, method="DOP853")
    return t, sol.y[0], np.sin(omega * t), (t_start, t_end)


@pytest.fixture(scope="module")
def first_order():
    """Measured gains and phases of the first-order estimator at RATIOS * fc."""
    freqs = RATIOS / (2 * math.pi * TAU)
    fits = []
    for f in freqs:
        t, y, u, window = _first_order_run(f)
        fits.append(sinusoid_response(t, y, u, f, window=window))
    return freqs, fits


def test_first_order_gain_and_phase(first_order):
    freqs, fits = first_order
    x = 2 * math.pi * freqs * TAU
    # integration tolerance 1e-11 and the e^{-20} transient: the fits are exact to ~1e-9
    assert_allclose([r.gain for r in fits], 1 / np.sqrt(1 + x**2), rtol=1e-7)
    assert_allclose([r.phase_deg for r in fits], -np.degrees(np.arctan(x)), rtol=0, atol=1e-6)
    assert max(r.output_residual for r in fits) < 1e-7  # a pure sine: residual ~ solver error
    assert max(r.input_residual for r in fits) < 1e-12


def test_first_order_bandwidth(first_order):
    freqs, fits = first_order
    frd = frequency_response(freqs, [r.gain for r in fits], [r.phase_deg for r in fits],
                             name="first-order")
    assert isinstance(frd, control.FrequencyResponseData)
    assert_allclose(frd.omega, 2 * np.pi * freqs, rtol=1e-15)
    x = 2 * math.pi * freqs * TAU
    assert_allclose(np.asarray(frd.frdata).ravel(), 1 / (1 + 1j * x), rtol=1e-6)
    # The reference is the gain at fc / 100, 1 - 5e-5, which moves the -3 dB point to
    # fc sqrt(1.0002) = 1.0001 fc; fc is measured (at -3.0103 dB), so the interpolation
    # to 1.5 fc covers only that 1e-4 offset.
    assert bandwidth_hz(frd) == pytest.approx(1 / (2 * math.pi * TAU), rel=2e-4)
    bw = half_power_bandwidth(frd)
    assert bw.reason is None and bw.reference_frequency_hz == pytest.approx(freqs[0])


def test_bandwidth_interpolation_error_is_bounded_by_the_curvature():
    # Gains exact, frequencies every h = 0.1 decade, none at fc. The gain in dB of a
    # first-order lag has |d2/dL2| = 40 ln(10) x^2 / (1 + x^2)^2 <= 23.1 dB/decade^2
    # and slope 10 dB/decade at fc: linear interpolation misplaces the crossing by at
    # most 23.1 h^2 / 8 / 10 decades (0.29 %), i.e. a relative 10^that - 1 = 0.67 %.
    f = 10.0 ** np.arange(-2.05, 1.0, 0.1)
    got = bandwidth_hz((f, 1 / np.sqrt(1 + f**2)))
    assert abs(math.log10(got)) <= 23.1 * 0.1**2 / 8 / 10
    assert got != 1.0  # between two samples: an interpolated value


def test_bandwidth_not_crossed_and_degenerate():
    bw = half_power_bandwidth(([1.0, 2.0, 4.0], [1.0, 0.9, 0.8]))
    assert bw.hz is None and "beyond the measured range" in bw.reason
    assert half_power_bandwidth(([1.0], [1.0])).hz is None
    assert "zero gain" in half_power_bandwidth(([1.0, 2.0], [0.0, 0.0])).reason
    # relative to the lowest frequency's gain (2 here, not 1); exactly at it: that frequency
    assert bandwidth_hz(([1.0, 2.0, 4.0], [2.0, 2 * HALF_POWER, 0.1])) == pytest.approx(2.0, rel=1e-12)
    assert bandwidth_hz(([1.0, 2.0, 4.0], [2.0, 1.0, 0.5])) < 2.0


def test_sinusoid_response_ignores_offset_and_trend_and_wraps_the_phase():
    t = np.linspace(0.0, 7.0, 3001)
    w = 2 * math.pi * 1.3
    u = 0.2 + np.sin(w * t + 0.4)
    y = 3.0 + 0.1 * t + 0.25 * np.sin(w * t + 0.4 + math.radians(200.0))
    r = sinusoid_response(t, y, u, 1.3)
    assert r.gain == pytest.approx(0.25, rel=1e-12)
    assert r.phase_deg == pytest.approx(-160.0, abs=1e-9)
    assert r.input_amplitude == pytest.approx(1.0, rel=1e-12)
    noisy = y + 0.025 * np.random.default_rng(3).standard_normal(t.size)
    # residual ~ 0.025 / 0.25 = 0.1 of the amplitude
    assert sinusoid_response(t, noisy, u, 1.3).output_residual == pytest.approx(0.1, rel=0.1)


@pytest.mark.parametrize(("args", "field"), [
    ((np.linspace(0, 1, 11), np.ones(11), np.sin(np.linspace(0, 1, 11)), 0.5), "frequency"),
    ((np.linspace(0, 1, 11), np.ones(11), np.ones(11), 2.0), "u"),
    ((np.linspace(0, 1, 11), np.ones(11), np.ones(11), 0.0), "frequency"),
    ((np.linspace(0, 1, 11), np.ones((11, 2)), np.ones(11), 2.0), "y"),
    ((np.linspace(0, 1, 11), np.ones(10), np.ones(11), 2.0), "y"),
])
def test_sinusoid_response_bad_input(args, field):
    with pytest.raises(ParameterError) as info:
        sinusoid_response(*args)
    assert info.value.field == field


@pytest.mark.parametrize(("args", "field"), [
    (([2.0, 1.0], [1, 1], [0, 0]), "frequencies_hz"), (([0.0, 1.0], [1, 1], [0, 0]), "frequencies_hz"),
    (([1.0, 2.0], [1, -1], [0, 0]), "gains"), (([1.0, 2.0], [1], [0, 0]), "gains"),
    (([1.0, 2.0], [1, 1], [0, np.nan]), "phases_deg"),
])
def test_frequency_response_bad_input(args, field):
    with pytest.raises(ParameterError) as info:
        frequency_response(*args)
    assert info.value.field == field


def test_records_and_csv_shape():
    a = frequency_response([0.1, 1.0, 10.0], [1.0, 0.7, 0.1], [-5.0, -45.0, -84.0])
    b = frequency_response([0.1, 1.0], [1.0, 0.9], [0.0, -10.0])
    rec = bandwidth_records({"adaptive": a, "sliding": b})
    assert list(rec) == ["adaptive", "sliding"]
    assert set(rec["adaptive"]) == {"bandwidth_hz", "frequencies_hz", "gain", "phase_deg"}
    assert_allclose(rec["adaptive"]["frequencies_hz"], [0.1, 1.0, 10.0], rtol=1e-15)
    assert_allclose(rec["adaptive"]["phase_deg"], [-5.0, -45.0, -84.0], rtol=1e-12)
    assert rec["sliding"]["bandwidth_hz"] is None
    json.dumps(rec, allow_nan=False)  # JSON-ready
    rows = list(csv.DictReader(io.StringIO(bandwidth_csv({"adaptive": a, "sliding": b}))))
    assert len(rows) == 5 and list(rows[0]) == ["law", "frequency_hz", "gain", "phase_deg",
                                                "bandwidth_hz"]
    assert float(rows[1]["gain"]) == 0.7 and rows[4]["bandwidth_hz"] == ""
    with pytest.raises(ParameterError, match="responses"):
        bandwidth_records({})
    with pytest.raises(ParameterError, match="FrequencyResponseData"):
        bandwidth_records({"x": (1, 2)})


def test_bode_figure(first_order):
    freqs, fits = first_order
    frd = frequency_response(freqs, [r.gain for r in fits], [r.phase_deg for r in fits])
    slow = frequency_response(freqs, [1.0] * freqs.size, [0.0] * freqs.size)
    fig = bode_figure({"first-order": frd, "ideal": slow})
    mag, phase = fig.axes[:2]
    assert "Hz" in phase.get_xlabel() and mag.get_xscale() == "log"
    marks = [ln for ln in mag.get_lines() if ln.get_marker() == "x"]
    assert len(marks) == 1  # only the first-order law crosses -3 dB
    assert_allclose(marks[0].get_xdata(), [bandwidth_hz(frd)], rtol=1e-12)
    with pytest.raises(ParameterError):
        bode_figure({})

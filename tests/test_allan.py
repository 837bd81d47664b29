"""Allan deviation against the analytic sigma(tau) of white noise and random walks.

Tolerances come from the estimator's own confidence: the overlapping ADEV at
averaging factor ``m`` of ``N`` phase points has ``edf`` equivalent degrees of
freedom (Greenhall's formula, ``allantools.edf_greenhall``), and
``edf * sigma_hat^2 / sigma^2`` is chi-square with ``edf`` degrees of freedom. Each
tau is checked against its two-sided 99.99 % interval (fixed seeds, so the test is
deterministic; a wrong formula fails it by far more than the interval).
"""

from __future__ import annotations

import json
import math

import allantools
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.stats import chi2

from gyroctl import ParameterError
from gyroctl.allan import (
    BIAS_INSTABILITY_FACTOR,
    AllanResult,
    allan_deviation,
    arw_to_deg_per_sqrt_h,
    bias_instability,
    flicker_source,
    rate_to_deg_per_h,
)
from gyroctl.report.figures import allan_figure

# alpha of the power-law noise of the rate (freq) data: white FM 0, random-walk FM -2.
WHITE, RANDOM_WALK = 0, -2
P_OUT = 1e-4  # probability of leaving the interval, per tau


def _log_interval(res: AllanResult, alpha: int) -> tuple[np.ndarray, np.ndarray]:
    """Per tau, ``log(sigma_hat / sigma)``'s 99.99 % interval (chi-square, Greenhall edf)."""
    lo, hi = [], []
    for tau in res.tau_s:
        m = int(round(tau * res.sample_rate_hz))
        edf = allantools.edf_greenhall(alpha=alpha, d=2, m=m, N=res.n_samples + 1,
                                       overlapping=True, modified=False)
        lo.append(0.5 * math.log(chi2.ppf(P_OUT / 2, edf) / edf))
        hi.append(0.5 * math.log(chi2.ppf(1 - P_OUT / 2, edf) / edf))
    return np.array(lo), np.array(hi)


def _inside(res: AllanResult, expected: np.ndarray, alpha: int) -> None:
    lo, hi = _log_interval(res, alpha)
    err = np.log(res.adev_rad_s / expected)
    assert np.all((err >= lo) & (err <= hi)), (err, lo, hi)


def test_white_noise_sigma_and_arw():
    s, fs = 2e-3, 1000.0  # rad/s, Hz
    res = allan_deviation(s * np.random.default_rng(11).standard_normal(8192), fs)
    _inside(res, s / np.sqrt(fs * res.tau_s), WHITE)
    # N is a weighted mean of log(sigma sqrt(tau)) over the fitted taus, so it lies
    # within the same weighted mean of those taus' intervals.
    lo, hi = _log_interval(res, WHITE)
    a, b = res.arw_tau_range_s
    sel = (res.tau_s >= a) & (res.tau_s <= b)
    w = 1.0 / res.tau_s[sel]
    err = math.log(res.arw_rad_per_sqrt_s / (s / math.sqrt(fs)))
    assert np.sum(w * lo[sel]) / w.sum() <= err <= np.sum(w * hi[sel]) / w.sum()
    assert sel.sum() >= 3 and a == res.tau_s[0]  # the region starts at the shortest tau
    assert res.tau_s[-1] == 2048 / fs and res.tau_1s_measured and not res.arw_extrapolated
    assert res.minimum_at_end  # white noise only: sigma still falls, B is an upper bound
    assert res.bias_instability_rad_s == res.adev_rad_s[-1] / BIAS_INSTABILITY_FACTOR


def test_arw_is_extrapolated_when_the_record_is_shorter_than_one_second():
    s, fs = 1e-3, 1000.0
    res = allan_deviation(s * np.random.default_rng(3).standard_normal(2000), fs)
    assert res.tau_s[-1] < 1.0 and not res.tau_1s_measured and res.arw_extrapolated
    assert_allclose(res.arw_rad_per_sqrt_s, s / math.sqrt(fs), rtol=0.05)  # ~4 sigma of m=1


def test_rate_random_walk_has_slope_plus_half():
    k, fs = 1e-3, 100.0  # K in rad/s/sqrt(s)
    walk = np.cumsum(np.random.default_rng(5).standard_normal(20000)) * k / np.sqrt(fs)
    res = allan_deviation(walk, fs)
    # the sampled walk's exact AVAR: K^2 tau / 3 plus K^2 / (6 fs^2 tau) from the
    # discrete steps (q^2 (2 m^2 + 1) / (6 m), q = K / sqrt(fs)); -> K sqrt(tau / 3).
    _inside(res, k * np.sqrt(res.tau_s / 3 + 1 / (6 * fs**2 * res.tau_s)), RANDOM_WALK)
    assert res.arw_rad_per_sqrt_s is None and "-1/2" in res.arw_reason
    assert res.tau_at_minimum_s == res.tau_s[0] and not res.minimum_at_end


def test_constant_adds_nothing_and_a_constant_alone_has_no_arw():
    w = 1e-2 * np.random.default_rng(7).standard_normal(4096)
    plain, shifted = allan_deviation(w, 50.0), allan_deviation(0.5 + w, 50.0)
    # ADEV differences averages: a constant cancels; round-off of the phase cumsum
    # (|x| ~ 0.5 * 4096 / 50) is ~1e-13 against sigma ~ 1e-3.
    assert_allclose(shifted.adev_rad_s, plain.adev_rad_s, rtol=1e-8)
    assert_allclose(shifted.arw_rad_per_sqrt_s, plain.arw_rad_per_sqrt_s, rtol=1e-8)
    flat = allan_deviation(np.full(64, 0.3), 10.0)
    assert flat.arw_rad_per_sqrt_s is None and "constant" in flat.arw_reason
    assert flat.to_dict()["arw_deg_per_sqrt_h"] is None


def test_white_plus_random_walk_has_a_flat_minimum():
    s, k, fs = 1e-2, 5.4e-3, 100.0
    rng = np.random.default_rng(9)
    rate = s * rng.standard_normal(65536) + np.cumsum(rng.standard_normal(65536)) * k / 10.0
    res = allan_deviation(rate, fs)
    tau_star = math.sqrt(3.0) * s / (math.sqrt(fs) * k)  # d sigma^2 / d tau = 0
    assert not res.minimum_at_end
    # octave taus: the minimum is on one of the two taus either side of tau_star
    assert tau_star / 2 <= res.tau_at_minimum_s <= 2 * tau_star
    assert res.bias_instability_rad_s == pytest.approx(res.adev_rad_s.min() / 0.66428, rel=1e-4)


def _interior_minimum() -> AllanResult:
    """White noise plus a random walk: the minimum between the ends (no flicker)."""
    rng = np.random.default_rng(9)
    rate = 1e-2 * rng.standard_normal(65536) + np.cumsum(rng.standard_normal(65536)) * 5.4e-4
    res = allan_deviation(rate, 100.0)
    assert not res.minimum_at_end
    return res


def test_bias_instability_comes_only_from_a_flat_of_a_flicker_source():
    # Issue 22: an interior minimum is no bias instability without a flicker source.
    walk = _interior_minimum()
    white = allan_deviation(np.random.default_rng(0).standard_normal(4096), 100.0)
    assert white.minimum_at_end
    for res in (walk, white):
        bi = bias_instability(res, flicker=False)
        assert bi.kind == "upper_bound" and bi.deg_per_h is None
        assert bi.bound_deg_per_h == res.bias_instability_deg_per_h
        assert "no flat" in bi.reason and "upper bound" in bi.reason
        assert ("the largest" in bi.reason) == res.minimum_at_end
    flat = bias_instability(walk, flicker=True)
    assert flat.kind == "flat" and flat.reason is None
    assert flat.deg_per_h == flat.bound_deg_per_h == walk.bias_instability_deg_per_h
    falling = bias_instability(white, flicker=True)  # a flicker source, no flat yet
    assert falling.kind == "upper_bound" and "still falls" in falling.reason
    # Source unknown: the curve alone judges.
    assert bias_instability(walk).kind == "flat"
    assert bias_instability(white).kind == "upper_bound"
    with pytest.raises(ParameterError, match="result"):
        bias_instability(1.0)


def test_flicker_source_is_the_sensing_flicker_corner():
    from gyroctl import load_scenario

    s = load_scenario("benchmark-identify")
    assert not flicker_source(s)
    assert flicker_source(s.with_overrides({"sensing": {
        "position_density": 1e-15, "flicker_corner": 10.0}}))


def test_unit_conversions_against_hand_values():
    assert BIAS_INSTABILITY_FACTOR == pytest.approx(0.664, abs=5e-4)
    # 1 rad/sqrt(s) = (180/pi) deg / (sqrt(h) / 60) = 3437.7467707849 deg/sqrt(h)
    assert arw_to_deg_per_sqrt_h(1.0) == pytest.approx(3437.7467707849, rel=1e-12)
    # 1 deg/h = pi / 180 / 3600 rad/s = 4.84813681109536e-6 rad/s
    assert rate_to_deg_per_h(4.84813681109536e-6) == pytest.approx(1.0, rel=1e-12)
    res = allan_deviation(1e-3 * np.random.default_rng(1).standard_normal(1024), 10.0)
    d = res.to_dict()
    assert d["arw_deg_per_sqrt_h"] == pytest.approx(res.arw_rad_per_sqrt_s * 3437.7467707849)
    assert d["bias_instability_deg_per_h"] == pytest.approx(
        res.bias_instability_rad_s * 206264.80624709636)


def test_json_form():
    res = allan_deviation(1e-3 * np.random.default_rng(2).standard_normal(512), 100.0)
    d = json.loads(res.to_json())
    assert list(d)[:4] == ["tau_s", "adev_rad_s", "arw_deg_per_sqrt_h",
                           "bias_instability_deg_per_h"]
    assert d["tau_s"] == res.tau_s.tolist() and len(d["adev_rad_s"]) == len(d["tau_s"])
    assert d["tau_at_minimum_s"] == res.tau_at_minimum_s


def test_tau_lists():
    rate = np.random.default_rng(4).standard_normal(1000)
    assert_allclose(allan_deviation(rate, 10.0).tau_s, 2.0 ** np.arange(8) / 10)  # m <= 250
    assert_allclose(allan_deviation(rate, 10.0, taus="decade").tau_s,
                    [0.1, 0.2, 0.4, 1.0, 2.0, 4.0, 10.0, 20.0])
    assert allan_deviation(rate, 10.0, taus="all").tau_s.size == 250
    assert_allclose(allan_deviation(rate, 10.0, taus=[0.1, 5.0, 0.51]).tau_s, [0.1, 0.5, 5.0])


@pytest.mark.parametrize(("kwargs", "field", "match"), [
    ({"rate": np.zeros((20, 2))}, "rate", "1-D"),
    ({"rate": np.zeros(15)}, "rate", "at least 16"),
    ({"rate": np.r_[np.zeros(20), np.nan]}, "rate", "finite"),
    ({"rate": "abc"}, "rate", "numeric"),
    ({"sample_rate_hz": 0.0}, "sample_rate_hz", "> 0"),
    ({"sample_rate_hz": math.inf}, "sample_rate_hz", "finite"),
    ({"taus": "weekly"}, "taus", "octave"),
    ({"taus": [0.0]}, "taus", "positive"),
    ({"taus": [100.0]}, "taus", "must lie"),
])
def test_bad_input(kwargs, field, match):
    args = {"rate": np.arange(32.0), "sample_rate_hz": 10.0} | kwargs
    with pytest.raises(ParameterError, match=match) as info:
        allan_deviation(args.pop("rate"), args.pop("sample_rate_hz"), **args)
    assert info.value.field == field


def test_figure():
    rng = np.random.default_rng(6)
    a = allan_deviation(1e-3 * rng.standard_normal(1024), 100.0)
    b = allan_deviation(np.cumsum(rng.standard_normal(1024)), 100.0)
    fig = allan_figure({"adaptive": a, "sliding": b})
    ax = fig.axes[0]
    assert ax.get_xscale() == ax.get_yscale() == "log"
    assert "(s)" in ax.get_xlabel() and "(rad/s)" in ax.get_ylabel()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    # a: curve, ARW line, BI marker; b: curve, BI marker (no -1/2 region)
    assert len(labels) == 5 and "upper bound" in labels[2]
    # With what each minimum is (no flicker source): both markers are upper bounds.
    fig = allan_figure({"a": a, "b": b}, bias={
        "a": bias_instability(a, False), "b": bias_instability(b, False)})
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "upper bound" in labels[2] and "upper bound" in labels[4]
    with pytest.raises(ParameterError, match="results"):
        allan_figure({})
    with pytest.raises(ParameterError, match="AllanResult"):
        allan_figure({"x": 1.0})


def test_the_recorder_gives_the_same_record_in_chunks_as_whole():
    # The trapezoid across chunk edges: the chunked Fisher information equals the whole
    # record's to round-off, and so do the kept rate samples and their mean error.
    from gyroctl.allan import AllanRecorder
    from gyroctl.information import fisher_information

    t = np.linspace(0.0, 60.0, 601)
    X = np.column_stack([np.sin(6.7 * t), 6.7 * np.cos(6.7 * t), np.sin(5.1 * t),
                         5.1 * np.cos(5.1 * t)])
    u, om = np.zeros((601, 2)), 0.1 + 1e-3 * np.random.default_rng(4).standard_normal(601)
    S = np.array([[2.0, 0.5], [0.5, 3.0]])
    whole = AllanRecorder(10.0, 1000.0, 0.1, S, None)
    whole.consume(t, X, u, om)
    parts = AllanRecorder(10.0, 1000.0, 0.1, S, None)
    for a in range(0, 601, 77):
        parts.consume(t[a:a + 77], X[a:a + 77], u[a:a + 77], om[a:a + 77])
    np.testing.assert_allclose(parts.F, whole.F, rtol=1e-12)
    np.testing.assert_allclose(whole.F, fisher_information(t, X, S, (10.0, 60.0)),
                               rtol=1e-12)
    np.testing.assert_array_equal(parts.rate_rad_s(), whole.rate_rad_s())
    assert parts.duration == whole.duration == 50.0


def test_an_infinite_floor_has_no_efficiency():
    from gyroctl.allan import FloorComparison
    from gyroctl.information import THETA_NAMES, ThermalFloor

    floor = ThermalFloor(std=dict.fromkeys(THETA_NAMES, math.inf), duration=10.0, w0=1000.0,
                         truth=dict.fromkeys(THETA_NAMES, 1.0), temperature=300.0)
    c = FloorComparison(1.0, floor, None, "test")
    assert c.efficiency is None and "not excited" in c.efficiency_reason
    assert c.to_dict()["arw_floor_deg_per_sqrt_h"] is None

"""The SI pick-off noise of [sensing] (densities, flicker, ADC): its spectrum and its keys."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_array_equal
from scipy.signal import welch

from gyroctl import ParameterError, load_scenario
from gyroctl.sensing import SensingSettings, flicker_noise, sensing_noise

W0, Q0 = 1000.0, 1e-6
TS = 0.01  # non-dimensional: 10 us, f_s = 100 kHz
FS = W0 / TS  # [Hz]


def _si(settings: SensingSettings, n: int) -> np.ndarray:
    """The noise in SI (m on x, y and m/s on x', y') over n samples."""
    v = sensing_noise(settings, n * settings.sample_time, w0=W0, q0=Q0).values
    return v * np.array([Q0, Q0 * W0, Q0, Q0 * W0])


def test_the_white_densities_have_the_stated_welch_psd():
    dp, dv = 3e-14, 2e-11  # m/sqrt(Hz), m/s/sqrt(Hz)
    n = 2**18
    s = SensingSettings(sample_time=TS, seed=9, position_density=dp, velocity_density=dv)
    # the per-sample variance is density^2 times the bandwidth f_s / 2
    assert math.isclose(s.density_std(W0, Q0)[0] * Q0, dp * math.sqrt(FS / 2), rel_tol=1e-12)
    x = _si(s, n)
    for channel, d in ((0, dp), (1, dv), (2, dp), (3, dv)):
        f, psd = welch(x[:, channel], fs=FS, nperseg=1024)  # one-sided, as the density
        inner = psd[1:-1] / d**2  # DC and Nyquist bins have half the degrees of freedom
        # Each of 8 bands of ~64 bins averages 64 bins x 511 segments of chi^2_2 values,
        # fewer independent ones for the Hann window's correlation of adjacent bins and
        # overlapping segments (~2x): a relative standard error <= 0.9 %; 4 of them 3.5 %.
        bands = np.array([b.mean() for b in np.array_split(inner, 8)])
        assert np.all(np.abs(bands - 1.0) <= 0.035), (channel, bands)
        # the whole band: the sample variance of n values, 4 x sqrt(2 / n) < 1.2 %
        assert abs(inner.mean() - 1.0) <= 0.012, (channel, inner.mean())


def test_the_flicker_part_has_density_level_over_f():
    dp, fc = 1e-13, 200.0  # the flicker density equals the white one at 200 Hz
    n = 2**19  # (the sample limit is 1e6)
    s = SensingSettings(sample_time=TS, seed=3, position_density=dp, flicker_corner=fc)
    x = _si(s, n)[:, 0]
    f, psd = welch(x, fs=FS, nperseg=2**13)  # 12.2 Hz bins
    expected = dp**2 * (1.0 + fc / f[1:])
    ratio = psd[1:] / expected
    # Bins from 24 Hz to 50 kHz in 8 log-spaced bands: each band averages at least 3 bins
    # of 127 periodograms (Welch, Hann, 50 %: ~67 effectively independent chi^2_2
    # values per bin), a relative standard error of at most 6 %; the tolerance is 4 of
    # them, 25 %. The Kasdin generator's spectrum is exactly (qd / pi) / f only well
    # below Nyquist (the factor pi f tau0 / sin(pi f tau0)), where the white part
    # dominates by far (the flicker is 0.8 % of it at 25 kHz), and its first bin holds
    # the window's leakage of the 1/f rise: judged from the second bin on.
    edges = np.geomspace(f[2], f[-1], 9)
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        band = ratio[(f[1:] >= lo) & (f[1:] < hi)]
        assert band.size >= 4
        assert abs(band.mean() - 1.0) <= 0.25, (lo, hi, band.mean())
    # and the 1/f rise itself: 3 to 9 times the white level from 25 to 80 Hz
    low = ratio[(f[1:] > 24) & (f[1:] < 80)]
    assert abs(low.mean() - 1.0) <= 0.25


def test_flicker_is_seeded_and_leaves_numpy_s_global_generator_alone():
    np.random.seed(1)  # noqa: NPY002 - the state the test proves untouched
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    a = flicker_noise(1000, 1.0, seed=5, channel=1)
    assert_array_equal(np.random.get_state()[1], before)  # noqa: NPY002
    assert_array_equal(a, flicker_noise(1000, 1.0, seed=5, channel=1))
    assert not np.array_equal(a, flicker_noise(1000, 1.0, seed=5, channel=2))


def test_the_adc_quantises_and_clips_the_measured_positions():
    s = SensingSettings(sample_time=TS, adc_bits=8, adc_full_scale=2e-6)
    noise = sensing_noise(s, 1.0, w0=W0, q0=Q0)
    step = 2 * 2.0 / 2**8  # 2 full scale / 2^bits, in units of q0
    X = np.array([[0.3, 5.0, -0.77, 1.0], [9.0, 0.0, -9.0, 0.0]])
    got = noise.quantised(X)
    assert_array_equal(got[:, 1::2], X[:, 1::2])  # velocities untouched
    assert np.all(np.abs(got[0, 0::2] - X[0, 0::2]) <= step / 2)
    assert_array_equal(got[0, 0::2] / step, np.rint(got[0, 0::2] / step))
    assert got[1, 0] == 127 * step and got[1, 2] == -128 * step  # the codes' range


def test_no_new_key_changes_the_existing_noise():
    old = SensingSettings(position_noise=0.01, velocity_noise=0.02, seed=4)
    a = sensing_noise(old, 2.0)
    assert a.adc is None
    rng = np.random.default_rng(4).standard_normal((200, 4))
    assert_array_equal(a.values, np.array([0.01, 0.02, 0.01, 0.02]) * rng)


@pytest.mark.parametrize(("overrides", "key"), [
    ({"sensing": {"position_density": -1.0}}, "sensing.position_density"),
    ({"sensing": {"velocity_density": 1e9}}, "sensing.velocity_density"),
    ({"sensing": {"flicker_corner": 10.0}}, "sensing.flicker_corner"),
    ({"sensing": {"adc_bits": 12, "adc_full_scale": 1e-5}}, "sensing.adc_bits"),
    ({"sensing": {"adc_bits": 12}, "controller": {"sample_time": 0.01}},
     "sensing.adc_full_scale"),
    ({"sensing": {"adc_bits": 40, "adc_full_scale": 1e-5}}, "sensing.adc_bits"),
    ({"sensing": {"adc_bits": 2.5}}, "sensing.adc_bits"),
    ({"sensing": {"position_density": 1e-13, "sample_time": 0.02},
      "controller": {"sample_time": 0.01}}, "sensing.sample_time"),
    ({"disturbance": {"temperature": -3.0}}, "disturbance.temperature"),
    ({"disturbance": {"temperature": 1e5}}, "disturbance.temperature"),
    ({"disturbance": {"temperature": "hot"}}, "disturbance.temperature"),
])
def test_a_bad_noise_key_is_refused_naming_it(overrides, key):
    with pytest.raises(ParameterError) as err:
        load_scenario("benchmark", overrides=overrides)
    assert err.value.field == key or str(err.value).startswith(key), str(err.value)

"""The true plant drawn, seeded, within +-fraction of the nominal one."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gyroctl import (
    NondimensionalParameters,
    ParameterError,
    UncertaintySettings,
    draw_true_plant,
)
from gyroctl.uncertainty import UNCERTAIN_PARAMETERS

EPS = np.finfo(float).eps


def ratios(true: NondimensionalParameters, nominal: NondimensionalParameters) -> np.ndarray:
    return np.array([getattr(true, k) / getattr(nominal, k) for k in UNCERTAIN_PARAMETERS])


def test_the_perturbed_coefficients_are_spring_damping_and_coupling():
    assert set(UNCERTAIN_PARAMETERS) == {"dxx", "dyy", "dxy", "wx2", "wy2", "wxy"}


@pytest.mark.parametrize("fraction", [0.1, 0.3])
@pytest.mark.parametrize("seed", range(20))
def test_within_fraction_of_nominal_and_rate_unchanged(preset, fraction, seed):
    nominal = preset.plant.nondimensional()
    true = draw_true_plant(nominal, UncertaintySettings(enabled=True, fraction=fraction,
                                                        seed=seed))
    # Factor 1 + f u with |u| <= 1, then one rounded product: at most a few eps over f.
    assert np.all(np.abs(ratios(true, nominal) - 1.0) <= fraction + 4 * EPS)
    # Every coefficient moves (u = 0 exactly has probability zero).
    assert np.all(ratios(true, nominal) != 1.0)
    # The rate to be measured is never perturbed.
    assert true.omega_z == nominal.omega_z


def test_the_whole_band_is_used(fei2012_plant):
    dev = np.concatenate([
        ratios(draw_true_plant(fei2012_plant, UncertaintySettings(True, 0.1, seed)),
               fei2012_plant) - 1.0
        for seed in range(200)
    ])
    # 1200 uniform draws on [-0.1, 0.1]: the chance that none lands in the outer 5 % of
    # either end is 0.975**1200 ~ 1e-13, so a narrower or one-sided band fails this.
    assert dev.max() > 0.095 and dev.min() < -0.095


def test_same_seed_same_plant_and_different_seed_differs(benchmark_plant):
    a = draw_true_plant(benchmark_plant, UncertaintySettings(True, 0.1, 5))
    b = draw_true_plant(benchmark_plant, UncertaintySettings(True, 0.1, 5))
    c = draw_true_plant(benchmark_plant, UncertaintySettings(True, 0.1, 6))
    assert a == b
    assert a != c
    assert all(getattr(a, k) != getattr(c, k) for k in UNCERTAIN_PARAMETERS)


def test_disabled_or_zero_fraction_returns_the_nominal(fei2012_plant):
    assert draw_true_plant(fei2012_plant, UncertaintySettings(enabled=False)) is fei2012_plant
    assert draw_true_plant(fei2012_plant, UncertaintySettings(True, 0.0, 3)) is fei2012_plant


def test_the_presets_draw_ten_percent(preset):
    u = preset.uncertainty
    assert (u.enabled, u.fraction, u.seed) == (True, 0.1, 2012)
    nominal = preset.plant.nondimensional()
    true = draw_true_plant(nominal, u)
    # As above: the band plus a few eps for the rounded product.
    assert np.all(np.abs(ratios(true, nominal) - 1.0) <= 0.1 + 4 * EPS)
    assert true != nominal


def test_an_invalid_draw_is_reported():
    # Coupling at 0.99 of its bound: +-50 % factors often break positive definiteness.
    nominal = NondimensionalParameters(dxx=0.1, dyy=0.1, dxy=0.0, wx2=1.0, wy2=1.0, wxy=0.99,
                                       omega_z=0.1)
    failures = 0
    for seed in range(40):
        try:
            true = draw_true_plant(nominal, UncertaintySettings(True, 0.5, seed))
        except ParameterError as exc:
            assert exc.field == "plant.wxy"
            failures += 1
        else:
            assert true.wxy**2 < true.wx2 * true.wy2
    assert 0 < failures < 40


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(enabled=1), "uncertainty.enabled"),
        (dict(enabled="yes"), "uncertainty.enabled"),
        (dict(fraction=-0.1), "uncertainty.fraction"),
        (dict(fraction=1.0), "uncertainty.fraction"),
        (dict(fraction=math.nan), "uncertainty.fraction"),
        (dict(fraction="0.1"), "uncertainty.fraction"),
        (dict(seed=1.0), "uncertainty.seed"),
        (dict(seed=False), "uncertainty.seed"),
        (dict(seed=-3), "uncertainty.seed"),
    ],
)
def test_settings_validation(kwargs, field, raises_field):
    with raises_field(ParameterError, field):
        UncertaintySettings(**kwargs)

"""The seeded, zero-order-hold random disturbance of eqs (7)-(8)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from gyroctl import DisturbanceSettings, ParameterError, held_disturbance


def draw(t_final=5.0, **kwargs):
    return held_disturbance(DisturbanceSettings(**kwargs), t_final)


def test_same_seed_gives_the_same_sequence():
    a = draw(matched_std=1.0, unmatched_std=0.5, seed=7)
    b = draw(matched_std=1.0, unmatched_std=0.5, seed=7)
    assert_array_equal(a.matched, b.matched)
    assert_array_equal(a.unmatched, b.unmatched)


def test_different_seeds_differ():
    a = draw(matched_std=1.0, unmatched_std=0.5, seed=7)
    b = draw(matched_std=1.0, unmatched_std=0.5, seed=8)
    assert not np.array_equal(a.matched, b.matched)
    assert not np.array_equal(a.unmatched, b.unmatched)


def test_the_preset_disturbance_is_reproducible(fei2012):
    a = held_disturbance(fei2012.disturbance, fei2012.simulation.t_final)
    b = held_disturbance(fei2012.disturbance, fei2012.simulation.t_final)
    assert_array_equal(a.matched, b.matched)
    assert fei2012.disturbance.seed == 2012


def test_shapes_and_hold_count():
    d = draw(t_final=2.0, matched_std=1.0, hold=0.5)
    assert d.n_holds == 4
    assert d.matched.shape == (4, 2) and d.unmatched.shape == (4, 4)
    # A partial last interval still gets a value.
    assert draw(t_final=2.1, matched_std=1.0, hold=0.5).n_holds == 5
    # The preset: 20 time units held every 0.1.
    assert draw(t_final=20.0, matched_std=1.0, hold=0.1).n_holds == 200


def test_boundaries():
    d = draw(t_final=2.0, matched_std=1.0, hold=0.5)
    assert_array_equal(d.boundaries(2.0), [0.0, 0.5, 1.0, 1.5, 2.0])
    assert_array_equal(d.boundaries(1.2), [0.0, 0.5, 1.0, 1.2])


@pytest.mark.parametrize("hold", [0.1, 0.05, 0.3, 0.7])
def test_zero_order_hold_is_constant_on_each_interval(hold):
    t_final = 200 * hold
    d = draw(t_final=t_final, matched_std=1.0, unmatched_std=2.0, hold=hold, seed=3)
    edges = d.boundaries(t_final)
    assert len(edges) == d.n_holds + 1
    for k, (a, b) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        # From the interval's first instant (the boundary itself) to just before its end.
        t = a + (b - a) * np.array([0.0, 1e-6, 0.25, 0.5, 0.75, 0.999])
        fm, fu = d.values(t)
        assert_array_equal(fm, np.tile(d.matched[k], (6, 1)))
        assert_array_equal(fu, np.tile(d.unmatched[k], (6, 1)))
        assert d.index(a) == k
        assert d.index(0.5 * (a + b)) == k


def test_the_held_signal_changes_only_at_boundaries():
    d = draw(t_final=3.0, matched_std=1.0, hold=0.25, seed=11)
    t = np.linspace(0.0, 3.0, 3001)  # a 1e-3 grid with every boundary on it
    fm, _ = d.values(t)
    jumps = t[1:][np.any(fm[1:] != fm[:-1], axis=1)]
    # The grid hits every boundary 0.25 k; the signal jumps there and nowhere else.
    assert_allclose(jumps, 0.25 * np.arange(1, 12), rtol=0.0, atol=1e-12)


def test_index_is_clamped_to_the_horizon():
    d = draw(t_final=2.0, matched_std=1.0, hold=0.5)
    assert d.index(-0.1) == 0
    assert d.index(2.0) == 3
    assert d.index(10.0) == 3
    fm, _ = d.values(np.array([10.0]))
    assert_array_equal(fm[0], d.matched[-1])


def test_alpha_m_is_the_max_norm():
    d = draw(t_final=10.0, matched_std=1.5, unmatched_std=0.3, hold=0.1, seed=5)
    norms = np.sqrt(d.matched[:, 0] ** 2 + d.matched[:, 1] ** 2)
    # The same Euclidean norms computed another way: agree to a few eps.
    assert_allclose(d.alpha_m, norms.max(), rtol=1e-15)
    assert_allclose(d.alpha_u, np.linalg.norm(d.unmatched, axis=1).max(), rtol=1e-15)
    # The bound holds at every instant of the horizon.
    fm, fu = d.values(np.linspace(0.0, 10.0, 2001))
    assert np.all(np.linalg.norm(fm, axis=1) <= d.alpha_m)
    assert np.all(np.linalg.norm(fu, axis=1) <= d.alpha_u)


def test_unused_channels_are_zero():
    d = draw(matched_std=1.0, unmatched_std=0.0, seed=1)
    assert d.alpha_u == 0.0 and not np.any(d.unmatched)
    d = draw(matched_std=0.0, unmatched_std=1.0, seed=1)
    assert d.alpha_m == 0.0 and not np.any(d.matched)


def test_standard_deviation_rescales_the_same_sequence():
    unit = draw(matched_std=1.0, unmatched_std=1.0, seed=4)
    scaled = draw(matched_std=2.5, unmatched_std=0.5, seed=4)
    # The same draws times a constant: one rounded multiplication.
    assert_allclose(scaled.matched, 2.5 * unit.matched, rtol=1e-15, atol=0.0)
    assert_allclose(scaled.unmatched, 0.5 * unit.unmatched, rtol=1e-15, atol=0.0)


def test_zero_mean_and_the_requested_variance():
    d = draw(t_final=500.0, matched_std=2.0, unmatched_std=1.0, hold=0.01, seed=2012)
    for values, std in ((d.matched, 2.0), (d.unmatched, 1.0)):
        n = values.size
        # 5 standard errors of the sample mean (std / sqrt(n)) and of the sample
        # standard deviation (std / sqrt(2 n)): a correct generator stays inside.
        assert abs(values.mean()) < 5 * std / math.sqrt(n)
        assert abs(values.std() - std) < 5 * std / math.sqrt(2 * n)


def test_active():
    assert not DisturbanceSettings().active
    assert DisturbanceSettings(matched_std=0.1).active
    assert DisturbanceSettings(unmatched_std=0.1).active


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(matched_std=-1.0), "disturbance.matched_std"),
        (dict(matched_std=math.nan), "disturbance.matched_std"),
        (dict(unmatched_std=-0.1), "disturbance.unmatched_std"),
        (dict(hold=0.0), "disturbance.hold"),
        (dict(hold=-0.1), "disturbance.hold"),
        (dict(hold=math.inf), "disturbance.hold"),
        (dict(seed=1.0), "disturbance.seed"),
        (dict(seed=True), "disturbance.seed"),
        (dict(seed=-1), "disturbance.seed"),
        (dict(seed="1"), "disturbance.seed"),
    ],
)
def test_settings_validation(kwargs, field, raises_field):
    with raises_field(ParameterError, field):
        DisturbanceSettings(**kwargs)


def test_numpy_integer_seed_accepted():
    assert DisturbanceSettings(seed=np.int64(3)).seed == 3

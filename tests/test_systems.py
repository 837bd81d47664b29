"""Tests of the subsystems that :mod:`gyroctl.simulation` interconnects.

(Fixtures ``benchmark`` and ``benchmark_plant`` come from conftest.py.)

:mod:`gyroctl.systems` (plant, reference, held disturbance) and the controller
subsystems of :mod:`gyroctl.controllers.adaptive` and :mod:`gyroctl.controllers.sliding`, each evaluated at
fixed points and compared with the equations of docs/paper-notes.md written here.
"""

from __future__ import annotations

import numpy as np
import pytest
from handwritten import estimates_from, plant_matrix, reference_state
from numpy.testing import assert_allclose, assert_array_equal

import gyroctl
from gyroctl.controllers.adaptive import adaptive_block
from gyroctl.controllers.gainlaw import ESTIMATE_NAMES, GAIN_STATE_NAMES
from gyroctl.controllers.sliding import (
    INTEGRAL_STATE_NAMES,
    SURFACE_NAMES,
    sliding_block,
    switching_direction,
)
from gyroctl.errors import DesignError, DivergenceError
from gyroctl.systems import (
    MATCHED_NAMES,
    REFERENCE_NAMES,
    UNMATCHED_NAMES,
    disturbance_block,
    plant_block,
    reference_block,
)

B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
STATES = ["x", "x_dot", "y", "y_dot"]
PARAMS = ("dxx", "dyy", "dxy", "wx2", "wy2", "wxy", "omega_z")
# Round-off of a sum of products is at most (terms) * eps * (|A| |v|), the products of
# magnitudes (Higham, Accuracy and Stability, 3.5); with at most ~10 terms, 1e-13 times
# that magnitude is ample, while any wrong term is larger by many orders.
ROUNDOFF = 1e-13


def assert_roundoff_close(actual, desired, scale) -> None:
    """``|actual - desired| <= ROUNDOFF * scale`` elementwise (``scale`` from magnitude)."""
    err = np.abs(np.asarray(actual) - np.asarray(desired))
    bound = ROUNDOFF * np.asarray(scale)
    assert np.all(err <= bound), f"error {err} exceeds round-off bound {bound}"


def magnitude(*pairs) -> np.ndarray:
    """``sum |A| @ |v|`` over ``(A, v)`` pairs: the scale of the round-off of ``sum A v``."""
    return sum(np.abs(np.asarray(A)) @ np.abs(np.asarray(v)) for A, v in pairs)


RNG_POINTS = np.random.default_rng(20120327)  # fixed points, the same on every run
POINTS = [(float(t), RNG_POINTS.normal(size=4) * [1, 7, 1, 6], RNG_POINTS.normal(size=8))
          for t in (0.0, 0.37, 2.9)]


# --- plant -------------------------------------------------------------------------


def test_plant_signal_names(benchmark_plant):
    sys = plant_block(benchmark_plant).nlsys()
    assert sys.input_labels == ["ux", "uy", *MATCHED_NAMES, *UNMATCHED_NAMES]
    assert sys.state_labels == STATES and sys.output_labels == STATES


@pytest.mark.parametrize("t, x, u", POINTS)
def test_plant_right_hand_side_is_eq5_with_disturbance(benchmark_plant, t, x, u):
    sys = plant_block(benchmark_plant).nlsys()
    A = plant_matrix(benchmark_plant)
    expected = A @ x + B @ (u[0:2] + u[2:4]) + u[4:8]
    scale = magnitude((A, x), (B, np.abs(u[0:2]) + np.abs(u[2:4])), (np.eye(4), u[4:8]))
    assert_roundoff_close(sys.dynamics(t, x, u), expected, scale)
    assert_array_equal(sys.output(t, x, u), x)


def test_plant_raises_divergence_beyond_the_bound(benchmark_plant):
    sys = plant_block(benchmark_plant, divergence_bound=10.0, label="adaptive").nlsys()
    sys.dynamics(0.5, [10.0, -10.0, 0.0, 0.0], np.zeros(8))  # at the bound: still fine
    with pytest.raises(DivergenceError, match="adaptive controller diverged at t = 0.5") as info:
        sys.dynamics(0.5, [0.0, 10.5, 0.0, 0.0], np.zeros(8))
    assert info.value.controller == "adaptive" and info.value.time == 0.5
    with pytest.raises(DivergenceError, match="NaN"):
        sys.dynamics(1.0, [np.nan, 0.0, 0.0, 0.0], np.zeros(8))


# --- reference ----------------------------------------------------------------------


def test_reference_outputs_closed_form_of_eq6(benchmark):
    ref = benchmark.reference
    sys = reference_block(ref, integrated=False).nlsys()
    assert sys.nstates == 0 and sys.ninputs == 0
    assert sys.output_labels == list(REFERENCE_NAMES)
    assert_array_equal(sys.output(0.0, [], []), ref.initial_state())
    for t in (0.0, 0.37, 2.9):
        # one sin or cos times amplitude and frequency: round-off of |Xm| <= 10
        assert_roundoff_close(sys.output(t, [], []), reference_state(ref, t), 10.0)


def test_reference_satisfies_xm_dot_equals_am_xm(benchmark):
    ref = benchmark.reference
    sys = reference_block(ref, integrated=False).nlsys()
    h = 1e-4
    # Central difference: truncation h**2/6 max|Xm'''| <= h**2/6 a w**4, plus the
    # round-off eps max|Xm| / h of the difference quotient.
    a, w = max(ref.x_amplitude, ref.y_amplitude), max(ref.x_frequency, ref.y_frequency)
    tol = h**2 / 6.0 * a * w**4 + np.finfo(float).eps * a * w / h
    for t in (0.1, 1.3):
        derivative = (sys.output(t + h, [], []) - sys.output(t - h, [], [])) / (2.0 * h)
        assert_allclose(derivative, ref.Am @ sys.output(t, [], []), rtol=0, atol=tol)


# --- disturbance --------------------------------------------------------------------


@pytest.fixture(scope="module")
def held():
    settings = gyroctl.DisturbanceSettings(matched_std=1.0, unmatched_std=0.5, hold=0.1, seed=3)
    return gyroctl.held_disturbance(settings, 1.0)


def test_no_disturbance_is_zero():
    sys = disturbance_block(None).nlsys()
    assert sys.output_labels == list(MATCHED_NAMES + UNMATCHED_NAMES) and sys.nstates == 0
    assert_array_equal(sys.output(0.3, [], []), np.zeros(6))


def test_disturbance_is_held_on_each_interval(held):
    sys = disturbance_block(held).nlsys()
    assert held.n_holds == 10
    for k in range(held.n_holds):
        value = np.concatenate([held.matched[k], held.unmatched[k]])
        for t in (k * 0.1, k * 0.1 + 0.03, k * 0.1 + 0.0999):  # interval [k h, (k+1) h)
            assert_array_equal(sys.output(t, [], []), value)
    last = np.concatenate([held.matched[-1], held.unmatched[-1]])
    assert_array_equal(sys.output(1.0, [], []), last)  # the horizon end: last interval
    assert_array_equal(sys.output(1.7, [], []), last)


def test_hold_index_parameter_selects_the_interval(held):
    # A solver segment [k h, (k+1) h] passes hold_index = k so that its right end
    # still sees interval k, not the next one.
    sys = disturbance_block(held).nlsys()
    boundary = 0.3
    assert_array_equal(sys.output(boundary, [], []),
                       np.concatenate([held.matched[3], held.unmatched[3]]))
    assert_array_equal(sys.output(boundary, [], [], params={"hold_index": 2}),
                       np.concatenate([held.matched[2], held.unmatched[2]]))


# --- the controller subsystems wired into the loop ----------------------------------


@pytest.fixture(scope="module")
def adaptive_design(benchmark):
    return gyroctl.design_adaptive_gains(benchmark.reference.Am, B, benchmark.adaptive)


@pytest.fixture(scope="module")
def sliding_design(benchmark):
    return gyroctl.design_sliding_gains(benchmark.reference.Am, B, benchmark.sliding)


def test_adaptive_signal_names(benchmark, adaptive_design):
    sys = adaptive_block(adaptive_design, B, benchmark.reference).nlsys()
    assert sys.input_labels == STATES + list(REFERENCE_NAMES)
    assert sys.state_labels == list(GAIN_STATE_NAMES)
    assert sys.output_labels == ["ux", "uy", *ESTIMATE_NAMES]
    assert list(ESTIMATE_NAMES) == [f"{p}_hat" for p in PARAMS]


@pytest.mark.parametrize("t, x, k", POINTS)
def test_adaptive_controller_is_eqs_12_and_16(benchmark, adaptive_design, t, x, k):
    ref = benchmark.reference
    sys = adaptive_block(adaptive_design, B, ref).nlsys()
    Xm = reference_state(ref, t)
    KT = gyroctl.ideal_gain(benchmark.plant.nondimensional(), ref) + k.reshape(2, 4)
    e, d = x - Xm, adaptive_design
    inputs = np.concatenate([x, Xm])
    # K^T' = -M B^T P e X^T
    G = d.M @ B.T @ d.P
    dK = -np.outer(G @ e, x)
    scale = np.outer(magnitude((G, np.abs(x) + np.abs(Xm))), np.abs(x))
    assert_roundoff_close(sys.dynamics(t, KT.ravel(), inputs), dK.ravel(), scale.ravel())
    # u = K^T X + Kf e, then the estimates of paper-notes section 3
    out = sys.output(t, KT.ravel(), inputs)
    u = KT @ x + d.Kf @ e
    scale = magnitude((KT, x), (d.Kf, np.abs(x) + np.abs(Xm)))
    assert_roundoff_close(out[:2], u, scale)
    # (the estimates add w**2 ~ 45 to entries ~ 1e2: round-off relative to ~1e3)
    assert_roundoff_close(out[2:], estimates_from(KT, ref), 1e3)


def test_adaptive_controller_needs_P(benchmark):
    bad = gyroctl.AdaptiveSettings(Kf=[[100.0, 0, 0, 0], [0, 0, 100.0, 0]])
    design = gyroctl.design_adaptive_gains(benchmark.reference.Am, B, bad)
    assert design.P is None
    with pytest.raises(DesignError, match="Lyapunov"):
        adaptive_block(design, B, benchmark.reference).nlsys()


def test_sliding_signal_names(benchmark, sliding_design):
    sys = sliding_block(sliding_design, B, benchmark.reference).nlsys()
    assert sys.input_labels == STATES + list(REFERENCE_NAMES)
    assert sys.state_labels == list(GAIN_STATE_NAMES + INTEGRAL_STATE_NAMES)
    assert sys.output_labels == ["ux", "uy", *SURFACE_NAMES, *ESTIMATE_NAMES]


@pytest.mark.parametrize("epsilon", [0.01, 0.0])
@pytest.mark.parametrize("t, x, k", POINTS)
def test_sliding_controller_is_eqs_21_24_29_33(benchmark, t, x, k, epsilon):
    ref = benchmark.reference
    settings = gyroctl.SlidingSettings(Ke=benchmark.sliding.Ke, lambda_=benchmark.sliding.lambda_,
                                       rho=[3.0, 7.0], epsilon=epsilon, M=[2.0, 5.0])
    d = gyroctl.design_sliding_gains(ref.Am, B, settings)
    sys = sliding_block(d, B, ref).nlsys()
    Xm = reference_state(ref, t)
    KT = gyroctl.ideal_gain(benchmark.plant.nondimensional(), ref) + k.reshape(2, 4)
    z = k[:2] * 3.0
    e, lam = x - Xm, settings.lambda_
    s = lam @ e - z                                           # eq (21), z = int lam Acl e
    q = np.concatenate([KT.ravel(), z])
    inputs = np.concatenate([x, Xm])
    dK = -settings.M @ B.T @ lam.T @ np.outer(s, x)            # eq (29)
    dz = lam @ (ref.Am + B @ settings.Ke) @ e
    rhs = sys.dynamics(t, q, inputs)
    G = settings.M @ B.T @ lam.T
    s_scale = magnitude((lam, np.abs(x) + np.abs(Xm)), (np.eye(2), z))
    assert_roundoff_close(rhs[:8], dK.ravel(), np.outer(magnitude((G, s_scale)), np.abs(x)).ravel())
    lam_acl_magnitude = np.abs(lam) @ (np.abs(ref.Am) + np.abs(B) @ np.abs(settings.Ke))
    assert_roundoff_close(rhs[8:], dz, magnitude((lam_acl_magnitude, np.abs(x) + np.abs(Xm))))
    # eq (33) (eq 24 for epsilon = 0) with the matrix gain (lambda B)^-1 rho
    W = np.linalg.solve(lam @ B, settings.rho)
    direction = s / (np.linalg.norm(s) + epsilon)
    u = KT @ x + settings.Ke @ e - W @ direction
    out = sys.output(t, q, inputs)
    # the direction's round-off is that of s, divided by |s| + epsilon
    u_scale = magnitude((KT, x), (settings.Ke, np.abs(x) + np.abs(Xm)), (W, np.abs(direction))) \
        + magnitude((W, s_scale)) / (np.linalg.norm(s) + epsilon)
    assert_roundoff_close(out[:2], u, u_scale)
    assert_roundoff_close(out[2:4], s, s_scale)
    assert_roundoff_close(out[4:], estimates_from(KT, ref), 1e3)


def test_discontinuous_switching_is_zero_on_the_surface():
    assert_array_equal(switching_direction(np.zeros(2), 0.0), np.zeros(2))
    assert_allclose(switching_direction(np.array([1e-100, 0.0]), 0.0), [1.0, 0.0])
    assert_allclose(switching_direction(np.array([3.0, 4.0]), 5.0), [0.3, 0.4])


def test_sliding_controller_needs_invertible_lambda_B(benchmark):
    settings = gyroctl.SlidingSettings(Ke=benchmark.sliding.Ke,
                                       lambda_=[[1.0, 0, 0, 0], [0, 0, 1.0, 0]])  # lambda B = 0
    design = gyroctl.design_sliding_gains(benchmark.reference.Am, B, settings)
    with pytest.raises(DesignError, match="singular"):
        sliding_block(design, B, benchmark.reference).nlsys()

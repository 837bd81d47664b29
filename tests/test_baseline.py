"""The least-squares baseline (gyroctl.baseline): exactness, convergence order, closed loop.

Open-loop data are exact: the plant is augmented with the oscillators that generate
its sum-of-sines input, and the samples are ``expm(A dt)**k z0``, so the only error
left in the estimates is the baseline's own (the linear interpolation between
samples) and round-off.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import expm

import gyroctl
from gyroctl import NondimensionalParameters, ParameterError, plant_matrices
from gyroctl.baseline import (
    LeastSquaresEstimate,
    filtered_regression,
    identify_from_result,
    least_squares_identify,
    recursive_least_squares,
)

#: The benchmark plant (paper-notes section 6), used for the open-loop data.
PLANT = NondimensionalParameters(dxx=0.01, dyy=0.01, dxy=0.002, wx2=355.3055555555555,
                                 wy2=532.8888888888889, wxy=70.99444444444444, omega_z=0.1)
TRUTH = np.array([PLANT.as_dict()[k] for k in gyroctl.PARAMETER_NAMES])
#: Input frequencies (rad per time unit) and amplitudes: ux = 50 sin 3t + 30 sin 11t,
#: uy = 40 sin 7t + 60 sin 17t, below, between and near the plant's modes.
FREQS = np.array([3.0, 7.0, 11.0, 17.0])
NOMINAL = {"disturbance": {"matched_std": 0.0}, "uncertainty": {"enabled": False}}


def open_loop(n: int, t_final: float = 10.0):
    """``t, X, u`` of the plant at rest at t = 0 under the sum of sines, sampled exactly."""
    A, B = plant_matrices(PLANT)
    Ao = np.zeros((8, 8))
    for i, w in enumerate(FREQS):
        Ao[2 * i, 2 * i + 1], Ao[2 * i + 1, 2 * i] = w, -w  # (sin, cos) oscillator
    C = np.zeros((2, 8))
    C[0, [0, 4]] = [50.0, 30.0]
    C[1, [2, 6]] = [40.0, 60.0]
    Aa = np.block([[A, B @ C], [np.zeros((8, 4)), Ao]])
    t = np.linspace(0.0, t_final, n)
    E = expm(Aa * (t[1] - t[0]))
    Z = np.empty((n, 12))
    Z[0] = np.concatenate([np.zeros(4), np.tile([0.0, 1.0], 4)])
    for k in range(1, n):
        Z[k] = E @ Z[k - 1]
    return t, Z[:, :4], Z[:, 4:] @ C.T


def fastest_frequency() -> float:
    """The fastest frequency in the open-loop data: the plant's fastest mode (~23.6)."""
    A, _ = plant_matrices(PLANT)
    return float(max(np.abs(np.linalg.eigvals(A)).max(), FREQS.max()))


def relative_error(est: LeastSquaresEstimate) -> np.ndarray:
    return np.abs(est.theta - TRUTH) / np.abs(TRUTH)


# --------------------------------------------------------------------------- filters


def test_filter_is_exact_on_a_ramp():
    # A ramp is exactly piecewise linear, so the FOH discretisation must reproduce
    # H[t] = t - 2/a + (2/a + t) exp(-a t) and s H[t] = H[1] = 1 - (1 + a t) exp(-a t)
    # to round-off, even on a coarse grid (a dt = 0.5).
    a, t = 10.0, np.linspace(0.0, 3.0, 61)
    X = np.column_stack([t, np.ones_like(t), np.zeros_like(t), np.zeros_like(t)])
    Phi, y = filtered_regression(t, X, np.zeros((61, 2)), a)
    e = np.exp(-a * t)
    assert_allclose(Phi[:, 0, 3], t - 2 / a + (2 / a + t) * e, rtol=0, atol=1e-13)  # H[x]
    assert_allclose(Phi[:, 0, 0], 1 - (1 + a * t) * e, rtol=0, atol=1e-13)  # H[x']
    # H[x''] = H[0] = 0: s H[x'] minus the initial-condition term h(t) x'(0) cancels.
    assert_allclose(y[:, 0], 0.0, rtol=0, atol=1e-13)


# --------------------------------------------------------------------------- open loop


def test_open_loop_fine_sampling_recovers_truth():
    # dt = 0.0025 (w dt = 0.06 for the fastest mode). The module notes derive a
    # relative equation error of about (w dt / 2 pi)**4 of the target; parameter i
    # carries a share ||Phi_i theta_i|| / ||y|| of the target, so its relative error is
    # about (w dt / 2 pi)**4 ||y|| / ||Phi_i theta_i||. The constant of that estimate
    # measures 0.2-2.3 here, so the tolerance is 10 times the estimate.
    t, X, u = open_loop(4001)
    est = least_squares_identify(t, X, u)
    Phi, y = filtered_regression(t, X, u)
    share = np.linalg.norm(Phi.reshape(-1, 7) * TRUTH, axis=0) / np.linalg.norm(y)
    tol = 10.0 * (fastest_frequency() * (t[1] - t[0]) / (2 * np.pi)) ** 4 / share
    assert np.all(relative_error(est) <= tol), (relative_error(est), tol)
    assert np.max(relative_error(est)) < 2e-4  # dxy, the smallest term; measured 1.0e-4
    assert est.rank == 7 and est.condition_number < 10  # measured 3.4
    assert set(est.estimates) == set(gyroctl.PARAMETER_NAMES)


def test_error_converges_at_the_predicted_order():
    # Halving dt: with the start-up transient fitted, the error is the interpolation's
    # image remainder, O(dt**4) (measured orders 3.96-4.03 for every parameter);
    # without the fit, the transient kicked by the images switching on, O(dt**2),
    # dominates (measured 1.96). Bands of +-0.3 are far from the other order.
    coarse, fine = (least_squares_identify(*open_loop(n)) for n in (1001, 2001))
    order = np.log2(relative_error(coarse) / relative_error(fine))
    assert np.all((order > 3.7) & (order < 4.3)), order
    coarse, fine = (least_squares_identify(*open_loop(n), fit_transient=False)
                    for n in (2001, 4001))
    order = np.log2(relative_error(coarse).max() / relative_error(fine).max())
    assert 1.7 < order < 2.3, order


# --------------------------------------------------------------------------- closed loop


@pytest.fixture(scope="module")
def closed_loop():
    """The adaptive loop on the nominal benchmark preset, 2 time units (dt = 0.001)."""
    scenario = gyroctl.load_scenario("benchmark").with_overrides(NOMINAL)
    return gyroctl.simulate(scenario, "adaptive", t_final=2.0)


def test_closed_loop_identifies_the_truth(closed_loop):
    # The data here are the solver's (rtol 1e-6), whose error, not the baseline's, sets
    # the floor (next test): measured relative errors omega_z 1.7e-3, stiffness <= 3.3e-6,
    # dxx 0.11, dyy 4e-4, dxy 0.13. The damping terms are ~1e-4 of the stiffness terms
    # in the equation, so they take the solver's 1e-6 amplified ~1e4. Tolerances: 5x.
    est = identify_from_result(closed_loop)
    assert est.window == (0.1, 2.0)  # default skip: 5 % of the horizon
    truth = closed_loop.truth.as_dict()
    err = est.relative_errors(truth)
    assert err["omega_z"] < 1e-2
    assert max(err["wx2"], err["wy2"], err["wxy"]) < 2e-5
    assert max(err["dxx"], err["dyy"], err["dxy"]) < 0.6
    # ... far better than the adaptive law on the same data (omega_z_hat ~ 0.095 at t=2).
    own = abs(closed_loop.estimates["omega_z"][-1] - truth["omega_z"]) / truth["omega_z"]
    assert err["omega_z"] < own / 10


def test_closed_loop_error_is_the_solvers():
    # The same loop integrated at rtol 1e-10: every parameter within 1e-4 (measured
    # max 3.3e-6, on dxy; omega_z 4e-8), so the errors above come from the data.
    scenario = gyroctl.load_scenario("benchmark").with_overrides(
        {**NOMINAL, "simulation": {"rtol": 1e-10, "atol": 1e-13}})
    result = gyroctl.simulate(scenario, "adaptive", t_final=2.0)
    err = identify_from_result(result).relative_errors(result.truth)
    assert max(err.values()) < 1e-4, err
    assert err["omega_z"] < 1e-6


def test_filter_pole_matters_little(closed_loop):
    # The filter acts on both sides of the equation; measured omega_z spread 1.5e-3
    # to 1.7e-3 relative over a = 2 ... 40, all within the test above's 1e-2.
    for a in (2.0, 40.0):
        err = identify_from_result(closed_loop, filter_pole=a).relative_errors(
            closed_loop.truth)
        assert err["omega_z"] < 1e-2


# --------------------------------------------------------------------------- recursive


def _batch_with_prior(t, X, u, window, lam, delta):
    """The minimiser that RLS computes recursively, solved in one go (normal equations)."""
    from gyroctl.baseline import _stacked, _validate

    t, X, u, a = _validate(t, X, u, 10.0, window)
    Phi3, y2 = _stacked(t, X, u, a, True)
    n, rows = len(t), 2 * len(t)
    scale = np.sqrt(np.sum(Phi3**2, axis=(0, 1)) / rows)
    w = lam ** np.arange(n - 1, -1, -1.0)  # weight of each sample at the end
    Ps = Phi3 / scale
    R = np.einsum("k,kri,krj->ij", w, Ps, Ps) + lam**n * delta * rows * np.eye(11)
    r = np.einsum("k,kri,kr->i", w, Ps, y2)
    return (np.linalg.solve(R, r) / scale)[:7]


@pytest.mark.parametrize("lam", [1.0, 0.999])
def test_rls_is_the_recursive_form_of_the_weighted_batch(closed_loop, lam):
    # Two forms of one computation agree to round-off: the covariance recursion
    # starts from P0 = 1 / (delta N) = 1e12 / N, so its round-off is ~1e-16 * 1e6
    # relative to the final estimate (measured 3e-10); tolerance 1e-8.
    r, window, delta = closed_loop, (0.1, 2.0), 1e-12
    rls = recursive_least_squares(r.t, r.X, r.u, window=window, forgetting=lam,
                                  prior_weight=delta)
    assert_allclose(rls.theta[-1], _batch_with_prior(r.t, r.X, r.u, window, lam, delta),
                    rtol=1e-8, atol=0)


def test_rls_converges_to_the_batch_estimate(closed_loop):
    # With forgetting 1, RLS differs from batch only by the prior, whose pull is
    # ~ prior_weight * cond**2 * (largest / smallest scaled coefficient) ~ 1e-7
    # (measured 1.7e-7, on dxy); tolerance 1e-5. It settles on omega_z within 1 %
    # well inside the 2 time units (measured t = 0.6).
    r = closed_loop
    batch = identify_from_result(r)
    rls = recursive_least_squares(r.t, r.X, r.u, window=batch.window)
    assert_allclose(rls.theta[-1], batch.theta, rtol=1e-5, atol=0)
    assert rls.t[0] == batch.window[0] and rls.theta.shape == (batch.n_samples, 7)
    assert rls.final() == {k: float(v[-1]) for k, v in rls.estimates.items()}
    settle = rls.settling_time(r.truth)
    assert settle["omega_z"] is not None and settle["omega_z"] < 1.5
    # theta0 as a mapping (e.g. the nominal plant) is accepted.
    rls0 = recursive_least_squares(r.t, r.X, r.u, window=batch.window, theta0=r.nominal)
    assert_allclose(rls0.theta[-1], batch.theta, rtol=1e-5, atol=0)


# --------------------------------------------------------------------------- validation


@pytest.fixture(scope="module")
def data():
    return open_loop(201, t_final=2.0)


@pytest.mark.parametrize(
    "change, field",
    [
        (lambda t, X, u: (t[:-1], X, u), "X"),  # X does not match t
        (lambda t, X, u: (t, X[:, :3], u), "X"),
        (lambda t, X, u: (t, X, u[:, :1]), "u"),
        (lambda t, X, u: (t, X, u.T), "u"),
        (lambda t, X, u: (t[:, None], X, u), "t"),
        (lambda t, X, u: (t[:5], X[:5], u[:5]), "t"),  # fewer than MIN_SAMPLES
        (lambda t, X, u: (t**2, X, u), "t"),  # not uniform
        (lambda t, X, u: (t[::-1], X, u), "t"),  # decreasing
        (lambda t, X, u: (t, np.where(np.arange(201)[:, None] == 7, np.nan, X), u), "X"),
        (lambda t, X, u: (t, X, np.full_like(u, np.inf)), "u"),
        (lambda t, X, u: (t, np.zeros_like(X), np.zeros_like(u)), "X"),  # rank 4 < 11
    ],
)
def test_bad_data_is_refused_naming_the_argument(data, raises_field, change, field):
    with raises_field(ParameterError, field):
        least_squares_identify(*change(*data))


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"filter_pole": 0.0}, "filter_pole"),
        ({"filter_pole": -10.0}, "filter_pole"),
        ({"filter_pole": float("nan")}, "filter_pole"),
        ({"filter_pole": "10"}, "filter_pole"),
        ({"window": (1.0, 1.0 + 0.05)}, "window"),  # 6 samples < MIN_SAMPLES
        ({"window": (5.0, 9.0)}, "window"),  # outside the data
        ({"window": (1.5, 0.5)}, "window"),
        ({"window": (0.0, float("inf"))}, "window"),
        ({"window": 1.0}, "window"),
    ],
)
def test_bad_options_are_refused_naming_them(data, raises_field, kwargs, field):
    with raises_field(ParameterError, field):
        least_squares_identify(*data, **kwargs)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"forgetting": 0.0}, "forgetting"),
        ({"forgetting": 1.01}, "forgetting"),
        ({"prior_weight": 0.0}, "prior_weight"),
        ({"theta0": [1.0, 2.0]}, "theta0"),
        ({"theta0": {"dxx": 1.0}}, "theta0"),
        ({"filter_pole": -1.0}, "filter_pole"),
    ],
)
def test_bad_rls_options_are_refused_naming_them(data, raises_field, kwargs, field):
    with raises_field(ParameterError, field):
        recursive_least_squares(*data, **kwargs)


def test_identify_from_result_checks_its_arguments(closed_loop, raises_field):
    with raises_field(ParameterError, "result"):
        identify_from_result(object())
    with raises_field(ParameterError, "skip"):
        identify_from_result(closed_loop, skip=-1.0)
    with raises_field(ParameterError, "window"):
        identify_from_result(closed_loop, skip=1.999)  # leaves 2 samples
    with raises_field(ParameterError, "truth"):
        identify_from_result(closed_loop).relative_errors({"dxx": 1.0})
    # window overrides skip
    assert identify_from_result(closed_loop, window=(0.5, 1.5), skip=0.0).window == (0.5, 1.5)

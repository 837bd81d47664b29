"""Fisher information against a closed-form integral and a Monte Carlo of the regression."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gyroctl import PARAMETER_NAMES, ParameterError, simulate
from gyroctl.information import (
    BOUND_NOTE,
    NO_BOUND,
    THETA_NAMES,
    bound_reason,
    cramer_rao_bound,
    efficiency,
    fisher_information,
    regressors,
    run_bound,
)

# The regressors, written out from their definition: j = M s with s = (x, x', y, y').
M_X = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0, 0, 0, -2],
                [0, 0, 0, 0], [0, 0, 0, 0]], float)
M_Y = np.array([[0, 0, 0, 0], [0, 0, 0, 0], [1, 0, 0, 0], [0, 1, 0, 0], [0, 2, 0, 0],
                [0, 0, 1, 0], [0, 0, 0, 1]], float)


def _sinusoids(t, a, w1, b, w2, phase=0.0):
    """x = a sin(w1 t), y = b sin(w2 t + phase), and their derivatives."""
    return np.column_stack([a * np.sin(w1 * t), a * w1 * np.cos(w1 * t),
                            b * np.sin(w2 * t + phase), b * w2 * np.cos(w2 * t + phase)])


def _gram_closed_form(T, a, w1, b, w2, phase):
    """int_0^T s s^T dt for s_i = A_i sin(w_i t + p_i), by the product-to-sum formula."""
    amp = np.array([a, a * w1, b, b * w2])
    w = np.array([w1, w1, w2, w2])
    p = np.array([0.0, math.pi / 2, phase, phase + math.pi / 2])

    def int_cos(c, d):  # int_0^T cos(c t + d) dt
        return T * math.cos(d) if c == 0 else (math.sin(c * T + d) - math.sin(d)) / c

    G = np.empty((4, 4))
    for i in range(4):
        for j in range(4):
            G[i, j] = 0.5 * amp[i] * amp[j] * (int_cos(w[i] - w[j], p[i] - p[j])
                                               - int_cos(w[i] + w[j], p[i] + p[j]))
    return G


def test_theta_names_are_the_parameters():
    assert sorted(THETA_NAMES) == sorted(PARAMETER_NAMES) and len(THETA_NAMES) == 7
    jx, jy = regressors([[1.0, 2.0, 3.0, 4.0]])
    assert_allclose(jx[0], M_X @ [1, 2, 3, 4]) and assert_allclose(jy[0], M_Y @ [1, 2, 3, 4])


def test_fisher_information_matches_the_closed_form_integral():
    a, w1, b, w2, phase, T, S = 1.0, 6.71, 1.2, 5.11, 0.3, 13.7, 0.1  # T: no whole periods
    n = 20001
    t = np.linspace(0.0, T, n)
    F = fisher_information(t, _sinusoids(t, a, w1, b, w2, phase), S)
    G = _gram_closed_form(T, a, w1, b, w2, phase)
    expected = (M_X @ G @ M_X.T + M_Y @ G @ M_Y.T) / S
    # trapezoid error of products of sinusoids up to 2 w_max: relative (2 w h)^2 / 12
    rtol = (2 * max(w1, w2) * T / (n - 1)) ** 2 / 12
    assert_allclose(F, expected, rtol=rtol, atol=rtol * np.abs(expected).max())
    assert_allclose(F, F.T, rtol=0, atol=0)
    assert np.linalg.eigvalsh(F).min() > 0.0


def test_window_is_the_sub_record():
    t = np.linspace(0.0, 10.0, 1001)
    X = _sinusoids(t, 1.0, 3.0, 0.5, 2.0)
    # edges on samples: the same samples, the same trapezoid sum (to round-off)
    assert_allclose(fisher_information(t, X, 2.0, window=(2.0, 7.0)),
                    fisher_information(t[200:701], X[200:701], 2.0), rtol=1e-12, atol=1e-12)


def test_monte_carlo_covariance_of_least_squares_is_the_inverse_information():
    """Least squares on Euler increments of the regression, over seeded realisations.

    For dv = -J theta dt + sqrt(S) dW the least-squares estimate is exactly Gaussian
    with covariance (sum J^T J dt / S)^{-1}: the bound, reached. The trapezoid F of
    the same record differs from that left-point sum by O(dt / T) ~ 1e-3. With R
    realisations each sample variance has relative standard deviation
    sqrt(2 / (R - 1)); 5 of them bound it (seeded, so deterministic).
    """
    theta = np.array([45.0, 0.01, 1.2, 0.002, 0.1, 26.0, 0.01])  # THETA_NAMES order
    S, dt, T, R = 0.1, 0.01, 20.0, 4000
    t = np.arange(0.0, T + dt / 2, dt)
    X = _sinusoids(t, 1.0, 6.71, 1.2, 5.11, 0.3)
    # left point of each step, regressors from M_X, M_Y (independent of the module)
    J = np.vstack([X[:-1] @ M_X.T, X[:-1] @ M_Y.T])  # (2 (n - 1), 7): both channels
    rng = np.random.default_rng(20260101)
    dv = -(J @ theta)[:, None] * dt + math.sqrt(S * dt) * rng.standard_normal((J.shape[0], R))
    est = -np.linalg.solve(J.T @ J * dt, J.T @ dv)  # (7, R)
    cov = np.cov(est)
    bound = np.linalg.inv(fisher_information(t, X, S))
    # unbiased: the mean's standard deviation is the bound's over sqrt(R)
    assert np.all(np.abs(est.mean(axis=1) - theta) <= 5 * np.sqrt(np.diag(bound) / R))
    assert_allclose(np.diag(cov), np.diag(bound), rtol=5 * math.sqrt(2 / (R - 1)) + 2e-3)
    # correlations: the sample correlation's standard deviation is <= 1 / sqrt(R)
    d = np.sqrt(np.diag(cov)), np.sqrt(np.diag(bound))
    assert_allclose(cov / np.outer(d[0], d[0]), bound / np.outer(d[1], d[1]), rtol=0,
                    atol=5 / math.sqrt(R))
    crb = cramer_rao_bound(t, X, S)
    assert list(crb) == list(THETA_NAMES)
    assert_allclose([crb[k] for k in THETA_NAMES], np.sqrt(np.diag(bound)), rtol=1e-6)
    assert_allclose(efficiency(math.sqrt(cov[4, 4]), crb["omega_z"]), 1.0,
                    rtol=5 * math.sqrt(2 / (R - 1)) + 2e-3)


def test_no_excitation_gives_infinite_bounds():
    t = np.linspace(0.0, 5.0, 51)
    assert np.all(fisher_information(t, np.zeros((51, 4)), 1.0) == 0.0)
    assert all(v == math.inf for v in cramer_rao_bound(t, np.zeros((51, 4)), 1.0).values())


def test_partial_excitation_bounds_only_what_is_excited():
    # y = 0 over whole periods of x = sin t: wx2, dxx (j_x) and wxy (j_y) are excited;
    # dxy and omega_z share the regressor x' (times 1 and 2); wy2, dyy see nothing.
    t = np.linspace(0.0, 4 * np.pi, 4001)
    X = np.column_stack([np.sin(t), np.cos(t), 0 * t, 0 * t])
    crb = cramer_rao_bound(t, X, 0.5)
    half_T = 2 * np.pi  # int sin^2 = int cos^2 over two periods
    for name in ("wx2", "dxx", "wxy"):
        assert crb[name] == pytest.approx(math.sqrt(0.5 / half_T), rel=1e-9)
    for name in ("dxy", "omega_z", "wy2", "dyy"):
        assert crb[name] == math.inf


def test_efficiency():
    assert efficiency(2.0, 1.0) == 0.25 and efficiency(1.0, 1.0) == 1.0
    assert efficiency(1.0, 0.0) == 0.0
    for args, field in [((0.0, 1.0), "error_std"), ((-1.0, 1.0), "error_std"),
                        ((math.nan, 1.0), "error_std"), ((1.0, -1.0), "bound_std"),
                        ((1.0, math.inf), "bound_std"), ((1.0, "a"), "bound_std")]:
        with pytest.raises(ParameterError) as info:
            efficiency(*args)
        assert info.value.field == field


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"psd": 0.0}, "psd"), ({"psd": math.nan}, "psd"),
    ({"X": np.zeros((11, 3))}, "X"), ({"X": np.full((11, 4), math.nan)}, "X"),
    ({"X": np.zeros((10, 4))}, "X"), ({"X": np.zeros(11)}, "X"),
    ({"t": np.zeros(11)}, "t"), ({"window": (0.5, 0.2)}, "window"),
    ({"window": (0.0, 2.0)}, "window"),
])
def test_bad_input(kwargs, field):
    args = {"t": np.linspace(0.0, 1.0, 11), "X": np.ones((11, 4)), "psd": 1.0} | kwargs
    with pytest.raises(ParameterError) as info:
        cramer_rao_bound(**args)
    assert info.value.field == field


# ------------------------------------------------------------------ the bound of a run

WHITE = {"disturbance": {"kind": "white", "matched_std": 0.0, "psd": 0.01, "hold": 0.01}}


def test_bound_reason_names_why_a_run_has_no_bound(benchmark):
    assert bound_reason(benchmark) == NO_BOUND["held"]  # the paper's disturbance
    white = benchmark.with_overrides(WHITE)
    assert bound_reason(white) is None
    assert bound_reason(white.with_overrides({"disturbance": {"psd": 0.0}})) == \
        NO_BOUND["undisturbed"]
    assert bound_reason(white.with_overrides({"disturbance": {"unmatched_std": 0.1}})) == \
        NO_BOUND["unmatched"]
    sine = {"rate": {"profile": "sine", "amplitude": 1.0, "frequency": 2.5}}
    assert bound_reason(white.with_overrides(sine)) == NO_BOUND["rate"]
    # sensing noise keeps the (exact-state) bound
    assert bound_reason(white.with_overrides({"sensing": {"position_noise": 1e-3}})) is None


def test_run_bound_is_the_bound_of_the_runs_own_record(benchmark):
    white = benchmark.with_overrides(WHITE)
    result = simulate(white, "adaptive", t_final=0.5)
    bound = run_bound(result)
    assert bound.reason is None and bound.note == BOUND_NOTE and bound.psd == 0.01
    assert bound.std == cramer_rao_bound(result.t, result.X, 0.01)  # the same function
    errors = {p: 2.0 * bound.std[p] for p in THETA_NAMES}
    assert_allclose(list(bound.ratio(errors).values()), 2.0, rtol=1e-15)
    noisy = simulate(white.with_overrides({"sensing": {"velocity_noise": 1e-3}}), "adaptive",
                     t_final=0.2)
    assert not run_bound(noisy).exact_state and "looser" in run_bound(noisy).note
    held = run_bound(simulate(benchmark, "adaptive", t_final=0.2))
    assert (held.std, held.reason, held.ratio({})) == (None, NO_BOUND["held"], {})


def test_least_squares_on_white_noise_runs_attains_about_the_bound(benchmark_plant):
    """The baseline's least squares against the bound, over seeded white-noise runs.

    The free plant (u = 0, ringing from x0: its light damping keeps every parameter
    excited over T = 5) is driven by the disturbance's scheme for white noise, a held
    sequence of variance S / dt, integrated exactly per step (expm), so the record is
    what ``gyroctl.simulate`` would give, in milliseconds for all runs at once. With
    R = 60 runs the sample variance is ``sigma^2 chi^2_59 / 59``: an efficient
    estimator's measured efficiency exceeds 59 / chi^2_59(0.001) = 1.55 with
    probability 1e-3, and filtered least squares (colored equation error after the
    filter) is a little below efficient (0.7-0.9 measured at R = 200): [0.5, 1.55].
    """
    from scipy.linalg import expm
    from scipy.stats import chi2

    from gyroctl.baseline import least_squares_identify
    from gyroctl.plant import plant_matrices

    S, dt, n, R = 0.01, 0.01, 500, 60
    A, B = plant_matrices(benchmark_plant)
    M = np.zeros((6, 6))
    M[:4, :4], M[:4, 4:] = A, B
    E = expm(M * dt)
    rng = np.random.default_rng(11)
    X = np.zeros((n + 1, R, 4))
    X[0] = [1.0, 0.0, 1.2, 0.0]
    for k in range(n):
        w = rng.standard_normal((R, 2)) * math.sqrt(S / dt)
        X[k + 1] = X[k] @ E[:4, :4].T + w @ E[:4, 4:].T
    t = np.arange(n + 1) * dt
    truth = benchmark_plant.as_dict()
    errors, bounds = [], []
    for r in range(R):
        est = least_squares_identify(t, X[:, r], np.zeros((n + 1, 2)))
        errors.append([est.estimates[p] - truth[p] for p in THETA_NAMES])
        bounds.append(list(cramer_rao_bound(t, X[:, r], S).values()))
    std = np.std(errors, axis=0, ddof=1)
    eff = (np.median(bounds, axis=0) / std) ** 2
    upper = (R - 1) / chi2.ppf(0.001, R - 1)
    assert np.all((eff > 0.5) & (eff < upper)), dict(zip(THETA_NAMES, eff.round(3), strict=True))

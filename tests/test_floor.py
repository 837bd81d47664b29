"""The thermomechanical floor (gyroctl.information): validated against an independent estimator.

The floor is the Cramer-Rao bound of the plant's parameters under the force pair of PSD
matrix ``S = 2 k_B T D / (m w0^2 q0^2)`` with the state measured exactly. The check here
does not use the information module to estimate anything: it simulates the driven plant
under the force by the exact (Van Loan) step, estimates the parameters of every one of
many seeded records by generalised least squares on the velocity increments, and compares
the spread of the estimates across the records with the analytic bound. Tolerances are
stated from the sampling error of the compared statistic.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import expm

from gyroctl import GyroParameters, ParameterError, load_scenario
from gyroctl.information import (
    THETA_NAMES,
    cramer_rao_bound,
    fisher_information,
    floor_from_information,
    floor_reason,
    thermal_floor,
)
from gyroctl.plant import NondimensionalParameters, plant_matrices
from gyroctl.thermal import noise_factor, thermal_psd, van_loan

T_KELVIN = 300.0


def _theta(p: NondimensionalParameters) -> np.ndarray:
    return np.array([getattr(p, k) for k in THETA_NAMES])


def _monte_carlo(p: NondimensionalParameters, S: np.ndarray, *, h: float, n_steps: int,
                 runs: int, seed: int):
    """GLS estimates of theta from ``runs`` records of the driven plant under the force.

    The plant ``X' = A X + B u + G f`` is driven open loop by ``u = (a sin 6.71 t,
    b sin 5.11 t)`` (the presets' reference frequencies), held over each half step,
    and the force's increment is the exact Gaussian of covariance ``Q_h`` (Van Loan).
    The estimator integrates the equation exactly over each step: ``v_{k+1} - v_k - h u_k
    = -(int J dt) theta + e_k``, with ``e_k = int f dt ~ N(0, S h)`` independent from step
    to step, solved by GLS with weight ``(S h)^-1``. In ``int J dt`` the velocity columns
    are the position increments (exact) and the position columns the trapezoid; the step's
    noise enters them only at ``O(h^3/2)``, a bias ``~ (h / 2) sqrt(T S) / |x'|`` ~ 1e-6 of
    the spread here.
    """
    A, B = plant_matrices(p)
    half = h / 2  # two exact substeps per regression row (Simpson's rule below)
    M = np.zeros((6, 6))
    M[:4, :4], M[:4, 4:] = A, B
    E = expm(M * half)
    Phi, Gam = E[:4, :4], E[:4, 4:]
    Qc = np.zeros((4, 4))
    Qc[np.ix_([1, 3], [1, 3])] = S
    L = noise_factor(van_loan(A, Qc, half)[1])
    W = np.linalg.inv(S * h)
    rng = np.random.default_rng(seed)
    X = np.zeros((runs, 4))
    lhs = np.zeros((runs, 7, 7))
    rhs = np.zeros((runs, 7))
    record = np.empty((n_steps + 1, 4))  # the first run's state, for its bound
    record[0] = X[0]

    def drive(t):
        return np.array([300.0 * math.sin(6.71 * t), 360.0 * math.sin(5.11 * t)])

    zero = np.zeros(runs)
    for k in range(n_steps):
        t = k * h
        ua, ub = drive(t + half / 2), drive(t + 3 * half / 2)
        Xm = X @ Phi.T + Gam @ ua + rng.standard_normal((runs, 4)) @ L.T
        Xn = Xm @ Phi.T + Gam @ ub + rng.standard_normal((runs, 4)) @ L.T
        # int J dt over the step: int x' dt = x_{k+1} - x_k exactly, int x dt by
        # Simpson's rule on the two substeps (error ~ h^5 of the smooth motion)
        x = h / 6 * (X[:, 0] + 4 * Xm[:, 0] + Xn[:, 0])
        y = h / 6 * (X[:, 2] + 4 * Xm[:, 2] + Xn[:, 2])
        xd, yd = Xn[:, 0] - X[:, 0], Xn[:, 2] - X[:, 2]
        jx = np.stack([x, xd, y, yd, -2 * yd, zero, zero], axis=1)
        jy = np.stack([zero, zero, x, xd, 2 * xd, y, yd], axis=1)
        Z = -np.stack([jx, jy], axis=1)  # (runs, 2, 7)
        Y = (Xn[:, [1, 3]] - X[:, [1, 3]]) - half * (ua + ub)
        ZW = np.einsum("rij,ik->rjk", Z, W)  # Z^T W, (runs, 7, 2)
        lhs += ZW @ Z
        rhs += np.einsum("rjk,rk->rj", ZW, Y)
        X = Xn
        record[k + 1] = X[0]
    estimates = np.linalg.solve(lhs, rhs[:, :, None])[:, :, 0]
    return estimates, np.arange(n_steps + 1) * h, record


@pytest.fixture(scope="module")
def correlated_plant():
    """benchmark-identify's plant with a strong cross damping (correlation 0.9), so the
    full 2 x 2 PSD matters, at 300 K."""
    g = load_scenario("benchmark-identify").plant
    nd = g.nondimensional()
    p = NondimensionalParameters(dxx=nd.dxx, dyy=nd.dyy, dxy=0.9 * nd.dxx, wx2=nd.wx2,
                                 wy2=nd.wy2, wxy=nd.wxy, omega_z=nd.omega_z)
    S = thermal_psd(T_KELVIN, g.m, g.w0, g.q0, p.dxx, p.dyy, p.dxy)
    return g, p, S


def test_the_floor_is_the_spread_of_an_efficient_estimator(correlated_plant):
    g, p, S = correlated_plant
    runs = 1000
    est, t, X0 = _monte_carlo(p, S, h=0.02, n_steps=5000, runs=runs, seed=22)
    spread = est.std(axis=0, ddof=1)
    bound = cramer_rao_bound(t, X0, S)
    # The sample standard deviation of R Gaussian estimates has a relative standard error
    # 1 / sqrt(2 (R - 1)) = 2.2 % at R = 1000; the tolerance is four of them (8.9 %): a
    # change of seed still passes each check with probability 1 - 6e-5. Everything else
    # is far smaller: the step's noise covariance is exact (Van Loan), the estimator's
    # quadrature errs by ~ (w h)^4 / 180 = 1e-6 of the drive, the trapezoid bound differs
    # from a Riemann sum by O(1 / n) = 2e-4, and the records differ from the first one
    # (whose bound is computed) by the force's own motion, ~1e-5 of the drive.
    tolerance = 4.0 / math.sqrt(2 * (runs - 1))
    for k, name in enumerate(THETA_NAMES):
        assert abs(spread[k] / bound[name] - 1.0) < tolerance, (name, spread[k], bound[name])
    # The full matrix matters: the bound of a diagonal S (cross term dropped) misses the
    # spread by more than the tolerance (22 % for wy2 with this seed).
    diag = cramer_rao_bound(t, X0, np.diag(np.diag(S)))
    assert max(abs(spread[k] / diag[n] - 1.0) for k, n in enumerate(THETA_NAMES)) > 2 * tolerance
    # The estimates are centred on the truth (a check of the simulated records): within
    # 1e-5 relative, the estimator's deterministic quadrature error.
    assert_allclose(est.mean(axis=0)[4], p.omega_z, rtol=1e-5)


def test_the_arw_floor_in_si(correlated_plant):
    # N_floor = w0 sigma' sqrt(T / w0): Omega = w0 Omega' rad/s over T / w0 s. The same
    # number from the definition sigma_min(tau) sqrt(tau), tau in s, and independent of
    # the record's length under stationary operation (F grows as T).
    g, p, S = correlated_plant
    t = np.linspace(0.0, 400.0, 40_001)
    X = np.column_stack([np.sin(6.71 * t), 6.71 * np.cos(6.71 * t), 1.2 * np.sin(5.11 * t),
                         6.132 * np.cos(5.11 * t)])
    truth = {k: getattr(p, k) for k in THETA_NAMES}
    whole = thermal_floor(t, X, S, w0=g.w0, truth=truth, temperature=T_KELVIN)
    half = thermal_floor(t, X, S, w0=g.w0, truth=truth, temperature=T_KELVIN,
                         window=(0.0, 200.0))
    sigma = cramer_rao_bound(t, X, S)["omega_z"] * g.w0  # rad/s over 0.4 s
    assert_allclose(whole.arw_floor_rad_per_sqrt_s, sigma * math.sqrt(400.0 / g.w0),
                    rtol=1e-12)
    assert_allclose(whole.arw_floor_deg_per_sqrt_h,
                    whole.arw_floor_rad_per_sqrt_s * 180.0 / math.pi * 60.0, rtol=1e-12)
    # Quasi-periodic record: the half record's information is half, to the few periods'
    # edge effect (1e-3 of 200 units).
    assert_allclose(half.arw_floor_rad_per_sqrt_s, whole.arw_floor_rad_per_sqrt_s, rtol=2e-3)
    assert_allclose(whole.omega_sigma_rad_s([1.0, 4.0]),
                    whole.arw_floor_rad_per_sqrt_s * np.array([1.0, 0.5]), rtol=1e-12)


def test_the_matrix_psd_of_a_scalar_is_the_scalar_bound():
    # Two forms of one computation agree to round-off: S = s I and the scalar s.
    t = np.linspace(0.0, 30.0, 3001)
    X = np.column_stack([np.sin(3 * t), 3 * np.cos(3 * t), np.sin(2 * t + 1),
                         2 * np.cos(2 * t + 1)])
    assert_allclose(fisher_information(t, X, 0.2 * np.eye(2)), fisher_information(t, X, 0.2),
                    rtol=1e-12, atol=1e-12)


def test_a_bad_psd_matrix_is_refused():
    t = np.linspace(0.0, 1.0, 11)
    X = np.ones((11, 4))
    with pytest.raises(ParameterError, match="psd"):
        fisher_information(t, X, np.array([[1.0, 2.0], [2.0, 1.0]]))  # indefinite
    with pytest.raises(ParameterError, match="psd"):
        fisher_information(t, X, np.eye(3))


def test_no_floor_at_zero_kelvin():
    sc = load_scenario("benchmark-identify").with_overrides({"controller": {"sample_time":
                                                                            0.002}})
    assert floor_reason(sc).startswith("n/a: temperature = 0 K")
    assert floor_reason(sc.with_overrides({"disturbance": {"temperature": 300.0}})) is None


def test_floor_from_information_needs_a_duration():
    with pytest.raises(ParameterError, match="duration"):
        floor_from_information(np.eye(7), 0.0, w0=1000.0, truth=dict.fromkeys(THETA_NAMES, 1.0),
                               temperature=300.0)


def test_the_floor_scales_as_the_square_root_of_temperature():
    g = GyroParameters(m=1.8e-7, dxx=1.8e-6, dyy=1.8e-6, dxy=3.6e-7, kxx=63.955, kyy=95.92,
                       kxy=12.779, omega_z=100.0, w0=1000.0, q0=1e-6)
    nd = g.nondimensional()
    t = np.linspace(0.0, 50.0, 5001)
    X = np.column_stack([np.sin(6.71 * t), 6.71 * np.cos(6.71 * t), 1.2 * np.sin(5.11 * t),
                         6.132 * np.cos(5.11 * t)])
    truth = {k: getattr(nd, k) for k in THETA_NAMES}
    f = [thermal_floor(t, X, thermal_psd(T, g.m, g.w0, g.q0, nd.dxx, nd.dyy, nd.dxy), w0=g.w0,
                       truth=truth, temperature=T).arw_floor_deg_per_sqrt_h
         for T in (75.0, 300.0)]
    assert_allclose(f[1] / f[0], 2.0, rtol=1e-12)

"""gyroctl's sampled composite law against a sampled simulation written out by hand.

The hand-written simulation below calls none of gyroctl's kernels: the plant is
integrated between samples by its own matrix exponential (or by ``solve_ivp``), the
control is held over each sample, and the law's states are updated once per sample by
the convention ``composite_loop_step``'s docstring documents, implemented afresh:

* the filtered position ``p_f(t_k)`` is the filter's exact response to the cubic
  Hermite segment through the measured positions with the measured velocities as
  slopes (its weights by ``scipy.integrate.quad``); the filtered velocity is
  ``a (p - p_f)``; the filtered control ``u_f`` steps by the exact zero-order-hold
  response;
* the held control is the law's mean over the hold along the design's closed loop,
  ``u_k = K_k Xb + Kf (Xb - Xmb)``, ``[Xb, Xmb] = H [X_k, Xm_k]`` with
  ``H = (1/Ts) int_0^Ts expm(L s) ds`` (Gauss-Legendre quadrature, not Van Loan's block
  exponential);
* the gradient term ``F = -M B^T P (Xb - Xmb) Xb^T`` is held over the step and the
  prediction term is integrated exactly with ``X_f`` frozen (the linear system of
  ``eps`` and its integral, by one matrix exponential per sample).

A plain forward-Euler digital law (the textbook implementation: ``z_{k+1} = z_k + Ts
f(z_k, X_k)`` with the continuous law's ``f`` and ``u_k = K_k X_k + Kf e_k``) is
written out too: it is the comparison that tells the gains' instability from the
step's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from handwritten import ideal_gain_T, plant_matrix, reference_matrix, reference_state
from scipy.integrate import quad, solve_ivp
from scipy.linalg import expm, solve_continuous_lyapunov

import gyroctl
from gyroctl import DivergenceError
from gyroctl.simulation import build_closed_loop
from gyroctl.studies.datasheet import datasheet_conditions, noise_free

B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
B_PINV = B.T  # (B^T B)^-1 B^T with B^T B = I


class HandDesign:
    """The composite law's numbers, from the scenario's settings (not gyroctl's design).

    ``Kf`` is the one gain gyroctl's design is asked for: a two-input pole placement is
    not unique, so the hand simulation takes gyroctl's ``Kf`` and checks that it places
    the requested poles; ``P`` is solved here.
    """

    def __init__(self, scenario, Kf):
        p = scenario.plant.nondimensional()
        ref = scenario.reference
        settings = scenario.settings("composite")
        self.A = plant_matrix(p)
        self.Am = reference_matrix(ref)
        self.ref = ref
        self.K_star = ideal_gain_T(p, ref)
        self.K0 = scenario.simulation.k0_scale * self.K_star
        self.Kf = np.asarray(Kf, float)
        self.Acl = self.Am + B @ self.Kf
        poles = np.sort(np.linalg.eigvals(self.Acl).real)
        assert np.allclose(poles, np.sort(np.real(settings.poles)), rtol=1e-8), poles
        Q = np.asarray(settings.Q, float)
        # P Acl + Acl^T P = -Q
        self.P = solve_continuous_lyapunov(self.Acl.T, -Q)
        self.M = np.asarray(settings.M, float)
        self.G = self.M @ B.T @ self.P
        self.gamma = float(settings.gamma)
        self.a = float(settings.filter_pole)
        self.x0 = np.asarray(scenario.simulation.x0, float)


def hold_mean_quad(d: HandDesign, Ts: float) -> np.ndarray:
    """``(1/Ts) int_0^Ts expm(L s) ds``, ``L = [[Acl, -B Kf], [0, Am]]``, by quadrature.

    Gauss-Legendre on 12 nodes of ``expm(L s)`` (not Van Loan's block exponential):
    ``|L| Ts < 0.1`` here, so the rule's error, of order ``(|L| Ts)^24 / 24!``, is far
    below round-off.
    """
    L = np.zeros((8, 8))
    L[:4, :4], L[:4, 4:], L[4:, 4:] = d.Acl, -B @ d.Kf, d.Am
    nodes, weights = np.polynomial.legendre.leggauss(12)
    return sum(0.5 * wk * expm(L * Ts * 0.5 * (xk + 1.0)) for xk, wk in zip(nodes, weights, strict=True))


def hermite_quad(a: float, Ts: float) -> np.ndarray:
    """``[w0, Ts v0, w1, Ts v1]``: ``int_0^1 x e^{-x(1-s)} h(s) ds``, ``x = a Ts``."""
    x = a * Ts
    basis = (lambda s: 2 * s**3 - 3 * s**2 + 1, lambda s: (s**3 - 2 * s**2 + s) * Ts,
             lambda s: -2 * s**3 + 3 * s**2, lambda s: (s**3 - s**2) * Ts)
    return np.array([quad(lambda s, h=h: x * math.exp(-x * (1 - s)) * h(s), 0.0, 1.0,
                          epsabs=0.0, epsrel=1e-13)[0] for h in basis])


def zoh(A: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """``expm(A Ts)`` and ``int_0^Ts expm(A s) ds B`` of the held control."""
    aug = np.zeros((6, 6))
    aug[:4, :4], aug[:4, 4:] = A, B
    E = expm(aug * Ts)
    return E[:4, :4], E[:4, 4:]


def simulate_by_hand(d: HandDesign, Ts: float, T: float, *, law: str = "convention",
                     plant: str = "expm", bound: float = 1e6, every: int = 1) -> dict:
    """The sampled composite law by hand: samples ``t_k = k Ts`` up to ``T``.

    ``law = "convention"``: the documented step (module notes); ``"euler"``: forward
    Euler on the continuous law. ``plant = "expm"`` or ``"ivp"`` (DOP853, rtol 1e-12).
    Returns the sample times and, at every ``every``-th sample, ``X(t_k)`` and the
    gains ``K_k`` in force over ``[t_k, t_{k+1})``; ``u`` the held control of every
    sample; ``diverged`` is the first sample time with ``max |X| > bound`` (None if
    none).
    """
    n = int(round(T / Ts))
    a, g = d.a, d.gamma
    decay = math.exp(-a * Ts)
    H = hold_mean_quad(d, Ts) if law == "convention" else None
    w = hermite_quad(a, Ts) if law == "convention" else None
    Phi, Gam = zoh(d.A, Ts)
    X = d.x0.copy()
    K = d.K0.copy()
    Xf = np.zeros(4)              # Euler: the filtered state
    W = np.zeros(2)               # convention: the known part of p_f(t_k) (x, y)
    uf = np.zeros(2)
    ts, Xs, Ks, us = [], [], [], []
    diverged = None
    for k in range(n + 1):
        t = k * Ts
        Xm = reference_state(d.ref, t)
        if k % every == 0 or k == n:
            ts.append(t)
            Xs.append(X.copy())
            Ks.append(K.copy())
        if not np.max(np.abs(X)) <= bound:
            diverged = t
            break
        if k == n:
            break
        e = X - Xm
        if law == "convention":
            pos, vel = X[[0, 2]], X[[1, 3]]
            pf = W + w[2] * pos + w[3] * vel
            Xf = np.array([pf[0], a * (pos[0] - pf[0]), pf[1], a * (pos[1] - pf[1])])
            eps = B_PINV @ (a * (X - Xf) - d.Am @ Xf) - uf + K @ Xf
            mean = H @ np.concatenate([X, Xm])
            Xb, eb = mean[:4], mean[:4] - mean[4:]
            u = K @ Xb + d.Kf @ eb
            F = -d.G @ np.outer(eb, Xb)
            # eps' = F Xf - g |Xf|^2 M eps, J' = eps over [0, Ts]: exact with Xf frozen
            S = np.zeros((5, 5))
            S[:2, :2] = -g * (Xf @ Xf) * d.M
            S[:2, 4] = F @ Xf
            S[2:4, :2] = np.eye(2)
            J = (expm(S * Ts) @ np.concatenate([eps, [0.0, 0.0, 1.0]]))[2:4]
            K = K + Ts * F - g * d.M @ np.outer(J, Xf)
            us.append(u)
            W = decay * pf + w[0] * pos + w[1] * vel
            uf = u + decay * (uf - u)
        else:  # plain forward Euler of the continuous law
            eps = B_PINV @ (a * (X - Xf) - d.Am @ Xf) - uf + K @ Xf
            u = K @ X + d.Kf @ e
            dK = -d.G @ np.outer(e, X) - g * d.M @ np.outer(eps, Xf)
            dXf, duf = a * (X - Xf), a * (u - uf)
            K, Xf, uf = K + Ts * dK, Xf + Ts * dXf, uf + Ts * duf
            us.append(u)
        if plant == "expm":
            X = Phi @ X + Gam @ u
        else:
            X = solve_ivp(lambda _t, x, u=u: d.A @ x + B @ u, (t, t + Ts), X,
                          method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
    return {"t": np.array(ts), "X": np.array(Xs), "K": np.array(Ks), "u": np.array(us),
            "diverged": diverged}


# ------------------------------------------------------------------------- the tests

FEI = "fei2012-identify"


def _conditions(Ts: float, n: int):
    """The datasheet's noise-free conditions at ``Ts``, ``n`` samples, an output at each."""
    base = noise_free(datasheet_conditions(gyroctl.load_scenario(preset=FEI)))
    s = base.with_overrides({"controller": {"sample_time": Ts},
                             "simulation": {"t_final": n * Ts, "n_points": n + 1}})
    loop = build_closed_loop(s, "composite")
    return s, HandDesign(s, loop.design.Kf)


def _gains(result) -> np.ndarray:
    """gyroctl's recorded gains, (n, 2, 4): at ``t_j`` those held over ``[t_{j-1}, t_j)``."""
    names = [n for n in result.names if n.startswith("composite_K_")]
    return np.stack([result[n] for n in names], axis=1).reshape(-1, 2, 4)


def test_the_hand_design_is_gyroctls():
    s, d = _conditions(0.85e-3, 10)
    si = s.plant  # the scaling by hand: stiffness / (m w0^2), damping / (m w0), rate / w0
    m, w0 = si.m, si.w0
    assert np.allclose(d.A[1], [-si.kxx / (m * w0**2), -si.dxx / (m * w0), -si.kxy / (m * w0**2),
                                -(si.dxy / (m * w0) - 2.0 * si.omega_z / w0)], rtol=1e-14)
    design = build_closed_loop(s, "composite").design
    np.testing.assert_allclose(d.P, design.P, rtol=1e-12, atol=0)
    np.testing.assert_allclose(d.M, design.M, rtol=0, atol=0)
    assert (d.gamma, d.a) == (design.gamma, design.filter_pole)


#: Relative difference of one arithmetic step of the two implementations: both compute
#: the same quantities by different routes (the plant's step: gyroctl's 16 x 16 block
#: exponential against the 6 x 6 one here; the hold mean: Van Loan against
#: Gauss-Legendre, measured 4.4e-16 apart; the Hermite weights: 24-node Gauss-Legendre
#: against adaptive quadrature, 1e-18 apart; the gain step: phi1, phi2 against a 5 x 5
#: exponential), each to a few units of round-off (2.2e-16).
ETA = 1e-15
#: Margin above the round-off estimate (the estimate adds the steps' errors at the
#: largest amplification, so it is already a worst case in sign; the margin covers the
#: sensitivity's direction, measured along one perturbation).
SAFETY = 30.0


def test_gyroctls_sampled_composite_law_is_the_hand_written_one_where_it_converges():
    # Ts = 0.85 us on fei2012-identify, from rest: 1200 samples (t = 1.02), through the
    # start-up transient whose adaptation loop comes closest to its stability limit
    # (the regressor peaks at |X| ~ 19 near t = 0.93).
    Ts, n = 0.85e-3, 1200
    s, d = _conditions(Ts, n)
    hand = simulate_by_hand(d, Ts, n * Ts)
    assert hand["diverged"] is None
    r = gyroctl.simulate(s, "composite")
    np.testing.assert_allclose(r.t, hand["t"], rtol=0, atol=1e-12)
    # The tolerance: the two agree to the round-off of their arithmetic, amplified
    # by the loop. One step differs by ETA relative to what it computes: the held
    # control's response Ts |u| (|u| ~ |K*| |X|: the control cancels the stiffness,
    # 1.4e4) and the state |X|. The loop's amplification A of a relative
    # perturbation is measured on the hand simulation itself (its gains perturbed by
    # 1e-10 relative: A = 4.1e2 here, the same at 1e-12, so linear). Adding the n
    # steps' errors at that amplification bounds the difference, times SAFETY.
    delta = 1e-10
    rng = np.random.default_rng(2012)
    perturbed = HandDesign.__new__(HandDesign)
    perturbed.__dict__.update(d.__dict__,
                              K0=d.K0 * (1.0 + delta * rng.standard_normal(d.K0.shape)))
    other = simulate_by_hand(perturbed, Ts, n * Ts)
    size_X, size_K = np.abs(hand["X"]).max(), np.abs(hand["K"]).max()
    amplification = max(np.abs(other["X"] - hand["X"]).max() / size_X,
                        np.abs(other["K"] - hand["K"]).max() / size_K) / delta
    step_size = 1.0 + Ts * np.abs(hand["u"]).max() / size_X  # per unit of |X|
    tolerance = SAFETY * n * ETA * amplification * step_size  # relative
    assert tolerance < 1e-6  # measured: 2.5e-8; the differences: 2.5e-10 (X), 1.6e-11 (K)
    assert np.abs(r.X - hand["X"]).max() <= tolerance * size_X
    K = _gains(r)  # at t_j the gains of sample j - 1 (at t_0, K(0))
    assert np.abs(K[1:] - hand["K"][:-1]).max() <= tolerance * size_K
    np.testing.assert_array_equal(K[0], d.K0)
    # The tolerance tells the documented step from a plain forward-Euler one: the
    # textbook digital law differs from it by O(Ts) terms, far beyond round-off
    # (measured: 0.65 of max |X|, 2.6e7 tolerances; gyroctl made to step by forward
    # Euler fails this test).
    euler = simulate_by_hand(d, Ts, n * Ts, law="euler")
    assert np.abs(euler["X"] - hand["X"]).max() > 1e3 * tolerance * size_X


def test_at_1_5_us_the_hand_written_law_diverges_where_gyroctls_does():
    # fei2012-identify's composite gains at the datasheet's Ts = 1.5 us: gyroctl's
    # sampled law diverges in the start-up transient (|X| > 1e6 at t = 0.036, 24
    # samples). The hand-written law diverges at the same sample, and so does the
    # textbook forward-Euler law (at t = 0.0375): the gains do not hold at this
    # sample time, whatever the discretisation (docs/operation: the largest stable
    # sample time of this design from rest is about 0.94 us).
    Ts, n = 1.5e-3, 40
    s, d = _conditions(Ts, n)
    with pytest.raises(DivergenceError) as info:
        gyroctl.simulate(s, "composite")
    hand = simulate_by_hand(d, Ts, n * Ts)
    assert hand["diverged"] is not None
    assert abs(info.value.time - hand["diverged"]) <= Ts * (1.0 + 1e-9)
    assert simulate_by_hand(d, Ts, n * Ts, law="euler")["diverged"] is not None

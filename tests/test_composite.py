"""Tests of :mod:`gyroctl.controllers.composite`: the composite MRAC law (docs/theory.rst,
"A third law").

- the block's Jacobians against central differences, to a bound derived from
  round-off (the law is a polynomial of degree <= 2 along each coordinate, so the
  central difference has no truncation error);
- ``gamma = 0`` is the paper's adaptive law (16): same trajectory to the solvers'
  accuracy;
- the prediction error of the exact plant is ``eps = (K - K*)^T X_f`` (nominal,
  ``X(0) = 0``) and ``V(T) - V(0) = -int (e^T Q e / 2 + gamma ||eps||^2) dt``;
- a right-hand side written here from the equations, integrated by ``solve_ivp``,
  agrees with ``gyroctl.simulate``;
- design-check of the composite law on every shipped preset.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from handwritten import ideal_gain_T, plant_matrix, reference_matrix, reference_state
from numpy.testing import assert_allclose
from scipy.integrate import simpson, solve_ivp
from scipy.linalg import solve_continuous_lyapunov

import gyroctl
from gyroctl.config import PRESETS
from gyroctl.controllers.composite import FILTER_STATE_NAMES, PREDICTION_ERROR_NAMES
from gyroctl.design import place_gain
from gyroctl.simulation import build_closed_loop, simulate

EPS = float(np.finfo(float).eps)
B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
# A moderate design (non-stiff) and the two conditions the hand-written model covers.
MODERATE = {"poles": [-2.0, -2.5, -3.0, -3.5], "Q": 1.0, "M": 300.0, "gamma": 0.01,
            "filter_pole": 20.0}
NOMINAL = {"disturbance": {"matched_std": 0.0, "unmatched_std": 0.0},
           "uncertainty": {"enabled": False}}
PAPER_CONDITIONS = {"disturbance": {"matched_std": 1.0, "unmatched_std": 0.5, "hold": 0.07},
                    "uncertainty": {"enabled": True}}
TIGHTER = {"rtol": 1e-10, "atol": 1e-13}
COMPOSITE_CHECKS = ("composite_hurwitz", "composite_lyapunov", "composite_M_positive",
                    "composite_prediction_gain")


def scenario_with(preset: str, composite: dict | None = None, **sections: dict):
    s = gyroctl.load_scenario(preset)
    overrides = dict(sections)
    if composite is not None:
        overrides["composite"] = composite
    return s.with_overrides(overrides)


def states(result, names):
    return result.stack([f"composite_{n}" for n in names])


def max_abs(a) -> float:
    return float(np.max(np.abs(a)))


# ----------------------------------------------------------------- Jacobians

# Round-off of one evaluation of an entry f_i: at most ROUND_OFF_OPS * eps * S_i, with
# S_i the size of the terms summed into it (the prediction error sums 4 + 4 + 2 + 4
# products, and the update multiplies it by X_f once more: <= 16 terms as in
# tests/test_blocks.py). A factor 2 covers the crude estimate of S.
ROUND_OFF_OPS = 16


def central_difference(f, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Central differences with steps ``h_j = 1e-6 max(1, |v_j|)`` (as represented)."""
    h = 1e-6 * np.maximum(1.0, np.abs(v))
    cols = []
    for j in range(v.size):
        vp, vm = v.copy(), v.copy()
        vp[j] += h[j]
        vm[j] -= h[j]
        cols.append((f(vp) - f(vm)) / (vp[j] - vm[j]))
    return np.column_stack(cols), h


def assert_jacobian(f, J: np.ndarray, v: np.ndarray) -> float:
    """``|central difference - J| <= 2 ROUND_OFF_OPS eps S_i / h_j`` entry by entry.

    ``S = |J| |v| + |f - J v|`` (linear terms and the rest); no truncation term: along
    each coordinate the composite law is a polynomial of degree <= 2 (``K^T X_f X_f^T``
    is linear in ``K`` and quadratic in ``X_f``), where the central difference is exact.
    """
    fd, h = central_difference(f, v)
    S = np.abs(J) @ np.abs(v) + np.abs(f(v) - J @ v)
    tol = 2.0 * ROUND_OFF_OPS * EPS * S[:, None] / h[None, :]
    err = np.abs(fd - J)
    worst = np.unravel_index(np.argmax(err / tol), err.shape)
    assert np.all(err <= tol), (f"entry {worst}: |fd - J| = {err[worst]:.3g} > "
                                f"{tol[worst]:.3g} (J = {J[worst]:.6g})")
    return float(np.max(err / tol))


def random_point(rng, loop):
    """``(t, q, u)``: ``K`` within 10 % of ``K(0)``, ``X, Xm`` of order 1, ``X_f`` near
    ``X`` and ``u_f`` near ``K^T X_f`` (the sizes of a run: ``|u_f| ~ |K*| ~ 1e4`` on fei2012)."""
    K = loop.context.K0.reshape(8) * (1.0 + 0.1 * rng.standard_normal(8))
    X, Xm = rng.standard_normal(4), rng.standard_normal(4)
    xf = X + 0.1 * rng.standard_normal(4)
    uf = K.reshape(2, 4) @ xf * (1.0 + 0.01 * rng.standard_normal(2))
    return float(rng.uniform()), np.concatenate([K, xf, uf]), np.concatenate([X, Xm])


@pytest.mark.parametrize("preset", ["fei2012", "benchmark-identify"])
@pytest.mark.parametrize("sigma", [0.0, 0.1])
def test_block_jacobians_match_central_differences(preset, sigma):
    loop = build_closed_loop(scenario_with(preset, dict(MODERATE, sigma=sigma)), "composite",
                             1.0)
    block = loop.blocks[3]
    assert block.name == "composite" and len(block.states) == 14
    n = len(block.states)
    rng = np.random.default_rng(3)
    for _ in range(3):
        t, q, u = random_point(rng, loop)
        v = np.concatenate([q, u])
        for f, jac in ((block.update, block.update_jacobian),
                       (block.output, block.output_jacobian)):
            fx, fu = jac(t, q, u, {})
            assert_jacobian(lambda w, f=f, t=t: f(t, w[:n], w[n:], {}), np.hstack([fx, fu]), v)


def test_jacobian_check_detects_a_wrong_entry():
    # The bound is sharp enough to reject a Jacobian with one entry 1e-6 off.
    loop = build_closed_loop(scenario_with("benchmark", MODERATE), "composite", 1.0)
    block, n = loop.blocks[3], 14
    t, q, u = random_point(np.random.default_rng(4), loop)
    fx, fu = block.update_jacobian(t, q, u, {})
    J = np.hstack([fx, fu])
    J[0, 8] *= 1.0 + 1e-6
    with pytest.raises(AssertionError):
        assert_jacobian(lambda w: block.update(t, w[:n], w[n:], {}), J, np.concatenate([q, u]))


# ------------------------------------------------------------ gamma = 0 is (16)

@pytest.mark.parametrize("preset", ["fei2012-identify", "benchmark-identify"])
def test_gamma_zero_is_the_adaptive_law(preset):
    base = gyroctl.load_scenario(preset)
    adaptive = base.to_dict()["adaptive"]
    sections = dict(NOMINAL, simulation=dict(TIGHTER, t_final=2.0, n_points=201))
    composite = {"poles": adaptive["poles"], "Q": adaptive["Q"], "M": adaptive["M"],
                 "gamma": 0.0, "filter_pole": 20.0}
    s = scenario_with(preset, composite, **sections)
    a, c = simulate(s, "adaptive"), simulate(s, "composite")
    # Same equations for X and K; the two runs differ only through the six passive
    # filter states in the solver's step-size control, so they agree to the solvers'
    # global error at rtol 1e-10: measured 2.7e-8 (fei2012, poles to -21, M = 1e4) and
    # 3e-9 (benchmark) of each signal's range (of what adaptation changed, for K).
    # The bound is 1e-6 of it; any gamma > 0 changes the run by O(1) of it.
    assert_allclose(c.X, a.X, rtol=0, atol=1e-6 * max_abs(a.X))
    dK_a, dK_c = a.K - a.K[0], c.K - c.K[0]
    assert max_abs(dK_a) > 0.0
    assert_allclose(dK_c, dK_a, rtol=0, atol=1e-6 * max_abs(dK_a))
    for p in gyroctl.PARAMETER_NAMES:
        ea, ec = a.estimates[p], c.estimates[p]
        assert_allclose(ec - ec[0], ea - ea[0], rtol=0, atol=1e-6 * max_abs(ea - ea[0]))


# ----------------------------------------------- prediction error and Lyapunov

@functools.cache
def nominal_run(preset: str = "benchmark-identify", t_final: float = 3.0):
    s = scenario_with(preset, MODERATE, **NOMINAL,
                      simulation=dict(TIGHTER, t_final=t_final, n_points=3001))
    return s, simulate(s, "composite")


def test_prediction_error_is_the_gain_error_on_the_filtered_state():
    # Exact plant, X(0) = 0, filters from 0: eps = (K - K*)^T X_f from t = 0 on.
    s, r = nominal_run()
    assert np.all(s.simulation.x0 == 0.0)
    eps = r.stack(PREDICTION_ERROR_NAMES)
    xf = states(r, FILTER_STATE_NAMES[:4])
    K_tilde = r.K - r.K_star
    predicted = np.einsum("nij,nj->ni", K_tilde, xf)
    assert max_abs(eps) > 1e-2
    # The defect eps - (K - K*)^T X_f is a linear function L q of the loop's state with
    # d(L q)/dt = -a L q (exact plant), an invariant that Runge-Kutta and BDF steps keep
    # exactly: only round-off remains, in a cancellation of terms of size |K| |X_f|
    # (measured 7e-16 of it). 1e-12 of that size; a wrong term misses by O(1).
    scale = max_abs(r.K) * max_abs(xf)
    assert_allclose(eps, predicted, rtol=0, atol=1e-12 * scale)


def test_lyapunov_derivative_is_tracking_plus_prediction_error():
    """``V(T) - V(0) = -int (e^T Q e / 2 + gamma ||eps||^2) dt`` (docs/theory.rst)."""
    s, r = nominal_run()
    t, V = r.t, r.V
    assert np.all(np.isfinite(V))
    Q, gamma = r.design.Q, r.design.gamma
    eps = r.stack(PREDICTION_ERROR_NAMES)
    tracking = -0.5 * np.einsum("ni,ij,nj->n", r.e, Q, r.e)
    prediction = -gamma * np.sum(eps**2, axis=1)
    rate = tracking + prediction
    integral = simpson(rate, x=t)
    # Quadrature error (Simpson against itself on every other sample) plus the
    # solver's relative accuracy on V; 10x both.
    quadrature = abs(integral - simpson(rate[::2], x=t[::2]))
    tol = 10.0 * (quadrature + s.simulation.rtol * V[0])
    assert tol < 0.01 * abs(simpson(prediction, x=t))  # the prediction term is resolved
    assert_allclose(V[-1] - V[0], integral, rtol=0, atol=tol)
    # and V never increases (beyond the solver's accuracy on it)
    assert np.max(np.diff(V)) <= 10.0 * s.simulation.rtol * V[0]


# -------------------------------------------------- the hand-written closed loop

class HandComposite:
    """Plant + reference + composite law written from docs/theory.rst, in numpy.

    State ``q = [X (4), K^T row-major (8), X_f (4), u_f (2)]``; the reference in
    closed form. gyroctl supplies the settings, the placed ``Kf``, the drawn true plant
    and the held disturbance; none of the composite law's code is called.
    """

    def __init__(self, scenario, truth):
        c, ref, sim = scenario.settings("composite"), scenario.reference, scenario.simulation
        nominal = scenario.plant.nondimensional()
        self.ref, self.A = ref, plant_matrix(truth)
        self.Am = reference_matrix(ref)
        self.Kf = place_gain(self.Am, B, c.poles)
        P = solve_continuous_lyapunov((self.Am + B @ self.Kf).T, -c.Q)
        self.G = c.M @ B.T @ P                   # the gradient term's M B^T P
        self.M, self.gamma, self.a = c.M, c.gamma, c.filter_pole
        self.q0 = np.concatenate([sim.x0, sim.k0_scale * ideal_gain_T(nominal, ref).ravel(),
                                  np.zeros(6)])

    def split(self, t, q):
        X, KT, xf, uf = q[:4], q[4:12].reshape(2, 4), q[12:16], q[16:18]
        return X, KT, xf, uf, X - reference_state(self.ref, t)

    def control(self, t, q):
        X, KT, _, _, e = self.split(t, q)
        return KT @ X + self.Kf @ e

    def prediction_error(self, t, q):
        X, KT, xf, uf, _ = self.split(t, q)
        # rows x_dot and y_dot of the filtered model  d/dt X_f = Am X_f + B (u_f - K*^T X_f)
        dxf = self.a * (X - xf) - self.Am @ xf
        return np.array([dxf[1], dxf[3]]) - uf + KT @ xf

    def rhs(self, t, q, fm, fu):
        X, KT, xf, uf, e = self.split(t, q)
        u = self.control(t, q)
        eps = self.prediction_error(t, q)
        dX = self.A @ X + B @ (u + fm) + fu
        dK = -np.outer(self.G @ e, X) - self.gamma * np.outer(self.M @ eps, xf)
        return np.concatenate([dX, dK.ravel(), self.a * (X - xf), self.a * (u - uf)])


def integrate_hand(loop, scenario, held, times, tightening=100.0):
    """``q`` at ``times``, piecewise over the hold intervals, ``tightening`` x tighter."""
    sim = scenario.simulation
    T = float(times[-1])
    if held is None:
        pieces = [(0.0, T, np.zeros(2), np.zeros(4))]
    else:
        edges = list(held.boundaries(T))
        pieces = [(a, b, held.matched[held.index(0.5 * (a + b))],
                   held.unmatched[held.index(0.5 * (a + b))])
                  for a, b in zip(edges[:-1], edges[1:], strict=True)]
    Y = np.full((len(times), len(loop.q0)), np.nan)
    Y[0] = q = loop.q0
    for a, b, fm, fu in pieces:
        mask = (times > a) & (times <= b)
        t_eval = np.append(times[mask], b) if not mask.any() or times[mask][-1] < b \
            else times[mask]
        sol = solve_ivp(loop.rhs, (a, b), q, method="DOP853", t_eval=t_eval,
                        rtol=sim.rtol / tightening, atol=sim.atol / tightening, args=(fm, fu))
        assert sol.success, sol.message
        Y[mask] = sol.y.T[:mask.sum()]
        q = sol.y[:, -1]
    assert np.all(np.isfinite(Y))
    return Y


@pytest.mark.parametrize("engine", ["fused", "compiled"])
@pytest.mark.parametrize("condition", ["nominal", "uncertain+disturbed"])
def test_simulation_matches_hand_written_composite_loop(condition, engine):
    sections = NOMINAL if condition == "nominal" else PAPER_CONDITIONS
    s = scenario_with("benchmark", MODERATE, **sections,
                      simulation=dict(TIGHTER, t_final=1.0, n_points=21, engine=engine))
    loop = build_closed_loop(s, "composite")
    r = simulate(s, "composite")
    hand = HandComposite(s, loop.truth)
    assert (loop.held is None) == (condition == "nominal")
    Y = integrate_hand(hand, s, loop.held, r.t)
    # gyroctl's global error at rtol 1e-10 is far below 1e-6 of each signal's range
    # (measured <= 5e-10, as in tests/test_simulation.py); the comparisons are relative
    # to that range (for K, to what adaptation changed: K is ~1e2 and moves by less).
    assert_allclose(r.X, Y[:, :4], rtol=0, atol=1e-6 * max_abs(Y[:, :4]))
    dK_hand = Y[:, 4:12] - Y[0, 4:12]
    assert max_abs(dK_hand) > 0.0
    assert_allclose(r.K.reshape(-1, 8) - r.K.reshape(-1, 8)[0], dK_hand, rtol=0,
                    atol=1e-6 * max_abs(dK_hand))
    assert_allclose(states(r, FILTER_STATE_NAMES), Y[:, 12:18], rtol=0,
                    atol=1e-6 * max_abs(Y[:, 12:18]))
    eps_hand = np.array([hand.prediction_error(tk, q) for tk, q in zip(r.t, Y, strict=True)])
    # eps cancels terms of size |u_f|: its tolerance is that of u_f and K^T X_f.
    tol_eps = 1e-6 * (max_abs(Y[:, 16:18]) + max_abs(Y[:, 4:12]) * max_abs(Y[:, 12:16]))
    assert_allclose(r.stack(PREDICTION_ERROR_NAMES), eps_hand, rtol=0, atol=tol_eps)
    u_hand = np.array([hand.control(tk, q) for tk, q in zip(r.t, Y, strict=True)])
    assert_allclose(r.u, u_hand, rtol=0, atol=1e-6 * max_abs(u_hand))


def test_hand_written_comparison_detects_a_wrong_law():
    # The same comparison against the loop without the prediction term (the paper's
    # law) misses by far more than its tolerance.
    s = scenario_with("benchmark", MODERATE, **NOMINAL,
                      simulation=dict(TIGHTER, t_final=1.0, n_points=21))
    loop = build_closed_loop(s, "composite")
    r = simulate(s, "composite")
    wrong = HandComposite(s, loop.truth)
    wrong.gamma = 0.0
    Y = integrate_hand(wrong, s, None, r.t)
    dK_hand = Y[:, 4:12] - Y[0, 4:12]
    miss = max_abs(r.K.reshape(-1, 8) - r.K.reshape(-1, 8)[0] - dK_hand)
    assert miss > 100.0 * 1e-6 * max_abs(dK_hand)


# ------------------------------------------------------------- design-check

@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_design_check_of_the_composite_law_passes_on_every_preset(preset):
    s = gyroctl.load_scenario(preset)
    report = gyroctl.check_design(s, "composite")
    checks = {c.name: c for c in report.checks if c.name.startswith("composite_")}
    assert tuple(checks) == COMPOSITE_CHECKS
    assert all(c.passed for c in checks.values()), [c.detail for c in checks.values()]
    d, settings = report.designs["composite"], s.settings("composite")
    # control.place is exact to round-off relative to the gain.
    assert_allclose(np.sort(d.eigenvalues.real), np.sort(np.real(settings.poles)), rtol=1e-8)
    assert_allclose(d.eigenvalues.imag, 0.0, atol=1e-8)


def test_gamma_zero_fails_the_prediction_gain_check():
    s = scenario_with("benchmark", dict(MODERATE, gamma=0.0))
    check = {c.name: c for c in gyroctl.check_design(s, "composite").checks}
    assert not check["composite_prediction_gain"].passed
    assert "gradient law" in check["composite_prediction_gain"].detail


# --------------------------------------------------------------- the sampled law's step

def _sampled_loop(Ts=0.0015, **composite):
    s = gyroctl.load_scenario("benchmark-identify").with_overrides({
        **NOMINAL, "composite": composite, "controller": {"sample_time": Ts},
        "simulation": {"t_final": 1.0, "engine": "compiled"}})
    return build_closed_loop(s, "composite")


def test_the_filter_step_is_the_exact_discrete_response_of_a_first_order_filter():
    # a / (s + a) with its input held over each step: the ZOH discretisation
    # (scipy's cont2discrete) is exact; from rest under a held 1 the response is
    # 1 - exp(-a t) at every sample. Round-off only: 1e-14.
    from scipy.signal import cont2discrete, lfilter

    from gyroctl.controllers.composite import filter_step

    a, Ts = 20.0, 0.0015
    v = np.sin(np.arange(400) * 0.07) + 1.0  # a held input sequence
    w, out = 0.0, []
    for vk in v:
        w = filter_step.python(w, vk, np.exp(-a * Ts))
        out.append(w)
    num, den, _ = cont2discrete(([a], [1.0, a]), Ts, method="zoh")
    # lfilter's output k is the filter at sample k; filter_step's, at the next one
    assert_allclose(out[:-1], lfilter(num.ravel(), den, v)[1:], rtol=0, atol=1e-14)
    step, w = [], 0.0
    for _ in range(200):
        w = filter_step.python(w, 1.0, np.exp(-a * Ts))
        step.append(w)
    assert_allclose(step, 1.0 - np.exp(-a * Ts * np.arange(1, 201)), rtol=0, atol=1e-14)


def test_the_sampled_gain_step_is_the_matrix_exponential_of_the_held_gain_law():
    # The step reads the filtered state at the sample (the rows xf, yf hold W_k, the
    # part known at the last sample: p_f = W + w1 p + Ts v1 p', v_f = a (p - p_f)),
    # holds the control's mean over the hold (u = K^T Xb + Kf (Xb - Xmb), [Xb, Xmb] =
    # H [X, Xm]) and takes the gradient term with the same means, F = -G eb Xb^T.
    # Then, with F and X_f held over Ts, the gain law is affine in vec(K^T):
    # K' = F - gamma M (c + K X_f) X_f^T. Its exact step is the exponential of the
    # augmented 9 x 9 matrix; the law's step must give it to round-off (rtol 1e-10 of
    # |K|: the exponentials' own error is 1e-13), with a full 2 x 2 M (its
    # eigenvectors are used) and N = gamma |X_f|^2 Ts M well past forward Euler's
    # limit of 2. (Before the Hermite filter and the hold mean the step filtered X as
    # held and held u_k = K^T X_k + Kf e_k; this test pinned that.)
    from scipy.linalg import expm

    from gyroctl.controllers import composite as comp

    loop = _sampled_loop(M=[[1000.0, 300.0], [300.0, 700.0]], gamma=0.03)
    p = loop.compiled_parameters(None)
    (G, Kf, a, _, _, _, _, _, _, _, _, _, _, _, _, _, Ts_p, H,
     hermite) = comp.composite_parameters.python(p)
    rng = np.random.default_rng(4)
    q = np.concatenate([rng.normal(size=8), 300.0 * rng.normal(size=8), 3.0 * rng.normal(size=4),
                        rng.normal(size=2)])
    Ts, gamma = 0.0015, 0.03
    assert Ts_p == Ts and a == 20.0
    w0, tv0, w1, tv1 = hermite
    X, K = q[0:4], q[8:16].reshape(2, 4)
    read = q.copy()  # the filtered state at the sample
    read[[16, 18]] = q[[16, 18]] + w1 * X[[0, 2]] + tv1 * X[[1, 3]]
    read[[17, 19]] = a * (X[[0, 2]] - read[[16, 18]])
    _, _, e0, e1 = comp.composite_flat_parts.python(read, p)
    mean = H @ q[0:8]
    Xb, eb = mean[0:4], mean[0:4] - mean[4:8]
    ux, uy = K @ Xb + Kf @ eb
    F, v = -np.outer(G @ eb, Xb), read[16:20]
    M = np.array([[1000.0, 300.0], [300.0, 700.0]])
    c = np.array([e0, e1]) - K @ v
    assert gamma * (v @ v) * Ts * np.linalg.eigvalsh(M).max() > 2.0
    A8 = -gamma * np.kron(M, np.outer(v, v))  # row-major vec(K): index 4 i + j
    b8 = (F - gamma * np.outer(M @ c, v)).ravel()
    aug = np.zeros((9, 9))
    aug[:8, :8], aug[:8, 8] = A8, b8
    exact = (expm(aug * Ts) @ np.concatenate([K.ravel(), [1.0]]))[:8]
    stepped, u = q.copy(), np.zeros(2)
    comp.composite_loop_step.python(stepped, 0.0, p, Ts, u, np.zeros(22))
    assert_allclose(u, [ux, uy], rtol=1e-13, atol=0)
    assert_allclose(stepped[8:16], exact, rtol=0, atol=1e-10 * np.abs(K).max())
    decay = np.exp(-a * Ts)  # the filters: W_{k+1}, the sample's v_f, u_f's ZOH step
    W = decay * read[[16, 18]] + w0 * X[[0, 2]] + tv0 * X[[1, 3]]
    assert_allclose(stepped[[16, 18]], W, rtol=1e-14)
    assert_allclose(stepped[[17, 19]], read[[17, 19]], rtol=0, atol=0)
    assert_allclose(stepped[20:22], [ux, uy] + decay * (q[20:22] - [ux, uy]), rtol=1e-14)
    # the outputs at the sample are the step's: the held control, eps at t_k
    out = comp.composite_loop_signals.python(q[None, :], p)[0]
    assert_allclose(out[[0, 1, 9, 10]], [*u, e0, e1], rtol=0, atol=0)
    # the compiled step is the same computation
    compiled, u2 = q.copy(), np.zeros(2)
    loop.compiled.step(compiled, 0.0, p, Ts, u2, np.zeros(22))
    assert_allclose(compiled, stepped, rtol=1e-13, atol=1e-13 * np.abs(q).max())


def test_the_hermite_weights_filter_a_cubic_exactly():
    # The filter's response over one sample to the cubic through (p0, p1) with slopes
    # (v0, v1), against a fine trapezoid sum of its convolution (error ~1e-12).
    from gyroctl.controllers.composite import hermite_weights

    a, Ts = 20.0, 0.0015
    w = hermite_weights(a, Ts)
    p0, v0, p1, v1 = 0.3, -2.0, 0.29, 1.5
    s = np.linspace(0.0, 1.0, 200001)
    h = ((2 * s**3 - 3 * s**2 + 1) * p0 + (s**3 - 2 * s**2 + s) * Ts * v0
         + (-2 * s**3 + 3 * s**2) * p1 + (s**3 - s**2) * Ts * v1)
    x = a * Ts
    reference = np.trapezoid(x * np.exp(-x * (1.0 - s)) * h, s)
    assert_allclose(w @ [p0, v0, p1, v1], reference, rtol=1e-10)


def _frozen_gain_run(Ts):
    base = gyroctl.load_scenario("benchmark-identify")
    s = base.with_overrides({
        **NOMINAL, "composite": {"M": 1e-9},
        "controller": {"sample_time": Ts},
        "simulation": {"t_final": 4.0, "n_points": 4001, "k0_scale": 1.0,
                       "x0": base.reference.state(0.0).tolist(), "engine": "compiled"}})
    r = simulate(s, "composite")
    late = r.t > 2.0  # the filters' initial mismatch gone (e^-40)
    return np.sqrt(np.mean(r["eps1"][late] ** 2 + r["eps2"][late] ** 2))


def test_the_sampled_prediction_error_at_the_true_gains_falls_faster_than_ts():
    # Known answer: at the true gains (M = 1e-9, so K stays at K*) the prediction
    # error is zero for the continuous law; the sampled law's is the error of its
    # discretisation. Filtering X as held made it O(Ts) (rms 1.2 at Ts = 0.0015);
    # the Hermite filter and the hold mean make it fall by 11.8x when Ts halves
    # (measured rms |eps|: 1.01e-7 at 0.0015, 8.5e-9 at 0.00075). 4x is the O(Ts^2)
    # bound.
    coarse, fine = _frozen_gain_run(0.0015), _frozen_gain_run(0.00075)
    assert coarse < 1e-6
    assert coarse / fine >= 4.0


def test_the_sampled_composite_law_identifies_the_rate_at_the_physical_sample_time():
    # benchmark-identify from the true gains at Ts = 0.0015 (1.5 us), no thermal
    # force. Before the Hermite filter and the hold mean the Omega_z estimate swung
    # by about 38 % of the truth (std 37.8 rad/s at 100 rad/s, 300 time units); now,
    # once the filters' start-up transient has settled (the continuous law's too),
    # it stays within 0.14 % over [30, 60] (measured max |error| 0.134 %; the
    # continuous law's 6e-5 %). 1 % is the bound.
    base = gyroctl.load_scenario("benchmark-identify")
    s = base.with_overrides({
        **NOMINAL, "controller": {"sample_time": 0.0015},
        "simulation": {"t_final": 60.0, "n_points": 601, "k0_scale": 1.0,
                       "x0": base.reference.state(0.0).tolist(), "engine": "compiled"}})
    r = simulate(s, "composite")
    late = r.t >= 30.0
    error = r.estimates["omega_z"][late] / r.truth.omega_z - 1.0
    assert np.max(np.abs(error)) < 1e-2


def test_the_sampled_composite_law_converges_at_the_physical_sample_time():
    # Before its exact step the sampled composite law diverged at t = 0.61 on this
    # preset at Ts = 0.0015 (forward Euler of its prediction term, N = 3.3 > 2). Now it
    # runs 300 time units under the thermal force at 300 K from the converged start
    # and its Omega_z estimate stays within 0.5 % of the truth (the noise's spread of
    # the mean over the last 100 units is ~0.05 %).
    base = gyroctl.load_scenario("benchmark-identify")
    s = base.with_overrides({
        **NOMINAL, "disturbance": {"matched_std": 0.0, "temperature": 300.0},
        "controller": {"sample_time": 0.0015},
        "simulation": {"t_final": 300.0, "n_points": 3001, "k0_scale": 1.0,
                       "x0": base.reference.state(0.0).tolist(), "engine": "compiled"}})
    r = simulate(s, "composite")
    late = r.t >= 200.0
    assert np.all(np.isfinite(r.X))
    assert abs(np.mean(r.estimates["omega_z"][late]) / r.truth.omega_z - 1.0) < 5e-3

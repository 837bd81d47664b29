"""Tests of :mod:`gyroctl.simulation`: the interconnected closed loop.

The closed loop that gyroctl builds with ``control.interconnect`` is checked against
models written here, independently, from the equations of docs/paper-notes.md
(eqs 5, 6, 12, 16, 21, 29, 33): a hand-written right-hand side integrated by
``scipy.integrate.solve_ivp`` piecewise across the hold intervals of the disturbance,
and, where the loop is linear (adaptation off), the exact solution by ``expm``.
gyroctl supplies only settings, the designed gains ``Kf``/``Ke``, the drawn true plant
and the held disturbance sequence; the controllers' code is never called here.
"""

from __future__ import annotations

import copy
import functools

import numpy as np
import pytest
from handwritten import ideal_gain_T, plant_matrix, reference_matrix, reference_state
from numpy.testing import assert_allclose, assert_array_equal
from scipy.integrate import simpson, solve_ivp
from scipy.linalg import expm, solve_continuous_lyapunov

import gyroctl
from gyroctl.errors import DesignError, DivergenceError, ParameterError
from gyroctl.simulation import build_closed_loop, simulate

B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])

# Moderate, pole-placed designs: non-stiff, so the long checks stay fast.
MODERATE_ADAPTIVE = {"poles": [-1.0, -2.0, -3.0, -4.0], "M": 100.0}
MODERATE_SLIDING = {"poles": [-1.0, -2.0, -3.0, -4.0], "rho": 5.0, "epsilon": 0.5, "M": 1.0}
UNDISTURBED = {"matched_std": 0.0, "unmatched_std": 0.0}
NOMINAL = {"enabled": False}
# gyroctl tolerances for the checks against exact or hand-written solutions (the presets
# use rtol 1e-6, atol 1e-9); the moderate sliding loop needs TIGHTER to keep its global
# error (3e-7 of max|X| at rtol 1e-9) well inside the 1e-6 of the agreement test.
TIGHT = {"rtol": 1e-9, "atol": 1e-12}
TIGHTER = {"rtol": 1e-10, "atol": 1e-13}
# The hand-written reference integration runs 100x tighter than gyroctl in each
# comparison, so its own error is negligible there.
REFERENCE_TIGHTENING = 100.0
# BDF's global error in these contracting loops, relative to its local tolerance
# rtol * max|X| + atol, was at most 12 in every run measured (tests 2, 3, 8); 100
# leaves a margin while any wrong term of the equations gives errors of order 1e-2 or more.
GLOBAL_ERROR_FACTOR = 100.0


def make_scenario(preset: str = "benchmark", **sections: dict) -> gyroctl.Scenario:
    """``preset`` with the keys of ``sections`` replaced (a given gain replaces poles)."""
    data = copy.deepcopy(gyroctl.load_scenario(preset).to_dict())
    for section, table in sections.items():
        if {"Kf", "Ke", "poles"} & set(table):
            for key in ("Kf", "Ke", "poles"):
                data[section].pop(key, None)
        data[section].update(table)
    return gyroctl.scenario_from_dict(data, name=f"{preset} (test)")


# --- the closed loop written from paper-notes, in numpy -----------------------------


class HandLoop:
    """Plant + reference + controller of eqs (5), (6), (12)/(16) or (21)/(29)/(33).

    State ``q = [X (4), K^T row-major (8)]`` plus ``z (2)`` (the integral of eq 21) for
    the sliding controller, so that ``s = lambda e - z``.
    """

    def __init__(self, scenario, controller: str, *, truth=None):
        self.controller = controller
        self.ref = ref = scenario.reference
        nominal = scenario.plant.nondimensional()
        self.truth = gyroctl.draw_true_plant(nominal, scenario.uncertainty) \
            if truth is None else truth
        self.A = plant_matrix(self.truth)
        Am = reference_matrix(ref)
        sim = scenario.simulation
        K0 = sim.k0_scale * ideal_gain_T(nominal, ref)
        if controller == "adaptive":
            a = scenario.adaptive
            self.gain = gyroctl.design_adaptive_gains(Am, B, a).Kf
            # P (Am + B Kf) + (Am + B Kf)^T P = -Q
            P = solve_continuous_lyapunov((Am + B @ self.gain).T, -a.Q)
            self.update = -a.M @ B.T @ P          # K^T' = -M B^T P e X^T
            self.q0 = np.concatenate([sim.x0, K0.ravel()])
        else:
            sl = scenario.sliding
            self.gain = gyroctl.design_sliding_gains(Am, B, sl).Ke
            self.lam, self.eps = sl.lambda_, sl.epsilon
            self.switch = np.linalg.solve(sl.lambda_ @ B, sl.rho)  # (lambda B)^-1 rho
            self.update = -sl.M @ B.T @ sl.lambda_.T          # K^T' = -M B^T lam^T s X^T
            self.lam_acl = sl.lambda_ @ (Am + B @ self.gain)       # z' = lam (Am + B Ke) e
            self.q0 = np.concatenate([sim.x0, K0.ravel(), np.zeros(2)])

    def error(self, t, q):
        return q[:4] - reference_state(self.ref, t)

    def surface(self, t, q):
        return self.lam @ self.error(t, q) - q[12:14]

    def control(self, t, q):
        X, KT, e = q[:4], q[4:12].reshape(2, 4), self.error(t, q)
        u = KT @ X + self.gain @ e
        if self.controller == "sliding":
            s = self.surface(t, q)
            denom = np.linalg.norm(s) + self.eps
            u = u - self.switch @ (s / denom if denom > 0 else np.zeros(2))
        return u

    def rhs(self, t, q, fm, fu):
        X, e = q[:4], self.error(t, q)
        dX = self.A @ X + B @ (self.control(t, q) + fm) + fu
        drive = e if self.controller == "adaptive" else self.surface(t, q)
        dK = np.outer(self.update @ drive, X).ravel()
        if self.controller == "adaptive":
            return np.concatenate([dX, dK])
        return np.concatenate([dX, dK, self.lam_acl @ e])


def hold_pieces(scenario, t_final: float, shift: int = 0):
    """``[(start, end, fm, fu)]``: the held disturbance, interval by interval.

    ``shift`` reads each interval's value from ``shift`` intervals later (a deliberately
    wrong model, to show that the comparisons can fail).
    """
    if not scenario.disturbance.active:
        return [(0.0, t_final, np.zeros(2), np.zeros(4))]
    held = gyroctl.held_disturbance(scenario.disturbance, t_final)
    h, n = scenario.disturbance.hold, held.n_holds
    starts = [k * h for k in range(n) if k * h < t_final]
    ends = starts[1:] + [t_final]
    return [(a, b, held.matched[min(k + shift, n - 1)], held.unmatched[min(k + shift, n - 1)])
            for k, (a, b) in enumerate(zip(starts, ends, strict=True))]


def integrate_hand(loop: HandLoop, scenario, times: np.ndarray, *, method: str,
                   shift: int = 0) -> np.ndarray:
    """``q`` at ``times`` (starting at 0), integrated piecewise over the hold intervals.

    At tolerances ``REFERENCE_TIGHTENING`` times tighter than the scenario's.
    """
    sim = scenario.simulation
    rtol, atol = sim.rtol / REFERENCE_TIGHTENING, sim.atol / REFERENCE_TIGHTENING
    Y = np.full((len(times), len(loop.q0)), np.nan)
    Y[0] = loop.q0
    q = loop.q0
    for a, b, fm, fu in hold_pieces(scenario, float(times[-1]), shift):
        mask = (times > a) & (times <= b)
        t_eval = times[mask]
        if t_eval.size == 0 or t_eval[-1] < b:
            t_eval = np.append(t_eval, b)
        sol = solve_ivp(loop.rhs, (a, b), q, method=method, t_eval=t_eval,
                        rtol=rtol, atol=atol, args=(fm, fu))
        assert sol.success, sol.message
        Y[mask] = sol.y.T[:mask.sum()]
        q = sol.y[:, -1]
    assert np.all(np.isfinite(Y))
    return Y


def max_abs(a) -> float:
    return float(np.max(np.abs(a)))


# --- 1 and 8: agreement with the hand-written closed loop ----------------------------

# (id, preset, controller, stiff, t_final, overrides); the stiff (literal) cases run at
# TIGHT, the others at TIGHTER.
AGREEMENT_CASES = [
    ("adaptive-literal-undisturbed-nominal", "benchmark", "adaptive", True, 0.5,
     {"disturbance": UNDISTURBED, "uncertainty": NOMINAL}),
    ("adaptive-literal-matched+unmatched-uncertain", "benchmark", "adaptive", True, 0.5,
     {"disturbance": {"matched_std": 1.0, "unmatched_std": 0.5}}),
    ("adaptive-fei2012-matched-uncertain", "fei2012", "adaptive", True, 0.3, {}),
    ("adaptive-moderate-unmatched-offgrid-hold", "benchmark", "adaptive", False, 1.0,
     {"adaptive": MODERATE_ADAPTIVE, "uncertainty": NOMINAL,
      "disturbance": {"matched_std": 0.0, "unmatched_std": 1.0, "hold": 0.07}}),
    ("adaptive-moderate-matched-uncertain", "benchmark", "adaptive", False, 1.0,
     {"adaptive": MODERATE_ADAPTIVE}),
    ("sliding-moderate-undisturbed-nominal", "benchmark", "sliding", False, 1.0,
     {"sliding": MODERATE_SLIDING, "disturbance": UNDISTURBED, "uncertainty": NOMINAL}),
    ("sliding-moderate-matched+unmatched-uncertain", "benchmark", "sliding", False, 1.0,
     {"sliding": MODERATE_SLIDING,
      "disturbance": {"matched_std": 1.0, "unmatched_std": 0.5, "hold": 0.07}}),
    ("sliding-literal-matched-uncertain", "benchmark", "sliding", True, 0.2, {}),
]


@functools.cache
def agreement_run(case_id: str):
    _, preset, controller, stiff, t_final, overrides = AGREEMENT[case_id]
    sections = copy.deepcopy(overrides)
    sections.setdefault("simulation", {}).update(TIGHT if stiff else TIGHTER, t_final=t_final,
                                                 n_points=21)
    scenario = make_scenario(preset, **sections)
    result = simulate(scenario, controller)
    # Radau for the stiff literal gains (eigenvalues to -6000, rho/epsilon = 1e6);
    # the 8th-order explicit DOP853 is accurate and fast for the moderate designs.
    method = "Radau" if stiff else "DOP853"
    loop = HandLoop(scenario, controller)
    Y = integrate_hand(loop, scenario, result.t, method=method)
    return scenario, result, loop, Y, method


AGREEMENT = {case[0]: case for case in AGREEMENT_CASES}


@pytest.fixture(params=list(AGREEMENT))
def agreement(request):
    return agreement_run(request.param)


def test_interconnection_matches_hand_written_closed_loop(agreement):
    scenario, result, loop, Y, _ = agreement
    t = result.t
    # gyroctl integrates the reference model with the plant (Xm' = Am Xm), the hand
    # loop uses its closed form: the solver's global error, as for X below.
    assert_allclose(result.Xm, reference_state(loop.ref, t).T, rtol=0, atol=1e-6 * max_abs(result.Xm))
    # gyroctl's global error (at TIGHT or TIGHTER) was <= 3e-8 of max|X| in these runs:
    # 1e-6 of the signal range is a 30x margin.
    assert_allclose(result.X, Y[:, :4], rtol=0, atol=1e-6 * max_abs(Y[:, :4]))
    # K^T is ~1e2 while the literal gains move it by ~1e-4, so compare what adaptation
    # changed: its error scales with the change itself (<= 1.6e-7 of it measured); 1e-6.
    dK_hand = Y[:, 4:12] - Y[0, 4:12]
    dK = result.K.reshape(-1, 8) - result.K.reshape(-1, 8)[0]
    assert max_abs(dK_hand) > 0.0
    assert_allclose(dK, dK_hand, rtol=0, atol=1e-6 * max_abs(dK_hand))
    # K(0) = k0_scale K* of the nominal plant: the same formula, equal to round-off.
    assert_allclose(result.K[0], loop.q0[4:12].reshape(2, 4), rtol=1e-14, atol=0)
    if result.controller == "sliding":
        s_hand = np.array([loop.surface(tk, q) for tk, q in zip(t, Y, strict=True)])
        # s = lambda e - z is a linear function of the state: same relative tolerance.
        assert_allclose(result.s, s_hand, rtol=0, atol=1e-6 * max_abs(s_hand))
    else:
        assert result.signal_array("s") is None


@pytest.mark.parametrize("case_id", list(AGREEMENT))
def test_compiled_engine_matches_hand_written_closed_loop(case_id):
    # The compiled engine (numba kernels through odeint) against the same hand-written
    # loop and with the same bounds as the fused engine above.
    scenario, fused, loop, Y, _ = agreement_run(case_id)
    compiled = simulate(scenario.with_overrides({"simulation": {"engine": "compiled"}}),
                        fused.controller)
    assert compiled.scenario.simulation.engine == "compiled"
    assert_allclose(compiled.X, Y[:, :4], rtol=0, atol=1e-6 * max_abs(Y[:, :4]))
    dK_hand = Y[:, 4:12] - Y[0, 4:12]
    dK = compiled.K.reshape(-1, 8) - compiled.K.reshape(-1, 8)[0]
    assert_allclose(dK, dK_hand, rtol=0, atol=1e-6 * max_abs(dK_hand))


def test_control_input_matches_hand_written_law(agreement):
    scenario, result, loop, Y, _ = agreement
    u_hand = np.array([loop.control(tk, q) for tk, q in zip(result.t, Y, strict=True)])
    # The tolerances of the state comparison above, propagated to first order through
    # the control law: |du| <= ||K^T + G||_inf |dX| + 4 |dK| |X| (+ the switching term's
    # ||(lambda B)^-1 rho||_inf |d(s / (|s| + eps))| for sliding).
    tol_X = 1e-6 * max_abs(Y[:, :4])
    tol_K = 1e-6 * max_abs(Y[:, 4:12] - Y[0, 4:12])
    feedback = max(np.linalg.norm(KT + loop.gain, np.inf) for KT in Y[:, 4:12].reshape(-1, 2, 4))
    tol_u = feedback * tol_X + 4.0 * tol_K * max_abs(Y[:, :4])
    if result.controller == "sliding":
        # d(s / (|s| + eps)) / ds has 2-norm <= 1 / eps.
        s_hand = np.array([loop.surface(tk, q) for tk, q in zip(result.t, Y, strict=True)])
        tol_s = 1e-6 * max_abs(s_hand)
        tol_u += np.linalg.norm(loop.switch, np.inf) * np.sqrt(2.0) * tol_s / loop.eps
    assert_allclose(result.u, u_hand, rtol=0, atol=tol_u)


# Deliberately wrong hand models: each must disagree with gyroctl by far more than the
# tolerance above, or the agreement test could not fail.
WRONG_MODELS = ["nominal plant", "Coriolis sign", "disturbance one hold late",
                "no disturbance", "adaptation gain doubled"]


@pytest.fixture
def sensitivity_run():
    return agreement_run("adaptive-moderate-matched-uncertain")


@pytest.mark.parametrize("wrong", WRONG_MODELS)
def test_agreement_check_detects_a_wrong_model(sensitivity_run, wrong):
    scenario, result, loop, Y, method = sensitivity_run
    nominal = scenario.plant.nondimensional()
    assert loop.truth != nominal and scenario.disturbance.active  # the case exercises both
    wrong_loop, wrong_scenario, shift = loop, scenario, 0
    if wrong == "nominal plant":
        wrong_loop = HandLoop(scenario, "adaptive", truth=nominal)
    elif wrong == "Coriolis sign":
        flipped = loop.truth.replace(omega_z=-loop.truth.omega_z)
        wrong_loop = HandLoop(scenario, "adaptive", truth=flipped)
    elif wrong == "disturbance one hold late":
        shift = 1
    else:
        sections = {"adaptive": MODERATE_ADAPTIVE,
                    "simulation": dict(scenario.to_dict()["simulation"])}
        if wrong == "no disturbance":
            sections["disturbance"] = UNDISTURBED
        else:
            sections["adaptive"] = dict(MODERATE_ADAPTIVE, M=2.0 * MODERATE_ADAPTIVE["M"])
        wrong_scenario = make_scenario("benchmark", **sections)
        wrong_loop = HandLoop(wrong_scenario, "adaptive", truth=loop.truth)
    Y_bad = integrate_hand(wrong_loop, wrong_scenario, result.t, method=method, shift=shift)
    # 100x the tolerance of the agreement test on X or on the adaptation.
    miss_X = max_abs(result.X - Y_bad[:, :4]) / (1e-6 * max_abs(Y[:, :4]))
    dK_hand = Y[:, 4:12] - Y[0, 4:12]
    miss_K = max_abs(result.K.reshape(-1, 8) - Y_bad[:, 4:12]) / (1e-6 * max_abs(dK_hand))
    assert max(miss_X, miss_K) > 100.0


# --- 8: the held disturbance, against the exact solution of the linear loop ----------


def exact_linear_error(scenario, controller: str, times: np.ndarray, shift: int = 0):
    """``e(t)`` when adaptation is off (M = 0, rho = 0) and ``K = K*`` of the nominal plant.

    Then ``e' = (Am + B G + dA) e + dA Xm + B fm + fu`` with ``dA = A_true - A_nominal``
    and ``G = Kf`` or ``Ke``: linear, with ``Xm' = Am Xm`` and a forcing that is
    constant on each hold interval, so ``[e, Xm, 1]`` is propagated exactly by ``expm``.
    """
    ref = scenario.reference
    nominal = scenario.plant.nondimensional()
    truth = gyroctl.draw_true_plant(nominal, scenario.uncertainty)
    dA = plant_matrix(truth) - plant_matrix(nominal)
    Am = reference_matrix(ref)
    G = (gyroctl.design_adaptive_gains(Am, B, scenario.adaptive).Kf if controller == "adaptive"
         else gyroctl.design_sliding_gains(Am, B, scenario.sliding).Ke)
    F = np.zeros((9, 9))
    F[:4, :4] = Am + B @ G + dA
    F[:4, 4:8] = dA
    F[4:8, 4:8] = Am
    y = np.concatenate([scenario.simulation.x0 - reference_state(ref, 0.0),
                        reference_state(ref, 0.0), [1.0]])
    out = np.full((len(times), 4), np.nan)
    out[0] = y[:4]
    for a, b, fm, fu in hold_pieces(scenario, float(times[-1]), shift):
        F[:4, 8] = B @ fm + fu
        mask = (times > a) & (times <= b)
        for i in np.flatnonzero(mask):
            out[i] = (expm(F * (times[i] - a)) @ y)[:4]
        y = expm(F * (b - a)) @ y
    return out


# Without adaptation the loop keeps K = K* of the nominal plant, so the +-10 % plant
# error dA enters e' unopposed: only the literal, high-gain designs stay stable with it
# (a contracting loop, as GLOBAL_ERROR_FACTOR assumes); the moderate ones use the
# nominal plant.
LINEAR_CASES = [
    ("adaptive-moderate-nominal-hold-on-grid", "adaptive",
     {"adaptive": dict(MODERATE_ADAPTIVE, M=0.0)}, 0.1, False),
    ("adaptive-literal-uncertain-hold-off-grid", "adaptive", {"adaptive": {"M": 0.0}}, 0.07, True),
    ("sliding-moderate-nominal-hold-off-grid", "sliding",
     {"sliding": dict(MODERATE_SLIDING, M=0.0, rho=0.0)}, 0.07, False),
    ("sliding-literal-uncertain-hold-on-grid", "sliding",
     {"sliding": {"M": 0.0, "rho": 0.0}}, 0.1, True),
]


@pytest.fixture(scope="module", params=LINEAR_CASES, ids=[c[0] for c in LINEAR_CASES])
def linear_disturbed(request):
    _, controller, sections, hold, uncertain = request.param
    ref = gyroctl.load_scenario("benchmark").reference
    scenario = make_scenario(
        "benchmark", **copy.deepcopy(sections),
        disturbance={"matched_std": 1.0, "unmatched_std": 0.5, "hold": hold, "seed": 7},
        uncertainty={"enabled": uncertain, "seed": 11},
        simulation=dict(TIGHT, t_final=1.0, n_points=21, k0_scale=1.0,
                        x0=ref.initial_state().tolist()))
    return scenario, controller, simulate(scenario, controller)


def test_held_disturbance_is_constant_on_each_hold_interval(linear_disturbed):
    scenario, controller, result = linear_disturbed
    e_exact = exact_linear_error(scenario, controller, result.t)
    assert max_abs(e_exact) > 1e-2  # the disturbance and the uncertainty do drive e
    # Global BDF error: GLOBAL_ERROR_FACTOR times the local tolerance rtol |X| + atol.
    sim = scenario.simulation
    tol = GLOBAL_ERROR_FACTOR * (sim.rtol * max_abs(result.X) + sim.atol)
    assert_allclose(result.e, e_exact, rtol=0, atol=tol)
    # The same check rejects the sequence read one interval late (by > 100x tol).
    e_late = exact_linear_error(scenario, controller, result.t, shift=1)
    assert max_abs(result.e - e_late) > 100.0 * tol


# --- 2: the ideal equilibrium --------------------------------------------------------

# (id, controller, t_final, overrides, solver tolerances): the literal sliding loop
# (boundary-layer gain rho / epsilon = 1e6) runs at the preset tolerances, to stay fast.
EQUILIBRIUM_CASES = [
    ("adaptive-literal", "adaptive", 1.0, {}, TIGHT),
    ("sliding-literal", "sliding", 0.2, {}, {}),
    ("adaptive-moderate", "adaptive", 2.0, {"adaptive": MODERATE_ADAPTIVE}, TIGHT),
    ("sliding-moderate", "sliding", 1.0, {"sliding": MODERATE_SLIDING}, TIGHT),
]


@pytest.mark.parametrize("controller, t_final, sections, tolerances",
                         [c[1:] for c in EQUILIBRIUM_CASES], ids=[c[0] for c in EQUILIBRIUM_CASES])
def test_ideal_gain_and_matched_initial_state_stay_at_equilibrium(controller, t_final, sections,
                                                                  tolerances):
    ref = gyroctl.load_scenario("benchmark").reference
    scenario = make_scenario(
        "benchmark", **copy.deepcopy(sections), disturbance=UNDISTURBED, uncertainty=NOMINAL,
        simulation=dict(tolerances, t_final=t_final, n_points=201, k0_scale=1.0,
                        x0=ref.initial_state().tolist()))
    result = simulate(scenario, controller)
    sim = scenario.simulation
    K_star = ideal_gain_T(scenario.plant.nondimensional(), ref)
    max_X = max_abs(result.X)
    # e = 0 solves the loop exactly; what remains is the solver's global error,
    # GLOBAL_ERROR_FACTOR times its local tolerance.
    e_tol = GLOBAL_ERROR_FACTOR * (sim.rtol * max_X + sim.atol)
    assert max_abs(result.e) <= e_tol
    # The update laws are proportional to e (or s): integrating them bounds the drift,
    # |K(t) - K*| <= t_final ||gain|| max|drive| max|X|; 2x for the maximum of the drive
    # between output samples (K' vanishes with the drive, so has no solver error of its own).
    if controller == "adaptive":
        Am = reference_matrix(ref)
        a = scenario.adaptive
        Kf = gyroctl.design_adaptive_gains(Am, B, a).Kf
        P = solve_continuous_lyapunov((Am + B @ Kf).T, -a.Q)
        gain, drive = a.M @ B.T @ P, result.e
    else:
        lam = scenario.sliding.lambda_
        # s = lambda e - z with z' = lambda Acl e: its error is at most lambda times e's.
        assert max_abs(result.s) <= np.linalg.norm(lam, 2) * e_tol
        gain, drive = scenario.sliding.M @ B.T @ lam.T, result.s
    K_tol = 2.0 * t_final * np.linalg.norm(gain, 2) * max_abs(drive) * max_X
    assert_allclose(result.K, np.broadcast_to(K_star, result.K.shape), rtol=0, atol=K_tol)
    # The estimates are combinations of K's entries with weights summing to <= 1 (plus
    # the round-off of adding w1**2 or w2**2): the true parameters, to K_tol.
    for name, value in scenario.plant.nondimensional().as_dict().items():
        assert_allclose(result.estimates[name], value, rtol=1e-14, atol=K_tol)


# --- 3: adaptation off, the error follows the linear closed loop --------------------

E0 = np.array([0.5, -1.0, 0.3, 0.8])

LINEAR_FREE_CASES = [
    ("adaptive-literal", "adaptive", 2.0, {"adaptive": {"M": 0.0}}),
    ("adaptive-moderate", "adaptive", 5.0, {"adaptive": dict(MODERATE_ADAPTIVE, M=0.0)}),
    ("sliding-literal-rho0", "sliding", 1.0, {"sliding": {"M": 0.0, "rho": 0.0}}),
    ("sliding-moderate-rho0", "sliding", 5.0,
     {"sliding": dict(MODERATE_SLIDING, M=0.0, rho=0.0)}),
]


@pytest.mark.parametrize("controller, t_final, sections",
                         [c[1:] for c in LINEAR_FREE_CASES], ids=[c[0] for c in LINEAR_FREE_CASES])
def test_without_adaptation_error_follows_linear_closed_loop(controller, t_final, sections):
    ref = gyroctl.load_scenario("benchmark").reference
    scenario = make_scenario(
        "benchmark", **copy.deepcopy(sections), disturbance=UNDISTURBED, uncertainty=NOMINAL,
        simulation=dict(TIGHT, t_final=t_final, n_points=101, k0_scale=1.0,
                        x0=(ref.initial_state() + E0).tolist()))
    result = simulate(scenario, controller)
    Am = reference_matrix(ref)
    G = (gyroctl.design_adaptive_gains(Am, B, scenario.adaptive).Kf if controller == "adaptive"
         else gyroctl.design_sliding_gains(Am, B, scenario.sliding).Ke)
    e_exact = np.array([expm((Am + B @ G) * t) @ E0 for t in result.t])
    sim = scenario.simulation
    tol = GLOBAL_ERROR_FACTOR * (sim.rtol * max_abs(result.X) + sim.atol)
    assert_allclose(result.e, e_exact, rtol=0, atol=tol)
    # M = 0: K' is exactly zero, so K stays at K(0) = K* (gyroctl's formula for K* is this
    # one: equal to round-off).
    K_star = ideal_gain_T(scenario.plant.nondimensional(), ref)
    assert_allclose(result.K, np.broadcast_to(K_star, result.K.shape), rtol=1e-15, atol=0)
    assert np.all(np.isnan(result.V))  # V needs M^-1
    if controller == "sliding":
        # d(lambda e)/dt = lambda Acl e = z', so s = lambda e - z stays at lambda e(0).
        # z is a pure integrator (no contraction), so its global error is the sum of its
        # local errors, not a multiple of one: measured <= 0.6 ||lambda|| times the e
        # tolerance; 10x allows a 15x margin.
        lam = scenario.sliding.lambda_
        s_tol = 10.0 * np.linalg.norm(lam, 2) * tol
        assert_allclose(result.s, np.broadcast_to(lam @ E0, result.s.shape), rtol=0, atol=s_tol)


# --- 4: the Lyapunov function -------------------------------------------------------

LYAPUNOV_CASES = {
    "adaptive-moderate": ("adaptive", 3.0, {"adaptive": MODERATE_ADAPTIVE}, TIGHT, 2001),
    "sliding-moderate": ("sliding", 2.0, {"sliding": MODERATE_SLIDING}, TIGHT, 4001),
    "adaptive-literal": ("adaptive", 1.0, {}, {}, 2001),
    "sliding-literal": ("sliding", 0.2, {}, {}, 2001),
}


@functools.cache
def lyapunov_simulation(case_id: str):
    controller, t_final, sections, tolerances, n = LYAPUNOV_CASES[case_id]
    scenario = make_scenario("benchmark", **copy.deepcopy(sections), disturbance=UNDISTURBED,
                             uncertainty=NOMINAL,
                             simulation=dict(tolerances, t_final=t_final, n_points=n))
    return scenario, simulate(scenario, controller)


@pytest.fixture
def lyapunov_run(request):
    return lyapunov_simulation(request.param)


@pytest.mark.parametrize("lyapunov_run", list(LYAPUNOV_CASES), indirect=True)
def test_lyapunov_function_is_non_increasing(lyapunov_run):
    scenario, result = lyapunov_run
    V = result.V
    assert np.all(np.isfinite(V))
    # V is a quadratic form of states each known to relative accuracy ~rtol, so the
    # sampled V can wobble by ~rtol V(0); 10x that is allowed.
    tol = 10.0 * scenario.simulation.rtol * V[0]
    assert np.max(np.diff(V)) <= tol
    assert V[0] - V[-1] > 10.0 * tol  # and it does decrease, by much more than that


# Only the moderate loops: the literal ones' transients (time constant 1/6000) fall
# between output samples, so their integral cannot be computed from the samples.
@pytest.mark.parametrize("lyapunov_run", ["adaptive-moderate", "sliding-moderate"],
                         indirect=True)
def test_lyapunov_derivative_matches_theorem(lyapunov_run):
    """V(T) - V(0) = -int e^T Q e / 2 (Theorem 1), -int s^T rho s / (|s| + eps) (Theorem 2).

    (With the 1/2 of V, docs/theory.rst; the paper writes -e^T Q e.)
    """
    scenario, result = lyapunov_run
    t = result.t
    if result.controller == "adaptive":
        rate = -0.5 * np.einsum("ni,ij,nj->n", result.e, scenario.adaptive.Q, result.e)
    else:
        s, sl = result.s, scenario.sliding
        rate = -np.einsum("ni,ij,nj->n", s, sl.rho, s) / (np.linalg.norm(s, axis=1) + sl.epsilon)
    integral = simpson(rate, x=t)
    # Quadrature error, estimated by Simpson on every other sample (Richardson), plus
    # the solver's relative accuracy on V; 10x both.
    quadrature = abs(integral - simpson(rate[::2], x=t[::2]))
    tol = 10.0 * (quadrature + scenario.simulation.rtol * result.V[0])
    assert tol < 0.01 * abs(integral)  # the check is sharp
    assert_allclose(result.V[-1] - result.V[0], integral, rtol=0, atol=tol)


# --- 5: reproducibility -------------------------------------------------------------

SEEDED = """
[simulation]
t_final = 0.5
n_points = 51
[adaptive]
poles = [-1.0, -2.0, -3.0, -4.0]
M = 100.0
[sliding]
poles = [-1.0, -2.0, -3.0, -4.0]
rho = 5.0
epsilon = 0.5
M = 1.0
[disturbance]
matched_std = 1.0
unmatched_std = 0.5
seed = {dseed}
[uncertainty]
enabled = true
seed = {useed}
"""


def seeded(write_config, dseed: int = 3, useed: int = 4):
    path = write_config(SEEDED.format(dseed=dseed, useed=useed), f"seed_{dseed}_{useed}.toml")
    return gyroctl.load_scenario("benchmark", path)


@pytest.mark.parametrize("controller", ["adaptive", "sliding"])
def test_same_seeds_give_bit_identical_results(write_config, controller):
    first = simulate(seeded(write_config), controller)
    second = simulate(seeded(write_config), controller)
    for name in ("t", "X", "K", "u", "V"):
        assert np.array_equal(getattr(first, name), getattr(second, name)), name
    assert first.truth == second.truth


def test_different_seeds_give_different_results(write_config):
    base = simulate(seeded(write_config), "adaptive")
    other_disturbance = simulate(seeded(write_config, dseed=5), "adaptive")
    other_plant = simulate(seeded(write_config, useed=6), "adaptive")
    assert other_disturbance.truth == base.truth  # the disturbance seed moves only f(t)
    assert other_plant.truth != base.truth
    for other in (other_disturbance, other_plant):
        assert not np.array_equal(other.X, base.X)
        assert not np.array_equal(other.K, base.K)
        # Not round-off either: a different realisation moves the state by O(0.01) or more.
        assert max_abs(other.X - base.X) > 1e-3


# --- 6: divergence ------------------------------------------------------------------

NON_HURWITZ = [[100.0, 0.0, 0.0, 0.0], [0.0, 0.0, 100.0, 0.0]]  # Acl eigenvalues +-7.4, +-8.6
NEGATIVE_DAMPING = [[0.0, 5.0, 0.0, 0.0], [0.0, 0.0, 0.0, 5.0]]  # Acl eigenvalues 2.5 +- ...


def test_divergence_raises_naming_sliding_controller_and_time(write_config):
    path = write_config(f"""
[sliding]
Ke = {NON_HURWITZ}
[simulation]
t_final = 5.0
divergence_bound = 1e3
""")
    with pytest.raises(DivergenceError) as info:
        simulate(gyroctl.load_scenario("benchmark", path), "sliding")
    err = info.value
    assert err.controller == "sliding"
    assert 0.0 < err.time < 5.0
    assert "sliding" in str(err) and f"t = {err.time:.6g}" in str(err)


def test_divergence_raises_naming_adaptive_controller():
    scenario = make_scenario("benchmark", adaptive={"Kf": NEGATIVE_DAMPING},
                             simulation={"t_final": 5.0, "divergence_bound": 1e3})
    with pytest.raises(DivergenceError, match=r"adaptive controller diverged at t = ") as info:
        simulate(scenario, "adaptive")
    assert info.value.controller == "adaptive" and 0.0 < info.value.time < 5.0


def test_adaptive_loop_without_lyapunov_solution_is_a_design_error():
    # Acl with eigenvalues +-a has no unique P, so the adaptive law (16) is undefined.
    scenario = make_scenario("benchmark", adaptive={"Kf": NON_HURWITZ})
    with pytest.raises(DesignError, match="Lyapunov"):
        build_closed_loop(scenario, "adaptive", t_final=1.0)


@pytest.mark.parametrize("engine", ["fused", "compiled"])
@pytest.mark.parametrize("controller, gain", [("adaptive", NEGATIVE_DAMPING),
                                              ("sliding", NON_HURWITZ)])
def test_divergence_time_is_when_the_state_crosses_the_bound(controller, gain, engine):
    # Adaptation off: X = Xm + expm(Acl t) e(0) exactly, so the crossing time is known.
    ref = gyroctl.load_scenario("benchmark").reference
    key = "Kf" if controller == "adaptive" else "Ke"
    off = {key: gain, "M": 0.0} if controller == "adaptive" else {key: gain, "M": 0.0, "rho": 0.0}
    bound, t_final = 1e3, 5.0
    scenario = make_scenario("benchmark", **{controller: off}, disturbance=UNDISTURBED,
                             uncertainty=NOMINAL,
                             simulation={"t_final": t_final, "k0_scale": 1.0,
                                         "divergence_bound": bound, "engine": engine})
    with pytest.raises(DivergenceError, match=r"\|state\| = .* > divergence_bound = 1000") \
            as info:
        simulate(scenario, controller)
    assert info.value.controller == controller
    dt = 1e-4
    step = expm((reference_matrix(ref) + B @ np.array(gain)) * dt)
    e = scenario.simulation.x0 - reference_state(ref, 0.0)
    t_cross = None
    for k in range(int(t_final / dt)):
        if max_abs(reference_state(ref, k * dt) + e) > bound:
            t_cross = k * dt
            break
        e = step @ e
    assert t_cross is not None
    # Detected at the first right-hand-side evaluation beyond the bound: no later than
    # one solver step (max_step) after the crossing, no earlier than the crossing less
    # the resolution dt of this search.
    assert t_cross - dt <= info.value.time <= t_cross + scenario.simulation.max_step


# --- segmenting and the public entry points ------------------------------------------


@pytest.mark.parametrize("hold, n_points", [(0.1, 21), (0.07, 21), (0.1, 3)])
def test_segments_cut_at_every_hold_boundary(hold, n_points):
    scenario = make_scenario("benchmark", disturbance={"hold": hold},
                             simulation={"t_final": 1.0, "n_points": n_points})
    loop = build_closed_loop(scenario, "adaptive")
    grid = np.linspace(0.0, 1.0, n_points)
    segments = loop.segments(grid)
    starts = np.array([a for a, _, _ in segments])
    ends = np.array([b for _, b, _ in segments])
    assert starts[0] == 0.0 and ends[-1] == 1.0
    assert_array_equal(starts[1:], ends[:-1])  # contiguous
    assert np.all(ends > starts)
    boundaries = np.arange(1, loop.held.n_holds) * hold
    for c in boundaries[boundaries < 1.0]:
        # every boundary is a segment edge (to round-off: a cut may be snapped to the grid)
        assert np.min(np.abs(ends - c)) <= 1e-9
    for a, b, params in segments:
        # each segment lies in one hold interval, and carries its index
        k = params["hold_index"]
        assert k * hold - 1e-9 <= a and b <= (k + 1) * hold + 1e-9


def test_simulate_reports_progress_up_to_the_horizon():
    calls = []
    scenario = make_scenario("benchmark", adaptive=MODERATE_ADAPTIVE,
                             simulation={"t_final": 0.2, "n_points": 11})
    simulate(scenario, "adaptive", progress=lambda done, total: calls.append((done, total)))
    done = [d for d, _ in calls]
    assert {total for _, total in calls} == {0.2}
    assert done == sorted(done) and done[-1] == 0.2


def test_t_final_argument_overrides_the_scenario():
    scenario = make_scenario("benchmark", adaptive=MODERATE_ADAPTIVE,
                             simulation={"t_final": 5.0, "n_points": 11})
    result = simulate(scenario, "adaptive", t_final=0.1)
    assert_array_equal(result.t, np.linspace(0.0, 0.1, 11))


@pytest.mark.parametrize("controller, t_final", [("pid", None), ("adaptive", 0.0),
                                                 ("adaptive", float("nan"))])
def test_bad_controller_or_horizon_is_a_parameter_error(controller, t_final):
    with pytest.raises(ParameterError):
        build_closed_loop(gyroctl.load_scenario("benchmark"), controller, t_final=t_final)

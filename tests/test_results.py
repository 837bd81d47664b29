"""Tests of :class:`gyroctl.results.SimulationResult` as :func:`gyroctl.simulation.simulate`
fills it: shapes, the summary, SI conversion and the consistency of the derived arrays
(estimates, V, u, e) with the states, written here from docs/paper-notes.md.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.linalg import solve_continuous_lyapunov

import gyroctl
from gyroctl.metrics import rms_tracking_error
from gyroctl.simulation import simulate

B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
PARAMS = ("dxx", "dyy", "dxy", "wx2", "wy2", "wxy", "omega_z")
T_FINAL, N_POINTS = 0.5, 101
# Every derived array is a few products and sums of O(1e2..1e4) numbers: 1e-12 of the
# largest magnitude involved is far above round-off and far below any wrong formula.
ROUNDOFF = 1e-12


def scenario_for(controller: str) -> gyroctl.Scenario:
    data = copy.deepcopy(gyroctl.load_scenario("benchmark").to_dict())
    gains = {"adaptive": {"poles": [-1.0, -2.0, -3.0, -4.0], "M": 100.0},
             "sliding": {"poles": [-1.0, -2.0, -3.0, -4.0], "rho": 5.0, "epsilon": 0.5,
                         "M": 1.0}}[controller]
    data[controller].pop("Kf" if controller == "adaptive" else "Ke")
    data[controller].update(gains)
    data["simulation"].update(t_final=T_FINAL, n_points=N_POINTS)
    data["disturbance"].update(matched_std=1.0, unmatched_std=0.5)  # both channels, seeded
    return gyroctl.scenario_from_dict(data, name=f"benchmark ({controller} test)")


@pytest.fixture(scope="module", params=["adaptive", "sliding"])
def run(request):
    scenario = scenario_for(request.param)
    return scenario, simulate(scenario, request.param)


def si_factors(plant) -> dict[str, float]:
    """Damping * m w0, stiffness * m w0**2, rate * w0 (paper-notes section 1)."""
    mw, mw2 = plant.m * plant.w0, plant.m * plant.w0**2
    return {"dxx": mw, "dyy": mw, "dxy": mw, "wx2": mw2, "wy2": mw2, "wxy": mw2,
            "omega_z": plant.w0}


def ideal_gain_T(p, ref) -> np.ndarray:
    w1s, w2s = ref.x_frequency**2, ref.y_frequency**2
    return np.array([[p.wx2 - w1s, p.dxx, p.wxy, p.dxy - 2.0 * p.omega_z],
                     [p.wxy, p.dxy + 2.0 * p.omega_z, p.wy2 - w2s, p.dyy]])


def test_shapes(run):
    _, r = run
    n = N_POINTS
    assert_array_equal(r.t, np.linspace(0.0, T_FINAL, n))  # the requested output grid
    assert r.X.shape == (n, 4) and r.Xm.shape == (n, 4) and r.e.shape == (n, 4)
    assert r.u.shape == (n, 2)
    assert r.K.shape == (n, 2, 4)
    assert r.V.shape == (n,)
    assert r.K_star.shape == (2, 4)
    assert set(r.estimates) == set(PARAMS)
    assert all(v.shape == (n,) for v in r.estimates.values())
    if r.controller == "sliding":  # the sliding law's own array (its signal_arrays)
        assert r.s.shape == (n, 2)
        assert_array_equal(r.signal_array("s"), r.stack(("s1", "s2")))
    else:
        assert r.signal_array("s") is None and not hasattr(r, "s")
    for a in (r.X, r.Xm, r.u, r.K, r.V):
        assert np.all(np.isfinite(a))


def test_arrays_written_to_npz(run):
    _, r = run
    arrays = r.arrays()
    expected = {"t", "X", "Xm", "e", "u", "K", "V", "K_star", "omega_z_hat",
                *(f"{p}_hat" for p in PARAMS)}
    expected |= set(r.signals) | set(r.states)  # every signal and state by name
    assert set(arrays) == expected | ({"s"} if r.controller == "sliding" else set())
    assert_array_equal(arrays["omega_z_hat"], r.estimates["omega_z"])


def test_summary_keys_and_values(run):
    scenario, r = run
    summary = r.summary()
    for key in ("controller", "t_final", "truth", "final_estimates", "rms_tracking_error",
                "max_abs_tracking_error_final"):
        assert key in summary, key
    assert summary["controller"] == r.controller
    assert summary["t_final"] == T_FINAL
    for key in ("truth", "final_estimates"):
        assert set(summary[key]) == {"nondimensional", "si"}
        for units in ("nondimensional", "si"):
            assert list(summary[key][units]) == list(PARAMS)
    json.dumps(summary)  # the CLI writes it as JSON
    assert summary["max_abs_tracking_error_final"] == np.max(np.abs(r.X[-1] - r.Xm[-1]))
    # RMS of |e| over the last 10 % of the horizon (the documented window).
    # The window holds output times only (0.9 T is one), so the trapezoid rule on its
    # samples is the definition of gyroctl.metrics.rms; computed here with numpy.
    window = r.t >= 0.9 * T_FINAL - 1e-12
    tw, e2 = r.t[window], np.sum((r.X - r.Xm)[window] ** 2, axis=1)
    rms = np.sqrt(np.trapezoid(e2, tw) / (tw[-1] - tw[0]))
    assert_allclose(summary["rms_tracking_error"], rms, rtol=ROUNDOFF)
    assert_allclose(rms_tracking_error(r.t, r.e), rms, rtol=ROUNDOFF)
    for p in PARAMS:
        final, true = summary["final_estimates"]["nondimensional"][p], \
            summary["truth"]["nondimensional"][p]
        assert final == r.estimates[p][-1]
        assert_allclose(summary["relative_estimate_error"][p], abs(final - true) / abs(true),
                        rtol=ROUNDOFF)


def test_si_conversion_is_consistent_with_estimates(run):
    scenario, r = run
    factor = si_factors(scenario.plant)
    final = r.final_estimates()
    truth = r.truth_dict()
    for p in PARAMS:
        # one multiplication each: round-off only
        assert_allclose(final["si"][p], final["nondimensional"][p] * factor[p], rtol=ROUNDOFF)
        assert_allclose(truth["si"][p], truth["nondimensional"][p] * factor[p], rtol=ROUNDOFF)
        assert_allclose(r.estimates_si[p], r.estimates[p] * factor[p], rtol=ROUNDOFF)
    # omega_z is not perturbed by the uncertainty: its SI truth is the configured rate.
    assert_allclose(truth["si"]["omega_z"], scenario.plant.omega_z, rtol=ROUNDOFF)
    # and the SI truth of the nominal plant is the [plant] section (a round trip).
    nominal = scenario.plant.nondimensional().as_dict()
    plant = scenario.plant
    si_plant = {"dxx": plant.dxx, "dyy": plant.dyy, "dxy": plant.dxy, "wx2": plant.kxx,
                "wy2": plant.kyy, "wxy": plant.kxy, "omega_z": plant.omega_z}
    for p in PARAMS:
        assert_allclose(nominal[p] * factor[p], si_plant[p], rtol=ROUNDOFF)


def test_estimates_are_read_from_K_as_in_section_3(run):
    scenario, r = run
    K, ref = r.K, scenario.reference
    expected = {
        "dxx": K[:, 0, 1], "dyy": K[:, 1, 3], "dxy": 0.5 * (K[:, 1, 1] + K[:, 0, 3]),
        "wx2": K[:, 0, 0] + ref.x_frequency**2, "wy2": K[:, 1, 2] + ref.y_frequency**2,
        "wxy": 0.5 * (K[:, 0, 2] + K[:, 1, 0]), "omega_z": 0.25 * (K[:, 1, 1] - K[:, 0, 3]),
    }
    scale = np.abs(K).max() + max(ref.x_frequency, ref.y_frequency) ** 2
    for p in PARAMS:
        assert_allclose(r.estimates[p], expected[p], rtol=0, atol=ROUNDOFF * scale)


def test_truth_nominal_and_ideal_gain(run):
    scenario, r = run
    nominal = scenario.plant.nondimensional()
    assert r.nominal == nominal
    assert r.truth == gyroctl.draw_true_plant(nominal, scenario.uncertainty)
    assert r.truth != nominal  # the benchmark preset draws a perturbed plant
    assert_allclose(r.K_star, ideal_gain_T(r.truth, scenario.reference), rtol=ROUNDOFF)
    # K(0) = k0_scale K* of the *nominal* plant (the controller knows only that one)
    assert_allclose(r.K[0], scenario.simulation.k0_scale * ideal_gain_T(nominal, scenario.reference),
                    rtol=ROUNDOFF)


def test_disturbance_bounds_are_the_realised_maxima(run):
    scenario, r = run
    held = gyroctl.held_disturbance(scenario.disturbance, T_FINAL)
    assert r.alpha_m == np.max(np.linalg.norm(held.matched, axis=1))
    assert r.alpha_u == np.max(np.linalg.norm(held.unmatched, axis=1))
    assert r.alpha_m > 0.0 and r.alpha_u > 0.0


def test_reference_and_error_arrays(run):
    scenario, r = run
    ref = scenario.reference
    a1, w1, a2, w2 = ref.x_amplitude, ref.x_frequency, ref.y_amplitude, ref.y_frequency
    t = r.t
    Xm = np.column_stack([a1 * np.sin(w1 * t), a1 * w1 * np.cos(w1 * t),
                          a2 * np.sin(w2 * t), a2 * w2 * np.cos(w2 * t)])
    # The reference model is integrated with the plant, so Xm carries the solver's
    # error: controlled to rtol = 1e-6 per step, and over this half period it stays of
    # that order (measured 3.5e-8 of max|Xm|; rtol * max|Xm| is a 30x margin).
    assert_allclose(r.Xm, Xm, rtol=0, atol=scenario.simulation.rtol * np.abs(Xm).max())
    assert_array_equal(r.e, r.X - r.Xm)
    assert_array_equal(r.X[0], scenario.simulation.x0)


def test_control_input_is_the_law_applied_to_the_states(run):
    scenario, r = run
    ref = scenario.reference
    e = r.X - r.Xm
    if r.controller == "adaptive":
        Kf = gyroctl.design_adaptive_gains(ref.Am, B, scenario.adaptive).Kf
        u = np.einsum("nij,nj->ni", r.K, r.X) + e @ Kf.T
        scale = np.abs(r.K).max() * np.abs(r.X).max() + np.abs(Kf).max() * np.abs(e).max()
    else:
        sl = scenario.sliding
        Ke = gyroctl.design_sliding_gains(ref.Am, B, sl).Ke
        W = np.linalg.solve(sl.lambda_ @ B, sl.rho)
        direction = r.s / (np.linalg.norm(r.s, axis=1, keepdims=True) + sl.epsilon)
        u = np.einsum("nij,nj->ni", r.K, r.X) + e @ Ke.T - direction @ W.T
        scale = np.abs(r.K).max() * np.abs(r.X).max() + np.abs(Ke).max() * np.abs(e).max() \
            + np.abs(W).max() * (1.0 + np.abs(r.s).max() / sl.epsilon)
    # sums of 8 products: 8 * ROUNDOFF of the largest product
    assert_allclose(r.u, u, rtol=0, atol=8.0 * ROUNDOFF * scale)


def test_lyapunov_function_values(run):
    scenario, r = run
    ref = scenario.reference
    K_tilde = r.K - ideal_gain_T(r.truth, ref)  # K~ against the TRUE plant
    settings = scenario.adaptive if r.controller == "adaptive" else scenario.sliding
    Minv = np.linalg.inv(settings.M)
    gain_term = 0.5 * np.array([np.trace(k.T @ Minv @ k) for k in K_tilde])
    if r.controller == "adaptive":
        Kf = gyroctl.design_adaptive_gains(ref.Am, B, settings).Kf
        P = solve_continuous_lyapunov((ref.Am + B @ Kf).T, -settings.Q)
        e = r.X - r.Xm
        V = 0.5 * np.einsum("ni,ij,nj->n", e, P, e) + gain_term
    else:
        V = 0.5 * np.sum(r.s**2, axis=1) + gain_term
        # s(0) = lambda e(0): the integral term starts at zero
        assert_allclose(r.s[0], settings.lambda_ @ (r.X[0] - r.Xm[0]), rtol=ROUNDOFF)
    # P from two Lyapunov solvers agrees to ~1e-12 of ||P||, and V is quadratic in it.
    assert_allclose(r.V, V, rtol=1e-9)

"""The thermomechanical force and the exact noise step (gyroctl.thermal): known answers.

Every statistical check states its tolerance from the sampling error of the estimate it
judges: the number of effectively independent samples follows from the correlation of
the process (computed exactly from the step's exponential), and the tolerance is four
standard errors. The runs are seeded, so each check is deterministic; four standard
errors is the margin a change of seed (or of platform, which changes the last bits)
still passes with probability 1 - 6e-5.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import expm, solve_discrete_lyapunov

from gyroctl import GyroParameters, ParameterError, load_scenario, sampled
from gyroctl.kernels import HAVE_NUMBA
from gyroctl.plant import plant_matrices
from gyroctl.simulation import build_closed_loop, run_closed_loop, simulate
from gyroctl.thermal import (
    BOLTZMANN,
    ThermalForce,
    check_thermal,
    exact_response,
    noise_factor,
    stationary_covariance,
    thermal_psd,
    van_loan,
)

T_KELVIN = 300.0


def _plant_covariance(gyro: GyroParameters, temperature: float = T_KELVIN) -> np.ndarray:
    nd = gyro.nondimensional()
    S = thermal_psd(temperature, gyro.m, gyro.w0, gyro.q0, nd.dxx, nd.dyy, nd.dxy)
    return ThermalForce(psd=S, seed=0).plant_covariance()


def test_the_nondimensional_psd_is_the_si_psd_rescaled():
    # An independent route: the SI two-sided PSD 2 k_B T c [N^2/Hz], with forces divided
    # by m w0^2 q0 and delta(t) = w0 delta(tau), is 2 k_B T c w0 / (m w0^2 q0)^2.
    g = load_scenario("fei2012").plant
    nd = g.nondimensional()
    S = thermal_psd(T_KELVIN, g.m, g.w0, g.q0, nd.dxx, nd.dyy, nd.dxy)
    for (i, j), c in {(0, 0): g.dxx, (1, 1): g.dyy, (0, 1): g.dxy}.items():
        si = 2.0 * BOLTZMANN * T_KELVIN * c
        assert_allclose(S[i, j], si * g.w0 / (g.m * g.w0**2 * g.q0) ** 2, rtol=1e-12)


@pytest.mark.parametrize("preset", ["fei2012", "benchmark"])
def test_the_stationary_state_is_the_boltzmann_distribution(preset):
    # The Lyapunov solution of the presets' own plants (cross damping, cross stiffness
    # and the Coriolis coupling included) is k_B T K^-1 for the positions and
    # (k_B T / m) I for the velocities, with no correlation between them: an algebraic
    # identity, so to round-off of the Lyapunov solver (cond(A) ~ 1e6 for fei2012).
    g = load_scenario(preset).plant
    nd = g.nondimensional()
    A, _ = plant_matrices(nd)
    P = stationary_covariance(A, _plant_covariance(g))
    unit = BOLTZMANN * T_KELVIN / (g.m * g.w0**2 * g.q0**2)  # k_B T in units of m w0^2 q0^2
    K = np.array([[nd.wx2, nd.wxy], [nd.wxy, nd.wy2]])
    pos, vel = np.ix_([0, 2], [0, 2]), np.ix_([1, 3], [1, 3])
    assert_allclose(P[pos], unit * np.linalg.inv(K), rtol=1e-8)
    assert_allclose(P[vel], unit * np.eye(2), rtol=1e-8, atol=1e-8 * unit)
    assert_allclose(P[np.ix_([0, 2], [1, 3])], 0.0, atol=1e-8 * unit)
    # and control.lyap agrees with scipy's solver
    assert_allclose(control.lyap(A, _plant_covariance(g)), P, rtol=1e-8, atol=1e-12 * unit)


def test_the_exact_step_has_the_continuous_stationary_covariance_as_its_fixed_point():
    # Exact discretisation: P = Phi P Phi^T + Q_h holds for the continuous P at any step.
    g = load_scenario("benchmark").plant
    A, _ = plant_matrices(g.nondimensional())
    Qc = _plant_covariance(g)
    P = stationary_covariance(A, Qc)
    for h in (1e-3, 0.05, 0.7):
        Phi, Qd = van_loan(A, Qc, h)
        assert_allclose(Phi, expm(A * h), rtol=1e-12,
                        atol=1e-14)
        assert_allclose(solve_discrete_lyapunov(Phi, Qd), P, rtol=1e-7, atol=1e-9 * P.max())
        L = noise_factor(Qd)
        assert_allclose(L @ L.T, Qd, rtol=1e-10, atol=1e-14 * Qd.max())


def test_van_loan_against_the_closed_form_of_a_wiener_and_an_ou_process():
    # Ornstein-Uhlenbeck x' = -a x + w, PSD s: Q_h = s (1 - e^{-2 a h}) / (2 a).
    a, s, h = 0.7, 3.0, 0.4
    Phi, Qd = van_loan(np.array([[-a]]), np.array([[s]]), h)
    assert_allclose(Phi[0, 0], math.exp(-a * h), rtol=1e-14)
    assert_allclose(Qd[0, 0], s * (1 - math.exp(-2 * a * h)) / (2 * a), rtol=1e-13)
    # Integrated white noise (a free mass), noise on the velocity: [[h^3/3, h^2/2], ...]
    Phi, Qd = van_loan(np.array([[0.0, 1.0], [0.0, 0.0]]), np.diag([0.0, s]), h)
    assert_allclose(Qd, s * np.array([[h**3 / 3, h**2 / 2], [h**2 / 2, h]]), rtol=1e-13)


def _effective_samples(Phi: np.ndarray, P: np.ndarray, i: int, n: int) -> float:
    """Independent samples in n steps of the estimate mean(x_i^2) of a stationary Gaussian
    AR(1) vector process: Var(mean x^2) = (2 P_ii^2 / n) (1 + 2 sum_k rho_k^2), with
    rho_k = (Phi^k P)_ii / P_ii (Isserlis: Cov(x_0^2, x_k^2) = 2 Cov(x_0, x_k)^2)."""
    C, total = P.copy(), 0.0
    for _ in range(200_000):
        C = Phi @ C
        rho2 = (C[i, i] / P[i, i]) ** 2
        total += rho2
        if rho2 < 1e-14 and abs(C[i, i]) < 1e-7 * P[i, i]:
            break
    return n / (1.0 + 2.0 * total)


def _free_run(g: GyroParameters, h: float, n: int, seed: int):
    """The uncontrolled plant under the thermal force alone, stepped exactly, started in
    its stationary state (so no transient enters the averages)."""
    A, _ = plant_matrices(g.nondimensional())
    Qc = _plant_covariance(g)
    Phi, Qd = van_loan(A, Qc, h)
    P = stationary_covariance(A, Qc)
    rng = np.random.default_rng(seed)
    x0 = noise_factor(P) @ rng.standard_normal(4)
    X = exact_response(Phi, noise_factor(Qd), rng.standard_normal((n, 4)), x0)
    return X, Phi, P


# A device with no cross stiffness (so <x^2> = k_B T / kxx exactly), a rate of 100 rad/s
# (Coriolis coupling, which does no work) and a scaled damping of 0.5 per axis, so that
# 1e5 time units hold ~5e4 correlation times: 4 standard errors of <x^2> are ~2.6 %.
EQUIPARTITION_DEVICE = GyroParameters(m=1.8e-7, dxx=0.5 * 1.8e-7 * 1e3, dyy=0.6 * 1.8e-7 * 1e3,
                                      dxy=0.0, kxx=63.955, kyy=95.92, kxy=0.0, omega_z=100.0)


def test_equipartition_of_the_uncontrolled_plant():
    g = EQUIPARTITION_DEVICE
    h, n = 0.05, 2_000_000  # 1e5 time units (0.1 s), 1.2 s of work
    X, Phi, P = _free_run(g, h, n, seed=22)
    kT = BOLTZMANN * T_KELVIN
    # SI: x = q0 x', xdot = q0 w0 x'
    expected = {0: (kT / g.kxx, g.q0), 1: (kT / g.m, g.q0 * g.w0),
                2: (kT / g.kyy, g.q0), 3: (kT / g.m, g.q0 * g.w0)}
    for i, (value, scale) in expected.items():
        measured = np.mean((X[:, i] * scale) ** 2)
        n_eff = _effective_samples(Phi, P, i, n)
        tolerance = 4.0 * math.sqrt(2.0 / n_eff)  # 4 standard errors of a mean square
        assert n_eff > 2e4, n_eff  # the run spans enough correlation times
        assert abs(measured / value - 1.0) <= tolerance, (i, measured / value, tolerance)


def test_the_long_run_covariance_is_the_lyapunov_solution_of_a_damped_oscillator():
    # A single damped oscillator (the y axis decoupled: no rate, no cross terms); every
    # entry of the empirical covariance against the continuous Lyapunov solution, each
    # within 4 standard errors (Bartlett: Var(mean x_i x_j) = (1/n) sum_k (C_ii C_jj +
    # C_ij C_ji)(k), summed exactly from the step's exponential).
    g = EQUIPARTITION_DEVICE.replace(omega_z=0.0)
    h, n = 0.1, 1_000_000
    X, Phi, P = _free_run(g, h, n, seed=5)
    emp = X[:, :2].T @ X[:, :2] / n
    Pk = P[:2, :2]
    Ck = [Pk]
    for _ in range(20_000):
        Ck.append(Phi[:2, :2] @ Ck[-1])
        if np.abs(Ck[-1]).max() < 1e-9 * np.abs(Pk).max():
            break
    for i, j in ((0, 0), (0, 1), (1, 1)):
        s = sum(C[i, i] * C[j, j] + C[i, j] * C[j, i] for C in Ck[1:])
        var = (Pk[i, i] * Pk[j, j] + Pk[i, j] ** 2 + 2.0 * s) / n
        scale = math.sqrt(Pk[i, i] * Pk[j, j])
        assert abs(emp[i, j] - Pk[i, j]) <= 4.0 * math.sqrt(var) + 1e-12 * scale, (i, j)


def test_the_held_realisation_has_the_white_noise_impulse():
    S = thermal_psd(T_KELVIN, 1.8e-7, 1e3, 1e-6, 0.01, 0.02, 0.005)
    hold, n = 0.01, 200_000
    draws = ThermalForce(psd=S, seed=4).held(hold, n)
    # covariance S / hold; 4 standard errors of each entry of a sample covariance
    emp = draws.T @ draws / n
    C = S / hold
    for i, j in ((0, 0), (0, 1), (1, 1)):
        se = math.sqrt((C[i, i] * C[j, j] + C[i, j] ** 2) / n)
        assert abs(emp[i, j] - C[i, j]) <= 4.0 * se
    assert np.array_equal(draws, ThermalForce(psd=S, seed=4).held(hold, n))


def test_a_coarse_held_realisation_is_refused_naming_the_hold():
    s = load_scenario("benchmark")
    with pytest.raises(ParameterError, match=r"disturbance\.hold"):
        s.with_overrides({"disturbance": {"temperature": 300.0, "hold": 0.1}})
    # 0.35 / sqrt(wy2) = 0.0152: a hold of 0.01 is fine; so is any hold on the exact path
    s.with_overrides({"disturbance": {"temperature": 300.0, "hold": 0.01}})
    ok = s.with_overrides({"disturbance": {"temperature": 300.0, "hold": 0.1},
                           "controller": {"sample_time": 0.01}})
    check_thermal(ok)


# --- the force in the engines -------------------------------------------------------

QUIET = {"matched_std": 0.0, "unmatched_std": 0.0}


def _sampled(temperature=T_KELVIN, seed=3, t_final=1.0, Ts=0.01, **sections):
    return load_scenario("benchmark-identify").with_overrides({
        "uncertainty": {"enabled": False},
        "disturbance": {**QUIET, "temperature": temperature, "seed": seed},
        "controller": {"sample_time": Ts},
        "simulation": {"t_final": t_final, "n_points": int(round(t_final / Ts)) + 1},
        **sections})


def test_the_sampled_engine_adds_the_van_loan_increment_of_the_documented_stream():
    # Output times on the samples: each recorded step is X_{k+1} = E [X_k, Xm_k, u_k]
    # + L_h xi_k, with xi_k the k-th row of the exact stream; recover xi_k from the
    # record and compare with the stream (to round-off of the 8 x 16 product, carried
    # through the division by L_h: the increments are ~1e-6 of the state).
    s = _sampled()
    loop = build_closed_loop(s, "adaptive")
    r = run_closed_loop(loop)
    Ts = s.controller.sample_time
    E = sampled._step_exponential(sampled._held_generator(loop), Ts)
    q = np.column_stack([r.X, r.Xm])
    u = np.column_stack([r["ux"], r["uy"]])
    v = np.hstack([u, np.zeros((len(u), 6))])
    # the output recorded at t_{k+1} is the one held over [t_k, t_{k+1}] (a sample at
    # t_{k+1} starts the next step)
    predicted = q[:-1] @ E[:, :8].T + v[1:] @ E[:, 8:].T
    increments = q[1:, :4] - predicted[:, :4]
    L = sampled._thermal_factor(loop, Ts)
    xi = np.linalg.solve(L, increments.T).T
    expected = loop.thermal.exact_draws().standard_normal((len(xi), 4))
    assert_allclose(xi, expected, rtol=0, atol=1e-6)
    assert_allclose(q[1:, 4:], predicted[:, 4:], rtol=0, atol=1e-12)  # Xm: no noise


def test_thermal_runs_are_seeded_and_zero_kelvin_is_the_unset_key():
    a, b = (simulate(_sampled(seed=3), "adaptive") for _ in range(2))
    c = simulate(_sampled(seed=4), "adaptive")
    assert np.array_equal(a.X, b.X) and not np.array_equal(a.X, c.X)
    cold = simulate(_sampled(temperature=0.0), "adaptive")
    unset = simulate(load_scenario("benchmark-identify").with_overrides({
        "uncertainty": {"enabled": False}, "disturbance": {**QUIET, "seed": 3},
        "controller": {"sample_time": 0.01}, "simulation": {"t_final": 1.0,
                                                          "n_points": 101}}), "adaptive")
    assert np.array_equal(cold.X, unset.X) and not np.array_equal(cold.X, a.X)


@pytest.mark.skipif(not HAVE_NUMBA, reason="the compiled loop needs numba")
def test_the_compiled_walk_with_every_noise_equals_the_python_loop(monkeypatch):
    # Thermal force, pick-off densities with flicker and the ADC: the compiled walk and
    # run_sampled's Python loop run the same draws in the same order; only the 8 x 16
    # and 4 x 4 products' summation order differs (tests/test_sampled_compiled.py: 1e-10
    # of max|signal| leaves three orders over 1000 samples).
    pickoff = {"position_density": 2e-12, "velocity_density": 1e-9, "flicker_corner": 50.0,
               "adc_bits": 16, "adc_full_scale": 5e-6, "sample_time": 1e-3, "seed": 2}
    s = _sampled(Ts=1e-3, sensing=pickoff,
                 simulation={"t_final": 1.0, "engine": "compiled", "n_points": 401})
    a = simulate(s, "adaptive")
    with monkeypatch.context() as m:
        m.setattr(sampled, "HAVE_NUMBA", False)
        b = sampled.run_sampled(build_closed_loop(s, "adaptive"))
    assert a.names == b.names
    for name in a.names:
        scale = max(np.max(np.abs(b[name])), 1.0)
        assert_allclose(a[name], b[name], rtol=0, atol=1e-10 * scale, err_msg=name)
    assert not np.array_equal(a["x_meas"], a["x"])


def test_the_continuous_engines_hold_the_force_in_the_disturbance():
    s = load_scenario("benchmark-identify").with_overrides({
        "uncertainty": {"enabled": False}, "simulation": {"t_final": 0.2},
        "disturbance": {**QUIET, "temperature": T_KELVIN, "hold": 0.01, "seed": 1}})
    loop = build_closed_loop(s, "adaptive")
    assert loop.held is not None and loop.held.n_holds == 20
    assert_allclose(loop.held.matched, loop.thermal.held(0.01, 20), rtol=0, atol=0)
    assert not loop.held.unmatched.any()
    hot = run_closed_loop(loop)
    cold = simulate(s.with_overrides({"disturbance": {"temperature": 0.0}}), "adaptive")
    assert not np.array_equal(hot.X, cold.X)


def test_the_allan_study_takes_the_thermal_force_as_its_noise():
    from gyroctl.studies.operation import allan_study

    s = _sampled(Ts=0.002, t_final=20.0, simulation={"t_final": 20.0, "engine": "compiled"})
    study = allan_study(s, "adaptive", t_final=20.0)
    assert set(study.results) == {"adaptive"}

"""Gain design: pole placement, the Lyapunov equation, lambda B and the rho bound."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from gyroctl import (
    AdaptiveSettings,
    DesignError,
    ParameterError,
    ReferenceModel,
    SlidingSettings,
    design_adaptive_gains,
    design_sliding_gains,
    is_hurwitz,
    place_gain,
    plant_matrices,
    rho_bound,
    solve_lyapunov,
)
from gyroctl.design import LYAPUNOV_RTOL

EPS = np.finfo(float).eps
AM = ReferenceModel(1.0, 6.71, 1.2, 5.11).Am
B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
PAPER_KF = np.array([[-10000.0, -10000.0, 1000.0, 20000.0], [-1000.0, -1000.0, -1000.0, -1000.0]])
PAPER_LAMBDA = np.array([[0.0, 10.0, 0.0, 0.0], [0.0, 0.0, 0.0, 10.0]])
SINGULAR_LAMBDA = [[0.0, 1.0, 0.0, 0.0], [0.0, 2.0, 0.0, 0.0]]


def as_complex(poles) -> np.ndarray:
    return np.array([complex(*p) if isinstance(p, list) else p for p in poles], dtype=complex)


POLE_SETS = {
    "real": [-1.0, -2.0, -3.0, -4.0],
    "complex_pairs_as_lists": [-1.0, -2.0, [-3.0, 1.0], [-3.0, -1.0]],
    "two_complex_pairs": [[-2.0, 5.0], [-2.0, -5.0], [-50.0, 30.0], [-50.0, -30.0]],
    "python_complex": [-1.5 + 2j, -1.5 - 2j, -0.5, -7.0],
    "repeated_twice": [-1.0, -1.0, -2.0, -2.0],
    "four_decades": [-10.0, -100.0, -1000.0, -5000.0],
    "unstable": [1.0, 2.0, [0.5, 3.0], [0.5, -3.0]],
}


@pytest.mark.parametrize("poles", POLE_SETS.values(), ids=POLE_SETS.keys())
def test_place_gain_places_the_requested_poles(poles, fei2012_plant):
    requested = np.sort_complex(as_complex(poles))
    scale = np.abs(requested).max()
    # On Am (the design model) and on the stiff plant A (entries ~1e4).
    for M in (AM, plant_matrices(fei2012_plant)[0]):
        G = place_gain(M, B, poles)
        assert G.shape == (2, 4)
        got = np.sort_complex(np.linalg.eigvals(M + B @ G))
        # place_poles is backward stable: the placed eigenvalues are exact to about
        # eps * ||M + B G|| (measured <= 1e-14 relative to the largest pole); 1e-9
        # relative to the largest pole leaves room for eigenvalue sensitivity.
        assert_allclose(got, requested, rtol=0.0, atol=1e-9 * scale)


def test_complex_pole_spellings_give_the_same_gain():
    G_list = place_gain(AM, B, [-1.0, -2.0, [-3.0, 1.0], [-3.0, -1.0]])
    G_complex = place_gain(AM, B, [-1.0, -2.0, -3.0 + 1.0j, -3.0 - 1.0j])
    assert_array_equal(G_list, G_complex)


@pytest.mark.parametrize(
    "poles, field, match",
    [
        ([-1.0, -2.0, [-3.0, 1.0], [-3.0, 2.0]], "poles", "no conjugate"),
        ([-1.0, -2.0, -3.0 + 1j, -4.0], "poles", "no conjugate"),
        ([-1.0, -2.0, -3.0], "poles", "expected 4 poles, got 3"),
        ([-1.0, -2.0, -3.0, -4.0, -5.0], "poles", "expected 4 poles, got 5"),
        ([-1.0, -2.0, -3.0, [-4.0, 1.0, 2.0]], "poles[3]", r"\[real, imag\]"),
        ([-1.0, math.nan, -3.0, -4.0], "poles[1]", "finite"),
        ([-1.0, "-2", -3.0, -4.0], "poles[1]", "number"),
        ([-1.0, -1.0, -1.0, -2.0], "poles", "cannot place"),
    ],
)
def test_place_gain_rejects_bad_poles(poles, field, match, raises_field):
    with raises_field(ParameterError, field) as info:
        place_gain(AM, B, poles)
    assert info.match(match)


def test_place_gain_names_the_given_field(raises_field):
    with raises_field(ParameterError, "sliding.poles"):
        place_gain(AM, B, [-1.0, -2.0], fieldname="sliding.poles")


# ------------------------------------------------------------------------------- Lyapunov


def test_lyapunov_diagonal_closed_form():
    a = np.array([-1.0, -2.5, -0.3, -40.0])
    rng = np.random.default_rng(1)
    R = rng.standard_normal((4, 4))
    Q = R @ R.T + 4 * np.eye(4)
    P, res = solve_lyapunov(np.diag(a), Q)
    # For diagonal Acl, P_ij = -Q_ij / (a_i + a_j): one rounded division per entry,
    # and the solver's own error is a few eps relative to ||P||.
    assert_allclose(P, -Q / (a[:, None] + a[None, :]), rtol=1e-12, atol=0.0)
    assert res < 1e-14  # relative residual of a backward-stable solve, a few eps


@pytest.fixture(params=["paper_Kf", "placed"])
def acl(request):
    if request.param == "paper_Kf":
        return AM + B @ PAPER_KF
    return AM + B @ place_gain(AM, B, [-1.0, -2.0, [-3.0, 1.0], [-3.0, -1.0]])


def test_lyapunov_residual_is_round_off(acl):
    Q = np.diag([1.0, 2.0, 3.0, 4.0])
    P, res = solve_lyapunov(acl, Q)
    R = P @ acl + acl.T @ P + Q
    rel = np.linalg.norm(R) / (2 * np.linalg.norm(P) * np.linalg.norm(acl) + np.linalg.norm(Q))
    # Bartels-Stewart is backward stable: a relative residual of a few n * eps ~ 1e-15.
    assert rel < 1e-13
    assert res == pytest.approx(rel, rel=1e-6)  # same quantity; 1e-6 absorbs summation order
    assert_array_equal(P, P.T)
    assert np.linalg.eigvalsh(P).min() > 0.0


def test_lyapunov_agrees_with_the_kronecker_form(acl):
    # vec(P Acl + Acl^T P) = (I kron Acl^T + Acl^T kron I) vec(P): solve that 16x16
    # system directly and compare with the Schur-based solver.
    Q = np.eye(4)
    Kron = np.kron(np.eye(4), acl.T) + np.kron(acl.T, np.eye(4))
    P_kron = np.linalg.solve(Kron, -Q.reshape(-1, order="F")).reshape(4, 4, order="F")
    P, _ = solve_lyapunov(acl, Q)
    # Both solutions are backward stable, so they differ by at most about
    # cond(Kron) * eps relative (forward error bound); x10 for the constants.
    tol = 10 * np.linalg.cond(Kron) * EPS
    assert tol < 1e-6  # the comparison is meaningful only for a well-conditioned system
    assert_allclose(P, P_kron, rtol=0.0, atol=tol * np.abs(P).max())


def test_lyapunov_without_a_unique_solution_is_an_error():
    # Am has eigenvalues +-6.71j, +-5.11j: pairs sum to zero, so P Am + Am^T P = -Q is
    # singular (and no P > 0 exists for a marginally stable Am).
    with pytest.raises(DesignError, match="no unique solution"):
        solve_lyapunov(AM, np.eye(4))
    mixed = AM + B @ place_gain(AM, B, [-1.0, -2.0, 1.0, 2.0])
    with pytest.raises(DesignError, match="no unique solution"):
        solve_lyapunov(mixed, np.eye(4))


def test_unstable_closed_loop_has_no_positive_definite_p():
    acl = AM + B @ place_gain(AM, B, [1.0, 2.0, 3.0, 4.0])
    P, res = solve_lyapunov(acl, np.eye(4))
    assert res < 1e-13  # solvable (no eigenvalue pair sums to zero); round-off residual
    # Lyapunov's theorem: Q > 0 and P > 0 would make Acl Hurwitz; here P is negative definite.
    assert np.linalg.eigvalsh(P).max() < 0.0


def test_is_hurwitz():
    assert is_hurwitz(np.array([-1.0, -2.0 + 3j, -2.0 - 3j, -1e-300]))
    assert not is_hurwitz(np.array([-1.0, 0.0]))
    assert not is_hurwitz(np.array([-1.0, 1e-300 + 2j]))
    assert not is_hurwitz(np.array([5.11j, -5.11j]))


# ---------------------------------------------------------------------- adaptive design


def test_paper_adaptive_design(preset):
    A, Bp = plant_matrices(preset.plant.nondimensional())
    d = design_adaptive_gains(preset.reference.Am, Bp, preset.adaptive)
    assert_array_equal(d.Kf, PAPER_KF)
    assert_array_equal(d.Acl, AM + B @ PAPER_KF)
    assert d.hurwitz and d.P_positive_definite
    assert d.lyapunov_residual <= LYAPUNOV_RTOL
    assert d.lyapunov_error is None
    assert_array_equal(d.Q, np.eye(4))
    assert_array_equal(d.M, 20.0 * np.eye(2))
    # paper-notes section 7: the printed gains put the eigenvalues from about -0.4 to -6000.
    re = np.real(d.eigenvalues)
    assert -0.5 < re.max() < -0.3
    assert -6100.0 < re.min() < -5900.0


def test_adaptive_design_from_poles():
    poles = [-1.0, -2.0, [-3.0, 1.0], [-3.0, -1.0]]
    d = design_adaptive_gains(AM, B, AdaptiveSettings(poles=poles, Q=2.0, M=[5.0, 7.0]))
    # Same call as place_gain: identical gain.
    assert_array_equal(d.Kf, place_gain(AM, B, poles))
    # As for place_gain: eigenvalues exact to round-off relative to the largest pole.
    assert_allclose(np.sort_complex(d.eigenvalues), np.sort_complex(as_complex(poles)),
                    rtol=0.0, atol=1e-9 * 3.2)
    assert_array_equal(d.Q, 2.0 * np.eye(4))
    assert_array_equal(d.M, np.diag([5.0, 7.0]))


def test_adaptive_design_of_a_marginal_kf_has_no_p():
    d = design_adaptive_gains(AM, B, AdaptiveSettings(Kf=np.zeros((2, 4))))
    assert not d.hurwitz
    assert d.P is None and d.P_eigenvalues is None
    assert not d.P_positive_definite
    assert math.isnan(d.lyapunov_residual)
    assert "no unique solution" in d.lyapunov_error


def test_gain_forms_are_equivalent():
    full = np.diag([1.0, 2.0, 3.0, 4.0])
    assert_array_equal(AdaptiveSettings(Kf=PAPER_KF, Q=[1.0, 2.0, 3.0, 4.0]).Q, full)
    assert_array_equal(AdaptiveSettings(Kf=PAPER_KF, Q=full).Q, full)
    assert_array_equal(AdaptiveSettings(Kf=PAPER_KF, Q=3).Q, 3.0 * np.eye(4))
    assert_array_equal(AdaptiveSettings(Kf=PAPER_KF, M=0.0).M, np.zeros((2, 2)))


def test_settings_arrays_are_read_only():
    s = AdaptiveSettings(Kf=PAPER_KF.tolist())
    with pytest.raises(ValueError):
        s.Kf[0, 0] = 1.0
    with pytest.raises(ValueError):
        s.Q[0, 0] = 2.0


NOT_SYMMETRIC_Q = np.eye(4) + np.triu(np.ones((4, 4)), 1)


@pytest.mark.parametrize(
    "kwargs, field, match",
    [
        (dict(Kf=PAPER_KF, poles=[-1.0, -2.0, -3.0, -4.0]), "adaptive.Kf", "not both"),
        (dict(), "adaptive.Kf", "give either"),
        (dict(Kf=np.zeros((2, 3))), "adaptive.Kf", r"shape \(2, 4\)"),
        (dict(Kf=np.zeros((4, 2))), "adaptive.Kf", r"shape \(2, 4\)"),
        (dict(Kf=[[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]), "adaptive.Kf", "numeric array"),
        (dict(Kf=np.full((2, 4), np.inf)), "adaptive.Kf", "finite"),
        (dict(poles=[-1.0, -2.0, [-3.0, 1.0], -4.0]), "adaptive.poles", "no conjugate"),
        (dict(poles=[-1.0, -2.0]), "adaptive.poles", "expected 4 poles"),
        (dict(Kf=PAPER_KF, Q=NOT_SYMMETRIC_Q), "adaptive.Q", "symmetric"),
        (dict(Kf=PAPER_KF, Q=[1.0, 1.0, 0.0, 1.0]), "adaptive.Q", "positive definite"),
        (dict(Kf=PAPER_KF, Q=-1.0), "adaptive.Q", "positive definite"),
        (dict(Kf=PAPER_KF, Q=[1.0, 1.0, 1.0]), "adaptive.Q", r"shape \(4,\)"),
        (dict(Kf=PAPER_KF, Q=math.nan), "adaptive.Q", "finite"),
        (dict(Kf=PAPER_KF, M=-1.0), "adaptive.M", "positive semidefinite"),
        (dict(Kf=PAPER_KF, M=[20.0, -1.0]), "adaptive.M", "positive semidefinite"),
        (dict(Kf=PAPER_KF, M=[[1.0, 2.0], [0.0, 1.0]]), "adaptive.M", "symmetric"),
        (dict(Kf=PAPER_KF, M=np.eye(3)), "adaptive.M", r"shape \(2, 2\)"),
    ],
)
def test_adaptive_settings_validation(kwargs, field, match, raises_field):
    with raises_field(ParameterError, field) as info:
        AdaptiveSettings(**kwargs)
    assert info.match(match)


# ----------------------------------------------------------------------- sliding design


def test_paper_sliding_design(preset):
    d = design_sliding_gains(preset.reference.Am, B, preset.sliding)
    assert_array_equal(d.Ke, PAPER_KF)
    assert d.hurwitz
    # lambda B picks columns 2 and 4 of lambda: exactly 10 I.
    assert_array_equal(d.lambda_B, 10.0 * np.eye(2))
    assert d.lambda_B_condition == 1.0
    assert_array_equal(d.rho, 1e4 * np.eye(2))
    assert d.rho_min == 1e4
    assert (d.epsilon, d.eta) == (0.01, 1.0)
    # (10 I)^-1 * 1e4 I = 1000 I up to one rounding of 1/10.
    assert_allclose(d.switching_matrix(), 1000.0 * np.eye(2), rtol=4 * EPS, atol=0.0)


def test_lambda_b_of_a_general_lambda():
    lam = np.array([[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0]])
    d = design_sliding_gains(AM, B, SlidingSettings(Ke=PAPER_KF, lambda_=lam, rho=1.0))
    assert_array_equal(d.lambda_B, [[2.0, 4.0], [6.0, 8.0]])
    # cond_2 of [[2, 4], [6, 8]] from its singular values; SVD is accurate to a few eps.
    s = np.linalg.svd(d.lambda_B, compute_uv=False)
    assert_allclose(d.lambda_B_condition, s[0] / s[1], rtol=1e-13)
    # (lambda B)^-1 rho with rho = I: the inverse of a 2x2 with cond ~ 30 is good to
    # about cond * eps ~ 7e-15 per entry.
    assert_allclose(d.switching_matrix() @ d.lambda_B, np.eye(2), rtol=0.0, atol=1e-13)


@pytest.mark.parametrize("lam", [SINGULAR_LAMBDA, np.zeros((2, 4))])
def test_singular_lambda_b(lam):
    d = design_sliding_gains(AM, B, SlidingSettings(Ke=PAPER_KF, lambda_=lam))
    assert d.lambda_B_inv is None
    assert d.lambda_B_condition == math.inf
    with pytest.raises(DesignError, match=r"^sliding\.lambda: lambda B is singular"):
        d.switching_matrix()


def test_sliding_design_from_poles():
    poles = [[-2.0, 5.0], [-2.0, -5.0], [-50.0, 30.0], [-50.0, -30.0]]
    d = design_sliding_gains(AM, B, SlidingSettings(poles=poles))
    assert_array_equal(d.Ke, place_gain(AM, B, poles))
    # As for place_gain: exact to round-off relative to the largest pole (|p| ~ 58).
    assert_allclose(np.sort_complex(d.eigenvalues), np.sort_complex(as_complex(poles)),
                    rtol=0.0, atol=1e-9 * 60.0)


@pytest.mark.parametrize(
    "kwargs, field, match",
    [
        (dict(Ke=PAPER_KF, poles=[-1.0, -2.0, -3.0, -4.0]), "sliding.Ke", "not both"),
        (dict(), "sliding.Ke", "give either"),
        (dict(Ke=np.zeros(8)), "sliding.Ke", r"shape \(2, 4\)"),
        (dict(poles=[-1.0, -2.0, -3.0, -4.0, -5.0]), "sliding.poles", "expected 4 poles"),
        (dict(Ke=PAPER_KF, lambda_=[0.0, 10.0, 0.0, 10.0]), "sliding.lambda", r"shape \(2, 4\)"),
        (dict(Ke=PAPER_KF, lambda_=np.zeros((4, 2))), "sliding.lambda", r"shape \(2, 4\)"),
        (dict(Ke=PAPER_KF, rho=-1.0), "sliding.rho", "positive semidefinite"),
        (dict(Ke=PAPER_KF, rho=[[1.0, 2.0], [0.0, 1.0]]), "sliding.rho", "symmetric"),
        (dict(Ke=PAPER_KF, epsilon=-0.01), "sliding.epsilon", ">= 0"),
        (dict(Ke=PAPER_KF, epsilon=math.inf), "sliding.epsilon", "finite"),
        (dict(Ke=PAPER_KF, eta=0.0), "sliding.eta", "> 0"),
        (dict(Ke=PAPER_KF, eta=-1.0), "sliding.eta", "> 0"),
        (dict(Ke=PAPER_KF, M=[1.0, -1.0]), "sliding.M", "positive semidefinite"),
    ],
)
def test_sliding_settings_validation(kwargs, field, match, raises_field):
    with raises_field(ParameterError, field) as info:
        SlidingSettings(**kwargs)
    assert info.match(match)


def test_epsilon_zero_is_the_discontinuous_law():
    assert SlidingSettings(Ke=PAPER_KF, epsilon=0).epsilon == 0.0


# ---------------------------------------------------------------------------- rho bound


def test_rho_bound_of_the_paper_lambda():
    lam_B = PAPER_LAMBDA @ B
    # ||10 I||_2 = ||lambda||_2 = 10, so the bound is 10 am + 10 au + eta; the SVD
    # behind the 2-norms is accurate to a few eps.
    assert_allclose(rho_bound(lam_B, PAPER_LAMBDA, 2.0, 3.0, 1.0), 51.0, rtol=1e-14)
    assert_allclose(rho_bound(lam_B, PAPER_LAMBDA, 0.0, 0.0, 0.5), 0.5, rtol=1e-14)


def test_rho_bound_uses_spectral_norms():
    lam = np.array([[3.0, 0.0, 0.0, 4.0], [0.0, 0.0, 0.0, 0.0]])
    lam_B = lam @ B  # [[0, 4], [0, 0]]
    # ||lam||_2 = 5 (its only row has norm 5), ||lam B||_2 = 4; SVD accurate to a few eps.
    assert_allclose(rho_bound(lam_B, lam, 1.0, 1.0, 0.0), 9.0, rtol=1e-14)

"""The model-reference adaptive controller of Section 3 (eqs 12 and 16).

.. math::

    u = K^T(t) X + K_f e, \\qquad \\dot K^T = -M B^T P e X^T, \\qquad e = X - X_m

It needs ``Am + B Kf`` Hurwitz, ``Q = Q^T > 0`` and ``P = P^T > 0`` from the
Lyapunov equation ``P Acl + Acl^T P = -Q``, and ``M > 0`` (Theorem 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import _checks
from ..blocks import Block
from ..compiled import (
    PLANT_SIZE,
    CompiledLaw,
    euler_advance,
    feedback_jacobian,
    flat_start,
    gain_control,
    gain_estimates,
    gain_gradient,
    gain_leak,
    jacobian_start,
    leak_jacobian,
    pack_rows,
    plant_jacobian,
    plant_rhs,
)
from ..design import bandwidth_poles, gain_or_poles, is_hurwitz, solve_lyapunov
from ..errors import DesignError
from ..kernels import (
    control_gain_jacobian,
    dot,
    gain_law_derivative,
    gain_law_jacobian,
    kernel,
    zeros,
)
from ..plant import INPUT_NAMES
from ..reference import ReferenceModel
from .base import Controller, DesignContext, SectionKey, gain_lyapunov_term
from .capabilities import (
    CompiledKernels,
    DesignChecks,
    DesignDescription,
    LyapunovFunction,
    SearchGrid,
)
from .checks import describe_matrix, eigenvalue_text, hurwitz_check, lyapunov_check, m_check
from .gainlaw import ESTIMATE_NAMES, GAIN_STATE_NAMES, feedback_gain, gain_law_arrays, kernel_block

__all__ = ["AdaptiveSettings", "AdaptiveDesign", "AdaptiveController", "design_adaptive_gains",
           "adaptive_block"]


@dataclass(frozen=True)
class AdaptiveSettings:
    """What the user specifies for the adaptive controller (eqs 12, 16).

    Parameters
    ----------
    Kf : array_like, shape (2, 4), optional
        Feedback gain of ``u = K^T X + Kf e``. Exactly one of ``Kf`` and ``poles``.
    poles : sequence, optional
        Four requested eigenvalues of ``Am + B Kf`` (numbers, complex numbers or
        ``[real, imag]`` pairs, complex ones in conjugate pairs); ``Kf`` is then placed.
    Q : float or array_like
        ``Q = Q^T > 0`` of the Lyapunov equation: a scalar (times I), 4 diagonal
        entries or a 4x4 matrix. Default 1.
    M : float or array_like
        Adaptation gain ``M = M^T >= 0`` (scalar, 2 diagonal entries or 2x2).
        ``M = 0`` switches adaptation off (and fails the design check ``M > 0``).
    sigma : float
        Leakage ``sigma >= 0`` of the sigma-modification (a robust variant beyond
        the paper): ``K^T' = -M (B^T P e X^T + sigma (K^T - K^T(0)))``, pulling the
        estimate towards its initial value ``K(0)`` (the nominal plant's ``K*``
        scaled by ``k0_scale``) so that a disturbance cannot make it drift without
        bound, at the price of a bias of order ``sigma``. Default 0: the paper's law.

    Raises
    ------
    ParameterError
        Naming the offending field.
    """

    Kf: np.ndarray | None = None
    poles: tuple[complex, ...] | None = None
    Q: np.ndarray = field(default_factory=lambda: np.eye(4))
    M: np.ndarray = field(default_factory=lambda: 20.0 * np.eye(2))
    sigma: float = 0.0
    section = "adaptive"
    gain_name = "Kf"

    def __post_init__(self) -> None:
        gain_or_poles(self)
        Q = _checks.square_gain(f"{self.section}.Q", self.Q, 4)
        _checks.symmetric_psd(f"{self.section}.Q", Q, strict=True)
        object.__setattr__(self, "Q", Q)
        M = _checks.square_gain(f"{self.section}.M", self.M, 2)
        _checks.symmetric_psd(f"{self.section}.M", M, strict=False)
        object.__setattr__(self, "M", M)
        object.__setattr__(self, "sigma", _checks.nonnegative(f"{self.section}.sigma",
                                                              self.sigma))


@dataclass(frozen=True)
class AdaptiveDesign:
    """The computed adaptive design: the settings plus everything derived from them.

    Attributes
    ----------
    Kf, Q, M : ndarray
        Gains actually used (``Kf`` placed if poles were requested).
    Acl : ndarray
        ``Am + B Kf``.
    eigenvalues : ndarray
        Eigenvalues of ``Acl``.
    P : ndarray or None
        Solution of the Lyapunov equation (None if it has none).
    P_eigenvalues : ndarray or None
    lyapunov_residual : float
        Relative residual (see :func:`solve_lyapunov`); nan without P.
    lyapunov_error : str or None
        Why the Lyapunov equation has no solution (None when it has one).
    """

    Kf: np.ndarray
    Q: np.ndarray
    M: np.ndarray
    Acl: np.ndarray
    eigenvalues: np.ndarray
    P: np.ndarray | None
    P_eigenvalues: np.ndarray | None
    lyapunov_residual: float
    lyapunov_error: str | None = None

    @property
    def hurwitz(self) -> bool:
        return is_hurwitz(self.eigenvalues)

    @property
    def P_positive_definite(self) -> bool:
        return self.P is not None and bool(self.P_eigenvalues.min() > 0.0)


def design_adaptive_gains(Am: np.ndarray, B: np.ndarray,
                          settings: AdaptiveSettings) -> AdaptiveDesign:
    """Compute ``Kf`` (given or placed), ``Acl``, its eigenvalues and ``P``.

    Parameters
    ----------
    Am, B : array_like, shapes (4, 4) and (4, 2)
        The reference model's matrix (eq 6) and the input matrix (eq 5), as for
        :func:`~gyroctl.controllers.gainlaw.feedback_gain`.
    settings : AdaptiveSettings
        What the user specified.

    Returns
    -------
    AdaptiveDesign
        The gains and everything computed from them. A Lyapunov equation without a
        solution is recorded (``P = None``, ``lyapunov_error``), not raised.

    Raises
    ------
    ParameterError
        If requested poles cannot be placed.

    Examples
    --------
    >>> from gyroctl import ReferenceModel
    >>> Am = ReferenceModel(1.0, 6.71, 1.2, 5.11).Am
    >>> B = np.array([[0, 0], [1, 0], [0, 0], [0, 1.0]])
    >>> d = design_adaptive_gains(Am, B, AdaptiveSettings(poles=[-1, -2, -3, -4]))
    >>> d.hurwitz, d.P_positive_definite, d.lyapunov_residual < 1e-12
    (True, True, True)
    """
    s = settings
    Kf, Acl, eig = feedback_gain(Am, B, s)
    try:
        P, res = solve_lyapunov(Acl, s.Q)
        Peig = np.linalg.eigvalsh(P)
        err = None
    except DesignError as exc:
        P, res, Peig, err = None, float("nan"), None, str(exc)
    return AdaptiveDesign(Kf=Kf, Q=s.Q, M=s.M, Acl=Acl, eigenvalues=eig, P=P,
                          P_eigenvalues=Peig, lyapunov_residual=res, lyapunov_error=err)


@kernel
def adaptive_update(k: np.ndarray, X: np.ndarray, Xm: np.ndarray, gain: np.ndarray,
                    leak: np.ndarray, k_prior: np.ndarray, leaky: bool) -> np.ndarray:
    """Eq (16): ``vec(K^T)' = -vec(M B^T P e X^T) - sigma (M kron I4) (k - k_prior)``.

    Parameters
    ----------
    k : ndarray, shape (8,)
        ``vec(K^T)``.
    X, Xm : ndarray, shape (4,)
        Plant and reference states (``e = X - Xm``).
    gain : ndarray, shape (2, 4)
        ``M B^T P``.
    leak, k_prior, leaky : ndarray, ndarray, bool
        The sigma-modification (:func:`~gyroctl.controllers.gainlaw.gain_law_arrays`;
        ``leak`` read only when ``leaky``).

    Returns
    -------
    ndarray, shape (8,)
    """
    e = X - Xm
    dk = gain_law_derivative(dot(gain, e), X)
    return dk - dot(leak, k - k_prior) if leaky else dk


@kernel
def adaptive_update_jacobian(k: np.ndarray, X: np.ndarray, Xm: np.ndarray, gain: np.ndarray,
                             leak_jacobian: np.ndarray):
    """Jacobians of ``adaptive_update`` with respect to ``k`` and ``[X, Xm]``.

    Parameters
    ----------
    k, X, Xm, gain : ndarray
        As for :func:`adaptive_update`.
    leak_jacobian : ndarray, shape (8, 8)
        ``-sigma kron(M, I4)``.

    Returns
    -------
    fx : ndarray, shape (8, 8)
    fu : ndarray, shape (8, 8)
    """
    e = X - Xm
    dv, dX = gain_law_jacobian(dot(gain, e), X)
    d_e = dot(dv, gain)  # e = X - Xm
    fu = np.empty((8, 8))
    fu[:, 0:4] = dX + d_e
    fu[:, 4:8] = -d_e
    return leak_jacobian, fu


@kernel
def adaptive_control(k: np.ndarray, X: np.ndarray, Xm: np.ndarray,
                     Kf: np.ndarray) -> np.ndarray:
    """Eq (12): ``u = K^T X + Kf e``, the control part of :func:`adaptive_output`.

    The closed loop's right-hand side needs ``u`` only, not the estimates.

    Parameters
    ----------
    k : ndarray, shape (8,)
        ``vec(K^T)``.
    X, Xm : ndarray, shape (4,)
        Plant and reference states.
    Kf : ndarray, shape (2, 4)
        Feedback gain.

    Returns
    -------
    ndarray, shape (2,)
        ``ux, uy``.
    """
    e = X - Xm
    return dot(k.reshape(2, 4), X) + dot(Kf, e)


@kernel
def adaptive_output(k: np.ndarray, X: np.ndarray, Xm: np.ndarray, Kf: np.ndarray,
                    E: np.ndarray, E_offset: np.ndarray) -> np.ndarray:
    """Eq (12) and the estimates: ``[K^T X + Kf e, E k + E_offset]``.

    Parameters
    ----------
    k, X, Xm, Kf : ndarray
        As for :func:`adaptive_control`.
    E, E_offset : ndarray, shapes (7, 8) and (7,)
        The affine map from ``vec(K^T)`` to the estimates.

    Returns
    -------
    ndarray, shape (9,)
        ``ux, uy`` and the seven estimates.
    """
    y = np.empty(9)
    y[0:2] = adaptive_control(k, X, Xm, Kf)
    y[2:9] = dot(E, k) + E_offset
    return y


@kernel
def adaptive_output_jacobian(k: np.ndarray, X: np.ndarray, Xm: np.ndarray, Kf: np.ndarray,
                             E: np.ndarray):
    """Jacobians of ``adaptive_output`` with respect to ``k`` and ``[X, Xm]``.

    Parameters
    ----------
    k, X, Xm, Kf, E : ndarray
        As for :func:`adaptive_output`.

    Returns
    -------
    gx : ndarray, shape (9, 8)
    gu : ndarray, shape (9, 8)
    """
    dk, dX = control_gain_jacobian(k.reshape(2, 4), X)
    gx = np.empty((9, 8))
    gx[0:2] = dk
    gx[2:9] = E
    gu = np.zeros((9, 8))
    gu[0:2, 0:4] = dX + Kf
    gu[0:2, 4:8] = -Kf
    return gx, gu


def _adaptive_arrays(design: AdaptiveDesign, B: np.ndarray, reference: ReferenceModel,
                     sigma: float, K_prior: np.ndarray | None, law: str = "adaptive") -> dict:
    """The arrays of the adaptive kernels, derived once from the design.

    Also the gradient part of the composite law's (``law`` names it in the error).
    """
    if design.P is None:
        raise DesignError(f"{law}: no Lyapunov solution P ({design.lyapunov_error})")
    return {"gain": design.M @ B.T @ design.P,  # M B^T P, 2x4
            "Kf": design.Kf, **gain_law_arrays(design.M, sigma, K_prior, reference)}


def adaptive_block(design: AdaptiveDesign, B: np.ndarray, reference: ReferenceModel,
                   name: str = "adaptive", *, sigma: float = 0.0,
                   K_prior: np.ndarray | None = None) -> Block:
    """The adaptive controller as a :class:`~gyroctl.blocks.Block`, with Jacobians.

    Inputs ``x, x_dot, y, y_dot, xm, xm_dot, ym, ym_dot``; states the 8 entries of
    ``K^T`` (:data:`GAIN_STATE_NAMES`); outputs ``ux, uy`` and the estimates
    :data:`ESTIMATE_NAMES`. Its functions are the kernels ``adaptive_update``,
    ``adaptive_output`` and their Jacobians, run as Python.

    Parameters
    ----------
    design : AdaptiveDesign
        Must have a solution ``P`` of the Lyapunov equation.
    B : ndarray, shape (4, 2)
        Input matrix of the nominal plant.
    reference : ReferenceModel
        Its frequencies turn ``K^T`` into stiffness estimates.
    name : str
        Name of the subsystem.
    sigma : float
        Leakage of the sigma-modification, ``K^T' = ... - sigma M (K^T - K_prior)``
        (0, the default, is the paper's law (16)).
    K_prior : ndarray, shape (2, 4), optional
        What the leakage pulls ``K^T`` towards; default zero.

    Returns
    -------
    Block

    Raises
    ------
    DesignError
        If the design has no ``P``.
    """
    a = _adaptive_arrays(design, B, reference, sigma, K_prior)
    return kernel_block(
        name, GAIN_STATE_NAMES, INPUT_NAMES + ESTIMATE_NAMES,
        update=(adaptive_update, [a[n] for n in ("gain", "leak", "k_prior", "leaky")]),
        output=(adaptive_output, [a[n] for n in ("Kf", "E", "E_offset")]),
        update_jacobian=(adaptive_update_jacobian, [a["gain"], a["leak_jacobian"]]),
        output_jacobian=(adaptive_output_jacobian, [a["Kf"], a["E"]]))


# The compiled closed loop (gyroctl.compiled): the law's part of the parameter vector,
# then the loop's right-hand side, Jacobian and signals from the kernels above.
_ADAPTIVE_ROWS = 22  # rows of 8 (gyroctl.compiled.pack_rows)


@kernel
def adaptive_parameters(p: np.ndarray):
    """The adaptive kernels' arrays from a loop parameter vector (``_adaptive_vector``).

    Parameters
    ----------
    p : ndarray
        :func:`gyroctl.compiled.loop_parameters` with the law's part last.

    Returns
    -------
    tuple
        ``gain, Kf, E, E_offset, leak, k_prior, leaky``.
    """
    w = p[PLANT_SIZE:PLANT_SIZE + 8 * _ADAPTIVE_ROWS].reshape(_ADAPTIVE_ROWS, 8)
    return w[0:2, 0:4], w[2:4, 0:4], w[4:11], w[11, 0:7], w[12:20], w[20], w[21, 0] != 0.0


def _adaptive_vector(a: dict) -> np.ndarray:
    """The law's part of the parameter vector, in the order ``adaptive_parameters`` reads."""
    return pack_rows([a[n] for n in ("gain", "Kf", "E", "E_offset", "leak", "k_prior",
                                     "leaky")])


# The compiled closed loop's kernels are flat: loops over the state and the parameter
# vector, no views and no array temporaries but the result (and, for the Jacobian, the
# control rows). They compute the products of the kernels above in the same order
# (``dot`` compiled: a sum from 0 in index order, zero entries included), so their
# numbers are those of the closed loop chained from the kernels above bit for bit,
# at a fifth of numba's compile time (benchmarks/PROFILE.md, issue 21). The
# parameter offsets are those of ``adaptive_parameters``: row r of the law's part at
# ``PLANT_SIZE + 8 r``. Division is NumPy's (``error_model="numpy"``: no test for
# zero), as in the kernels' array arithmetic.
_GAIN, _KF, _E, _E_OFFSET, _LEAK, _K_PRIOR, _LEAKY = (PLANT_SIZE + 8 * r
                                                      for r in (0, 2, 4, 11, 12, 20, 21))


@kernel(macro=True)
def adaptive_flat_control(q: np.ndarray, p: np.ndarray):
    """``u = K^T X + Kf e`` (:func:`adaptive_control`) from the closed-loop state.

    Parameters
    ----------
    q : ndarray, shape (16,)
        Closed-loop state ``[X, Xm, vec(K^T)]``.
    p : ndarray
        Loop parameter vector.

    Returns
    -------
    ux, uy : float
    """
    ux, uy = gain_control(q, p, _KF, 8)
    return ux, uy


@kernel(macro=True)
def adaptive_flat_update(q: np.ndarray, p: np.ndarray, dq: np.ndarray) -> None:
    """``dq[8:16]``: the gain law ``d vec(K^T)/dt`` (:func:`adaptive_update`) as loops.

    Parameters
    ----------
    q, p : ndarray
        As for :func:`adaptive_flat_control`.
    dq : ndarray, shape (16,)
        The derivative (entries 8-15 written).
    """
    gain_gradient(q, p, dq, _GAIN, 8)  # -vec(outer(gain e, X))
    gain_leak(q, p, dq, _LEAK, _K_PRIOR, _LEAKY)  # - leak (k - k_prior)


@kernel(error_model="numpy")
def adaptive_loop_rhs(q: np.ndarray, t: float, p: np.ndarray, status: np.ndarray):
    """``dq/dt`` of the adaptive closed loop ``[X, Xm, vec(K^T)]``.

    :func:`gyroctl.compiled.loop_derivative` of :func:`adaptive_control` and
    :func:`adaptive_update`, flat.
    """
    dq, running = flat_start(q, t, status)
    if running:
        ux, uy = adaptive_flat_control(q, p)
        plant_rhs(q, t, p, dq, ux, uy)
        adaptive_flat_update(q, p, dq)
    return dq


@kernel(error_model="numpy")
def adaptive_loop_jacobian(q: np.ndarray, t: float, p: np.ndarray, status: np.ndarray):
    """``d(dq/dt)/dq`` of the adaptive closed loop.

    :func:`gyroctl.compiled.loop_jacobian` of :func:`adaptive_update_jacobian` and
    :func:`adaptive_output_jacobian`, flat.
    """
    J, d_control, stopped = jacobian_start(q, status)  # d_control: d [ux, uy] / d q
    if stopped:
        return J
    feedback_jacobian(q, p, d_control, _KF, 8)
    plant_jacobian(t, p, J, d_control)
    v0, v1 = 0.0, 0.0  # gain e
    for j in range(4):
        v0 += p[_GAIN + j] * (q[j] - q[4 + j])
        v1 += p[_GAIN + 8 + j] * (q[j] - q[4 + j])
    for r in range(8):  # fu = [dX + dv gain, -dv gain]; fx = -leak
        i = r // 4  # entry r of vec(K^T) is K^T[i, jj]
        jj = r - 4 * i
        # dv = d (gain e X^T) / d X has one nonzero, -X[jj] in column i; the other
        # column's term of dv gain, 0.0 times the (finite) gain, is +-0, and adding it
        # to 0.0 + x (never -0.0) changes nothing, so it is left out
        dv = -q[jj]
        v = v0 if i == 0 else v1
        for j in range(4):
            d_e = 0.0 + dv * p[_GAIN + 8 * i + j]
            J[8 + r, j] = (-v if j == jj else 0.0) + d_e
            J[8 + r, 4 + j] = -d_e
        leak_jacobian(p, J, r, _LEAK)
    return J


@kernel(error_model="numpy")
def adaptive_loop_signals(qs: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The adaptive block's outputs along a run: one row per closed-loop state of ``qs``.

    :func:`adaptive_output`, flat.
    """
    ys = zeros(qs.shape[0], 9)
    for row in range(qs.shape[0]):
        q = qs[row]
        ys[row, 0], ys[row, 1] = adaptive_flat_control(q, p)
        gain_estimates(q, p, ys, row, 2, _E, _E_OFFSET)
    return ys


@kernel(error_model="numpy")
def adaptive_loop_step(q: np.ndarray, t: float, p: np.ndarray, Ts: float, u: np.ndarray,
                       dq: np.ndarray) -> None:
    """One sample of the sampled adaptive law: ``u = K^T X + Kf e``, then ``K^T`` by Euler.

    The law's discrete step (:attr:`gyroctl.compiled.CompiledLaw.step`): the control of
    the sample, and ``vec(K^T) <- vec(K^T) + Ts d vec(K^T)/dt`` (forward Euler, what a
    discrete gradient law implements), in place and without allocating.
    """
    ux, uy = adaptive_flat_control(q, p)
    u[0], u[1] = ux, uy
    adaptive_flat_update(q, p, dq)
    euler_advance(q, dq, Ts)


class AdaptiveController(DesignChecks, DesignDescription, LyapunovFunction, CompiledKernels,
                         SearchGrid, Controller):
    """The paper's model-reference adaptive law (Section 3) as a registered controller.

    Its capabilities: design checks, description, Lyapunov function (Theorem 1),
    compiled kernels and a search grid.
    """

    name = "adaptive"
    description = "model-reference adaptive control, gradient law (Fei & Yang 2012, Sec. 3)"
    title = "adaptive control"
    Settings = AdaptiveSettings
    section = {"Kf": SectionKey("array", range=_checks.FEEDBACK_RANGE),
               "poles": SectionKey("array", range=_checks.POLES_RANGE),
               "Q": SectionKey("gain", range=_checks.GAIN_RANGE),
               "M": SectionKey("gain", range=_checks.ADAPTATION_RANGE),
               "sigma": SectionKey("number", range=_checks.LEAKAGE_RANGE)}
    alternatives = ("Kf", "poles")

    def design(self, context: DesignContext, settings: AdaptiveSettings) -> AdaptiveDesign:
        return design_adaptive_gains(context.Am, context.B, settings)

    def checks(self, context, design):
        n = self.name  # also the composite law's, which extends this one
        return [hurwitz_check(f"{n}_hurwitz", "Am + B Kf", design.eigenvalues),
                lyapunov_check(f"{n}_lyapunov", design.P, design.P_eigenvalues,
                               design.lyapunov_residual, design.lyapunov_error),
                m_check(f"{n}_M_positive", design.M)]

    def describe(self, context, design):
        a = design
        lines = describe_matrix("Kf", a.Kf)
        lines.append("eig(Am + B Kf) = " + eigenvalue_text(a.eigenvalues))
        lines += describe_matrix("Q", a.Q)
        if a.P is not None:
            lines += describe_matrix("P", a.P)
            lines.append("eig(P) = " + np.array2string(a.P_eigenvalues, precision=6))
            lines.append(f"Lyapunov relative residual = {a.lyapunov_residual:.3e}")
        else:
            lines.append(f"P: {a.lyapunov_error}")
        lines += describe_matrix("M", a.M)
        data = {"Kf": a.Kf.tolist(), "eigenvalues": np.asarray(a.eigenvalues, complex),
                "Q": a.Q.tolist(),
                "P": None if a.P is None else a.P.tolist(),
                "P_eigenvalues": None if a.P_eigenvalues is None else a.P_eigenvalues.tolist(),
                "lyapunov_residual": a.lyapunov_residual, "lyapunov_error": a.lyapunov_error,
                "M": a.M.tolist()}
        return lines, data

    def block(self, context, design, settings):
        return adaptive_block(design, context.B, context.reference, name=self.name,
                              sigma=settings.sigma, K_prior=context.K0)

    def compiled(self, context, design, settings):
        a = _adaptive_arrays(design, context.B, context.reference, settings.sigma, context.K0)
        return CompiledLaw(adaptive_loop_rhs, adaptive_loop_jacobian, adaptive_loop_signals,
                           _adaptive_vector(a), INPUT_NAMES + ESTIMATE_NAMES,
                           step=adaptive_loop_step)

    def lyapunov(self, design, e, K_tilde, signals):
        # ``V = e^T P e / 2 + tr(K~ M^-1 K~^T) / 2`` (Theorem 1); nan for singular M.
        gain_term = gain_lyapunov_term(design.M, K_tilde)
        if gain_term is None or design.P is None:
            return np.full(len(e), np.nan)
        return 0.5 * np.einsum("ni,ij,nj->n", e, design.P, e) + gain_term

    def search_grid(self, quick: bool = False) -> dict:
        """The design search's grid for this law (:mod:`gyroctl.studies.designsearch`).

        Pole bandwidths ``a`` (poles :func:`~gyroctl.design.bandwidth_poles`) and
        adaptation gains ``M = m I``; ``Q`` stays ``I``, since scaling ``Q`` scales
        ``P`` and so acts on the update law (16) like scaling ``M``.

        Parameters
        ----------
        quick : bool
            The small grid around the chosen designs instead of the documented one.

        Returns
        -------
        dict
            ``{"bandwidths": (...), "gains": (...)}``.
        """
        if quick:
            return {"bandwidths": (2.0, 4.0), "gains": (300.0, 1000.0)}
        return {"bandwidths": (1.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0),
                "gains": (100.0, 300.0, 1000.0, 3000.0, 10000.0)}

    def candidates(self, grid: dict | None = None) -> list[tuple[str, dict]]:
        """The design search's candidates: ``[adaptive]`` tables and their labels.

        Parameters
        ----------
        grid : dict, optional
            Shaped like :meth:`search_grid` (its documented grid by default).

        Returns
        -------
        list of (str, dict)
            ``(label, table)`` for every combination, bandwidth-major; a table sets
            ``poles``, ``Q = 1`` and ``M``.

        Examples
        --------
        >>> [label for label, _ in AdaptiveController().candidates(
        ...     {"bandwidths": [4.0], "gains": [1000.0]})]
        ['a=4 M=1000']
        """
        g = self.search_grid() if grid is None else grid
        gains = [float(m) for m in g["gains"]]
        return [(f"a={a:g} M={m:g}", {"poles": bandwidth_poles(a), "Q": 1.0, "M": m})
                for a in g["bandwidths"] for m in gains]

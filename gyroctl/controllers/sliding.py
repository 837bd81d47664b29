"""The adaptive sliding-mode controller of Section 4 (eqs 21, 24, 29 and 33).

.. math::

    s &= \\lambda e - z, \\qquad \\dot z = \\lambda (A_m + B K_e) e, \\quad z(0) = 0 \\\\
    u &= K^T X + K_e e - (\\lambda B)^{-1} \\rho \\frac{s}{\\lVert s\\rVert + \\varepsilon},
    \\qquad \\dot K^T = -M B^T \\lambda^T s X^T

With ``epsilon = 0`` the discontinuous law (24) is used, with ``s / ||s|| = 0`` at
``s = 0``. It needs ``Am + B Ke`` Hurwitz, ``lambda B`` nonsingular, ``M > 0`` and,
for Theorem 2, the switching gain bound
``rho >= ||lambda B|| alpha_m + ||lambda|| alpha_u + eta``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import _checks
from ..blocks import Block
from ..compiled import (
    PLANT_SIZE,
    CompiledLaw,
    euler_advance,
    flat_start,
    gain_estimates,
    gain_feedback,
    gain_leak,
    jacobian_start,
    leak_jacobian,
    pack_rows,
    plant_jacobian,
    plant_rhs,
)
from ..design import bandwidth_poles, gain_or_poles, is_hurwitz
from ..errors import DesignError, ParameterError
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
    ExtraSignals,
    LyapunovFunction,
    SearchGrid,
    SimulationLimits,
)
from .checks import Check, describe_matrix, eigenvalue_text, hurwitz_check, m_check
from .gainlaw import ESTIMATE_NAMES, GAIN_STATE_NAMES, feedback_gain, gain_law_arrays, kernel_block

__all__ = ["INTEGRAL_STATE_NAMES", "SURFACE_NAMES", "SINGULAR_CONDITION", "SEARCH_LAMBDA",
           "SlidingSettings", "SlidingDesign", "SlidingController", "design_sliding_gains",
           "rho_bound", "sliding_block", "switching_direction",
           "switching_direction_jacobian"]

#: Names of the integral term ``z`` of the surface.
INTEGRAL_STATE_NAMES = ("z1", "z2")
#: Names of the sliding-surface outputs.
SURFACE_NAMES = ("s1", "s2")
#: Horizons beyond this many boundary-layer time constants ``epsilon / rho`` get a
#: warning before the run. Measured (issue 14): fei2012's sliding loop, ``t_final rho /
#: epsilon = 2e7``, runs in 2.6 s; ``epsilon = 1e-6`` (5e9 over t = 0.5) took 52 s.
LONG_BOUNDARY_LAYER = 1e9
#: A matrix such as ``lambda B`` counts as singular when its condition number
#: exceeds ``1 / (100 eps)``.
SINGULAR_CONDITION = 1.0 / (100.0 * np.finfo(float).eps)
#: The sliding-surface gain of every design-search candidate: ``lambda B = I``
#: (:meth:`SlidingController.search_grid`).
SEARCH_LAMBDA = ((1.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 1.0))


@dataclass(frozen=True)
class SlidingSettings:
    """What the user specifies for the adaptive sliding-mode controller (eqs 21-33).

    Parameters
    ----------
    Ke : array_like, shape (2, 4), optional
        Gain of ``u = K^T X + Ke e - (lambda B)^-1 rho s / (||s|| + epsilon)``.
        Exactly one of ``Ke`` and ``poles``.
    poles : sequence, optional
        Four requested eigenvalues of ``Am + B Ke``.
    lambda_ : array_like, shape (2, 4)
        Sliding-surface gain ``lambda`` of eq (21) (``lambda`` in a config file).
    rho : float or array_like
        Switching gain: scalar, 2 diagonal entries or 2x2, symmetric ``>= 0``.
    epsilon : float
        Boundary layer of eq (33), ``>= 0``; ``0`` gives the discontinuous law (24).
    M : float or array_like
        Adaptation gain ``M = M^T >= 0``.
    eta : float
        Margin ``eta > 0`` of Theorem 2's bound on ``rho``.
    sigma : float
        Leakage ``sigma >= 0`` of the sigma-modification of eq (29), beyond the
        paper: ``K^T' = -M (B^T lambda^T s X^T + sigma (K^T - K^T(0)))``. Default 0.

    Raises
    ------
    ParameterError
        Naming the offending field.
    """

    Ke: np.ndarray | None = None
    poles: tuple[complex, ...] | None = None
    lambda_: np.ndarray = field(
        default_factory=lambda: np.array([[0.0, 10.0, 0.0, 0.0], [0.0, 0.0, 0.0, 10.0]])
    )
    rho: np.ndarray = field(default_factory=lambda: 1e4 * np.eye(2))
    epsilon: float = 0.01
    M: np.ndarray = field(default_factory=lambda: 20.0 * np.eye(2))
    eta: float = 1.0
    sigma: float = 0.0
    section = "sliding"
    gain_name = "Ke"

    def __post_init__(self) -> None:
        sec = self.section
        gain_or_poles(self)
        object.__setattr__(self, "lambda_", _checks.matrix(f"{sec}.lambda", self.lambda_, (2, 4)))
        rho = _checks.square_gain(f"{sec}.rho", self.rho, 2)
        _checks.symmetric_psd(f"{sec}.rho", rho, strict=False)
        object.__setattr__(self, "rho", rho)
        object.__setattr__(self, "epsilon", _checks.nonnegative(f"{sec}.epsilon", self.epsilon))
        M = _checks.square_gain(f"{sec}.M", self.M, 2)
        _checks.symmetric_psd(f"{sec}.M", M, strict=False)
        object.__setattr__(self, "M", M)
        object.__setattr__(self, "eta", _checks.positive(f"{sec}.eta", self.eta))
        rho_max = float(np.max(np.abs(rho)))
        if 0.0 < self.epsilon < 1e-9 * rho_max:
            raise ParameterError(f"{sec}.epsilon", f"{self.epsilon:g} is below 1e-9 rho = "
                                 f"{1e-9 * rho_max:g}: a boundary layer that thin cannot be "
                                 "resolved by the solver (the law is then discontinuous in "
                                 "effect); widen it")
        object.__setattr__(self, "sigma", _checks.nonnegative(f"{sec}.sigma", self.sigma))


@dataclass(frozen=True)
class SlidingDesign:
    """The computed sliding-mode design.

    Attributes
    ----------
    Ke, lambda_, rho, M : ndarray
    epsilon, eta : float
    Acl : ndarray
        ``Am + B Ke``.
    eigenvalues : ndarray
    lambda_B : ndarray
        ``lambda B`` (2x2).
    lambda_B_condition : float
        2-norm condition number of ``lambda B`` (inf if singular).
    lambda_B_inv : ndarray or None
        Its inverse, None if singular.
    """

    Ke: np.ndarray
    lambda_: np.ndarray
    rho: np.ndarray
    epsilon: float
    M: np.ndarray
    eta: float
    Acl: np.ndarray
    eigenvalues: np.ndarray
    lambda_B: np.ndarray
    lambda_B_condition: float
    lambda_B_inv: np.ndarray | None

    @property
    def hurwitz(self) -> bool:
        return is_hurwitz(self.eigenvalues)

    @property
    def rho_min(self) -> float:
        """Smallest eigenvalue of ``rho``: the gain guaranteed in every direction of s."""
        return float(np.linalg.eigvalsh(self.rho).min())

    def switching_matrix(self) -> np.ndarray:
        """``(lambda B)^-1 rho``, the matrix of the switching term.

        Raises
        ------
        DesignError
            If ``lambda B`` is singular.
        """
        if self.lambda_B_inv is None:
            raise DesignError(
                f"sliding.lambda: lambda B is singular (condition number "
                f"{self.lambda_B_condition:.3g}); the sliding controller needs it invertible"
            )
        return self.lambda_B_inv @ self.rho


def design_sliding_gains(Am: np.ndarray, B: np.ndarray,
                         settings: SlidingSettings) -> SlidingDesign:
    """Compute ``Ke`` (given or placed), ``Acl``, its eigenvalues and ``lambda B``.

    Parameters
    ----------
    Am, B : array_like, shapes (4, 4) and (4, 2)
        The reference model's matrix (eq 6) and the input matrix (eq 5), as for
        :func:`~gyroctl.controllers.gainlaw.feedback_gain`.
    settings : SlidingSettings
        What the user specified.

    Returns
    -------
    SlidingDesign
        The gains and everything computed from them. A singular ``lambda B`` is
        recorded (``lambda_B_inv = None``), not raised.

    Raises
    ------
    ParameterError
        If requested poles cannot be placed.

    Examples
    --------
    >>> from gyroctl import ReferenceModel
    >>> Am = ReferenceModel(1.0, 6.71, 1.2, 5.11).Am
    >>> B = np.array([[0, 0], [1, 0], [0, 0], [0, 1.0]])
    >>> d = design_sliding_gains(Am, B, SlidingSettings(poles=[-1, -2, -3, -4]))
    >>> d.lambda_B, d.lambda_B_condition
    (array([[10.,  0.],
           [ 0., 10.]]), 1.0)
    """
    s = settings
    Ke, Acl, eig = feedback_gain(Am, B, s)
    lam_B = s.lambda_ @ B
    cond = float(np.linalg.cond(lam_B, 2))
    inv = np.linalg.inv(lam_B) if np.isfinite(cond) and cond < SINGULAR_CONDITION else None
    if inv is None:
        cond = float("inf") if not np.isfinite(cond) else cond
    return SlidingDesign(Ke=Ke, lambda_=s.lambda_, rho=s.rho, epsilon=s.epsilon, M=s.M,
                         eta=s.eta, Acl=Acl, eigenvalues=eig,
                         lambda_B=lam_B, lambda_B_condition=cond, lambda_B_inv=inv)


def rho_bound(lambda_B: np.ndarray, lam: np.ndarray, alpha_m: float, alpha_u: float,
              eta: float) -> float:
    """Theorem 2's lower bound ``||lambda B|| alpha_m + ||lambda|| alpha_u + eta`` (2-norms).

    Parameters
    ----------
    lambda_B : array_like, shape (2, 2)
        ``lambda B``.
    lam : array_like, shape (2, 4)
        The sliding-surface gain ``lambda`` of eq (21).
    alpha_m : float
        Bound on the matched disturbance, ``||fm(t)|| <= alpha_m``.
    alpha_u : float
        Bound on the unmatched disturbance, ``||fu(t)|| <= alpha_u``.
    eta : float
        Margin ``eta > 0``.

    Returns
    -------
    float
        The smallest ``rho`` for which the proof of Theorem 2 holds.

    Examples
    --------
    >>> lam = np.array([[0, 10.0, 0, 0], [0, 0, 0, 10.0]])
    >>> rho_bound(10.0 * np.eye(2), lam, alpha_m=2.0, alpha_u=0.0, eta=1.0)
    21.0
    """
    lambda_B = _checks.array("lambda_B", lambda_B, shape=(2, 2), finite_entries=True)
    lam = _checks.array("lambda", lam, shape=(2, 4), finite_entries=True)
    alpha_m = _checks.nonnegative("alpha_m", alpha_m)
    alpha_u = _checks.nonnegative("alpha_u", alpha_u)
    eta = _checks.finite("eta", eta)
    return float(
        np.linalg.norm(lambda_B, 2) * alpha_m + np.linalg.norm(lam, 2) * alpha_u + eta
    )


@kernel
def switching_direction(s: np.ndarray, epsilon: float) -> np.ndarray:
    """``s / (||s|| + epsilon)``; for ``epsilon = 0``, ``s / ||s||`` and 0 at ``s = 0``.

    Parameters
    ----------
    s : ndarray, shape (2,)
        The sliding surface ``s = lambda e - z``.
    epsilon : float
        Width of the boundary layer, ``>= 0`` (0: the discontinuous law, eq 24).

    Returns
    -------
    ndarray, shape (2,)
        The switching direction, of norm ``< 1`` (``1`` for ``epsilon = 0``, ``s != 0``).

    Examples
    --------
    >>> switching_direction.python(np.array([3.0, 4.0]), 0.0)
    array([0.6, 0.8])
    >>> switching_direction.python(np.zeros(2), 0.0)
    array([0., 0.])
    """
    norm = math.hypot(s[0], s[1])  # no underflow of s @ s for tiny s
    denom = norm + epsilon
    return s / denom if denom > 0.0 else np.zeros_like(s)


@kernel
def switching_direction_jacobian(s: np.ndarray, epsilon: float) -> np.ndarray:
    """``d/ds`` of :func:`switching_direction`: ``I / (n + eps) - s s^T / (n (n + eps)^2)``.

    At ``s = 0`` it is ``I / epsilon`` (and 0 for ``epsilon = 0``, where the law is
    discontinuous).

    Parameters
    ----------
    s : ndarray, shape (2,)
        The sliding surface ``s = lambda e - z``.
    epsilon : float
        Width of the boundary layer, ``>= 0``.

    Returns
    -------
    ndarray, shape (2, 2)
        Symmetric.

    Examples
    --------
    >>> switching_direction_jacobian.python(np.zeros(2), 0.5)
    array([[2., 0.],
           [0., 2.]])
    """
    norm = math.hypot(s[0], s[1])
    denom = norm + epsilon
    if norm == 0.0:
        return np.eye(2) / epsilon if epsilon > 0.0 else np.zeros((2, 2))
    return np.eye(2) / denom - np.outer(s, s) / (norm * denom * denom)


@kernel
def sliding_surface(q: np.ndarray, X: np.ndarray, Xm: np.ndarray,
                    lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq (21): the tracking error ``e = X - Xm`` and the surface ``s = lambda e - z``.

    Parameters
    ----------
    q : ndarray, shape (10,)
        ``vec(K^T)``, then ``z``.
    X, Xm : ndarray, shape (4,)
        Plant and reference states.
    lam : ndarray, shape (2, 4)
        Sliding-surface gain.

    Returns
    -------
    e : ndarray, shape (4,)
    s : ndarray, shape (2,)
    """
    e = X - Xm
    return e, dot(lam, e) - q[8:10]


@kernel
def sliding_update(q: np.ndarray, X: np.ndarray, Xm: np.ndarray, lam: np.ndarray,
                   gain: np.ndarray, lam_acl: np.ndarray, leak: np.ndarray,
                   k_prior: np.ndarray, leaky: bool) -> np.ndarray:
    """Eqs (21, 29): ``vec(K^T)' = -vec(M B^T lambda^T s X^T)`` (+ leakage), ``z' = lambda Acl e``.

    Parameters
    ----------
    q, X, Xm, lam : ndarray
        As for :func:`sliding_surface`.
    gain : ndarray, shape (2, 2)
        ``M B^T lambda^T``.
    lam_acl : ndarray, shape (2, 4)
        ``lambda (Am + B Ke)``.
    leak, k_prior, leaky : ndarray, ndarray, bool
        The sigma-modification (:func:`~gyroctl.controllers.gainlaw.gain_law_arrays`;
        ``leak`` read only when ``leaky``).

    Returns
    -------
    ndarray, shape (10,)
    """
    e, s = sliding_surface(q, X, Xm, lam)
    dk = gain_law_derivative(dot(gain, s), X)
    dq = np.empty(10)
    dq[0:8] = dk - dot(leak, q[0:8] - k_prior) if leaky else dk
    dq[8:10] = dot(lam_acl, e)
    return dq


@kernel
def sliding_update_jacobian(q: np.ndarray, X: np.ndarray, Xm: np.ndarray, lam: np.ndarray,
                            gain: np.ndarray, leak_jacobian: np.ndarray, ds_du: np.ndarray,
                            ds_dz: np.ndarray, dz_du: np.ndarray):
    """Jacobians of ``sliding_update`` with respect to ``q`` and ``[X, Xm]``.

    Parameters
    ----------
    q, X, Xm, lam, gain : ndarray
        As for :func:`sliding_update`.
    leak_jacobian : ndarray, shape (8, 8)
        ``-sigma kron(M, I4)``.
    ds_du, ds_dz, dz_du : ndarray, shapes (2, 8), (2, 2), (2, 8)
        ``d s / d [X, Xm]``, ``d s / d z`` and ``d z' / d [X, Xm]``.

    Returns
    -------
    fx : ndarray, shape (10, 10)
    fu : ndarray, shape (10, 8)
    """
    _, s = sliding_surface(q, X, Xm, lam)
    dv, dX = gain_law_jacobian(dot(gain, s), X)
    fx = np.zeros((10, 10))
    fx[0:8, 0:8] = leak_jacobian
    fx[0:8, 8:10] = dot(dot(dv, gain), ds_dz)
    fu = np.empty((10, 8))
    fu[0:8] = dot(dot(dv, gain), ds_du)
    fu[8:10] = dz_du
    fu[0:8, 0:4] += dX
    return fx, fu


@kernel
def sliding_control(q: np.ndarray, X: np.ndarray, Xm: np.ndarray, lam: np.ndarray,
                    Ke: np.ndarray, switching: np.ndarray,
                    epsilon: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq (33): ``u = K^T X + Ke e - (lambda B)^-1 rho s / (||s|| + eps)``, and ``s``.

    The control part of :func:`sliding_output`: the closed loop's right-hand side
    needs ``u`` only, not the estimates.

    Parameters
    ----------
    q, X, Xm, lam : ndarray
        As for :func:`sliding_surface`.
    Ke : ndarray, shape (2, 4)
        Feedback gain.
    switching : ndarray, shape (2, 2)
        ``(lambda B)^-1 rho``.
    epsilon : float
        Boundary layer.

    Returns
    -------
    u : ndarray, shape (2,)
        ``ux, uy``.
    s : ndarray, shape (2,)
        The sliding surface ``lambda e - z``.
    """
    e, s = sliding_surface(q, X, Xm, lam)
    u = (dot(q[0:8].reshape(2, 4), X) + dot(Ke, e)
         - dot(switching, switching_direction(s, epsilon)))
    return u, s


@kernel
def sliding_output(q: np.ndarray, X: np.ndarray, Xm: np.ndarray, lam: np.ndarray,
                   Ke: np.ndarray, switching: np.ndarray, epsilon: float, E: np.ndarray,
                   E_offset: np.ndarray) -> np.ndarray:
    """Eq (33): ``u = K^T X + Ke e - (lambda B)^-1 rho s / (||s|| + eps)``, ``s``, estimates.

    Parameters
    ----------
    q, X, Xm, lam, Ke, switching, epsilon : ndarray or float
        As for :func:`sliding_control`.
    E, E_offset : ndarray, shapes (7, 8) and (7,)
        The estimate map.

    Returns
    -------
    ndarray, shape (11,)
        ``ux, uy``, ``s1, s2`` and the seven estimates.
    """
    u, s = sliding_control(q, X, Xm, lam, Ke, switching, epsilon)
    y = np.empty(11)
    y[0:2] = u
    y[2:4] = s
    y[4:11] = dot(E, q[0:8]) + E_offset
    return y


@kernel
def sliding_output_jacobian(q: np.ndarray, X: np.ndarray, Xm: np.ndarray, lam: np.ndarray,
                            Ke: np.ndarray, switching: np.ndarray, epsilon: float,
                            E: np.ndarray, ds_du: np.ndarray, ds_dz: np.ndarray):
    """Jacobians of ``sliding_output`` with respect to ``q`` and ``[X, Xm]``.

    Parameters
    ----------
    q, X, Xm, lam, Ke, switching, epsilon, E : ndarray or float
        As for :func:`sliding_output`.
    ds_du, ds_dz : ndarray, shapes (2, 8) and (2, 2)
        ``d s / d [X, Xm]`` and ``d s / d z``.

    Returns
    -------
    gx : ndarray, shape (11, 10)
    gu : ndarray, shape (11, 8)
    """
    _, s = sliding_surface(q, X, Xm, lam)
    dk, dX = control_gain_jacobian(q[0:8].reshape(2, 4), X)
    W = dot(switching, switching_direction_jacobian(s, epsilon))  # d(switching term)/ds
    gx = np.zeros((11, 10))
    gx[0:2, 0:8] = dk
    gx[0:2, 8:10] = dot(-W, ds_dz)
    gx[2:4, 8:10] = ds_dz
    gx[4:11, 0:8] = E
    gu = np.zeros((11, 8))
    gu[0:2, 0:4] = Ke
    gu[0:2, 4:8] = -Ke
    gu[0:2] = gu[0:2] - dot(W, ds_du)
    gu[0:2, 0:4] += dX
    gu[2:4] = ds_du
    return gx, gu


def _sliding_arrays(design: SlidingDesign, B: np.ndarray, reference: ReferenceModel,
                    sigma: float, K_prior: np.ndarray | None) -> dict:
    """The arrays of the sliding kernels, derived once from the design."""
    switching = design.switching_matrix()  # (lambda B)^-1 rho, raises if singular
    lam = design.lambda_
    lam_acl = lam @ design.Acl     # lambda (Am + B Ke), 2x4
    return {"switching": switching, "lam": lam, "Ke": design.Ke,
            "epsilon": float(design.epsilon),
            "gain": design.M @ B.T @ lam.T,  # M B^T lambda^T, 2x2
            "lam_acl": lam_acl, **gain_law_arrays(design.M, sigma, K_prior, reference),
            # s = lam e - z: d s / d [X, Xm], d s / d z; z' = lam_acl e: d z' / d [X, Xm]
            "ds_du": np.hstack([lam, -lam]), "ds_dz": -np.eye(2),
            "dz_du": np.hstack([lam_acl, -lam_acl])}


def sliding_block(design: SlidingDesign, B: np.ndarray, reference: ReferenceModel,
                  name: str = "sliding", *, sigma: float = 0.0,
                  K_prior: np.ndarray | None = None) -> Block:
    """The adaptive sliding-mode controller as a :class:`~gyroctl.blocks.Block`.

    Inputs ``x, x_dot, y, y_dot, xm, xm_dot, ym, ym_dot``; states the 8 entries of
    ``K^T`` then ``z1, z2``; outputs ``ux, uy``, ``s1, s2`` and the estimates. Its
    functions are the kernels ``sliding_update``, ``sliding_output`` and
    their Jacobians, run as Python.

    Parameters
    ----------
    design : SlidingDesign
        ``lambda B`` must be nonsingular.
    B, reference : ndarray, ReferenceModel
        As for :func:`~gyroctl.controllers.adaptive.adaptive_block`.
    name, sigma, K_prior : str, float, ndarray
        As for :func:`~gyroctl.controllers.adaptive.adaptive_block` (``sigma = 0``, the
        default, is the paper's law (29)).

    Returns
    -------
    Block

    Raises
    ------
    DesignError
        If ``lambda B`` is singular.
    """
    a = _sliding_arrays(design, B, reference, sigma, K_prior)
    control = [a[n] for n in ("lam", "Ke", "switching", "epsilon", "E")]
    return kernel_block(
        name, GAIN_STATE_NAMES + INTEGRAL_STATE_NAMES,
        INPUT_NAMES + SURFACE_NAMES + ESTIMATE_NAMES,
        update=(sliding_update, [a[n] for n in ("lam", "gain", "lam_acl", "leak", "k_prior",
                                                "leaky")]),
        output=(sliding_output, [*control, a["E_offset"]]),
        update_jacobian=(sliding_update_jacobian, [a[n] for n in (
            "lam", "gain", "leak_jacobian", "ds_du", "ds_dz", "dz_du")]),
        output_jacobian=(sliding_output_jacobian, [*control, a["ds_du"], a["ds_dz"]]))


# The compiled closed loop (gyroctl.compiled): the law's part of the parameter vector,
# then the loop's right-hand side, Jacobian and signals from the kernels above.
_SLIDING_VECTOR = ("switching", "lam", "Ke", "epsilon", "gain", "lam_acl", "E", "E_offset",
                   "leak", "k_prior", "leaky", "ds_du", "ds_dz", "dz_du")


_SLIDING_ROWS = 35  # rows of 8 (gyroctl.compiled.pack_rows)


def _sliding_vector(a: dict) -> np.ndarray:
    """The law's part of the parameter vector, in the order ``sliding_parameters`` reads."""
    return pack_rows([a[name] for name in _SLIDING_VECTOR])


@kernel
def sliding_parameters(p: np.ndarray):
    """The sliding kernels' arrays from a loop parameter vector (``_sliding_vector``).

    Parameters
    ----------
    p : ndarray
        :func:`gyroctl.compiled.loop_parameters` with the law's part last.

    Returns
    -------
    tuple
        ``switching, lam, Ke, epsilon, gain, lam_acl, E, E_offset, leak, k_prior, leaky,
        ds_du, ds_dz, dz_du``.
    """
    w = p[PLANT_SIZE:PLANT_SIZE + 8 * _SLIDING_ROWS].reshape(_SLIDING_ROWS, 8)
    return (w[0:2, 0:2], w[2:4, 0:4], w[4:6, 0:4], w[6, 0], w[7:9, 0:2], w[9:11, 0:4],
            w[11:18], w[18, 0:7], w[19:27], w[27], w[28, 0] != 0.0, w[29:31],
            w[31:33, 0:2], w[33:35])


# The compiled closed loop's kernels are flat: loops over the state and the parameter
# vector, no views and no array temporaries but the result (and, for the Jacobian, the
# control rows). They compute the products of the kernels above in the same order
# (``dot`` compiled: a sum from 0 in index order, zero entries included), so their
# numbers are those of the closed loop chained from the kernels above bit for bit,
# at a fraction of numba's compile time (benchmarks/PROFILE.md, issue 21). The
# parameter offsets are those of ``sliding_parameters``: row r of the law's part at
# ``PLANT_SIZE + 8 r``. Division is NumPy's (``error_model="numpy"``: no test for
# zero), as in the kernels' array arithmetic.
(_SWITCHING, _LAM, _KE, _EPSILON, _GAIN, _LAM_ACL, _E, _E_OFFSET, _LEAK, _K_PRIOR, _LEAKY,
 _DS_DU, _DS_DZ, _DZ_DU) = (PLANT_SIZE + 8 * r for r in (0, 2, 4, 6, 7, 9, 11, 18, 19, 27,
                                                         28, 29, 31, 33))


@kernel(macro=True)
def sliding_flat_surface(q: np.ndarray, p: np.ndarray):
    """The sliding surface ``s = lambda e - z`` from the closed-loop state (a macro).

    Parameters
    ----------
    q, p : ndarray
        Closed-loop state ``[X, Xm, vec(K^T), z]`` and loop parameter vector.

    Returns
    -------
    s1, s2 : float
    """
    s0, s1 = 0.0, 0.0  # s = lambda e - z
    for i in range(2):
        ls = 0.0
        for j in range(4):
            ls += p[_LAM + 8 * i + j] * (q[j] - q[4 + j])
        if i == 0:
            s0 = ls - q[16]
        else:
            s1 = ls - q[17]
    return s0, s1


@kernel(macro=True)
def sliding_flat_control(q: np.ndarray, p: np.ndarray):
    """:func:`sliding_control` from the closed-loop state: ``ux, uy`` and ``s``.

    Parameters
    ----------
    q : ndarray, shape (18,)
        Closed-loop state ``[X, Xm, vec(K^T), z]``.
    p : ndarray
        Loop parameter vector.

    Returns
    -------
    ux, uy, s1, s2 : float
    """
    s0, s1 = sliding_flat_surface(q, p)  # s = lambda e - z
    denom = math.hypot(s0, s1) + p[_EPSILON]  # switching_direction
    d0, d1 = (s0 / denom, s1 / denom) if denom > 0.0 else (0.0, 0.0)
    ux, uy = 0.0, 0.0
    for i in range(2):
        kx, ke = gain_feedback(q, p, i, _KE, 8)
        sw = 0.0
        sw += p[_SWITCHING + 8 * i] * d0
        sw += p[_SWITCHING + 8 * i + 1] * d1
        if i == 0:
            ux = (kx + ke) - sw
        else:
            uy = (kx + ke) - sw
    return ux, uy, s0, s1


@kernel(macro=True)
def sliding_flat_update(q: np.ndarray, p: np.ndarray, dq: np.ndarray, s0: float,
                        s1: float) -> None:
    """``dq[8:18]``: the gain law and the surface's integral (:func:`sliding_update`).

    Parameters
    ----------
    q, p : ndarray
        As for :func:`sliding_flat_control`.
    dq : ndarray, shape (18,)
        The derivative (entries 8-17 written).
    s0, s1 : float
        The sliding surface (:func:`sliding_flat_control`).
    """
    for i in range(2):
        v = 0.0  # M B^T lambda^T s
        v += p[_GAIN + 8 * i] * s0
        v += p[_GAIN + 8 * i + 1] * s1
        lz = 0.0  # z' = lambda Acl e
        for j in range(4):
            dq[8 + 4 * i + j] = -(v * q[j])
            lz += p[_LAM_ACL + 8 * i + j] * (q[j] - q[4 + j])
        dq[16 + i] = lz
    gain_leak(q, p, dq, _LEAK, _K_PRIOR, _LEAKY)  # - leak (k - k_prior)


@kernel(error_model="numpy")
def sliding_loop_rhs(q: np.ndarray, t: float, p: np.ndarray, status: np.ndarray):
    """``dq/dt`` of the sliding closed loop ``[X, Xm, vec(K^T), z]``.

    :func:`gyroctl.compiled.loop_derivative` of :func:`sliding_control` and
    :func:`sliding_update`, flat.
    """
    dq, running = flat_start(q, t, status)
    if running:
        ux, uy, s0, s1 = sliding_flat_control(q, p)
        plant_rhs(q, t, p, dq, ux, uy)
        sliding_flat_update(q, p, dq, s0, s1)
    return dq


@kernel(error_model="numpy")
def sliding_loop_jacobian(q: np.ndarray, t: float, p: np.ndarray, status: np.ndarray):
    """``d(dq/dt)/dq`` of the sliding closed loop.

    :func:`gyroctl.compiled.loop_jacobian` of :func:`sliding_update_jacobian` and
    :func:`sliding_output_jacobian`, flat.
    """
    J, d_control, stopped = jacobian_start(q, status)  # d_control: d [ux, uy] / d q
    if stopped:
        return J
    s0, s1 = sliding_flat_surface(q, p)  # s = lambda e - z
    eps = p[_EPSILON]
    norm = math.hypot(s0, s1)  # switching_direction_jacobian: sj
    denom = norm + eps
    if norm == 0.0:
        sj00 = sj11 = (1.0 / eps if eps > 0.0 else 0.0)
        sj01 = sj10 = (0.0 / eps if eps > 0.0 else 0.0)
    else:
        curvature = norm * denom * denom
        sj00 = 1.0 / denom - (s0 * s0) / curvature
        sj01 = 0.0 / denom - (s0 * s1) / curvature
        sj10 = 0.0 / denom - (s1 * s0) / curvature
        sj11 = 1.0 / denom - (s1 * s1) / curvature
    for i in range(2):
        w0 = (0.0 + p[_SWITCHING + 8 * i] * sj00) + p[_SWITCHING + 8 * i + 1] * sj10
        w1 = (0.0 + p[_SWITCHING + 8 * i] * sj01) + p[_SWITCHING + 8 * i + 1] * sj11
        for j in range(4):  # Ke [I, -I] - W ds_du + [K^T, 0], columns j and 4 + j
            g = p[_KE + 8 * i + j] - ((0.0 + w0 * p[_DS_DU + j]) + w1 * p[_DS_DU + 8 + j])
            d_control[i, j] = g + q[8 + 4 * i + j]
            d_control[i, 4 + j] = -p[_KE + 8 * i + j] - (
                (0.0 + w0 * p[_DS_DU + 4 + j]) + w1 * p[_DS_DU + 12 + j])
            d_control[i, 8 + 4 * i + j] = q[j]  # d K^T X / d vec(K^T) (zero elsewhere)
        for c in range(2):  # -W ds_dz
            d_control[i, 16 + c] = (0.0 + (-w0) * p[_DS_DZ + c]) + (-w1) * p[_DS_DZ + 8 + c]
    plant_jacobian(t, p, J, d_control)
    for r in range(8):  # the gain law's rows: fx = [-leak, dv gain ds_dz], fu
        i = r // 4  # entry r of vec(K^T) is K^T[i, jj]
        jj = r - 4 * i
        v = 0.0
        v += p[_GAIN + 8 * i] * s0
        v += p[_GAIN + 8 * i + 1] * s1
        # dv = d (v X^T) / d v has one nonzero, -X[jj] in column i; the other column's
        # term of dv gain, 0.0 times the (finite) gain, is +-0, and adding it to 0.0 + x
        # (never -0.0) changes nothing, so it is left out
        dv = -q[jj]
        dg0 = 0.0 + dv * p[_GAIN + 8 * i]
        dg1 = 0.0 + dv * p[_GAIN + 8 * i + 1]
        for c in range(8):
            J[8 + r, c] = (0.0 + dg0 * p[_DS_DU + c]) + dg1 * p[_DS_DU + 8 + c]
        J[8 + r, jj] += -v  # ... + dX, -v at X[jj] (+ 0.0 elsewhere, which changes nothing)
        leak_jacobian(p, J, r, _LEAK)
        for c in range(2):
            J[8 + r, 16 + c] += (0.0 + dg0 * p[_DS_DZ + c]) + dg1 * p[_DS_DZ + 8 + c]
    for i in range(2):  # z' = lambda Acl e
        for c in range(8):
            J[16 + i, c] = p[_DZ_DU + 8 * i + c]
    return J


@kernel(error_model="numpy")
def sliding_loop_signals(qs: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The sliding block's outputs along a run: one row per closed-loop state of ``qs``.

    :func:`sliding_output`, flat.
    """
    ys = zeros(qs.shape[0], 11)
    for row in range(qs.shape[0]):
        q = qs[row]
        ys[row, 0], ys[row, 1], ys[row, 2], ys[row, 3] = sliding_flat_control(q, p)
        gain_estimates(q, p, ys, row, 4, _E, _E_OFFSET)
    return ys


@kernel(error_model="numpy")
def sliding_loop_step(q: np.ndarray, t: float, p: np.ndarray, Ts: float, u: np.ndarray,
                      dq: np.ndarray) -> None:
    """One sample of the sampled sliding law: its control, then its states by Euler.

    The law's discrete step (:attr:`gyroctl.compiled.CompiledLaw.step`): ``u`` of
    :func:`sliding_control`, and ``[vec(K^T), z] <- [vec(K^T), z] + Ts d/dt [...]``
    (forward Euler), in place and without allocating.
    """
    ux, uy, s0, s1 = sliding_flat_control(q, p)
    u[0], u[1] = ux, uy
    sliding_flat_update(q, p, dq, s0, s1)
    euler_advance(q, dq, Ts)


class SlidingController(DesignChecks, DesignDescription, LyapunovFunction, ExtraSignals,
                        CompiledKernels, SearchGrid, SimulationLimits, Controller):
    """The paper's adaptive sliding-mode law with a PI surface (Section 4), registered.

    Its capabilities: design checks (Theorem 2's, with :func:`rho_bound`),
    description, Lyapunov function, the surface ``s1, s2`` as extra signals (the
    array ``result.s``, the figure ``sliding_surface``, the paper's Fig. 10),
    compiled kernels, a search grid and simulation limits (``epsilon = 0`` is
    refused, a thin boundary layer warned about).
    """

    name = "sliding"
    description = ("adaptive sliding mode control, PI sliding surface (Fei & Yang 2012, "
                   "Sec. 4)")
    title = "adaptive sliding mode control"
    Settings = SlidingSettings
    section = {
        "Ke": SectionKey("array", range=_checks.FEEDBACK_RANGE),
        "poles": SectionKey("array", range=_checks.POLES_RANGE),
        "lambda": SectionKey("array", "lambda_", _checks.Range(
            None, 1e6, "the sliding surface's weights; " + _checks.STIFF, entries=True)),
        "rho": SectionKey("gain", range=_checks.Range(
            1e-12, 1e8, "the switching gain; larger gains make the boundary layer too thin "
            "to integrate", entries=True)),
        "epsilon": SectionKey("number", range=_checks.Range(
            0.0, 1e6, "the boundary layer's width (0: the discontinuous law); it must "
            "also be at least 1e-9 rho")),
        "M": SectionKey("gain", range=_checks.ADAPTATION_RANGE),
        "eta": SectionKey("number", range=_checks.Range(
            0.0, 1e8, "the margin of Theorem 2's bound on rho", low_open=True)),
        "sigma": SectionKey("number", range=_checks.LEAKAGE_RANGE)}
    alternatives = ("Ke", "poles")
    signals = SURFACE_NAMES
    signal_arrays = {"s": SURFACE_NAMES}
    figures = {"sliding_surface": (SURFACE_NAMES, "Convergence of the sliding surface s(t)")}

    def design(self, context: DesignContext, settings: SlidingSettings) -> SlidingDesign:
        return design_sliding_gains(context.Am, context.B, settings)

    def checks(self, context, design):
        bound = rho_bound(design.lambda_B, design.lambda_, context.alpha_m, context.alpha_u,
                          design.eta)
        invertible = design.lambda_B_inv is not None
        ok = design.rho_min >= bound
        return [hurwitz_check("sliding_hurwitz", "Am + B Ke", design.eigenvalues),
                Check("sliding_lambda_B_nonsingular", invertible,
                      f"cond(lambda B) = {design.lambda_B_condition:.6g}"
                      + ("" if invertible else "; lambda B must be invertible")),
                Check("sliding_rho_bound", bool(ok),
                      f"min eig(rho) = {design.rho_min:.6g} {'>=' if ok else '<'} "
                      f"{bound:.6g} = ||lambda B|| alpha_m + ||lambda|| alpha_u + eta"),
                m_check("sliding_M_positive", design.M)]

    def describe(self, context, design):
        s = design
        bound = rho_bound(s.lambda_B, s.lambda_, context.alpha_m, context.alpha_u, s.eta)
        lines = describe_matrix("Ke", s.Ke)
        lines.append("eig(Am + B Ke) = " + eigenvalue_text(s.eigenvalues))
        lines += describe_matrix("lambda", s.lambda_) + describe_matrix("lambda B", s.lambda_B)
        lines.append(f"cond(lambda B) = {s.lambda_B_condition:.6g}")
        lines += describe_matrix("rho", s.rho)
        lines.append(f"rho bound = ||lambda B|| alpha_m + ||lambda|| alpha_u + eta = "
                     f"{bound:.6g} (alpha_m = {context.alpha_m:.6g}, "
                     f"alpha_u = {context.alpha_u:.6g}, eta = {s.eta:.6g})")
        lines.append(f"epsilon = {s.epsilon:.6g}")
        lines += describe_matrix("M", s.M)
        data = {"Ke": s.Ke.tolist(), "eigenvalues": np.asarray(s.eigenvalues, complex),
                "lambda": s.lambda_.tolist(),
                "lambda_B": s.lambda_B.tolist(), "lambda_B_condition": s.lambda_B_condition,
                "rho": s.rho.tolist(), "rho_bound": bound, "alpha_m": context.alpha_m,
                "alpha_u": context.alpha_u, "eta": s.eta, "epsilon": s.epsilon,
                "M": s.M.tolist()}
        return lines, data

    def check_simulation(self, settings: SlidingSettings) -> None:
        if settings.epsilon == 0.0:
            raise ParameterError(
                "sliding.epsilon",
                "epsilon = 0 (the discontinuous law, eq 24) cannot be integrated faithfully "
                "by the variable-step solvers: BDF returns spurious results and the others "
                "stall in the chattering; simulate its limit with a thin boundary layer "
                "instead (e.g. epsilon = 1e-4), whose results converge as epsilon -> 0")

    def long_run_warning(self, settings, t_final, budget):
        # The solver resolves the boundary layer's time constant epsilon / rho.
        if settings.epsilon == 0.0:
            return None
        rho = float(np.max(np.abs(settings.rho)))
        layers = t_final * rho / settings.epsilon
        if layers <= LONG_BOUNDARY_LAYER:
            return None
        return (f"sliding: the horizon is {layers:.3g} boundary-layer time constants "
                f"(epsilon / rho = {settings.epsilon / rho:.3g}); the run may take very long "
                f"({budget})")

    def block(self, context, design, settings):
        return sliding_block(design, context.B, context.reference, name=self.name,
                             sigma=settings.sigma, K_prior=context.K0)

    def compiled(self, context, design, settings):
        a = _sliding_arrays(design, context.B, context.reference, settings.sigma, context.K0)
        return CompiledLaw(sliding_loop_rhs, sliding_loop_jacobian, sliding_loop_signals,
                           _sliding_vector(a), INPUT_NAMES + SURFACE_NAMES + ESTIMATE_NAMES,
                           step=sliding_loop_step)

    def lyapunov(self, design, e, K_tilde, signals):
        # ``V = s^T s / 2 + tr(K~ M^-1 K~^T) / 2`` (Theorem 2); nan for singular M.
        gain_term = gain_lyapunov_term(design.M, K_tilde)
        if gain_term is None:
            return np.full(len(e), np.nan)
        return 0.5 * (signals["s1"] ** 2 + signals["s2"] ** 2) + gain_term

    def search_grid(self, quick: bool = False) -> dict:
        """The design search's grid for this law (:mod:`gyroctl.studies.designsearch`).

        Adaptation gains ``M = m I``, switching gains ``rho`` and boundary layers
        ``epsilon`` at one pole bandwidth of ``Ke``; ``lambda`` is ``((1, 1, 0, 0),
        (0, 0, 1, 1))`` unless the grid gives one: ``lambda B = I``. Only ``lambda B``
        enters the surface dynamics and the update law (29), so this normalises it
        and leaves the scale of the identifier to ``M epsilon / rho``.

        Parameters
        ----------
        quick : bool
            The small grid around the chosen designs instead of the documented one.

        Returns
        -------
        dict
            ``{"gains", "rhos", "epsilons", "bandwidth"}`` (optionally ``"lambda"``
            and ``"eta"``, default 1).
        """
        if quick:
            return {"gains": (300.0,), "rhos": (30.0, 100.0), "epsilons": (1.0,),
                    "bandwidth": 2.0}
        return {"gains": (100.0, 300.0, 1000.0), "rhos": (10.0, 30.0, 100.0, 300.0),
                "epsilons": (0.3, 1.0, 3.0), "bandwidth": 2.0}

    def candidates(self, grid: dict | None = None) -> list[tuple[str, dict]]:
        """The design search's candidates: ``[sliding]`` tables and their labels.

        Parameters
        ----------
        grid : dict, optional
            Shaped like :meth:`search_grid` (its documented grid by default).

        Returns
        -------
        list of (str, dict)
            ``(label, table)`` for every combination, ``M``-major; a table sets
            ``poles, lambda, rho, epsilon, M, eta``.

        Examples
        --------
        >>> [label for label, _ in SlidingController().candidates(
        ...     {"gains": [300.0], "rhos": [100.0], "epsilons": [1.0], "bandwidth": 2.0})]
        ['M=300 rho=100 eps=1']
        """
        g = self.search_grid() if grid is None else grid
        lam = g.get("lambda", SEARCH_LAMBDA)
        poles, eta = bandwidth_poles(g["bandwidth"]), float(g.get("eta", 1.0))
        rhos, epsilons = [float(r) for r in g["rhos"]], [float(e) for e in g["epsilons"]]
        return [(f"M={m:g} rho={r:g} eps={e:g}",
                 {"poles": poles, "lambda": lam, "rho": r, "epsilon": e, "M": float(m),
                  "eta": eta})
                for m in g["gains"] for r in rhos for e in epsilons]

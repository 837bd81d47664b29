"""Composite model-reference adaptive control with filtered regressors (beyond the paper).

The gradient laws of the paper adapt ``K^T`` only through the tracking error ``e``:
once the loop tracks, ``e`` is small and the estimates all but stop, which is why
their parameters converge slowly (docs/theory, "A third law"). The composite law of
Slotine & Li (1989; *Applied Nonlinear Control*, 1991, Sec. 8.8) adds a second,
direct source of adaptation: the *prediction error* of a filtered model of the
plant. With the first-order filter ``a / (s + a)`` applied to the state and to the
control,

.. math::

    \\dot X_f = a (X - X_f), \\qquad \\dot u_f = a (u - u_f), \\qquad
    \\varepsilon = B^+ \\big(a (X - X_f) - A_m X_f\\big) - u_f + K^T X_f ,

and by the matching condition ``A = Am - B K*^T`` the prediction error of the exact
plant is ``varepsilon = (K^T - K*^T) X_f`` (after a transient ``exp(-a t)`` of the
filters' initial mismatch, zero for ``X(0) = 0``). The law is

.. math::

    u = K^T X + K_f e, \\qquad
    \\dot K^T = -M \\left(B^T P e X^T + \\gamma\\, \\varepsilon X_f^T\\right)

and along it ``V = e^T P e / 2 + tr(K~ M^-1 K~^T) / 2`` has
``V' = -e^T Q e / 2 - gamma ||varepsilon||^2 <= 0``. With ``gamma = 0`` it is the
paper's adaptive law (16) exactly.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np

from .. import _checks
from ..blocks import Block
from ..compiled import (
    PLANT_SIZE,
    CompiledLaw,
    feedback_jacobian,
    flat_start,
    gain_control,
    gain_estimates,
    gain_gradient,
    gain_leak,
    jacobian_start,
    plant_jacobian,
    plant_rhs,
)
from ..design import bandwidth_poles
from ..kernels import (
    control_gain_jacobian,
    dot,
    gain_law_derivative,
    gain_law_jacobian,
    kernel,
    zeros,
)
from ..plant import INPUT_NAMES
from .adaptive import (
    AdaptiveController,
    AdaptiveDesign,
    AdaptiveSettings,
    _adaptive_arrays,
    design_adaptive_gains,
)
from .base import DesignContext, SectionKey
from .capabilities import ExtraSignals
from .checks import Check
from .gainlaw import ESTIMATE_NAMES, GAIN_STATE_NAMES, kernel_block

__all__ = ["CompositeSettings", "CompositeDesign", "CompositeController", "composite_block",
           "FILTER_STATE_NAMES", "PREDICTION_ERROR_NAMES"]

#: States of the regressor filters: the filtered plant state, then the filtered control.
FILTER_STATE_NAMES = ("xf", "xf_dot", "yf", "yf_dot", "uxf", "uyf")
#: The prediction-error outputs.
PREDICTION_ERROR_NAMES = ("eps1", "eps2")


@dataclass(frozen=True)
class CompositeSettings(AdaptiveSettings):
    """What the user specifies for the composite law (section ``[composite]``).

    The adaptive law's settings (:class:`~gyroctl.AdaptiveSettings`, validated the
    same way) and the prediction error's two.

    Parameters
    ----------
    Kf : array_like, shape (2, 4), optional
        Feedback gain of ``u = K^T X + Kf e``. Exactly one of ``Kf`` and ``poles``.
    poles : sequence, optional
        Four requested eigenvalues of ``Am + B Kf``; default ``[-1, -2, -3, -4]``
        when neither is given.
    Q : float or array_like
        ``Q = Q^T > 0`` of the Lyapunov equation (scalar, 4 diagonal entries or 4x4).
    M : float or array_like
        Adaptation gain ``M = M^T >= 0`` (scalar, 2 diagonal entries or 2x2).
    sigma : float
        Leakage ``>= 0`` of the sigma-modification (as for ``[adaptive] sigma``).
    gamma : float
        Weight ``>= 0`` of the prediction error in the law (non-dimensional); 0 gives
        the paper's gradient law (16).
    filter_pole : float
        Pole ``a > 0`` of the regressor filters ``a / (s + a)`` (non-dimensional
        frequency, in units of ``w0``). Faster than the reference frequencies keeps
        the filtered regressor persistently exciting with little phase loss.

    Raises
    ------
    ParameterError
        Naming the offending field.
    """

    gamma: float = 1.0
    filter_pole: float = 20.0
    section = "composite"

    def __post_init__(self) -> None:
        sec = self.section
        if self.Kf is None and self.poles is None:
            object.__setattr__(self, "poles", (-1.0, -2.0, -3.0, -4.0))
        super().__post_init__()
        object.__setattr__(self, "gamma", _checks.nonnegative(f"{sec}.gamma", self.gamma))
        object.__setattr__(self, "filter_pole",
                           _checks.positive(f"{sec}.filter_pole", self.filter_pole))


@dataclass(frozen=True)
class CompositeDesign(AdaptiveDesign):
    """The computed composite design: the adaptive law's (:class:`~gyroctl.AdaptiveDesign`)
    and the prediction error's.

    Attributes
    ----------
    Kf, Q, M, Acl, eigenvalues, P, P_eigenvalues, lyapunov_residual, lyapunov_error
        As in :class:`~gyroctl.AdaptiveDesign`.
    gamma, filter_pole : float
        As set.
    B_pinv : ndarray, shape (2, 4)
        The left inverse ``B^+`` of the nominal input matrix.
    """

    gamma: float = 0.0
    filter_pole: float = 1.0
    B_pinv: np.ndarray | None = None


def design_composite_gains(context: DesignContext, settings: CompositeSettings
                           ) -> CompositeDesign:
    """``Kf`` (given or placed), ``Acl``, ``P`` (the adaptive law's design) and ``B^+``.

    Parameters
    ----------
    context : DesignContext
        The nominal plant and the reference.
    settings : CompositeSettings
        What the user specified.

    Returns
    -------
    CompositeDesign
        A Lyapunov equation without a solution is recorded (``P = None``).
    """
    base = design_adaptive_gains(context.Am, context.B, settings)
    return CompositeDesign(**{f.name: getattr(base, f.name) for f in fields(AdaptiveDesign)},
                           gamma=settings.gamma, filter_pole=settings.filter_pole,
                           B_pinv=np.linalg.pinv(context.B))


@kernel
def composite_parts(q: np.ndarray, X: np.ndarray, Xm: np.ndarray, Kf: np.ndarray, a: float,
                    Bp: np.ndarray, Am: np.ndarray):
    """The composite law's intermediate signals: ``e, K^T, X_f, u_f, u`` and ``varepsilon``.

    ``u = K^T X + Kf e`` and ``varepsilon = B^+ (a (X - X_f) - Am X_f) - u_f + K^T X_f``.

    Parameters
    ----------
    q : ndarray, shape (14,)
        ``vec(K^T)``, the filtered state ``X_f`` (4), the filtered control ``u_f`` (2).
    X, Xm : ndarray, shape (4,)
        Plant and reference states.
    Kf : ndarray, shape (2, 4)
        Feedback gain.
    a : float
        Filter pole.
    Bp : ndarray, shape (2, 4)
        ``B^+``.
    Am : ndarray, shape (4, 4)
        Reference-model matrix.

    Returns
    -------
    tuple
        ``e, KT, xf, uf, control, eps``.
    """
    e = X - Xm
    KT, xf, uf = q[0:8].reshape(2, 4), q[8:12], q[12:14]
    control = dot(KT, X) + dot(Kf, e)
    eps = dot(Bp, a * (X - xf) - dot(Am, xf)) - uf + dot(KT, xf)
    return e, KT, xf, uf, control, eps


@kernel
def composite_update(q: np.ndarray, X: np.ndarray, Xm: np.ndarray, G: np.ndarray,
                     Kf: np.ndarray, a: float, gamma: float, Bp: np.ndarray, Am: np.ndarray,
                     M: np.ndarray, leak: np.ndarray, k_prior: np.ndarray,
                     leaky: bool) -> np.ndarray:
    """The composite law and its filters: ``K^T' = -M (B^T P e X^T + gamma eps X_f^T)``.

    The filters are ``X_f' = a (X - X_f)`` and ``u_f' = a (u - u_f)``.

    Parameters
    ----------
    q : ndarray, shape (14,)
        The law's states.
    X, Xm : ndarray, shape (4,)
        Plant and reference states.
    G : ndarray, shape (2, 4)
        ``M B^T P``.
    Kf, a, Bp, Am : ndarray or float
        As for ``composite_parts``.
    gamma : float
        Weight of the prediction error.
    M : ndarray, shape (2, 2)
        Adaptation gain.
    leak, k_prior, leaky : ndarray, ndarray, bool
        The sigma-modification (:func:`~gyroctl.controllers.gainlaw.gain_law_arrays`;
        ``leak`` read only when ``leaky``).

    Returns
    -------
    ndarray, shape (14,)
    """
    e, KT, xf, uf, control, eps = composite_parts(q, X, Xm, Kf, a, Bp, Am)
    dk = gain_law_derivative(dot(G, e), X) + gamma * gain_law_derivative(dot(M, eps), xf)
    dq = np.empty(14)
    dq[0:8] = dk - dot(leak, q[0:8] - k_prior) if leaky else dk
    dq[8:12] = a * (X - xf)
    dq[12:14] = a * (control - uf)
    return dq


@kernel
def composite_update_jacobian(q: np.ndarray, X: np.ndarray, Xm: np.ndarray, G: np.ndarray,
                              Kf: np.ndarray, a: float, gamma: float, Bp: np.ndarray,
                              Am: np.ndarray, M: np.ndarray, leak_jacobian: np.ndarray,
                              deps_dxf_const: np.ndarray, deps_dX: np.ndarray):
    """Jacobians of ``composite_update`` with respect to ``q`` and ``[X, Xm]``.

    Parameters
    ----------
    q, X, Xm, G, Kf, a, gamma, Bp, Am, M : ndarray or float
        As for ``composite_update``.
    leak_jacobian : ndarray, shape (8, 8)
        ``-sigma kron(M, I4)``.
    deps_dxf_const : ndarray, shape (2, 4)
        ``-B^+ (a I + Am)``: ``d varepsilon / d X_f`` without the ``K^T`` part.
    deps_dX : ndarray, shape (2, 4)
        ``a B^+``.

    Returns
    -------
    fx : ndarray, shape (14, 14)
    fu : ndarray, shape (14, 8)
    """
    e, KT, xf, uf, control, eps = composite_parts(q, X, Xm, Kf, a, Bp, Am)
    dv, dXg = gain_law_jacobian(dot(G, e), X)          # gradient term
    dve, dxfp = gain_law_jacobian(dot(M, eps), xf)     # prediction term (times gamma)
    dk_eps = dot(gamma * dve, M)                      # d dk / d eps, 8x2 (v = M eps)
    deps_dk, _ = control_gain_jacobian(KT, xf)
    du_dk, _ = control_gain_jacobian(KT, X)
    fx = np.zeros((14, 14))
    fx[0:8, 0:8] = leak_jacobian + dot(dk_eps, deps_dk)
    fx[0:8, 8:12] = dot(dk_eps, deps_dxf_const + KT) + gamma * dxfp
    fx[0:8, 12:14] = -dk_eps
    fx[8:12, 8:12] = -a * np.eye(4)
    fx[12:14, 0:8] = a * du_dk
    fx[12:14, 12:14] = -a * np.eye(2)
    d_e = dot(dv, G)
    fu = np.zeros((14, 8))
    fu[0:8, 0:4] = dXg + d_e + dot(dk_eps, deps_dX)
    fu[0:8, 4:8] = -d_e
    fu[8:12, 0:4] = a * np.eye(4)
    fu[12:14, 0:4] = a * (KT + Kf)
    fu[12:14, 4:8] = -a * Kf
    return fx, fu


@kernel
def composite_output(q: np.ndarray, X: np.ndarray, Xm: np.ndarray, Kf: np.ndarray, a: float,
                     Bp: np.ndarray, Am: np.ndarray, E: np.ndarray,
                     E_offset: np.ndarray) -> np.ndarray:
    """``[u, E k + E_offset, varepsilon]``: control, estimates and prediction error.

    Parameters
    ----------
    q, X, Xm, Kf, a, Bp, Am : ndarray or float
        As for ``composite_parts``.
    E, E_offset : ndarray, shapes (7, 8) and (7,)
        The estimate map.

    Returns
    -------
    ndarray, shape (11,)
    """
    e, KT, xf, uf, control, eps = composite_parts(q, X, Xm, Kf, a, Bp, Am)
    y = np.empty(11)
    y[0:2] = control
    y[2:9] = dot(E, q[0:8]) + E_offset
    y[9:11] = eps
    return y


@kernel
def composite_output_jacobian(q: np.ndarray, X: np.ndarray, Xm: np.ndarray, Kf: np.ndarray,
                              a: float, Bp: np.ndarray, Am: np.ndarray, E: np.ndarray,
                              deps_dxf_const: np.ndarray, deps_dX: np.ndarray):
    """Jacobians of ``composite_output`` with respect to ``q`` and ``[X, Xm]``.

    Parameters
    ----------
    q, X, Xm, Kf, a, Bp, Am, E : ndarray or float
        As for ``composite_output``.
    deps_dxf_const, deps_dX : ndarray, shape (2, 4)
        As for ``composite_update_jacobian``.

    Returns
    -------
    gx : ndarray, shape (11, 14)
    gu : ndarray, shape (11, 8)
    """
    e, KT, xf, uf, control, eps = composite_parts(q, X, Xm, Kf, a, Bp, Am)
    du_dk, _ = control_gain_jacobian(KT, X)
    deps_dk, _ = control_gain_jacobian(KT, xf)
    gx = np.zeros((11, 14))
    gx[0:2, 0:8] = du_dk
    gx[2:9, 0:8] = E
    gx[9:11, 0:8] = deps_dk
    gx[9:11, 8:12] = deps_dxf_const + KT
    gx[9:11, 12:14] = -np.eye(2)
    gu = np.zeros((11, 8))
    gu[0:2, 0:4] = KT + Kf
    gu[0:2, 4:8] = -Kf
    gu[9:11, 0:4] = deps_dX
    return gx, gu


def _composite_arrays(design: CompositeDesign, context: DesignContext, sigma: float) -> dict:
    """The arrays of the composite kernels, derived once from the design.

    The adaptive law's (``gain = M B^T P``, ``Kf``, the estimate map, the leakage),
    then the prediction error's.
    """
    Am, M, a, Bp = context.Am, design.M, design.filter_pole, design.B_pinv
    return {**_adaptive_arrays(design, context.B, context.reference, sigma, context.K0,
                               law="composite"),
            "a": float(a), "gamma": float(design.gamma), "Bp": Bp, "Am": Am, "M": M,
            "deps_dxf_const": -Bp @ (a * np.eye(4) + Am),  # d eps / d xf without K^T
            "deps_dX": a * Bp,
            # the sampled step's exact prediction-error decay (composite_loop_step)
            **dict(zip(("M_eigenvalues", "M_eigenvectors"), np.linalg.eigh(M), strict=True)),
            # the sampled law's sample time, hold mean and Hermite filter weights
            # (composite_loop_step; inert for a continuous law, sample_time = 0)
            **sampled_arrays(design, context)}


def sampled_arrays(design: CompositeDesign, context: DesignContext) -> dict:
    """The sampled step's arrays (``composite_loop_step``), from the scenario's ``Ts``.

    ``sample_time`` (``[controller] sample_time``, 0 for a continuous law), the hold
    mean ``H`` (:func:`hold_mean`, along the design's closed loop ``Acl = Am + B Kf``)
    and the filter's Hermite weights (:func:`hermite_weights`); for ``Ts = 0`` the
    identity and zeros, which no continuous kernel reads.
    """
    Ts = float(context.scenario.controller.sample_time)
    return {"sample_time": Ts,
            "hold_mean": hold_mean(design.Acl, context.B @ design.Kf, context.Am, Ts),
            "hermite": hermite_weights(design.filter_pole, Ts)}


def composite_block(design: CompositeDesign, context: DesignContext, name: str = "composite",
                    *, sigma: float = 0.0) -> Block:
    """The composite law as a :class:`~gyroctl.blocks.Block`, with exact Jacobians.

    States ``K^T`` (8), the filtered state (4) and the filtered control (2); inputs
    ``X`` and ``Xm``; outputs ``ux, uy``, the estimates and ``eps1, eps2``. Its
    functions are the kernels ``composite_update``, ``composite_output`` and
    their Jacobians, run as Python; its sampled step (:attr:`~gyroctl.blocks.Block.step`)
    is the compiled law's, ``composite_loop_step``, run as Python.

    Parameters
    ----------
    design : CompositeDesign
        Must have a Lyapunov solution ``P``.
    context : gyroctl.DesignContext
        The nominal plant (``B``, ``Am``), the reference and ``K(0)``.
    name : str
        Name of the block (the law's name).
    sigma : float
        Leakage towards ``K(0)``.

    Returns
    -------
    Block

    Raises
    ------
    DesignError
        If the design has no ``P``.
    """
    c = _composite_arrays(design, context, sigma)
    parts = [c[n] for n in ("Kf", "a", "Bp", "Am", "E")]  # composite_output's
    gradient = [c[n] for n in ("gain", "Kf", "a", "gamma", "Bp", "Am", "M")]
    block = kernel_block(
        name, GAIN_STATE_NAMES + FILTER_STATE_NAMES,
        INPUT_NAMES + ESTIMATE_NAMES + PREDICTION_ERROR_NAMES,
        update=(composite_update, [*gradient, c["leak"], c["k_prior"], c["leaky"]]),
        output=(composite_output, [*parts, c["E_offset"]]),
        update_jacobian=(composite_update_jacobian, [*gradient, c["leak_jacobian"],
                                                     c["deps_dxf_const"], c["deps_dX"]]),
        output_jacobian=(composite_output_jacobian, [*parts, c["deps_dxf_const"],
                                                     c["deps_dX"]]))
    return dataclasses.replace(block, step=_sampled_block_step(c))


def _sampled_block_step(c: dict) -> Callable:
    """The block's sampled step (:attr:`~gyroctl.blocks.Block.step`): the compiled law's.

    The Python forms of ``composite_loop_signals`` and ``composite_loop_step``
    on the law's parameter vector (behind a zero plant part, which they do not read),
    so the Python sampled loop (engines ``fused``, ``interconnect``) takes the same
    discrete step as the compiled walk.
    """
    p = np.concatenate([np.zeros(PLANT_SIZE), _composite_vector(c)])
    signals, step = composite_loop_signals.python, composite_loop_step.python

    def sample(t, z, y, params, Ts):
        q = np.concatenate([y, z])  # [X, Xm] (the block's inputs), then the law's state
        out = signals(q[None, :], p)[0]
        step(q, t, p, Ts, np.empty(2), np.empty(q.size))
        return out, q[8:]

    return sample


# The compiled closed loop (gyroctl.compiled): the law's part of the parameter vector,
# then the loop's right-hand side, Jacobian and signals from the kernels above.
_COMPOSITE_VECTOR = ("gain", "Kf", "a", "gamma", "Bp", "Am", "M", "E", "E_offset", "leak",
                     "k_prior", "leaky", "deps_dxf_const", "deps_dX", "M_eigenvalues",
                     "M_eigenvectors", "sample_time", "hold_mean", "hermite")


def _composite_vector(c: dict) -> np.ndarray:
    """The law's part of the parameter vector, in the order ``composite_parameters`` reads."""
    return np.concatenate([np.ravel(np.asarray(c[n], float)) for n in _COMPOSITE_VECTOR])


@kernel
def composite_parameters(p: np.ndarray):
    """The composite kernels' arrays from a loop parameter vector (``_composite_vector``).

    Parameters
    ----------
    p : ndarray
        :func:`gyroctl.compiled.loop_parameters` with the law's part last.

    Returns
    -------
    tuple
        ``G, Kf, a, gamma, Bp, Am, M, E, E_offset, leak, k_prior, leaky, deps_dxf_const,
        deps_dX, M_eigenvalues, M_eigenvectors, sample_time, hold_mean, hermite`` (the
        last five for the sampled step ``composite_loop_step``: ``M``'s
        eigen-decomposition and :func:`sampled_arrays`).
    """
    w = p[PLANT_SIZE:]
    return (w[0:8].reshape(2, 4), w[8:16].reshape(2, 4), w[16], w[17], w[18:26].reshape(2, 4),
            w[26:42].reshape(4, 4), w[42:46].reshape(2, 2), w[46:102].reshape(7, 8),
            w[102:109], w[109:173].reshape(8, 8), w[173:181], w[181] != 0.0,
            w[182:190].reshape(2, 4), w[190:198].reshape(2, 4), w[198:200],
            w[200:204].reshape(2, 2), w[204], w[205:269].reshape(8, 8), w[269:273])


# The compiled closed loop's kernels are flat: loops over the state and the parameter
# vector, no views and no array temporaries but the result (and, for the Jacobian, the
# control rows). They compute the products of the kernels above in the same order
# (``dot`` compiled: a sum from 0 in index order, zero entries included), so their
# numbers are those of the closed loop chained from the kernels above bit for bit,
# at a fraction of numba's compile time (benchmarks/PROFILE.md, issue 21). The
# parameter offsets are those of ``composite_parameters`` (``PLANT_SIZE`` on). Division
# is NumPy's (``error_model="numpy"``: no test for zero), as in the kernels' arrays.
(_G, _KF, _A, _GAMMA, _BP, _AM, _M, _E, _E_OFFSET, _LEAK, _K_PRIOR, _LEAKY, _DEPS_DXF,
 _DEPS_DX, _M_EIGENVALUES, _M_EIGENVECTORS, _SAMPLE_TIME, _HOLD_MEAN, _HERMITE) = (
    PLANT_SIZE + o for o in (0, 8, 16, 17, 18, 26, 42, 46, 102, 109, 173, 181, 182, 190,
                             198, 200, 204, 205, 269))


@kernel(macro=True)
def composite_flat_parts(q: np.ndarray, p: np.ndarray):
    """:func:`composite_parts`' control and prediction error from the closed-loop state.

    Parameters
    ----------
    q : ndarray, shape (22,)
        Closed-loop state ``[X, Xm, vec(K^T), X_f, u_f]``.
    p : ndarray
        Loop parameter vector.

    Returns
    -------
    ux, uy, eps1, eps2 : float
    """
    a = p[_A]
    ux, uy, eps0, eps1 = 0.0, 0.0, 0.0, 0.0
    for i in range(2):
        kx, ke = 0.0, 0.0  # u = K^T X + Kf e (gain_feedback's sums)
        bp, kxf = 0.0, 0.0  # eps = B^+ (a (X - X_f) - Am X_f) - u_f + K^T X_f
        for j in range(4):  # the four sums in one loop (a loop costs numba more than its body)
            kx += q[8 + 4 * i + j] * q[j]
            ke += p[_KF + 4 * i + j] * (q[j] - q[4 + j])
            amx = 0.0
            for k in range(4):
                amx += p[_AM + 4 * j + k] * q[16 + k]
            bp += p[_BP + 4 * i + j] * (a * (q[j] - q[16 + j]) - amx)
            kxf += q[8 + 4 * i + j] * q[16 + j]
        if i == 0:
            ux, eps0 = kx + ke, (bp - q[20]) + kxf
        else:
            uy, eps1 = kx + ke, (bp - q[21]) + kxf
    return ux, uy, eps0, eps1


@kernel(macro=True)
def composite_flat_gradient(q: np.ndarray, p: np.ndarray, dq: np.ndarray) -> None:
    """``dq[8:16] = -vec(outer(G e, X))``: the gradient part of the gain law.

    Parameters
    ----------
    q, p : ndarray
        As for :func:`composite_flat_parts`.
    dq : ndarray, shape (22,)
        The derivative (entries 8-15 written).
    """
    gain_gradient(q, p, dq, _G, 4)


@kernel(macro=True)
def composite_flat_gain_law(q: np.ndarray, p: np.ndarray, dq: np.ndarray, eps0: float,
                            eps1: float) -> None:
    """``dq[8:16] = -vec(outer(G e, X)) + gamma (-vec(outer(M eps, X_f)))``, in one pass.

    The gradient part (:func:`composite_flat_gradient`) and the prediction part of the
    gain law, each entry summed in that order (one loop for both: a loop costs numba
    more than its body).

    Parameters
    ----------
    q, p, dq : ndarray
        As for :func:`composite_flat_gradient`.
    eps0, eps1 : float
        The prediction error (:func:`composite_flat_parts`).
    """
    gamma = p[_GAMMA]
    for i in range(2):
        v = 0.0  # G e
        for j in range(4):
            v += p[_G + 4 * i + j] * (q[j] - q[4 + j])
        vm = 0.0  # M eps
        vm += p[_M + 2 * i] * eps0
        vm += p[_M + 2 * i + 1] * eps1
        for j in range(4):
            dq[8 + 4 * i + j] = -(v * q[j]) + gamma * -(vm * q[16 + j])


@kernel(macro=True)
def composite_flat_held_control(q: np.ndarray, p: np.ndarray, at: np.ndarray):
    """The sampled control ``u_k = K^T Xb + Kf (Xb - Xmb)``: the law's mean over its hold.

    ``[Xb, Xmb] = H [X_k, Xm_k]`` with ``H = p[_HOLD_MEAN]`` (:func:`hold_mean`): the
    mean over ``[t_k, t_k + Ts]`` of the states along the design's closed loop, so the
    held control is the continuous law's mean over the hold (at the true gains), not
    its value at ``t_k`` (see ``composite_loop_step``).

    Parameters
    ----------
    q, p : ndarray
        As for :func:`composite_flat_parts`.
    at : ndarray, shape (>= 16,)
        Scratch: entries 0-15 are written ``[Xb, Xmb, vec(K^T)]``, so that ``at[0:8]``
        is the hold's mean regressor afterwards.

    Returns
    -------
    ux, uy : float
    """
    for j in range(8):
        acc = 0.0
        for k in range(8):
            acc += p[_HOLD_MEAN + 8 * j + k] * q[k]
        at[j] = acc
        at[8 + j] = q[8 + j]
    ux, uy = gain_control(at, p, _KF, 4)
    return ux, uy


@kernel(macro=True)
def composite_flat_sampled_filter(q: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """``out[16:20] = X_f(t_k)``: a sampled law's filtered state at its sample.

    A sampled run's state rows ``xf, yf`` hold ``W_k`` (``composite_loop_step``);
    the filtered position is completed by the sample's share, ``p_f(t_k) = W_k + w1
    p_k + Ts v1 p'_k`` (``p_k, p'_k`` the measured position and velocity, ``q[0:4]``),
    and the filtered velocity is ``v_f(t_k) = a (p_k - p_f(t_k))``. ``out`` may be
    ``q`` (each entry is read before it is written).

    Parameters
    ----------
    q, p : ndarray
        As for :func:`composite_flat_parts`; ``q[16:20]`` as a sampled run holds them.
    out : ndarray, shape (>= 20,)
        Entries 16-19 are written.
    """
    a = p[_A]
    for j in range(0, 4, 2):  # x (rows 16, 17), then y (rows 18, 19)
        position = (q[16 + j] + p[_HERMITE + 2] * q[j]) + p[_HERMITE + 3] * q[j + 1]
        out[16 + j] = position
        out[17 + j] = a * (q[j] - position)


def hold_mean(Acl: np.ndarray, BKf: np.ndarray, Am: np.ndarray, Ts: float) -> np.ndarray:
    """``H = (1 / Ts) int_0^Ts expm(L s) ds``: the mean of ``[X, Xm]`` over a hold.

    ``L = [[Acl, -B Kf], [0, Am]]`` is the design's closed loop at the true gains
    (``X' = A X + B (K*^T X + Kf e) = Acl X - B Kf Xm`` by the matching condition,
    ``Xm' = Am Xm``), so ``H [X_k, Xm_k]`` is the mean of the states over ``[t_k, t_k +
    Ts]`` along it (the thermal force and a disturbance aside). It is the top-right
    block of ``expm([[L, I], [0, 0]] Ts) / Ts`` (Van Loan). The identity for a
    continuous law (``Ts = 0``).

    Parameters
    ----------
    Acl, BKf, Am : ndarray, shape (4, 4)
        ``Am + B Kf``, ``B Kf`` and the reference-model matrix.
    Ts : float
        The sample time ``>= 0``.

    Returns
    -------
    ndarray, shape (8, 8)

    Examples
    --------
    >>> import numpy as np
    >>> bool(np.array_equal(hold_mean(np.eye(4), np.eye(4), np.eye(4), 0.0), np.eye(8)))
    True
    >>> Z = np.zeros((4, 4))  # L = 0: the states are constant, their mean is theirs
    >>> bool(np.allclose(hold_mean(Z, Z, Z, 0.01), np.eye(8), rtol=0, atol=1e-15))
    True
    """
    if Ts == 0.0:
        return np.eye(8)
    from scipy.linalg import expm  # deferred: scipy.linalg, for a sampled law only

    L = np.zeros((8, 8))
    L[0:4, 0:4], L[0:4, 4:8], L[4:8, 4:8] = Acl, -BKf, Am
    aug = np.zeros((16, 16))
    aug[0:8, 0:8], aug[0:8, 8:16] = L * Ts, np.eye(8) * Ts
    return expm(aug)[0:8, 8:16] / Ts


def hermite_weights(a: float, Ts: float) -> np.ndarray:
    """``[w0, Ts v0, w1, Ts v1]``: the filter ``a / (s + a)`` of a cubic Hermite segment.

    Over ``[t_k, t_k + Ts]`` the position is taken as the cubic through ``p_k,
    p_{k+1}`` with the slopes ``p'_k, p'_{k+1}`` (the measured velocities), ``p(t_k + s
    Ts) = h00(s) p_k + h10(s) Ts p'_k + h01(s) p_{k+1} + h11(s) Ts p'_{k+1}``. The
    filter's exact response to it is

    .. math:: p_f(t_{k+1}) = e^{-x} p_f(t_k) + w_0 p_k + T_s v_0 p'_k + w_1 p_{k+1}
              + T_s v_1 p'_{k+1}, \\qquad x = a T_s,

    each weight ``int_0^1 x e^{-x (1 - s)} h(s) ds`` of its basis polynomial ``h``
    (Gauss-Legendre with 24 nodes: exact to round-off for a cubic times an exponential
    of ``x <= 1``). Zeros for ``Ts = 0``.

    Parameters
    ----------
    a : float
        The filter pole ``> 0``.
    Ts : float
        The sample time ``>= 0``.

    Returns
    -------
    ndarray, shape (4,)

    Examples
    --------
    >>> import math
    >>> w = hermite_weights(20.0, 0.0015)  # a constant position: the filter's ZOH step
    >>> bool(abs(w[0] + w[2] - (1.0 - math.exp(-20.0 * 0.0015))) < 1e-15)
    True
    >>> hermite_weights(20.0, 0.0).tolist()
    [0.0, 0.0, 0.0, 0.0]
    """
    if Ts == 0.0:
        return np.zeros(4)
    x = a * Ts
    nodes, weights = np.polynomial.legendre.leggauss(24)
    s = 0.5 * (nodes + 1.0)
    kern = 0.5 * weights * x * np.exp(-x * (1.0 - s))
    h00, h10 = 2.0 * s**3 - 3.0 * s**2 + 1.0, s**3 - 2.0 * s**2 + s
    h01, h11 = -2.0 * s**3 + 3.0 * s**2, s**3 - s**2
    return np.array([kern @ h00, Ts * (kern @ h10), kern @ h01, Ts * (kern @ h11)])


@kernel
def decay_integrals(x: float) -> tuple[float, float]:
    """``phi1(x) = (1 - e^-x) / x`` and ``phi2(x) = (x - 1 + e^-x) / x^2``, for ``x >= 0``.

    The integrals of the exact step of ``r' = -x r / h + f`` over ``h``:
    ``r(h) = e^-x r0 + h phi1(x) f`` and ``int_0^h r = h phi1(x) r0 + h^2 phi2(x) f``;
    ``phi1(0) = 1``, ``phi2(0) = 1 / 2`` (forward Euler's).

    Parameters
    ----------
    x : float
        ``>= 0``.

    Returns
    -------
    phi1, phi2 : float

    Examples
    --------
    >>> [round(v, 12) for v in decay_integrals.python(0.0)]
    [1.0, 0.5]
    >>> [round(v, 12) for v in decay_integrals.python(1.0)]  # 1 - 1/e, 1/e
    [0.632120558829, 0.367879441171]
    """
    if x < 1e-2:  # the series: x + expm1(-x) cancels
        return (1.0 - x / 2.0 + x * x / 6.0 - x * x * x / 24.0,
                0.5 - x / 6.0 + x * x / 24.0 - x * x * x / 120.0)
    return -math.expm1(-x) / x, (x + math.expm1(-x)) / (x * x)


@kernel
def filter_step(state: float, held: float, decay: float) -> float:
    """The exact step of the filter ``a / (s + a)`` over ``Ts`` with its input held.

    ``w' = a (v - w)`` with ``v`` constant over the step is linear: its matrix
    exponential gives ``w(Ts) = decay w(0) + (1 - decay) v``, ``decay = exp(-a Ts)``
    (what ``scipy.signal.cont2discrete(..., method="zoh")`` gives), with no error of
    the step's own. Written as ``v + decay (w - v)``, which is exact for ``w = v``.

    Parameters
    ----------
    state : float
        ``w`` at the start of the step.
    held : float
        The input ``v`` over the step.
    decay : float
        ``exp(-a Ts)``.

    Returns
    -------
    float
        ``w`` at the end of the step.

    Examples
    --------
    >>> import math
    >>> filter_step.python(0.0, 1.0, math.exp(-20.0 * 0.05))  # 1 - e^-1
    0.6321205588285577
    """
    return held + decay * (state - held)


@kernel(error_model="numpy")
def composite_loop_rhs(q: np.ndarray, t: float, p: np.ndarray, status: np.ndarray):
    """``dq/dt`` of the composite closed loop ``[X, Xm, vec(K^T), X_f, u_f]``.

    :func:`gyroctl.compiled.loop_derivative` of :func:`composite_parts` and
    :func:`composite_update`, flat.
    """
    dq, running = flat_start(q, t, status)
    if running:
        ux, uy, eps0, eps1 = composite_flat_parts(q, p)
        plant_rhs(q, t, p, dq, ux, uy)
        composite_flat_gain_law(q, p, dq, eps0, eps1)
        gain_leak(q, p, dq, _LEAK, _K_PRIOR, _LEAKY)  # - leak (k - k_prior)
        a = p[_A]
        for j in range(4):  # X_f' = a (X - X_f)
            dq[16 + j] = a * (q[j] - q[16 + j])
        dq[20] = a * (ux - q[20])  # u_f' = a (u - u_f)
        dq[21] = a * (uy - q[21])
    return dq


@kernel(error_model="numpy")
def composite_loop_jacobian(q: np.ndarray, t: float, p: np.ndarray, status: np.ndarray):
    """``d(dq/dt)/dq`` of the composite closed loop.

    :func:`gyroctl.compiled.loop_jacobian` of :func:`composite_update_jacobian` and
    :func:`composite_output_jacobian`, flat.
    """
    J, d_control, stopped = jacobian_start(q, status)  # d_control: d [ux, uy] / d q
    if stopped:
        return J
    a, gamma = p[_A], p[_GAMMA]
    feedback_jacobian(q, p, d_control, _KF, 4)
    plant_jacobian(t, p, J, d_control)
    _, _, eps0, eps1 = composite_flat_parts(q, p)
    # The blocks' products without conditional expressions and with one loop over j
    # a row, bit for bit the same: a structural zero times a parameter (``gamma``,
    # ``M``, ``G``: finite) is +-0, and adding +-0 to ``0.0 + x`` (never -0.0) or to a
    # sum of such terms changes nothing, so those terms are left out; a zero times a
    # state-dependent value is kept (``dke1 * 0.0`` is NaN for an infinite state).
    for r in range(8):  # the gain law's rows: entry r of vec(K^T) is K^T[i, jj]
        i = r // 4
        jj = r - 4 * i
        g = gamma * -q[16 + jj]  # row r of dk_eps = (gamma dve) M: dve's -X_f[jj] in column i
        dke0 = 0.0 + g * p[_M + 2 * i]
        dke1 = 0.0 + g * p[_M + 2 * i + 1]
        vg = 0.0  # G e
        for j in range(4):
            vg += p[_G + 4 * i + j] * (q[j] - q[4 + j])
        vm = 0.0  # M eps
        vm += p[_M + 2 * i] * eps0
        vm += p[_M + 2 * i + 1] * eps1
        dv = -q[jj]  # d (G e X^T) / d e: -X[jj] in column i
        for j in range(4):
            xf = q[16 + j]  # fx[0:8, 0:8] = -leak + dk_eps deps_dk, deps_dk = [[X_f, 0], [0, X_f]]
            J[8 + r, 8 + j] += -p[_LEAK + 8 * r + j] + ((0.0 + dke0 * xf) + dke1 * 0.0)
            J[8 + r, 12 + j] += -p[_LEAK + 8 * r + 4 + j] + ((0.0 + dke0 * 0.0) + dke1 * xf)
            c0 = p[_DEPS_DXF + j] + q[8 + j]  # fx[0:8, 8:12] = dk_eps (deps_dxf_const + K^T)
            c1 = p[_DEPS_DXF + 4 + j] + q[12 + j]
            J[8 + r, 16 + j] += (0.0 + dke0 * c0) + dke1 * c1
            d_e = 0.0 + dv * p[_G + 4 * i + j]  # fu[0:8] = [dXg + d_e + dk_eps deps_dX, -d_e]
            dxg = -vg if j == jj else 0.0
            J[8 + r, j] = (dxg + d_e) + (
                (0.0 + dke0 * p[_DEPS_DX + j]) + dke1 * p[_DEPS_DX + 4 + j])
            J[8 + r, 4 + j] = -d_e
        # ... + gamma dxfp, dxfp = -vm I: (0.0 + x) + y is 0.0 + (x + y) for the x
        # above (never -0.0), and 0.0 + (x + gamma * 0.0) is 0.0 + x off the diagonal
        J[8 + r, 16 + jj] += gamma * -vm
        J[8 + r, 20] += -dke0  # fx[0:8, 12:14] = -dk_eps
        J[8 + r, 21] += -dke1
    # The filters' rows: a > 0, so their zeros (a * 0.0, 0.0 + -a * 0.0) are J's own
    for i in range(4):  # the filter X_f: fx = -a I, fu = [a I, 0]
        J[16 + i, 16 + i] += -a
        J[16 + i, i] = a
    for i in range(2):  # the filter u_f: fx = [a du_dk, 0, -a I], fu = [a (K^T + Kf), -a Kf]
        J[20 + i, 20 + i] += -a
        for j in range(4):
            J[20 + i, 8 + 4 * i + j] += a * q[j]
            J[20 + i, j] = a * (q[8 + 4 * i + j] + p[_KF + 4 * i + j])
            J[20 + i, 4 + j] = -a * p[_KF + 4 * i + j]
    return J


@kernel(macro=True)
def composite_flat_outputs(q: np.ndarray, p: np.ndarray, ys: np.ndarray, row: int) -> None:
    """Row ``row`` of the composite block's outputs at the closed-loop state ``q`` (a macro).

    Parameters
    ----------
    q, p : ndarray
        As for :func:`composite_flat_parts`.
    ys : ndarray, shape (rows, 11)
        The outputs ``[ux, uy, estimates (7), eps1, eps2]`` (row ``row`` written).
    row : int
        The row.
    """
    ys[row, 0], ys[row, 1], ys[row, 9], ys[row, 10] = composite_flat_parts(q, p)
    gain_estimates(q, p, ys, row, 2, _E, _E_OFFSET)


@kernel(error_model="numpy")
def composite_loop_signals(qs: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The composite block's outputs along a run: one row per closed-loop state of ``qs``.

    :func:`composite_output`, flat. A sampled law (``p[_SAMPLE_TIME] > 0``) reads its
    rows as ``composite_loop_step`` does: the filtered state completed at the
    sample (:func:`composite_flat_sampled_filter`) and the held control
    (:func:`composite_flat_held_control`), so the outputs at a sample are those of the
    step (its control is the one the plant is held at). A continuous run's are
    :func:`composite_continuous_signals`'.
    """
    ys = zeros(qs.shape[0], 11)
    sampled = p[_SAMPLE_TIME] != 0.0
    scratch = zeros(2, qs.shape[1] if sampled else 0)
    for row in range(qs.shape[0]):
        q = qs[row]
        if sampled:  # a copy of the row with X_f(t_k) in place of W_k
            at = scratch[0]
            for j in range(qs.shape[1]):
                at[j] = q[j]
            composite_flat_sampled_filter(q, p, at)
            q = at
        composite_flat_outputs(q, p, ys, row)
        if sampled:
            ys[row, 0], ys[row, 1] = composite_flat_held_control(q, p, scratch[1])
    return ys


@kernel(error_model="numpy")
def composite_continuous_signals(qs: np.ndarray, p: np.ndarray) -> np.ndarray:
    """:func:`composite_loop_signals` of a continuous law (``p[_SAMPLE_TIME] == 0``).

    The same numbers without the sampled reading of the rows, which is 40 % of that
    kernel's compile time on an empty numba cache (``benchmarks/PROFILE.md``, issue 21):
    the continuous engine's :attr:`~gyroctl.compiled.CompiledLaw.continuous_signals`.
    """
    ys = zeros(qs.shape[0], 11)
    for row in range(qs.shape[0]):
        composite_flat_outputs(qs[row], p, ys, row)
    return ys


@kernel(error_model="numpy")
def composite_loop_step(q: np.ndarray, t: float, p: np.ndarray, Ts: float, u: np.ndarray,
                        dq: np.ndarray) -> None:
    """One sample of the sampled composite law: every signal of ``eps`` at ``t_k``.

    The law's discrete step (:attr:`gyroctl.compiled.CompiledLaw.step`) at the sample
    ``t_k``: ``q = [X_k, Xm_k, vec(K_k^T), W_k, v_f, u_f(t_k)]`` with the measured
    ``X_k``; ``u`` receives the held control, ``dq`` is scratch. No state is added to
    the continuous law's; in a sampled run its filter rows hold

    * ``xf, yf`` (16, 18): ``W_k = e^{-a Ts} p_f(t_{k-1}) + w0 p_{k-1} + Ts v0
      p'_{k-1}``, the part of the filtered position ``p_f(t_k)`` known at the previous
      sample (at ``t = 0``: the initial ``X_f``, so the first filtered position is
      ``X_f(0) + w1 p_0 + Ts v1 p'_0``, a mismatch that decays as ``e^{-a t}`` like
      the filters' own);
    * ``xf_dot, yf_dot`` (17, 19): the filtered velocity ``v_f(t_{k-1})`` of the
      previous sample, a record only (each sample computes its own from ``W_k``);
    * ``uxf, uyf`` (20, 21): ``u_f(t_k)``, as in a continuous run.

    *The filters.* The prediction error ``eps = B^+ (a (X - X_f) - Am X_f) - u_f + K^T
    X_f`` vanishes at the true gains only if ``X``, ``X_f`` and ``u_f`` are the plant's
    and its exact filters' values at one instant. The control is held (zero-order
    hold), so ``u_f``'s exact step is the ZOH one (:func:`filter_step`),
    ``u_f(t_{k+1}) = u_k + d (u_f(t_k) - u_k)``, ``d = e^{-a Ts}``. ``X`` is not held:
    between two samples it is the continuous plant's. Filtering it as if held (the
    former step) delays ``X_f`` by about ``Ts / 2``, so ``eps`` at the true gains was
    ``O(Ts)`` (rms 1.2 at ``Ts = 0.0015`` on benchmark-identify), which the prediction
    term, fast at ``gamma M |X_f|^2 Ts > 2`` per sample, followed sample by sample:
    the rate estimate's spread was 38 rad/s. The step instead filters the cubic
    Hermite segment through ``p_k, p_{k+1}`` with the measured velocities as slopes
    (:func:`hermite_weights`): the velocity is the position's derivative, so the cubic
    is the position to ``O(Ts^4)`` and no acceleration is needed; the filtered
    velocity then follows exactly, ``v_f = d p_f / dt = a (p - p_f)``, the filter
    commuting with the derivative. As ``p_{k+1}`` is read only at the next sample,
    the state carries ``W_{k+1} = d p_f(t_k) + w0 p_k + Ts v0 p'_k`` and the next sample
    completes it (:func:`composite_flat_sampled_filter`), ``p_f(t_{k+1}) = W_{k+1} + w1
    p_{k+1} + Ts v1 p'_{k+1}``. At the true gains ``eps`` is then of the plant's
    round-off (5.7e-8 rms at ``Ts = 0.0015``).

    *The hold.* The held ``u_k`` acts over ``[t_k, t_k + Ts]``; the continuous law's
    value at ``t_k`` held that long lags it by ``Ts / 2``, and the gradient term
    ``-G e X^T`` then settles on gains whose damping entries are off by about ``K Ts /
    2`` (``K`` the stiffness), a bias the prediction term, correct now, disagrees with.
    So the step holds the law's mean over the hold instead (to ``O(Ts^2)`` at the true
    gains): ``u_k = K_k^T Xb + Kf (Xb - Xmb)`` with ``[Xb, Xmb] = H [X_k, Xm_k]`` the
    states' mean along the design's closed loop (:func:`hold_mean`,
    :func:`composite_flat_held_control`), and the gradient term is taken with the same
    mean signals, ``F = -G (Xb - Xmb) Xb^T``.

    *The gain step.* With ``X_f = X_f(t_k)``, the gain law ``K' = F - gamma M (c + K
    X_f) X_f^T`` with ``F`` (and the leak) held over the step is affine in ``K``, and
    the prediction error ``eps = c + K X_f`` obeys ``eps' = F X_f - gamma |X_f|^2 M
    eps``. Its exact step over ``Ts`` (:func:`decay_integrals` of ``N = gamma |X_f|^2
    Ts M`` by ``M``'s eigenvectors) is

    .. math:: K_{k+1} = K_k + T_s F - \\gamma T_s M \\big(\\phi_1(N) \\varepsilon_k
              + T_s \\phi_2(N) F X_f\\big) X_f^T .

    Forward Euler (``phi1 = 1``, ``phi2 = 0``) is unstable once ``N > 2``, which the
    benchmark's design reaches at ``Ts = 0.001``; the exact step is a contraction for
    every ``Ts``.

    ``H`` and the Hermite weights are the parameter vector's (:func:`sampled_arrays`,
    from the scenario's sample time, as ``Ts`` given here); ``d`` is ``exp(-a Ts)``.
    """
    composite_flat_sampled_filter(q, p, q)  # rows 16-19: X_f(t_k) in place of W_k
    _, _, eps0, eps1 = composite_flat_parts(q, p)
    ux, uy = composite_flat_held_control(q, p, dq)  # dq[0:8] = [Xb, Xmb]
    u[0], u[1] = ux, uy
    composite_flat_gradient(dq, p, dq)  # dq[8:16] = F = -G (Xb - Xmb) Xb^T
    gain_leak(q, p, dq, _LEAK, _K_PRIOR, _LEAKY)  # dq[8:16] = F, held over the step
    gamma = p[_GAMMA]
    v2 = 0.0
    for j in range(4):
        v2 += q[16 + j] * q[16 + j]
    f0, f1 = 0.0, 0.0  # F X_f
    for j in range(4):
        f0 += dq[8 + j] * q[16 + j]
        f1 += dq[12 + j] * q[16 + j]
    # gamma Ts M (phi1(N) eps + Ts phi2(N) F X_f), N = gamma |X_f|^2 Ts M = V diag V^T
    c0, c1 = 0.0, 0.0
    for m in range(2):
        mu = p[_M_EIGENVALUES + m]
        w0, w1 = p[_M_EIGENVECTORS + m], p[_M_EIGENVECTORS + 2 + m]  # column m
        phi1, phi2 = decay_integrals(gamma * v2 * Ts * mu)
        along = w0 * (phi1 * eps0 + Ts * phi2 * f0) + w1 * (phi1 * eps1 + Ts * phi2 * f1)
        c0 += gamma * Ts * mu * w0 * along
        c1 += gamma * Ts * mu * w1 * along
    for j in range(4):
        q[8 + j] = q[8 + j] + Ts * dq[8 + j] - c0 * q[16 + j]
        q[12 + j] = q[12 + j] + Ts * dq[12 + j] - c1 * q[16 + j]
    decay = math.exp(-p[_A] * Ts)
    for j in range(0, 4, 2):  # W_{k+1}; rows 17, 19 keep v_f(t_k)
        q[16 + j] = (decay * q[16 + j] + p[_HERMITE] * q[j]) + p[_HERMITE + 1] * q[j + 1]
    q[20] = filter_step(q[20], ux, decay)
    q[21] = filter_step(q[21], uy, decay)


class CompositeController(ExtraSignals, AdaptiveController):
    """Composite (tracking + prediction error) MRAC with filtered regressors, registered.

    It extends the adaptive law: the same design, checks, description and Lyapunov
    function, and the prediction error's gain check, settings and block; its extra
    signals are the prediction error ``eps1, eps2``.
    """

    name = "composite"
    description = ("composite MRAC: tracking + prediction error, filtered regressors "
                   "(Slotine & Li 1989)")
    title = "composite adaptive control"
    Settings = CompositeSettings
    section = {
        "Kf": SectionKey("array", range=_checks.FEEDBACK_RANGE),
        "poles": SectionKey("array", range=_checks.POLES_RANGE),
        "Q": SectionKey("gain", range=_checks.GAIN_RANGE),
        "M": SectionKey("gain", range=_checks.ADAPTATION_RANGE),
        "gamma": SectionKey("number", range=_checks.Range(
            0.0, 1e12, "the prediction error's weight (0: the paper's gradient law); "
            "products with M and X_f X_f^T overflow float64 beyond")),
        "filter_pole": SectionKey("number", range=_checks.Range(
            0.0, 1e6, "the regressor filters' pole a (units of w0); " + _checks.STIFF,
            low_open=True)),
        "sigma": SectionKey("number", range=_checks.LEAKAGE_RANGE)}
    alternatives = ("Kf", "poles")
    signals = PREDICTION_ERROR_NAMES
    figures = {"prediction_error": (PREDICTION_ERROR_NAMES,
                                    "Prediction error eps(t) = (K - K*)^T X_f")}

    def design(self, context, settings):
        return design_composite_gains(context, settings)

    def checks(self, context, design):
        ok = design.gamma > 0.0
        return super().checks(context, design) + [
            Check("composite_prediction_gain", ok,
                  f"gamma = {design.gamma:.6g} > 0" if ok else
                  "gamma = 0: no prediction error, the paper's gradient law (16)")]

    def describe(self, context, design):
        lines, data = super().describe(context, design)
        lines.append(f"gamma = {design.gamma:.6g}, filter pole a = {design.filter_pole:.6g}")
        return lines, {**data, "gamma": design.gamma, "filter_pole": design.filter_pole}

    def block(self, context, design, settings):
        return composite_block(design, context, name=self.name, sigma=settings.sigma)

    def compiled(self, context, design, settings):
        c = _composite_arrays(design, context, settings.sigma)
        return CompiledLaw(composite_loop_rhs, composite_loop_jacobian, composite_loop_signals,
                           _composite_vector(c),
                           INPUT_NAMES + ESTIMATE_NAMES + PREDICTION_ERROR_NAMES,
                           step=composite_loop_step,
                           continuous_signals=composite_continuous_signals)

    def search_grid(self, quick: bool = False) -> dict:
        """The design search's grid for this law (:mod:`gyroctl.studies.designsearch`).

        Pole bandwidths ``a`` of ``Kf`` (poles :func:`~gyroctl.design.bandwidth_poles`),
        adaptation gains ``M = m I``, prediction weights ``gamma`` (the prediction
        term adapts with gain ``gamma M``) and filter poles; ``Q = I`` (scaling ``Q``
        acts like scaling the gradient part of ``M``). The filter pole stays at 20,
        three times the fastest reference frequency (6.71): the filtered regressor
        keeps the reference's excitation with a phase lag below 20 degrees
        (docs/identification.rst shows the sensitivity to it).

        Parameters
        ----------
        quick : bool
            The small grid around the chosen designs instead of the documented one.

        Returns
        -------
        dict
            ``{"bandwidths", "gains", "gammas", "filter_poles"}``.
        """
        if quick:
            return {"bandwidths": (2.0, 4.0), "gains": (1000.0, 30000.0),
                    "gammas": (3e-4, 3e-2), "filter_poles": (20.0,)}
        return {"bandwidths": (2.0, 4.0, 8.0), "gains": (1000.0, 3000.0, 10000.0, 30000.0),
                "gammas": (1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2), "filter_poles": (20.0,)}

    def candidates(self, grid: dict | None = None) -> list[tuple[str, dict]]:
        """The design search's candidates: ``[composite]`` tables and their labels.

        Parameters
        ----------
        grid : dict, optional
            Shaped like :meth:`search_grid` (its documented grid by default).

        Returns
        -------
        list of (str, dict)
            ``(label, table)`` for every combination, bandwidth-major, then ``M``,
            ``gamma`` and the filter pole; a table sets ``poles, Q, M, gamma,
            filter_pole``.

        Examples
        --------
        >>> [label for label, _ in CompositeController().candidates(
        ...     {"bandwidths": [4.0], "gains": [1000.0], "gammas": [0.01],
        ...      "filter_poles": [20.0]})]
        ['a=4 M=1000 gamma=0.01 af=20']
        """
        g = self.search_grid() if grid is None else grid
        return [(f"a={a:g} M={m:g} gamma={gm:g} af={f:g}",
                 {"poles": bandwidth_poles(a), "Q": 1.0, "M": float(m), "gamma": float(gm),
                  "filter_pole": float(f)})
                for a in g["bandwidths"] for m in g["gains"] for gm in g["gammas"]
                for f in g["filter_poles"]]

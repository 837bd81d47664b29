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

from dataclasses import dataclass, fields

import numpy as np

from .. import _checks
from ..blocks import Block
from ..check import Check
from ..errors import DesignError
from ..plant import INPUT_NAMES, STATE_NAMES
from ..systems import REFERENCE_NAMES
from .adaptive import (
    AdaptiveController,
    AdaptiveDesign,
    AdaptiveSettings,
    design_adaptive_gains,
)
from .base import DesignContext, SectionKey
from .gainlaw import (
    ESTIMATE_NAMES,
    GAIN_STATE_NAMES,
    control_gain_jacobian,
    estimate_matrix,
    estimate_vector,
    gain_law_jacobian,
    leakage,
)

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
    Kf, Q, M : ndarray
        Gains actually used (``Kf`` placed if poles were requested).
    Acl : ndarray
        ``Am + B Kf``.
    eigenvalues : ndarray
        Eigenvalues of ``Acl``.
    P : ndarray or None
        Solution of the Lyapunov equation (None if it has none).
    P_eigenvalues : ndarray or None
        Its eigenvalues.
    lyapunov_residual : float
        Relative residual; nan without P.
    lyapunov_error : str or None
        Why the Lyapunov equation has no solution (None when it has one).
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


def composite_block(design: CompositeDesign, context: DesignContext, name: str = "composite",
                    *, sigma: float = 0.0) -> Block:
    """The composite law as a :class:`~gyroctl.blocks.Block`, with exact Jacobians.

    States ``K^T`` (8), the filtered state (4) and the filtered control (2); inputs
    ``X`` and ``Xm``; outputs ``ux, uy``, the estimates and ``eps1, eps2``.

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
    if design.P is None:
        raise DesignError(f"composite: no Lyapunov solution P ({design.lyapunov_error})")
    B, Am, M = context.B, context.Am, design.M
    G = M @ B.T @ design.P                        # M B^T P
    Kf, a, gamma, Bp = design.Kf, design.filter_pole, design.gamma, design.B_pinv
    ref = context.reference
    E = estimate_matrix(ref.x_frequency**2, ref.y_frequency**2)
    E_offset = estimate_vector(np.zeros((2, 4)), ref.x_frequency**2, ref.y_frequency**2)
    leak, leak_jacobian, k_prior = leakage(M, sigma, context.K0)
    deps_dxf_const = -Bp @ (a * np.eye(4) + Am)   # d eps / d xf without the K^T part
    deps_dX = a * Bp
    I2, I4 = np.eye(2), np.eye(4)

    def parts(q, u):
        X, e = u[0:4], u[0:4] - u[4:8]
        KT, xf, uf = q[0:8].reshape(2, 4), q[8:12], q[12:14]
        control = KT @ X + Kf @ e
        eps = Bp @ (a * (X - xf) - Am @ xf) - uf + KT @ xf
        return X, e, KT, xf, uf, control, eps

    def update(t, q, u, _params):
        X, e, KT, xf, uf, control, eps = parts(q, u)
        dk = -np.outer(G @ e, X).reshape(8) - gamma * np.outer(M @ eps, xf).reshape(8)
        if leak is not None:
            dk = dk - leak @ (q[0:8] - k_prior)
        return np.concatenate([dk, a * (X - xf), a * (control - uf)])

    def update_jacobian(t, q, u, _params):
        X, e, KT, xf, uf, control, eps = parts(q, u)
        dv, dXg = gain_law_jacobian(G @ e, X)          # gradient term
        dve, dxfp = gain_law_jacobian(M @ eps, xf)     # prediction term (times gamma)
        dk_eps = gamma * dve @ M                       # d dk / d eps, 8x2 (v = M eps)
        deps_dk, _ = control_gain_jacobian(KT, xf)
        du_dk, _ = control_gain_jacobian(KT, X)
        fx = np.zeros((14, 14))
        fx[0:8, 0:8] = leak_jacobian + dk_eps @ deps_dk
        fx[0:8, 8:12] = dk_eps @ (deps_dxf_const + KT) + gamma * dxfp
        fx[0:8, 12:14] = -dk_eps
        fx[8:12, 8:12] = -a * I4
        fx[12:14, 0:8] = a * du_dk
        fx[12:14, 12:14] = -a * I2
        d_e = dv @ G
        fu = np.zeros((14, 8))
        fu[0:8, 0:4] = dXg + d_e + dk_eps @ deps_dX
        fu[0:8, 4:8] = -d_e
        fu[8:12, 0:4] = a * I4
        fu[12:14, 0:4] = a * (KT + Kf)
        fu[12:14, 4:8] = -a * Kf
        return fx, fu

    def output(t, q, u, _params):
        _, _, _, _, _, control, eps = parts(q, u)
        return np.concatenate([control, E @ q[0:8] + E_offset, eps])

    def output_jacobian(t, q, u, _params):
        X, e, KT, xf, uf, control, eps = parts(q, u)
        du_dk, _ = control_gain_jacobian(KT, X)
        deps_dk, _ = control_gain_jacobian(KT, xf)
        gx = np.zeros((11, 14))
        gx[0:2, 0:8] = du_dk
        gx[2:9, 0:8] = E
        gx[9:11, 0:8] = deps_dk
        gx[9:11, 8:12] = deps_dxf_const + KT
        gx[9:11, 12:14] = -I2
        gu = np.zeros((11, 8))
        gu[0:2, 0:4] = KT + Kf
        gu[0:2, 4:8] = -Kf
        gu[9:11, 0:4] = deps_dX
        return gx, gu

    return Block(name, inputs=STATE_NAMES + REFERENCE_NAMES,
                 states=GAIN_STATE_NAMES + FILTER_STATE_NAMES,
                 outputs=INPUT_NAMES + ESTIMATE_NAMES + PREDICTION_ERROR_NAMES,
                 update=update, output=output, update_jacobian=update_jacobian,
                 output_jacobian=output_jacobian, feedthrough=True)


class CompositeController(AdaptiveController):
    """Composite (tracking + prediction error) MRAC with filtered regressors, registered.

    It extends the adaptive law: the same design, checks, description and Lyapunov
    function, and the prediction error's gain check, settings and block.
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
        from ..design import bandwidth_poles

        g = self.search_grid() if grid is None else grid
        return [(f"a={a:g} M={m:g} gamma={gm:g} af={f:g}",
                 {"poles": bandwidth_poles(a), "Q": 1.0, "M": float(m), "gamma": float(gm),
                  "filter_pole": float(f)})
                for a in g["bandwidths"] for m in g["gains"] for gm in g["gammas"]
                for f in g["filter_poles"]]

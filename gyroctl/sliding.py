"""The adaptive sliding-mode controller of Section 4 (eqs 21, 24, 29 and 33).

.. math::

    s &= \\lambda e - z, \\qquad \\dot z = \\lambda (A_m + B K_e) e, \\quad z(0) = 0 \\\\
    u &= K^T X + K_e e - (\\lambda B)^{-1} \\rho \\frac{s}{\\lVert s\\rVert + \\varepsilon},
    \\qquad \\dot K^T = -M B^T \\lambda^T s X^T

With ``epsilon = 0`` the discontinuous law (24) is used, with ``s / ||s|| = 0`` at
``s = 0``.
"""

from __future__ import annotations

import math

import control
import numpy as np

from .adaptive import ESTIMATE_NAMES, GAIN_STATE_NAMES, estimate_vector
from .design import SlidingDesign
from .plant import INPUT_NAMES, STATE_NAMES
from .reference import ReferenceModel
from .systems import REFERENCE_NAMES

__all__ = ["INTEGRAL_STATE_NAMES", "SURFACE_NAMES", "sliding_controller", "switching_direction"]

#: Names of the integral term ``z`` of the surface.
INTEGRAL_STATE_NAMES = ("z1", "z2")
#: Names of the sliding-surface outputs.
SURFACE_NAMES = ("s1", "s2")


def switching_direction(s: np.ndarray, epsilon: float) -> np.ndarray:
    """``s / (||s|| + epsilon)``; for ``epsilon = 0``, ``s / ||s||`` and 0 at ``s = 0``.

    Examples
    --------
    >>> switching_direction(np.array([3.0, 4.0]), 0.0)
    array([0.6, 0.8])
    >>> switching_direction(np.zeros(2), 0.0)
    array([0., 0.])
    """
    norm = math.hypot(*s)  # no underflow of s @ s for tiny s
    denom = norm + epsilon
    return s / denom if denom > 0.0 else np.zeros_like(s)


def sliding_controller(design: SlidingDesign, B: np.ndarray, reference: ReferenceModel,
                       name: str = "sliding") -> control.NonlinearIOSystem:
    """The adaptive sliding-mode controller as a ``NonlinearIOSystem``.

    Inputs ``x, x_dot, y, y_dot, xm, xm_dot, ym, ym_dot``; states the 8 entries of
    ``K^T`` then ``z1, z2``; outputs ``ux, uy``, ``s1, s2`` and the estimates.

    Raises
    ------
    DesignError
        If ``lambda B`` is singular.
    """
    switching = design.switching_matrix()  # (lambda B)^-1 rho, raises if singular
    lam, Ke, eps = design.lambda_, design.Ke, design.epsilon
    gain = design.M @ B.T @ lam.T  # M B^T lambda^T, 2x2
    lam_acl = lam @ design.Acl     # lambda (Am + B Ke), 2x4
    w1_sq, w2_sq = reference.x_frequency**2, reference.y_frequency**2

    def update(t, q, u, _params):
        X, e = u[0:4], u[0:4] - u[4:8]
        s = lam @ e - q[8:10]
        return np.concatenate([-np.outer(gain @ s, X).reshape(8), lam_acl @ e])

    def output(t, q, u, _params):
        X, e = u[0:4], u[0:4] - u[4:8]
        KT = q[0:8].reshape(2, 4)
        s = lam @ e - q[8:10]
        control_u = KT @ X + Ke @ e - switching @ switching_direction(s, eps)
        return np.concatenate([control_u, s, estimate_vector(KT, w1_sq, w2_sq)])

    return control.nlsys(
        update, output, name=name,
        inputs=list(STATE_NAMES + REFERENCE_NAMES),
        states=list(GAIN_STATE_NAMES + INTEGRAL_STATE_NAMES),
        outputs=list(INPUT_NAMES + SURFACE_NAMES + ESTIMATE_NAMES),
    )

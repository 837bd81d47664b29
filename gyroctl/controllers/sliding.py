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

from ..blocks import Block
from ..design import SlidingDesign
from ..plant import INPUT_NAMES, STATE_NAMES
from ..reference import ReferenceModel
from ..systems import REFERENCE_NAMES
from .adaptive import (
    ESTIMATE_NAMES,
    GAIN_STATE_NAMES,
    control_gain_jacobian,
    estimate_matrix,
    estimate_vector,
    gain_law_jacobian,
    leakage,
)

__all__ = ["INTEGRAL_STATE_NAMES", "SURFACE_NAMES", "sliding_block", "sliding_controller",
           "switching_direction", "switching_direction_jacobian"]

#: Names of the integral term ``z`` of the surface.
INTEGRAL_STATE_NAMES = ("z1", "z2")
#: Names of the sliding-surface outputs.
SURFACE_NAMES = ("s1", "s2")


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
    >>> switching_direction(np.array([3.0, 4.0]), 0.0)
    array([0.6, 0.8])
    >>> switching_direction(np.zeros(2), 0.0)
    array([0., 0.])
    """
    norm = math.hypot(*s)  # no underflow of s @ s for tiny s
    denom = norm + epsilon
    return s / denom if denom > 0.0 else np.zeros_like(s)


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
    >>> switching_direction_jacobian(np.zeros(2), 0.5)
    array([[2., 0.],
           [0., 2.]])
    """
    norm = math.hypot(*s)
    denom = norm + epsilon
    if norm == 0.0:
        return np.eye(2) / epsilon if epsilon > 0.0 else np.zeros((2, 2))
    return np.eye(2) / denom - np.outer(s, s) / (norm * denom * denom)


def sliding_block(design: SlidingDesign, B: np.ndarray, reference: ReferenceModel,
                  name: str = "sliding", *, sigma: float = 0.0,
                  K_prior: np.ndarray | None = None) -> Block:
    """The adaptive sliding-mode controller as a :class:`~gyroctl.blocks.Block`.

    Inputs ``x, x_dot, y, y_dot, xm, xm_dot, ym, ym_dot``; states the 8 entries of
    ``K^T`` then ``z1, z2``; outputs ``ux, uy``, ``s1, s2`` and the estimates.

    Parameters
    ----------
    design : SlidingDesign
        ``lambda B`` must be nonsingular.
    B : ndarray, shape (4, 2)
        Input matrix of the nominal plant.
    reference : ReferenceModel
        Its frequencies turn ``K^T`` into stiffness estimates.
    name : str
        Name of the subsystem.
    sigma : float
        Leakage of the sigma-modification, ``K^T' = ... - sigma M (K^T - K_prior)``
        (0, the default, is the paper's law (29)).
    K_prior : ndarray, shape (2, 4), optional
        What the leakage pulls ``K^T`` towards; default zero.

    Returns
    -------
    Block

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
    E = estimate_matrix(w1_sq, w2_sq)
    E_offset = estimate_vector(np.zeros((2, 4)), w1_sq, w2_sq)  # estimates = E k + offset
    # s = lam e - z: d s / d [X, Xm] and d s / d z
    ds_du = np.hstack([lam, -lam])
    ds_dz = -np.eye(2)
    dz_du = np.hstack([lam_acl, -lam_acl])
    leak, leak_jacobian, k_prior = leakage(design.M, sigma, K_prior)

    def update(t, q, u, _params):
        X, e = u[0:4], u[0:4] - u[4:8]
        s = lam @ e - q[8:10]
        dk = -np.outer(gain @ s, X).reshape(8)
        if leak is not None:
            dk = dk - leak @ (q[0:8] - k_prior)
        return np.concatenate([dk, lam_acl @ e])

    def update_jacobian(t, q, u, _params):
        X, e = u[0:4], u[0:4] - u[4:8]
        s = lam @ e - q[8:10]
        dv, dX = gain_law_jacobian(gain @ s, X)
        fx = np.zeros((10, 10))
        fx[0:8, 0:8] = leak_jacobian
        fx[0:8, 8:10] = dv @ gain @ ds_dz
        fu = np.vstack([dv @ gain @ ds_du, dz_du])
        fu[0:8, 0:4] += dX
        return fx, fu

    def output(t, q, u, _params):
        X, e = u[0:4], u[0:4] - u[4:8]
        KT = q[0:8].reshape(2, 4)
        s = lam @ e - q[8:10]
        control_u = KT @ X + Ke @ e - switching @ switching_direction(s, eps)
        return np.concatenate([control_u, s, E @ q[0:8] + E_offset])

    def output_jacobian(t, q, u, _params):
        X, e = u[0:4], u[0:4] - u[4:8]
        s = lam @ e - q[8:10]
        dk, dX = control_gain_jacobian(q[0:8].reshape(2, 4), X)
        W = switching @ switching_direction_jacobian(s, eps)  # d(switching term)/ds
        gx = np.zeros((11, 10))
        gx[0:2, 0:8] = dk
        gx[0:2, 8:10] = -W @ ds_dz
        gx[2:4, 8:10] = ds_dz
        gx[4:11, 0:8] = E
        gu = np.zeros((11, 8))
        gu[0:2] = np.hstack([Ke, -Ke]) - W @ ds_du
        gu[0:2, 0:4] += dX
        gu[2:4] = ds_du
        return gx, gu

    return Block(name, inputs=STATE_NAMES + REFERENCE_NAMES,
                 states=GAIN_STATE_NAMES + INTEGRAL_STATE_NAMES,
                 outputs=INPUT_NAMES + SURFACE_NAMES + ESTIMATE_NAMES, update=update,
                 output=output, update_jacobian=update_jacobian,
                 output_jacobian=output_jacobian, feedthrough=True)


def sliding_controller(design: SlidingDesign, B: np.ndarray, reference: ReferenceModel,
                       name: str = "sliding") -> control.NonlinearIOSystem:
    """The adaptive sliding-mode controller as a ``NonlinearIOSystem`` (:func:`sliding_block`).

    Inputs ``x, x_dot, y, y_dot, xm, xm_dot, ym, ym_dot``; states the 8 entries of
    ``K^T`` then ``z1, z2``; outputs ``ux, uy``, ``s1, s2`` and the estimates.

    Parameters
    ----------
    design : SlidingDesign
        ``lambda B`` must be nonsingular.
    B : ndarray, shape (4, 2)
        Input matrix of the nominal plant.
    reference : ReferenceModel
        Its frequencies turn ``K^T`` into stiffness estimates.
    name : str
        Name of the subsystem.

    Returns
    -------
    control.NonlinearIOSystem

    Raises
    ------
    DesignError
        If ``lambda B`` is singular.
    """
    return sliding_block(design, B, reference, name).nlsys()

"""The model-reference adaptive controller of Section 3 (eqs 12 and 16).

.. math::

    u = K^T(t) X + K_f e, \\qquad \\dot K^T = -M B^T P e X^T, \\qquad e = X - X_m
"""

from __future__ import annotations

import control
import numpy as np

from .design import AdaptiveDesign
from .errors import DesignError
from .plant import INPUT_NAMES, PARAMETER_NAMES, STATE_NAMES
from .reference import ReferenceModel
from .systems import REFERENCE_NAMES

__all__ = ["GAIN_STATE_NAMES", "ESTIMATE_NAMES", "adaptive_controller", "estimate_vector"]

#: Names of the 8 entries of ``K^T`` (row-major: row = input, column = state).
GAIN_STATE_NAMES = tuple(f"K_{u}_{x}" for u in INPUT_NAMES for x in STATE_NAMES)
#: Names of the parameter-estimate outputs.
ESTIMATE_NAMES = tuple(f"{p}_hat" for p in PARAMETER_NAMES)


def estimate_vector(KT: np.ndarray, w1_sq: float, w2_sq: float) -> np.ndarray:
    """``[dxx, dyy, dxy, wx2, wy2, wxy, omega_z]`` read from ``K^T`` (2x4).

    The same map as :func:`gyroctl.matching.estimates_from_gain`, written for one
    ``K^T`` in the hot path of the simulation.
    """
    return np.array([
        KT[0, 1],
        KT[1, 3],
        0.5 * (KT[1, 1] + KT[0, 3]),
        KT[0, 0] + w1_sq,
        KT[1, 2] + w2_sq,
        0.5 * (KT[0, 2] + KT[1, 0]),
        0.25 * (KT[1, 1] - KT[0, 3]),
    ])


def adaptive_controller(design: AdaptiveDesign, B: np.ndarray, reference: ReferenceModel,
                        name: str = "adaptive") -> control.NonlinearIOSystem:
    """The adaptive controller as a ``NonlinearIOSystem``.

    Inputs ``x, x_dot, y, y_dot, xm, xm_dot, ym, ym_dot``; states the 8 entries of
    ``K^T`` (:data:`GAIN_STATE_NAMES`); outputs ``ux, uy`` and the estimates
    :data:`ESTIMATE_NAMES`.

    Parameters
    ----------
    design : AdaptiveDesign
        Must have a solution ``P`` of the Lyapunov equation.
    B : ndarray, shape (4, 2)
    reference : ReferenceModel
        Its frequencies turn ``K^T`` into stiffness estimates.

    Raises
    ------
    DesignError
        If the design has no ``P``.
    """
    if design.P is None:
        raise DesignError(f"adaptive: no Lyapunov solution P ({design.lyapunov_error})")
    gain = design.M @ B.T @ design.P  # M B^T P, 2x4
    Kf = design.Kf
    w1_sq, w2_sq = reference.x_frequency**2, reference.y_frequency**2

    def update(t, k, u, _params):
        X, e = u[0:4], u[0:4] - u[4:8]
        return -np.outer(gain @ e, X).reshape(8)

    def output(t, k, u, _params):
        X, e = u[0:4], u[0:4] - u[4:8]
        KT = k.reshape(2, 4)
        return np.concatenate([KT @ X + Kf @ e, estimate_vector(KT, w1_sq, w2_sq)])

    return control.nlsys(
        update, output, name=name,
        inputs=list(STATE_NAMES + REFERENCE_NAMES),
        states=list(GAIN_STATE_NAMES),
        outputs=list(INPUT_NAMES + ESTIMATE_NAMES),
    )

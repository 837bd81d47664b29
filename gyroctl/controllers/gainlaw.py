"""Gain-law algebra shared by the identification laws built on ``u = K^T X + ...``.

Each law adapts ``K^T`` (2x4, one row per input) and reads the seven parameter
estimates back from it (:func:`estimate_vector`, the map of
:func:`gyroctl.matching.estimates_from_gain`). The Jacobians of the two products
every such law has, ``K^T X`` and ``-outer(v, X)``, are here once, as is the
sigma-modification's leakage term.
"""

from __future__ import annotations

import numpy as np

from .. import kernels as _kernels
from ..plant import INPUT_NAMES, PARAMETER_NAMES, STATE_NAMES

# gain_law_jacobian and control_gain_jacobian stay importable from here; they are
# documented where they are defined, in gyroctl.kernels.
__all__ = ["GAIN_STATE_NAMES", "ESTIMATE_NAMES", "estimate_vector", "estimate_matrix",
           "leakage"]

#: Names of the 8 entries of ``K^T`` (row-major: row = input, column = state).
GAIN_STATE_NAMES = tuple(f"K_{u}_{x}" for u in INPUT_NAMES for x in STATE_NAMES)
#: Names of the parameter-estimate outputs.
ESTIMATE_NAMES = tuple(f"{p}_hat" for p in PARAMETER_NAMES)


def estimate_vector(KT: np.ndarray, w1_sq: float, w2_sq: float) -> np.ndarray:
    """``[dxx, dyy, dxy, wx2, wy2, wxy, omega_z]`` read from ``K^T`` (2x4).

    The same map as :func:`gyroctl.matching.estimates_from_gain`, written for one
    ``K^T`` in the hot path of the simulation.

    Parameters
    ----------
    KT : ndarray, shape (2, 4)
        The adaptive gain ``K^T`` (row = input, column = state).
    w1_sq, w2_sq : float
        Squared reference frequencies (``x`` and ``y`` axes).

    Returns
    -------
    ndarray, shape (7,)
        The estimates, in the order of :data:`ESTIMATE_NAMES`.

    Examples
    --------
    >>> KT = np.array([[-1.0, -2.0, 0.0, 4.0], [0.0, 2.0, -6.0, -3.0]])
    >>> estimate_vector(KT, 45.0, 26.0)
    array([-2. , -3. ,  3. , 44. , 20. ,  0. , -0.5])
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


def estimate_matrix(w1_sq: float, w2_sq: float) -> np.ndarray:
    """The 7x8 matrix ``E`` with ``estimate_vector(K^T) = E k + c``, ``k = vec(K^T)``.

    Built from :func:`estimate_vector` itself (the map is affine), so the two cannot
    disagree.

    Parameters
    ----------
    w1_sq, w2_sq : float
        Squared reference frequencies.

    Returns
    -------
    ndarray, shape (7, 8)
    """
    base = estimate_vector(np.zeros((2, 4)), w1_sq, w2_sq)
    return np.column_stack([estimate_vector(np.eye(8)[j].reshape(2, 4), w1_sq, w2_sq) - base
                            for j in range(8)])


def leakage(M: np.ndarray, sigma: float, K_prior: np.ndarray | None):
    """The sigma-modification term ``sigma M (K^T - K_prior)`` in ``vec(K^T)`` form.

    Parameters
    ----------
    M : ndarray, shape (2, 2)
        Adaptation gain.
    sigma : float
        Leakage, ``>= 0``.
    K_prior : ndarray, shape (2, 4) or None
        Where the leakage pulls ``K^T``; ``None`` for zero.

    Returns
    -------
    L : ndarray, shape (8, 8) or None
        ``sigma kron(M, I4)`` (``None`` when ``sigma = 0``).
    jacobian : ndarray, shape (8, 8)
        ``-L`` (zeros when ``sigma = 0``).
    k_prior : ndarray, shape (8,)
        ``vec(K_prior)``.
    """
    k_prior = np.zeros(8) if K_prior is None else np.asarray(K_prior, float).reshape(8)
    if sigma == 0.0:
        return None, np.zeros((8, 8)), k_prior
    L = sigma * np.kron(M, np.eye(4))
    return L, -L, k_prior


#: Jacobians of the two products of every gain law (Python forms of the kernels).
gain_law_jacobian = _kernels.gain_law_jacobian.python
control_gain_jacobian = _kernels.control_gain_jacobian.python

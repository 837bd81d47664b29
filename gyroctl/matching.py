"""The matching condition (Assumption 3) and the map between K and the plant parameters.

``A + B K*^T = Am`` fixes ``K*^T`` (2x4, rows = inputs ``ux, uy``); because the
plant has a fixed structure every parameter and ``omega_z`` can be read back from an
estimate of ``K^T`` (paper-notes section 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _checks
from .errors import MatchingError
from .plant import NondimensionalParameters
from .reference import ReferenceModel

__all__ = [
    "MatchingResult",
    "matching_gain",
    "ideal_gain",
    "parameters_from_gain",
    "estimates_from_gain",
]

# The residual of A + B K*^T - Am must be at round-off relative to the matrices' size.
_MATCHING_RTOL = 1e-10


@dataclass(frozen=True)
class MatchingResult:
    """``K*^T`` and how well it satisfies ``A + B K*^T = Am``.

    Attributes
    ----------
    K_star : ndarray, shape (2, 4)
        The ideal gain ``K*^T`` (rows = inputs ``ux, uy``).
    residual : float
        Frobenius norm of ``A + B K*^T - Am``.
    """

    K_star: np.ndarray
    residual: float


def matching_gain(A: np.ndarray, B: np.ndarray, Am: np.ndarray) -> MatchingResult:
    """Solve ``A + B K^T = Am`` for ``K^T``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        Plant matrix of eq (5).
    B : array_like, shape (n, m)
        Input matrix of eq (5).
    Am : array_like, shape (n, n)
        Reference-model matrix of eq (6).

    Returns
    -------
    MatchingResult
        The least-squares ``K^T`` and the residual of the equation.

    Raises
    ------
    MatchingError
        If ``Am - A`` is not in the range of ``B`` (the rows of ``A`` and ``Am`` that
        ``B`` cannot reach differ), so no exact ``K*`` exists.

    Examples
    --------
    >>> from gyroctl import NondimensionalParameters, ReferenceModel, plant_matrices
    >>> p = NondimensionalParameters(0.01, 0.01, 0.002, 355.3, 532.9, 70.99, 0.1)
    >>> A, B = plant_matrices(p)
    >>> res = matching_gain(A, B, ReferenceModel(1.0, 6.71, 1.2, 5.11).Am)
    >>> res.K_star.shape, res.residual < 1e-9
    ((2, 4), True)
    """
    A = _checks.array("A", A, shape=(4, 4), finite_entries=True)
    B = _checks.array("B", B, shape=(4, 2), finite_entries=True)
    Am = _checks.array("Am", Am, shape=(4, 4), finite_entries=True)
    K_star_T, *_ = np.linalg.lstsq(B, Am - A, rcond=None)
    residual = float(np.linalg.norm(A + B @ K_star_T - Am))
    scale = max(np.linalg.norm(A), np.linalg.norm(Am), 1.0)
    if residual > _MATCHING_RTOL * scale:
        unreachable = [i for i in range(A.shape[0]) if not np.any(B[i])]
        raise MatchingError(
            "matching condition A + B K*^T = Am cannot hold: residual "
            f"{residual:.3g}; rows {unreachable} of A and Am (not reached by B) must be equal"
        )
    return MatchingResult(K_star=K_star_T, residual=residual)


def ideal_gain(params: NondimensionalParameters, reference: ReferenceModel) -> np.ndarray:
    """``K*^T`` (2x4) of the plant ``params`` tracking ``reference``, in closed form.

    Parameters
    ----------
    params : NondimensionalParameters
        The plant.
    reference : ReferenceModel
        The reference model (its frequencies enter ``K*``).

    Returns
    -------
    ndarray, shape (2, 4)
        ``K*^T`` (rows: inputs ``ux, uy``; columns: states ``x, x', y, y'``).

    Examples
    --------
    >>> from gyroctl import NondimensionalParameters, ReferenceModel
    >>> p = NondimensionalParameters(0.01, 0.01, 0.002, 355.3, 532.9, 70.99, 0.1)
    >>> ideal_gain(p, ReferenceModel(1.0, 6.71, 1.2, 5.11)).round(3).tolist()
    [[310.276, 0.01, 70.99, -0.198], [70.99, 0.202, 506.788, 0.01]]
    """
    _checks.instance("params", params, NondimensionalParameters)
    _checks.instance("reference", reference, ReferenceModel)
    p = params
    w1s = reference.x_frequency**2
    w2s = reference.y_frequency**2
    return np.array(
        [
            [p.wx2 - w1s, p.dxx, p.wxy, p.dxy - 2.0 * p.omega_z],
            [p.wxy, p.dxy + 2.0 * p.omega_z, p.wy2 - w2s, p.dyy],
        ]
    )


def estimates_from_gain(K: np.ndarray, reference: ReferenceModel) -> dict[str, np.ndarray]:
    """Plant-parameter estimates from ``K^T`` (shape (2, 4) or (n, 2, 4)).

    No validation is applied, so a transient estimate that is not a physically valid
    plant (negative damping, say) is still returned.

    Parameters
    ----------
    K : array_like, shape (2, 4) or (n, 2, 4)
        One estimate ``K^T`` or a time series of them.
    reference : ReferenceModel
        The reference model whose frequencies ``K^T`` was estimated against.

    Returns
    -------
    dict
        Keys ``dxx dyy dxy wx2 wy2 wxy omega_z`` (non-dimensional) and
        ``wxy_mismatch``: ``K^T[0, 2] - K^T[1, 0]``, both of which estimate ``wxy``
        (``wxy`` is their mean).
    """
    K = np.asarray(K, dtype=float)
    k = lambda i, j: K[..., i, j]  # noqa: E731
    return {
        "dxx": k(0, 1),
        "dyy": k(1, 3),
        "dxy": (k(1, 1) + k(0, 3)) / 2.0,
        "wx2": k(0, 0) + reference.x_frequency**2,
        "wy2": k(1, 2) + reference.y_frequency**2,
        "wxy": (k(0, 2) + k(1, 0)) / 2.0,
        "omega_z": (k(1, 1) - k(0, 3)) / 4.0,
        "wxy_mismatch": k(0, 2) - k(1, 0),
    }


def parameters_from_gain(K: np.ndarray, reference: ReferenceModel) -> NondimensionalParameters:
    """The (validated) plant whose ideal gain is ``K^T``; the inverse of :func:`ideal_gain`.

    Parameters
    ----------
    K : array_like, shape (2, 4)
        A gain ``K^T``.
    reference : ReferenceModel
        The reference model the gain belongs to.

    Returns
    -------
    NondimensionalParameters
        The plant read back from ``K^T`` (``wxy`` is the mean of its two entries).

    Raises
    ------
    ParameterError
        If the parameters read from ``K`` are not a valid plant.

    Examples
    --------
    >>> from gyroctl import NondimensionalParameters, ReferenceModel
    >>> p = NondimensionalParameters(0.01, 0.01, 0.002, 355.3, 532.9, 70.99, 0.1)
    >>> ref = ReferenceModel(1.0, 6.71, 1.2, 5.11)
    >>> q = parameters_from_gain(ideal_gain(p, ref), ref)
    >>> abs(q.omega_z - p.omega_z) < 1e-15
    True
    """
    est = estimates_from_gain(K, reference)
    return NondimensionalParameters(**{k: float(v) for k, v in est.items() if k != "wxy_mismatch"})

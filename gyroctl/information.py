"""Fisher information and the Cramer-Rao bound of the gyroscope's parameters.

With white process noise of power spectral density ``S`` entering each acceleration
channel (matched: it adds to the inputs) and the state measured exactly, the plant
``x'' = -j_x . theta + u_x + w_x``, ``y'' = -j_y . theta + u_y + w_y`` is a linear
regression of the accelerations on

* ``theta = (wx2, dxx, wxy, dxy, omega_z, wy2, dyy)`` (:data:`THETA_NAMES`),
* ``j_x = (x, x', y, y', -2 y', 0, 0)``, ``j_y = (0, 0, x, x', 2 x', y, y')``,

and the Fisher information of ``theta`` over a record is

.. math:: F = \\frac{1}{S} \\int_0^T (j_x j_x^T + j_y j_y^T)\\, dt .

Any unbiased estimator has ``cov(theta_hat) >= F^{-1}``, so the standard deviation
of ``theta_k`` is at least ``sqrt([F^{-1}]_{kk})``; :func:`efficiency` compares an
estimator's spread with it. Integrals use the trapezoid rule over the samples (the
convention of :mod:`gyroctl.metrics`, windows included).
"""

from __future__ import annotations

import math

import numpy as np

from . import _checks
from .errors import ParameterError
from .metrics import _trapezoid, _windowed
from .plant import PARAMETER_NAMES, STATE_NAMES

__all__ = [
    "RANK_RTOL",
    "THETA_NAMES",
    "cramer_rao_bound",
    "efficiency",
    "fisher_information",
    "regressors",
]

#: Order of ``theta`` in the Fisher information (the rows and columns of ``F``).
THETA_NAMES = ("wx2", "dxx", "wxy", "dxy", "omega_z", "wy2", "dyy")
assert sorted(THETA_NAMES) == sorted(PARAMETER_NAMES)  # the same parameters

#: Eigenvalues of ``F`` below ``RANK_RTOL`` times its largest are taken as zero (their
#: directions are not excited): well above round-off (``~1e-16``) and far below the
#: ``~1e-2`` spread of a well-excited gyroscope's directions.
RANK_RTOL = 1e-10


def regressors(X: object) -> tuple[np.ndarray, np.ndarray]:
    """The regressors ``j_x`` and ``j_y`` of the two acceleration channels, per sample.

    Parameters
    ----------
    X : array_like, shape (n, 4)
        The state, columns ``x, x', y, y'`` (:data:`~gyroctl.plant.STATE_NAMES`).

    Returns
    -------
    j_x, j_y : ndarray, shape (n, 7)
        Columns in :data:`THETA_NAMES` order.

    Raises
    ------
    ParameterError
        If ``X`` is not a finite ``(n, 4)`` array.

    Examples
    --------
    >>> jx, jy = regressors([[1.0, 2.0, 3.0, 4.0]])
    >>> jx.tolist(), jy.tolist()
    ([[1.0, 2.0, 3.0, 4.0, -8.0, 0.0, 0.0]], [[0.0, 0.0, 1.0, 2.0, 4.0, 3.0, 4.0]])
    """
    X = _checks.array("X", X, ndim=2, finite_entries=True)
    if X.shape[1] != len(STATE_NAMES):
        raise ParameterError("X", f"expected {len(STATE_NAMES)} columns {STATE_NAMES}, got "
                             f"shape {X.shape}")
    x, xd, y, yd = X.T
    zero = np.zeros_like(x)
    j_x = np.column_stack([x, xd, y, yd, -2.0 * yd, zero, zero])
    j_y = np.column_stack([zero, zero, x, xd, 2.0 * xd, y, yd])
    return j_x, j_y


def fisher_information(t: object, X: object, psd: float,
                       window: tuple[float, float] | None = None) -> np.ndarray:
    """Fisher information ``F = (1/S) int (j_x j_x^T + j_y j_y^T) dt`` of ``theta``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times.
    X : array_like, shape (n, 4)
        The exactly measured state, columns ``x, x', y, y'``.
    psd : float
        Power spectral density ``S > 0`` of the white noise on each acceleration
        channel (two-sided, so that ``int w dt`` over ``dt`` has variance ``S dt``).
    window : (t_start, t_end), optional
        The part of the record observed; default the whole record.

    Returns
    -------
    ndarray, shape (7, 7)
        Symmetric, positive semidefinite; rows and columns in :data:`THETA_NAMES` order.

    Raises
    ------
    ParameterError
        For bad times, state, window or a non-positive ``psd`` (naming the argument).

    Examples
    --------
    >>> t = np.linspace(0.0, 2 * np.pi, 2001)
    >>> X = np.column_stack([np.sin(t), np.cos(t), 0 * t, 0 * t])
    >>> F = fisher_information(t, X, psd=0.5)
    >>> round(float(F[0, 0]), 4), round(float(F[1, 1]), 4)  # 2 int sin^2, 2 int cos^2
    (6.2832, 6.2832)
    """
    s = _checks.positive("psd", psd)
    X = _checks.array("X", X, ndim=2)
    tw, Xw = _windowed(t, X, window, "X")
    j_x, j_y = regressors(Xw)
    outer = j_x[:, :, None] * j_x[:, None, :] + j_y[:, :, None] * j_y[:, None, :]
    return _trapezoid(tw, outer) / s


def cramer_rao_bound(t: object, X: object, psd: float,
                     window: tuple[float, float] | None = None) -> dict[str, float]:
    """Smallest standard deviation of an unbiased estimate of each parameter.

    ``sqrt([F^{-1}]_{kk})`` of :func:`fisher_information`. When ``F`` is singular
    (a direction of ``theta`` is not excited, ``RANK_RTOL``), a parameter whose unit
    vector has a component in ``F``'s null space cannot be identified and its bound
    is ``inf``; the others get ``sqrt(e_k^T F^+ e_k)`` (pseudo-inverse), the bound of
    an estimator told nothing about the unexcited directions. A record without any
    excitation (``F = 0``) gives ``inf`` for every parameter.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times.
    X : array_like, shape (n, 4)
        The exactly measured state, columns ``x, x', y, y'``.
    psd : float
        Power spectral density ``S > 0`` of the noise on each acceleration channel.
    window : (t_start, t_end), optional
        The part of the record observed; default the whole record.

    Returns
    -------
    dict of str to float
        Parameter name (of :data:`~gyroctl.plant.PARAMETER_NAMES`) -> its bound, in
        :data:`THETA_NAMES` order; ``inf`` for an unidentifiable parameter.

    Raises
    ------
    ParameterError
        For bad times, state, window or ``psd`` (naming the argument).

    Examples
    --------
    >>> t = np.linspace(0.0, 2 * np.pi, 2001)
    >>> X = np.column_stack([np.sin(t), np.cos(t), 0 * t, 0 * t])  # y never moves
    >>> bound = cramer_rao_bound(t, X, psd=0.5)
    >>> round(bound["wx2"], 4), round(bound["wxy"], 4), bound["wy2"]
    (0.3989, 0.3989, inf)
    >>> bound["omega_z"]  # y' = 0: its regressor 2 x' is that of dxy, times 2
    inf
    """
    F = fisher_information(t, X, psd, window)
    lam, V = np.linalg.eigh(F)
    top = lam[-1]
    kept = lam > RANK_RTOL * top if top > 0.0 else np.zeros(lam.size, bool)
    Vk, Vn = V[:, kept], V[:, ~kept]
    var = np.sum(Vk**2 / lam[kept], axis=1)  # diag of the pseudo-inverse
    unexcited = np.linalg.norm(Vn, axis=1) > math.sqrt(RANK_RTOL)
    std = np.where(unexcited, np.inf, np.sqrt(var))
    return {name: float(v) for name, v in zip(THETA_NAMES, std, strict=True)}


def efficiency(error_std: float, bound_std: float) -> float:
    """``(bound / std)^2``: an estimator's variance against the Cramer-Rao bound.

    1 means efficient (the estimator reaches the bound); below 1 it is above the
    bound (``0.25``: its standard deviation is twice the bound). Above 1 cannot
    happen for an unbiased estimator, so a value above 1 means a biased estimate,
    too few samples to estimate its spread, or a bound computed for other noise.

    Parameters
    ----------
    error_std : float
        The estimator's standard deviation (of its error), ``> 0``.
    bound_std : float
        The bound's standard deviation (:func:`cramer_rao_bound`), finite and ``>= 0``.

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        For a non-positive or non-finite ``error_std``, or a negative or infinite
        ``bound_std`` (an unidentifiable parameter has no efficiency).

    Examples
    --------
    >>> efficiency(0.02, 0.01)
    0.25
    """
    std = _checks.positive("error_std", error_std)
    bound = _checks.to_float("bound_std", bound_std)
    if math.isinf(bound):
        raise ParameterError("bound_std", "is infinite: the parameter is not identifiable "
                             "from this record, so no efficiency is defined")
    bound = _checks.nonnegative("bound_std", bound)
    return (bound / std) ** 2

"""Small validation helpers shared by the parameter dataclasses (private)."""

from __future__ import annotations

import math

import numpy as np

from .errors import ParameterError

# Any parameter beyond this is a typo, and its square would overflow in the models.
MAX_MAGNITUDE = 1e150


def finite(field: str, value: object) -> float:
    """Return ``value`` as a finite float, or raise naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(field, f"expected a number, got {type(value).__name__} {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(field, f"expected a finite number, got {value!r}")
    if abs(value) > MAX_MAGNITUDE:
        raise ParameterError(field, f"magnitude {value:g} is beyond {MAX_MAGNITUDE:g}")
    return value


def positive(field: str, value: object) -> float:
    value = finite(field, value)
    if value <= 0.0:
        raise ParameterError(field, f"must be > 0, got {value!r}")
    return value


def horizon(field: str, value: object) -> float:
    """A simulation horizon: the one rule for ``[simulation] t_final`` and every
    ``t_final`` argument (``simulate``, ``compare``, ``monte_carlo``, ``--t-final``)."""
    return positive(field, value)


def nonnegative(field: str, value: object) -> float:
    value = finite(field, value)
    if value < 0.0:
        raise ParameterError(field, f"must be >= 0, got {value!r}")
    return value


def matrix(field: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    """Return ``value`` as a read-only float array of ``shape``, or raise naming ``field``."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(
            field, f"expected a numeric array of shape {shape}, got {value!r}"
        ) from None
    if arr.shape != shape:
        raise ParameterError(field, f"expected shape {shape}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(field, "entries must be finite")
    if arr.size and np.max(np.abs(arr)) > MAX_MAGNITUDE:
        raise ParameterError(field, f"entries beyond {MAX_MAGNITUDE:g} in magnitude")
    arr.setflags(write=False)
    return arr


def square_gain(field: str, value: object, n: int) -> np.ndarray:
    """A scalar (times identity), a length-``n`` diagonal, or an ``n x n`` matrix."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(
            field, f"expected a number, a list of {n} numbers or a {n}x{n} matrix, got {value!r}"
        ) from None
    if arr.ndim == 0:
        out = finite(field, float(arr)) * np.eye(n)
    elif arr.ndim == 1:
        out = np.diag(matrix(field, arr, (n,)))
    else:
        out = np.array(matrix(field, arr, (n, n)))
    out.setflags(write=False)
    return out


def symmetric_psd(field: str, value: np.ndarray, *, strict: bool) -> None:
    """Raise unless ``value`` is symmetric and positive (semi)definite."""
    if not np.allclose(value, value.T, rtol=1e-12, atol=0.0):
        raise ParameterError(field, "must be symmetric")
    eig = np.linalg.eigvalsh(value)
    if strict and eig.min() <= 0.0:
        raise ParameterError(
            field, f"must be positive definite; smallest eigenvalue is {eig.min():.6g}"
        )
    if not strict and eig.min() < 0.0:
        raise ParameterError(
            field, f"must be positive semidefinite; smallest eigenvalue is {eig.min():.6g}"
        )


def seed(field: str, value: object) -> int:
    """Return ``value`` as a random seed (an integer >= 0), or raise naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ParameterError(field, f"expected an integer >= 0, got {value!r}")
    return int(value)

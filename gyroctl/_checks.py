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


def strict_json(value: object, path: str = "") -> tuple[object, list[str]]:
    """``value`` with every non-finite number replaced by ``None`` (JSON ``null``).

    Returns the cleaned value and the paths (``"a.b[2]"``) of the numbers replaced,
    so that a writer can flag them: strict JSON has no NaN or infinity.
    """
    replaced: list[str] = []

    def clean(v: object, where: str) -> object:
        if isinstance(v, dict):
            return {k: clean(x, f"{where}.{k}" if where else str(k)) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x, f"{where}[{i}]") for i, x in enumerate(v)]
        if isinstance(v, np.ndarray):
            return clean(v.tolist(), where)
        if isinstance(v, (bool, np.bool_)):
            return bool(v)
        if isinstance(v, (np.integer,)):
            return int(v)
        if isinstance(v, (float, np.floating)):
            if not math.isfinite(float(v)):
                replaced.append(where)
                return None
            return float(v)
        return v

    return clean(value, path), replaced


def json_text(value: dict, *, indent: int | None = 2) -> str:
    """Strict JSON of ``value``: non-finite numbers as ``null``, listed in ``"non_finite"``."""
    import json

    cleaned, replaced = strict_json(value)
    if replaced:
        cleaned = {**cleaned, "non_finite": replaced}  # type: ignore[dict-item]
    return json.dumps(cleaned, indent=indent, allow_nan=False)

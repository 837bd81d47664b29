"""Small validation helpers shared by the parameter dataclasses (private)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Mapping

import numpy as np

from .errors import ParameterError

# The value-level primitives live with the schema (gyroctl.schema, below this module);
# gyroctl._checks.Range stays importable for the plug-ins written against it.
from .schema import MAX_DEPTH, Range, leaves, one_of, show, to_float  # noqa: F401

# Any parameter beyond this is a typo, and its square would overflow in the models.
MAX_MAGNITUDE = 1e150


def finite(field: str, value: object) -> float:
    """Return ``value`` as a finite float, or raise naming ``field``."""
    value = to_float(field, value)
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
    except (TypeError, ValueError, OverflowError, RecursionError):
        raise ParameterError(
            field, f"expected a numeric array of shape {shape}, got {show(value)}"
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
    except (TypeError, ValueError, OverflowError, RecursionError):
        raise ParameterError(
            field, f"expected a number, a list of {n} numbers or a {n}x{n} matrix, got "
            f"{show(value)}") from None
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


def integer(field: str, value: object, low: int, high: int | None = None, *,
            what: str | None = None) -> int:
    """Return ``value`` as an integer ``low <= value (<= high)``, or raise naming ``field``
    (no bools, no floats): the one rule of every integer key and argument.

    The message says ``expected an integer >= low`` (``from low to high`` with a
    ``high``), or ``expected <what>``.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) \
            or value < low or (high is not None and value > high):
        expected = what or (f"an integer >= {low}" if high is None
                            else f"an integer from {low:g} to {high:g}")
        raise ParameterError(field, f"expected {expected}, got {show(value)}")
    return int(value)


def seed(field: str, value: object) -> int:
    """Return ``value`` as a random seed (an integer >= 0), or raise naming ``field``."""
    return integer(field, value, 0, MAX_SEED, what="an integer >= 0 (and <= 2**64 - 1)")


#: Largest random seed (numpy's SeedSequence takes any; 64 bits are plenty).
MAX_SEED = 2**64 - 1
#: The admissible range of every ``seed`` key of the configuration, declared once.
SEED_RANGE = Range(0, MAX_SEED, "a seed of numpy's generator")


def positive_int(field: str, value: object) -> int:
    """Return ``value`` as an integer >= 1, or raise naming ``field`` (no bools, no floats)."""
    return integer(field, value, 1)


def coerce(obj: object, prefix: str, checks: Mapping[str, Callable[[str, object], object]],
           *, optional: bool = False) -> None:
    """Replace each field ``name`` of the frozen dataclass ``obj`` by
    ``check(prefix + name, value)``, in the order of ``checks``: the one loop of the
    settings classes' ``__post_init__`` (``checks`` maps a field to its rule,
    :func:`finite`, :func:`positive`, :func:`seed`, ...).

    ``optional``: a field that is None (a key not given) is left as it is.
    """
    for name, check in checks.items():
        value = getattr(obj, name)
        if value is not None or not optional:
            object.__setattr__(obj, name, check(prefix + name, value))


def integer_text(field: str, text: str) -> int:
    """The integer a command-line option spells (ASCII digits, an optional sign), or raise
    naming ``field``: never an ``OverflowError``, whatever the number of digits."""
    digits = text.strip()
    body = digits[1:] if digits[:1] in ("+", "-") else digits
    if not body.isascii() or not body.isdigit():
        raise ParameterError(field, f"expected an integer, got {show(text)}")
    if len(body.lstrip("0")) > 4000:  # int() refuses more than 4300 digits
        raise ParameterError(field, f"expected an integer, got one of {len(body)} digits")
    return int(digits)


def cpu_count() -> int:
    """The CPUs this process may use (its affinity mask where the system has one), >= 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def worker_count(field: str, value: object, n_tasks: int | None = None) -> int:
    """The one rule for a number of worker processes (``--workers`` of every command,
    ``workers=`` and ``max_workers=`` of the studies): an integer >= 1, capped to the
    CPUs this process may use (:func:`cpu_count`) and to ``n_tasks``, the number of
    tasks to run (never more workers than tasks). Raises naming ``field``."""
    n = positive_int(field, value)
    cap = cpu_count() if n_tasks is None else min(cpu_count(), max(1, int(n_tasks)))
    return min(n, cap)


#: Why fast dynamics are refused (shared by the ranges of gains and poles).
STIFF = "faster dynamics are too stiff to integrate within any work budget"

#: Fastest rate of the scaled model (in units of w0) that runs in reasonable time:
#: the reference's frequencies, and the plant's natural frequencies sqrt(wx2),
#: sqrt(wy2) and omega_z / w0 (measured: a reference at 50 takes 2 s per 0.5 time units
#: with the sliding controller, at 100 it takes 17 s, at 1000 it uses up the budget).
MAX_SCALED_RATE = 50.0
#: Largest scaled stiffness or rate of the plant (fei2012: wx2 = 1.4e4); beyond, the
#: matching gain K* cancels terms so large that round-off dominates the dynamics.
MAX_SCALED_PLANT = 1e8
#: Largest scaled damping (fei2012: 0.01); measured: dxx / (m w0) = 5.6e12 diverges at
#: t = 5e-8 by round-off.
MAX_SCALED_DAMPING = 1e4
_PRODUCT = ("products of such entries with the states overflow or underflow float64 "
            "in the gain laws")
#: The range of a weighting gain's entries (``Q``).
GAIN_RANGE = Range(1e-12, 1e12, _PRODUCT, entries=True)
#: The range of a 2x4 feedback gain's entries (``Kf``, ``Ke``).
FEEDBACK_RANGE = Range(None, 1e8, STIFF, entries=True)
#: The range of requested poles' real and imaginary parts.
POLES_RANGE = Range(None, 1e6, "real and imaginary parts; " + STIFF
                    + ", and placement loses its accuracy", entries=True)
#: The range of a sigma-modification's leakage.
LEAKAGE_RANGE = Range(0.0, 1e6, "a leakage rate; " + STIFF)
# Measured: the sliding loop over 0.5 time units takes 1.8 s at M = 1e6, 11 s at 1e8.
#: The range of an adaptation gain's entries (``M``).
ADAPTATION_RANGE = Range(1e-12, 1e6, "the adaptation gain; faster adaptation is too stiff to "
                    "integrate in reasonable time, and smaller nonzero entries underflow",
                    entries=True)


def check_range(key: str, value: object, rng: Range | None) -> None:
    """Check ``value`` of config key ``key`` (``"section.key"``) against its range.

    A number is finite whether or not its key declares a range (a plug-in law's key
    may not), as every declared range is; a range whose upper bound is ``inf``
    (``simulation.max_step``: no limit) admits ``inf`` itself, and finite numbers.

    Parameters
    ----------
    key : str
        The key, ``"section.key"``.
    value : number or nested list of numbers
        Its value as read from the file.
    rng : Range or None
        Its admissible range (:func:`gyroctl.config.range_for`); None only asks a
        number to be finite.
    """
    for name, leaf in leaves(key, value):
        if isinstance(leaf, bool) or not isinstance(leaf, (int, float)):
            continue  # kinds are checked elsewhere
        no_limit = rng is not None and rng.high == math.inf
        if no_limit and leaf == math.inf:
            continue
        if rng is None or rng.high is None or no_limit:  # finite all the same
            finite(name, leaf)
        if rng is not None:
            rng.check(name, leaf)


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
    cleaned, replaced = strict_json(value)
    if replaced:
        cleaned = {**cleaned, "non_finite": replaced}  # type: ignore[dict-item]
    return json.dumps(cleaned, indent=indent, allow_nan=False)


def instance(field: str, value: object, cls: type, what: str | None = None) -> None:
    """Raise :class:`ParameterError` naming ``field`` unless ``value`` is a ``cls``."""
    if not isinstance(value, cls):
        raise ParameterError(field, f"expected {what or 'a ' + cls.__name__}, got "
                             f"{type(value).__name__} {show(value)}")


def array(field: str, value: object, *, shape: tuple[int, ...] | None = None,
          ndim: int | None = None, dtype: type = float, finite_entries: bool = False
          ) -> np.ndarray:
    """``value`` as a numeric array (of ``shape`` or ``ndim``), or raise naming ``field``."""
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError, OverflowError, RecursionError):
        raise ParameterError(field, f"expected a numeric array, got {type(value).__name__} "
                             f"{show(value)}") from None
    if shape is not None and arr.shape != shape:
        raise ParameterError(field, f"expected shape {shape}, got shape {arr.shape}")
    if ndim is not None and arr.ndim != ndim:
        raise ParameterError(field, f"expected a {ndim}-d array, got shape {arr.shape}")
    if finite_entries and not np.all(np.isfinite(arr)):
        raise ParameterError(field, "entries must be finite")
    return arr

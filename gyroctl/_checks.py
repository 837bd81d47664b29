"""Small validation helpers shared by the parameter dataclasses (private)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ParameterError

# Any parameter beyond this is a typo, and its square would overflow in the models.
MAX_MAGNITUDE = 1e150


def show(value: object, limit: int = 60) -> str:
    """A short, safe ``repr`` for messages (huge integers, deep or long arrays)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 200:
        return f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"
    try:
        text = repr(value)
    except (ValueError, RecursionError):
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def to_float(field: str, value: object) -> float:
    """``float(value)`` for any real number, or raise naming ``field`` (no OverflowError)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(
            value, (int, float, np.integer, np.floating)):
        raise ParameterError(field, f"expected a number, got {type(value).__name__} "
                             f"{show(value)}")
    try:
        return float(value)
    except OverflowError:
        raise ParameterError(field, f"{show(value)} is too large for a floating-point "
                             "number") from None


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


def seed(field: str, value: object) -> int:
    """Return ``value`` as a random seed (an integer >= 0), or raise naming ``field``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) \
            or not 0 <= value <= MAX_SEED:
        raise ParameterError(field, f"expected an integer >= 0 (and <= 2**64 - 1), got "
                             f"{show(value)}")
    return int(value)


#: Largest random seed (numpy's SeedSequence takes any; 64 bits are plenty).
MAX_SEED = 2**64 - 1


def positive_int(field: str, value: object) -> int:
    """Return ``value`` as an integer >= 1, or raise naming ``field`` (no bools, no floats)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) \
            or value < 1:
        raise ParameterError(field, f"expected an integer >= 1, got {show(value)}")
    return int(value)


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
    import os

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


@dataclass(frozen=True)
class Range:
    """The admissible values of a numeric configuration key, and why.

    For an array or gain key the range applies to each entry's magnitude: entries
    are 0 or have ``low <= |v| <= high``. Declared once in :data:`RANGES`; the
    configuration loader checks it and the configuration reference shows it.
    """

    low: float | None
    high: float | None
    reason: str
    low_open: bool = False
    entries: bool = False  # an array or gain: bounds on each entry's magnitude
    high_open: bool = False

    def text(self) -> str:
        """The range as a formula, e.g. ``0 < v <= 1e+06`` or ``|v| <= 1e+06``."""
        v = "|v|" if self.entries else "v"
        lo = "" if self.low is None else f"{self.low:g} {'<' if self.low_open else '<='} "
        hi = "" if self.high is None else f" {'<' if self.high_open else '<='} {self.high:g}"
        text = f"{lo}{v}{hi}"
        return f"v = 0 or {text}" if self.entries and self.low else text

    def check(self, field: str, value: object) -> None:
        """Raise :class:`ParameterError` naming ``field`` unless ``value`` is in range.

        Parameters
        ----------
        field : str
            The key as the user wrote it (``"plant.kxx"``, ``"adaptive.Q[1]"``).
        value : number
            The value (an entry of an array key).
        """
        x = to_float(field, value)
        if math.isnan(x):
            raise ParameterError(field, "NaN is not a value")
        m = abs(x) if self.entries else x
        if self.entries and m == 0.0:
            return
        low_bad = self.low is not None and (m <= self.low if self.low_open else m < self.low)
        high_bad = self.high is not None and (m >= self.high if self.high_open else m > self.high)
        if low_bad or high_bad:
            raise ParameterError(field, f"{show(value)} is outside the admissible range "
                                 f"{self.text()}: {self.reason}")


#: Why fast dynamics are refused (shared by the ranges of gains and poles).
STIFF = "faster dynamics are too stiff to integrate within any work budget"
_STIFF = STIFF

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
# Measured: the sliding loop over 0.5 time units takes 5.8 s at amplitude 100, 39 s at 1000.
_AMPLITUDE = ("non-dimensional (units of q0); the gains are tuned for amplitudes of order "
              "1 and the sliding loop slows down as the amplitude grows; also amplitude "
              "times max(1, frequency) below divergence_bound / 2")
# Measured: the sliding loop over 0.5 time units takes 1.8 s at M = 1e6, 11 s at 1e8.
#: The range of an adaptation gain's entries (``M``).
ADAPTATION_RANGE = Range(1e-12, 1e6, "the adaptation gain; faster adaptation is too stiff to "
                    "integrate in reasonable time, and smaller nonzero entries underflow",
                    entries=True)

#: Admissible range of every numeric key of the core sections, ``"section.key" ->
#: Range`` (one definition: the loader checks it, the configuration reference shows
#: it); a law declares its own keys' ranges in its ``section``
#: (:class:`gyroctl.SectionKey`), found by :func:`gyroctl.config.range_for`.
RANGES: dict[str, Range] = {
    "plant.m": Range(1e-15, 1e3, "a proof mass in kg; beyond, the scaled stiffness "
                     "k / (m w0^2) leaves float64's useful range", low_open=False),
    "plant.dxx": Range(0.0, 1e6, "damping in N s/m; also the scaled dxx / (m w0) <= 1e4"),
    "plant.dyy": Range(0.0, 1e6, "damping in N s/m; also the scaled dyy / (m w0) <= 1e4"),
    "plant.dxy": Range(-1e6, 1e6, "cross damping in N s/m (|dxy| <= sqrt(dxx dyy)); also "
                       "the scaled |dxy| / (m w0) <= 1e4"),
    "plant.kxx": Range(0.0, 1e12, "spring constant in N/m; also the scaled kxx / (m w0^2) "
                       "<= 1e8", low_open=True),
    "plant.kyy": Range(0.0, 1e12, "spring constant in N/m; also the scaled kyy / (m w0^2) "
                       "<= 1e8", low_open=True),
    "plant.kxy": Range(-1e12, 1e12, "cross stiffness in N/m (|kxy| < sqrt(kxx kyy)); also "
                       "the scaled |kxy| / (m w0^2) <= 1e8"),
    "plant.omega_z": Range(-1e9, 1e9, "an angular rate in rad/s; also |omega_z| / w0 <= 1e8"),
    "plant.w0": Range(1e-3, 1e9, "the scaling frequency in rad/s; w0^2 must not "
                      "underflow or overflow"),
    "plant.q0": Range(1e-15, 1e3, "the scaling length in m"),
    "reference.x_amplitude": Range(0.0, 100.0, _AMPLITUDE),
    "reference.y_amplitude": Range(0.0, 100.0, _AMPLITUDE),
    "reference.x_frequency": Range(0.0, MAX_SCALED_RATE, "non-dimensional (units of w0); "
                                   + _STIFF, low_open=True),
    "reference.y_frequency": Range(0.0, MAX_SCALED_RATE, "non-dimensional (units of w0); "
                                   + _STIFF, low_open=True),
    "simulation.t_final": Range(1e-6, 1e7, "the horizon must span a few solver steps "
                                "(shorter ones are below the step-size control's "
                                "resolution) and end within the work budget"),
    "simulation.x0": Range(None, 1e6, "an initial state beyond divergence_bound has "
                           "diverged before it starts", entries=True),
    "simulation.k0_scale": Range(-1e3, 1e3, "K(0) = k0_scale K*; larger initial gains "
                                 "overflow the control"),
    "simulation.rtol": Range(100 * float(np.finfo(float).eps), 0.1, "solve_ivp cannot "
                             "resolve below 100 eps, and rtol near 1 or above controls no "
                             "error at all"),
    "simulation.atol": Range(1e-20, 1.0, "below 1e-20 the error test asks for digits the "
                             "states (of order 1) do not have; above 1 it resolves nothing"),
    "simulation.max_step": Range(0.0, None, "> 0 (inf for no limit), and at least 1e-9 "
                                 "t_final", low_open=True),
    "simulation.n_points": Range(2, 1_000_000, "output times, each stored"),
    "simulation.divergence_bound": Range(1e-6, 1e100, "beyond 1e100, squares of the states "
                                         "overflow float64 before the bound is reached"),
    "simulation.max_evaluations": Range(1, 10**12, "right-hand-side evaluations of one run"),
    "disturbance.matched_std": Range(0.0, 1e6, "larger disturbances overflow the gain laws"),
    "disturbance.unmatched_std": Range(0.0, 1e6, "larger disturbances overflow the gain "
                                       "laws"),
    "disturbance.hold": Range(1e-6, 1e7, "each hold interval is a solver segment; at most "
                              "1e6 of them per run (t_final / hold)"),
    "disturbance.seed": Range(0, MAX_SEED, "a seed of numpy's generator"),
    "disturbance.psd": Range(0.0, 1e6, "kind = 'white': the matched channels' power "
                             "spectral density; larger disturbances overflow the gain laws"),
    "disturbance.temperature": Range(0.0, 1e4, "a temperature in K (the thermomechanical "
                                     "force 2 k_B T c); 0 for none"),
    "rate.step_to": Range(-1e9, 1e9, "an angular rate in rad/s (and |Omega_z| / w0 at most "
                          "0.1 of the lower natural frequency)"),
    "rate.step_time": Range(0.0, 1e4, "a time in s (w0 t in the model's time units)"),
    "rate.slope": Range(-1e12, 1e12, "an angular acceleration in rad/s^2"),
    "rate.start": Range(0.0, 1e4, "a time in s"),
    "rate.end": Range(0.0, 1e4, "a time in s, after start", low_open=True),
    "rate.amplitude": Range(0.0, 1e9, "an angular rate in rad/s (the sine's peak, with "
                            "omega_z, at most 0.1 of the lower natural frequency times w0)"),
    "rate.frequency": Range(0.0, 1e9, "in Hz; each period must span at least 4 output "
                            "intervals and, sampled, 4 sample times", low_open=True),
    "sensing.position_noise": Range(0.0, 1e6, "a standard deviation of the measured x, y "
                                    "(non-dimensional)"),
    "sensing.velocity_noise": Range(0.0, 1e6, "a standard deviation of the measured x', y' "
                                    "(non-dimensional)"),
    "sensing.sample_time": Range(1e-6, 1e7, "the noise is held over it; each sample is a "
                                 "solver segment (at most 1e6 per run)"),
    "sensing.seed": Range(0, MAX_SEED, "a seed of numpy's generator"),
    "sensing.position_density": Range(0.0, 1.0, "a one-sided noise density in m/sqrt(Hz) "
                                      "(MEMS pick-offs: 1e-15 to 1e-12)"),
    "sensing.velocity_density": Range(0.0, 1e3, "a one-sided noise density in m/s/sqrt(Hz)"),
    "sensing.flicker_corner": Range(0.0, 1e9, "a frequency in Hz, where the flicker "
                                    "(1/f) part equals the white density; 0 for none"),
    "sensing.adc_bits": Range(0, 32, "the ADC's resolution in bits (0: no quantisation); "
                              "32 is beyond any pick-off converter"),
    "sensing.adc_full_scale": Range(0.0, 1.0, "the ADC's range +-full scale in m (> 0 "
                                    "with adc_bits > 0)"),
    "controller.sample_time": Range(0.0, 1e7, "0 for the continuous law; each sample is a "
                                    "solver segment (at most 1e6 per run)"),
    "uncertainty.fraction": Range(0.0, 1.0, "a relative perturbation of each parameter; "
                                  "from 1 on a parameter may vanish or change sign",
                                  high_open=True),
    "uncertainty.seed": Range(0, MAX_SEED, "a seed of numpy's generator"),
}

#: Deepest nesting of an array in a configuration (a matrix of [real, imag] pairs).
MAX_DEPTH = 3


def leaves(field: str, value: object):
    """``(field[i][j], number)`` of every leaf of a nested list, without recursion.

    Raises :class:`ParameterError` for arrays nested deeper than :data:`MAX_DEPTH`.
    """
    stack = [(field, value, 0)]
    while stack:
        name, v, depth = stack.pop()
        if isinstance(v, list):
            if depth >= MAX_DEPTH:
                raise ParameterError(field, f"arrays nested deeper than {MAX_DEPTH} levels")
            stack.extend((f"{name}[{i}]", x, depth + 1) for i, x in reversed(list(enumerate(v))))
        else:
            yield name, v


def check_range(key: str, value: object, rng: Range | None) -> None:
    """Check ``value`` of config key ``key`` (``"section.key"``) against its range.

    A number is finite whether or not its key declares a range (a plug-in law's key
    may not), as every declared range is; ``simulation.max_step = inf`` means no limit.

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
        if key == "simulation.max_step" and leaf == math.inf:
            continue
        if rng is None or rng.high is None:  # undeclared or unbounded: finite all the same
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
    import json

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

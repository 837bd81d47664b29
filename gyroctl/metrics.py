"""Metrics of one simulation: tracking, identification, control effort, excitation.

The building blocks are pure functions on sampled signals ``(t, y)``, each checkable
against an analytic fact; :func:`run_metrics` applies them to a
:class:`~gyroctl.results.SimulationResult` and returns a :class:`RunMetrics`.

Integrals over time use the trapezoid rule on the samples inside a window
``(t_start, t_end)``; a window edge that falls between two samples gets the signal's
linear interpolation there, so the integral is exactly that of the piecewise-linear
interpolant of the signal's samples, on any (also non-uniform) grid. A window edge
within ``1e-12`` of the record's span of a sample is put on that sample.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from . import _checks
from .errors import ParameterError
from .plant import INPUT_NAMES, PARAMETER_NAMES, STATE_NAMES

if TYPE_CHECKING:  # pragma: no cover
    from .results import SimulationResult

__all__ = [
    "DEFAULT_EXCITATION_THRESHOLD",
    "Estimates",
    "LowExcitationWarning",
    "RunMetrics",
    "rms_tracking_error",
    "default_window",
    "excitation_eigenvalues",
    "excitation_gram",
    "excitation_ratio",
    "peak",
    "relative_error",
    "rms",
    "run_metrics",
    "settling_time",
    "relative_settling_time",
    "total_variation_rate",
]

#: Default smallest accepted ``lambda_min / lambda_max`` of the regressor Gram matrix.
#:
#: Identification needs every direction of the regressor ``X`` excited. Tracking the
#: paper's reference (amplitudes 1 and 1.2 at frequencies 6.71 and 5.11) gives over
#: whole periods ``G ~ diag(A_x^2, A_x^2 w_x^2, A_y^2, A_y^2 w_y^2) / 2``, a ratio
#: of ``0.5 / 22.5 ~ 0.02``: positions are naturally ``1 / w^2`` less excited than
#: velocities. ``1e-3``, twenty times below that, flags a direction whose amplitude is
#: under ~3 % (``sqrt(1e-3)``) of the strongest one, along which the estimates move at
#: least a thousand times slower than along the best excited direction: a window
#: shorter than a period, a constant or vanishing state.
DEFAULT_EXCITATION_THRESHOLD = 1e-3

#: Fraction of the horizon of the default window (as in ``rms_tracking_error``).
DEFAULT_WINDOW_FRACTION = 0.1

# Window edges within this fraction of the record's span of a sample snap onto it.
_SNAP = 1e-12


class LowExcitationWarning(UserWarning):
    """The regressor of a run does not excite every direction (see :func:`run_metrics`)."""


# ---------------------------------------------------------------------------- inputs


def _time(t: object, name: str = "t") -> np.ndarray:
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, f"expected a 1-D array of times, got {t!r}") from None
    if arr.ndim != 1 or arr.size < 2:
        raise ParameterError(name, f"expected a 1-D array of at least 2 times, got shape "
                             f"{arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(name, "times must be finite")
    if np.any(np.diff(arr) <= 0.0):
        raise ParameterError(name, "times must be strictly increasing")
    return arr


def _signal(t: np.ndarray, y: object, name: str = "y") -> np.ndarray:
    try:
        arr = np.asarray(y, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, f"expected a numeric array, got {y!r}") from None
    if arr.ndim not in (1, 2) or arr.shape[0] != t.size:
        raise ParameterError(name, f"expected shape ({t.size},) or ({t.size}, k) to match t, "
                             f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(name, "entries must be finite")
    return arr


def default_window(t: object, fraction: float = DEFAULT_WINDOW_FRACTION) -> tuple[float, float]:
    """The last ``fraction`` of the record: ``(t_end - fraction * span, t_end)``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times.
    fraction : float
        Fraction of the span ``t[-1] - t[0]``, in ``(0, 1]``.

    Returns
    -------
    tuple of float
        ``(t_start, t_end)``.

    Raises
    ------
    ParameterError
        For bad times or a fraction outside ``(0, 1]``.

    Examples
    --------
    >>> default_window([0.0, 5.0, 10.0])
    (9.0, 10.0)
    """
    t = _time(t)
    frac = _checks.positive("fraction", fraction)
    if frac > 1.0:
        raise ParameterError("fraction", f"must be <= 1, got {frac!r}")
    return float(t[-1] - frac * (t[-1] - t[0])), float(t[-1])


def _window(t: np.ndarray, window: object) -> tuple[float, float]:
    """``window`` validated against ``t`` (``None``: the whole record), edges snapped."""
    if window is None:
        return float(t[0]), float(t[-1])
    try:
        a, b = window  # type: ignore[misc]
    except (TypeError, ValueError):
        raise ParameterError("window", f"expected (t_start, t_end), got {window!r}") from None
    a = _checks.finite("window", a)
    b = _checks.finite("window", b)
    tol = _SNAP * (t[-1] - t[0])
    if not a < b:
        raise ParameterError("window", f"t_start must be < t_end, got ({a!r}, {b!r})")
    if a < t[0] - tol or b > t[-1] + tol:
        raise ParameterError("window", f"({a!r}, {b!r}) is not inside the record "
                             f"[{t[0]!r}, {t[-1]!r}]")
    snapped = []
    for edge in (a, b):
        j = int(np.clip(np.searchsorted(t, edge), 1, t.size - 1))
        near = j - 1 if edge - t[j - 1] <= t[j] - edge else j
        snapped.append(float(t[near]) if abs(t[near] - edge) <= tol else edge)
    a, b = snapped
    if not a < b:
        raise ParameterError("window", f"({a!r}, {b!r}) is narrower than the resolution "
                             f"of the record")
    return a, b


def _time_and_window(t: object, window: object, name: str = "t"
                     ) -> tuple[np.ndarray, tuple[float, float]]:
    """Checked times and ``window`` on them, :func:`default_window` when ``None``."""
    t = _time(t, name)
    return t, _window(t, default_window(t) if window is None else window)


def _require_1d(t: np.ndarray, y: np.ndarray, name: str) -> None:
    """Refuse a 2-D signal where one signal of ``t.size`` samples is expected."""
    if y.ndim != 1:
        raise ParameterError(name, f"expected shape ({t.size},), got shape {y.shape}")


def _at(t: np.ndarray, y: np.ndarray, tq: float) -> np.ndarray:
    """``y`` at ``tq`` by linear interpolation (a sample itself when ``tq`` is one)."""
    j = int(np.searchsorted(t, tq))
    if j < t.size and t[j] == tq:
        return y[j]
    w = (tq - t[j - 1]) / (t[j] - t[j - 1])
    return y[j - 1] + w * (y[j] - y[j - 1])


def _windowed(t: object, y: object, window: object, name: str = "y"
              ) -> tuple[np.ndarray, np.ndarray]:
    """Times and values on ``window``: its edges, and the samples strictly inside."""
    t = _time(t)
    y = _signal(t, y, name)
    a, b = _window(t, window)
    inside = (t > a) & (t < b)
    tw = np.concatenate([[a], t[inside], [b]])
    yw = np.concatenate([_at(t, y, a)[None], y[inside], _at(t, y, b)[None]])
    return tw, yw


def _trapezoid(tw: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Trapezoid rule along the first axis (``numpy.trapz`` renamed across versions)."""
    dt = np.diff(tw).reshape((-1,) + (1,) * (f.ndim - 1))
    return np.sum(0.5 * dt * (f[1:] + f[:-1]), axis=0)


def _out(value: np.ndarray) -> float | np.ndarray:
    return float(value) if np.ndim(value) == 0 else value


# ----------------------------------------------------------------- pure functions


def rms(t: object, y: object, window: tuple[float, float] | None = None) -> float | np.ndarray:
    """Root mean square ``sqrt((1/T_w) int_w y^2 dt)`` by the trapezoid rule.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times (any spacing).
    y : array_like, shape (n,) or (n, k)
        Samples; a 2-D ``y`` gives one value per column.
    window : (t_start, t_end), optional
        Inside ``[t[0], t[-1]]``; default the whole record.

    Returns
    -------
    float or ndarray of shape (k,)

    Raises
    ------
    ParameterError
        For bad times, samples or window (naming the argument).

    Examples
    --------
    >>> t = np.linspace(0.0, 2 * np.pi, 101)
    >>> round(rms(t, np.sin(t)), 12)  # exact for a trigonometric polynomial
    0.707106781187
    """
    tw, yw = _windowed(t, y, window)
    return _out(np.sqrt(_trapezoid(tw, yw**2) / (tw[-1] - tw[0])))


def peak(t: object, y: object, window: tuple[float, float] | None = None) -> float | np.ndarray:
    """Largest ``|y|`` on the window (of the piecewise-linear interpolant of the samples).

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times (any spacing).
    y : array_like, shape (n,) or (n, k)
        Samples; a 2-D ``y`` gives one value per column.
    window : (t_start, t_end), optional
        Inside ``[t[0], t[-1]]``; default the whole record.

    Returns
    -------
    float or ndarray of shape (k,)
        The peak, per column for a 2-D ``y``.

    Raises
    ------
    ParameterError
        For bad times, samples or window (naming the argument).

    Examples
    --------
    >>> peak([0.0, 1.0, 2.0], [0.0, -3.0, 1.0], window=(0.0, 0.5))  # -3 / 2 at 0.5
    1.5
    """
    _, yw = _windowed(t, y, window)
    return _out(np.max(np.abs(yw), axis=0))


def total_variation_rate(t: object, y: object, window: tuple[float, float] | None = None
                         ) -> float | np.ndarray:
    """Total variation per unit time, ``sum |diff y| / T_w``: a chattering index.

    A smooth signal of amplitude ``A`` and frequency ``w`` scores ``2 A w / pi``;
    a chattering one scores its switching amplitude times its switching rate.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times (any spacing).
    y : array_like, shape (n,) or (n, k)
        Samples; a 2-D ``y`` gives one value per column.
    window : (t_start, t_end), optional
        Inside ``[t[0], t[-1]]``; default the whole record.

    Returns
    -------
    float or ndarray of shape (k,)
        The rate (units of ``y`` per unit time), per column for a 2-D ``y``.

    Raises
    ------
    ParameterError
        For bad times, samples or window (naming the argument).

    Examples
    --------
    >>> t = np.linspace(0.0, 2 * np.pi, 401)  # samples on the extrema of sin
    >>> round(total_variation_rate(t, np.sin(t)) * 2 * np.pi, 12)  # 4 per period
    4.0
    """
    tw, yw = _windowed(t, y, window)
    return _out(np.sum(np.abs(np.diff(yw, axis=0)), axis=0) / (tw[-1] - tw[0]))


def settling_time(t: object, y: object, target: float, tolerance: float) -> float | None:
    """First sample time from which ``|y - target| <= tolerance`` holds to the end.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times.
    y : array_like, shape (n,)
        The signal (for example an estimate).
    target : float or array_like, shape (n,)
        The value it should settle at (for example the truth), or the value at each
        sample (a truth that changes, such as a time-varying rate).
    tolerance : float or array_like, shape (n,)
        Half-width of the band, ``>= 0`` (``band * |truth|`` for a relative band).

    Returns
    -------
    float or None
        ``t[k]`` for the smallest ``k`` with every sample from ``k`` on inside the band
        (``t[0]`` if always inside, ``t[-1]`` if only the last one is), resolved to
        the sampling grid; ``None`` if the last sample is outside (never settles).

    Raises
    ------
    ParameterError
        For bad times or samples, a non-finite target or a negative tolerance.

    Examples
    --------
    >>> settling_time([0.0, 1.0, 2.0, 3.0], [5.0, 1.05, 0.5, 1.02], 1.0, 0.1)
    3.0
    """
    t = _time(t)
    y = _signal(t, y)
    _require_1d(t, y, "y")
    target = _per_sample("target", target, t.size, _checks.finite)
    tolerance = _per_sample("tolerance", tolerance, t.size, _checks.nonnegative)
    outside = np.flatnonzero(np.abs(y - target) > tolerance)
    if outside.size == 0:
        return float(t[0])
    last = int(outside[-1])
    return None if last == t.size - 1 else float(t[last + 1])


def _per_sample(field: str, value: object, n: int, check) -> float | np.ndarray:
    """A number (checked by ``check``) or a finite array of ``n`` numbers."""
    if np.ndim(value) == 0:
        return check(field, value)
    arr = _checks.array(field, value, shape=(n,), finite_entries=True)
    if check is _checks.nonnegative and np.any(arr < 0.0):
        raise ParameterError(field, "entries must be >= 0")
    return arr


def relative_settling_time(t: object, estimate: object, truth: object, band: float
                           ) -> float | None:
    """:func:`settling_time` of an estimate into the relative band ``band * |truth|``.

    The one rule of every estimator's settling time (:meth:`Estimates.settling_times`,
    :func:`run_metrics`, :meth:`gyroctl.baseline.RecursiveEstimate.settling_time`).

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times.
    estimate : array_like, shape (n,)
        The estimate over time.
    truth : float or array_like, shape (n,)
        The true value, or its value at each sample.
    band : float
        Relative half-width of the band, ``> 0``.

    Returns
    -------
    float or None
        As :func:`settling_time`; ``None`` also when the truth is 0 at any sample
        (a relative band is then undefined).

    Raises
    ------
    ParameterError
        For bad times, samples or truth, or ``band <= 0``.

    Examples
    --------
    >>> relative_settling_time([0.0, 1.0, 2.0], [2.0, 1.05, 0.98], 1.0, 0.1)
    1.0
    >>> relative_settling_time([0.0, 1.0], [1.0, 1.0], 0.0, 0.1) is None
    True
    """
    band = _checks.positive("band", band)
    if np.any(np.asarray(truth) == 0.0):
        return None
    return settling_time(t, estimate, truth, band * np.abs(truth))


def _final(truth: object) -> float:
    """The truth at the last time: a number, or the last entry of a history."""
    return float(np.asarray(truth, dtype=float).reshape(-1)[-1])


def relative_error(estimate: float, truth: float) -> float | None:
    """``|estimate - truth| / |truth|``; ``None`` when ``truth == 0`` (undefined).

    Parameters
    ----------
    estimate : float
        The estimated value (finite).
    truth : float
        The true value (finite).

    Returns
    -------
    float or None
        The relative error, or ``None`` when ``truth == 0``.

    Raises
    ------
    ParameterError
        If either value is not a finite number.

    Examples
    --------
    >>> relative_error(1.1, 1.0) < 0.1 + 1e-15, relative_error(0.5, 0.0)
    (True, None)
    """
    estimate = _checks.finite("estimate", estimate)
    truth = _checks.finite("truth", truth)
    return None if truth == 0.0 else abs(estimate - truth) / abs(truth)


def _with_norm(v: object) -> np.ndarray:
    """``[v, ||v||]``: the columns of every tracking-error and control-effort metric."""
    v = np.asarray(v, dtype=float)
    return np.column_stack([v, np.linalg.norm(v, axis=1)])


def rms_tracking_error(t: object, e: object, window: tuple[float, float] | None = None
                       ) -> float:
    """RMS of ``||e(t)||`` over ``window`` (default :func:`default_window`).

    The one definition of "the RMS tracking error": the ``rms_tracking_error`` of a
    run's summary, ``rms_e_norm`` of :func:`run_metrics` and of ``gyroctl compare``,
    and the reproduction report's are this number.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times.
    e : array_like, shape (n, 4)
        Tracking error ``X - Xm``.
    window : (t_start, t_end), optional
        Default the last 10 % of the record.

    Returns
    -------
    float

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> e = np.zeros((11, 4)); e[:, 0] = 3.0; e[:, 2] = 4.0
    >>> round(rms_tracking_error(t, e), 12)
    5.0
    """
    tt, win = _time_and_window(t, window)
    return float(rms(tt, _with_norm(e), win)[-1])


@dataclass(frozen=True, eq=False)
class Estimates:
    """Parameter estimates over time, from any estimator, with the truth they estimate.

    Every estimator returns (or converts to) this type: a closed-loop law
    (:meth:`gyroctl.SimulationResult.estimate_history`) and the least-squares
    baseline (:meth:`gyroctl.LeastSquaresEstimate.estimates`), so final values,
    relative errors and settling times are computed one way for all of them.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Times of the estimates (one time for a batch estimate).
    values : dict of str to ndarray
        Per parameter of :data:`~gyroctl.plant.PARAMETER_NAMES`, shape ``(n,)``.
    truth : dict of str to (float or ndarray)
        The true value of each parameter: a number, or its value at each time of
        ``t`` (a time-varying rate); final errors use the value at the last time.
    method : str
        Who estimated (a law's name, ``"least-squares"``).
    """

    t: np.ndarray
    values: dict
    truth: dict
    method: str = ""

    @property
    def names(self) -> tuple[str, ...]:
        """The parameter names."""
        return tuple(self.values)

    def final(self) -> dict[str, float]:
        """The last estimate of each parameter.

        Returns
        -------
        dict of str to float
        """
        return {p: float(np.asarray(v)[-1]) for p, v in self.values.items()}

    def relative_errors(self) -> dict[str, float | None]:
        """:func:`relative_error` of each final estimate (None for a zero truth or a
        non-finite estimate).

        Returns
        -------
        dict of str to (float or None)
        """
        out = {}
        for p, v in self.final().items():
            out[p] = relative_error(v, _final(self.truth[p])) if math.isfinite(v) else None
        return out

    def settling_times(self, band: float) -> dict[str, float | None]:
        """:func:`settling_time` of each estimate into ``band * |truth|``.

        Parameters
        ----------
        band : float
            Relative band in ``(0, 1)``.

        Returns
        -------
        dict of str to (float or None)
            None for a zero truth or an estimate that never settles.
        """
        (band,) = _bands((band,))
        return {p: relative_settling_time(self.t, np.asarray(v, float),
                                     np.asarray(self.truth[p], dtype=float), band)
                for p, v in self.values.items()}


def excitation_gram(t: object, X: object, window: tuple[float, float] | None = None
                    ) -> np.ndarray:
    """The regressor Gram matrix ``(1/T_w) int_w X X^T dt`` by the trapezoid rule.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times.
    X : array_like, shape (n, k)
        The regressor (the plant state for the gyroscope, ``k = 4``).
    window : (t_start, t_end), optional
        Default the whole record.

    Returns
    -------
    ndarray, shape (k, k)
        Symmetric positive semidefinite.

    Raises
    ------
    ParameterError
        For bad times, regressor or window.

    Examples
    --------
    >>> t = np.linspace(0.0, 2 * np.pi, 101)
    >>> G = excitation_gram(t, np.column_stack([np.sin(t), np.cos(t)]))
    >>> np.round(G, 12) + 0.0
    array([[0.5, 0. ],
           [0. , 0.5]])
    """
    tw, Xw = _windowed(t, X, window, "X")
    if Xw.ndim != 2:
        raise ParameterError("X", f"expected shape (n, k), got shape {np.shape(X)}")
    G = _trapezoid(tw, Xw[:, :, None] * Xw[:, None, :]) / (tw[-1] - tw[0])
    return 0.5 * (G + G.T)


def excitation_eigenvalues(t: object, X: object, window: tuple[float, float] | None = None
                           ) -> np.ndarray:
    """Eigenvalues of :func:`excitation_gram`, ascending (negative round-off clipped to 0).

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times.
    X : array_like, shape (n, k)
        The regressor (the plant state for the gyroscope, ``k = 4``).
    window : (t_start, t_end), optional
        Default the whole record.

    Returns
    -------
    ndarray, shape (k,)
        Non-negative, ascending.

    Raises
    ------
    ParameterError
        For bad times, regressor or window.

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> excitation_eigenvalues(t, np.ones((11, 2))).round(12) + 0.0  # constant: rank 1
    array([0., 2.])
    """
    return np.clip(np.linalg.eigvalsh(excitation_gram(t, X, window)), 0.0, None)


# ---------------------------------------------------------------------- one run

_STATE_KEYS = (*STATE_NAMES, "norm")
_INPUT_KEYS = (*INPUT_NAMES, "norm")


def _eigenvalue_ratio(eig: np.ndarray) -> tuple[float, float, float]:
    lo, hi = float(eig[0]), float(eig[-1])
    return lo, hi, (lo / hi if hi > 0.0 else 0.0)


def excitation_ratio(t: object, X: object, window: tuple[float, float] | None = None
                     ) -> float:
    """``lambda_min / lambda_max`` of the Gram matrix of ``X`` on ``window``.

    The one definition of "the excitation ratio": ``excitation_ratio`` of
    :func:`run_metrics`, of ``gyroctl compare`` and of the reproduction report.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times.
    X : array_like, shape (n, k)
        The regressor (the plant state).
    window : (t_start, t_end), optional
        Default :func:`default_window` (the last 10 %).

    Returns
    -------
    float
        In ``[0, 1]``; 0 when ``X`` vanishes on the window.

    Examples
    --------
    >>> t = np.linspace(0.0, 2 * np.pi, 2001)
    >>> round(excitation_ratio(t, np.column_stack([np.sin(t), np.cos(t)]), (0, 2 * np.pi)), 6)
    1.0
    """
    tt, win = _time_and_window(t, window)
    return _eigenvalue_ratio(excitation_eigenvalues(tt, X, win))[2]


def _band_label(band: float) -> str:
    return f"{100.0 * band:g}pct"


@dataclass(frozen=True)
class RunMetrics:
    """Metrics of one run (see :func:`run_metrics`); everything non-dimensional.

    Attributes
    ----------
    controller : str
    scenario : str
        The scenario's name.
    window : (float, float)
        The window of every time-domain metric.
    bands : tuple of float
        Relative bands of the settling times.
    excitation_threshold : float
        Threshold on ``excitation_ratio``.
    tracking_rms, tracking_max : dict of str to float
        RMS and largest ``|e|`` per state (``x, x_dot, y, y_dot``) and of ``||e||``
        (``norm``) on the window.
    control_rms, control_peak : dict of str to float
        RMS and largest ``|u|`` per input (``ux, uy``) and of ``||u||`` (``norm``).
    chattering : dict of str to float
        :func:`total_variation_rate` of each input.
    settling_time : dict of float to dict of str to (float or None)
        Per band, per parameter: :func:`settling_time` of the estimate into
        ``band * |truth|`` over the whole run; ``None`` if it never settles or the
        truth is 0 (see ``notes``).
    final_error : dict of str to float
        ``estimate - truth`` at the final time, per parameter.
    final_relative_error : dict of str to (float or None)
        ``|estimate - truth| / |truth|`` at the final time (``None`` if the truth is 0).
    excitation_min, excitation_max : float
        Smallest and largest eigenvalue of the Gram matrix of ``X`` on the window.
    excitation_ratio : float
        ``excitation_min / excitation_max`` (0 when ``X`` vanishes).
    low_excitation : bool
        ``excitation_ratio < excitation_threshold``.
    notes : tuple of str
        Why a metric is missing.
    """

    controller: str
    scenario: str
    window: tuple[float, float]
    bands: tuple[float, ...]
    excitation_threshold: float
    tracking_rms: dict[str, float]
    tracking_max: dict[str, float]
    control_rms: dict[str, float]
    control_peak: dict[str, float]
    chattering: dict[str, float]
    settling_time: dict[float, dict[str, float | None]]
    final_error: dict[str, float]
    final_relative_error: dict[str, float | None]
    excitation_min: float
    excitation_max: float
    excitation_ratio: float
    low_excitation: bool
    notes: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict:
        """A JSON-ready nested dict (floats, bools, strings, ``None`` for missing).

        Examples
        --------
        >>> import json
        >>> from gyroctl import load_scenario, simulate
        >>> r = simulate(load_scenario("benchmark"), "adaptive", t_final=1.0)
        >>> d = run_metrics(r, window=(0.0, 1.0)).to_dict()
        >>> sorted(d["settling_time"]), d["excitation"]["low"]
        (['0.01', '0.05'], False)
        >>> len(json.dumps(d, allow_nan=False)) > 0
        True
        """
        return {
            "controller": self.controller,
            "scenario": self.scenario,
            "window": [_json(v) for v in self.window],
            "tracking_error": {"rms": _json_map(self.tracking_rms),
                               "max": _json_map(self.tracking_max)},
            "control": {"rms": _json_map(self.control_rms),
                        "peak": _json_map(self.control_peak),
                        "total_variation_rate": _json_map(self.chattering)},
            "settling_time": {f"{band:g}": _json_map(times)
                              for band, times in self.settling_time.items()},
            "final_error": _json_map(self.final_error),
            "final_relative_error": _json_map(self.final_relative_error),
            "excitation": {"min_eigenvalue": _json(self.excitation_min),
                           "max_eigenvalue": _json(self.excitation_max),
                           "ratio": _json(self.excitation_ratio),
                           "threshold": _json(self.excitation_threshold),
                           "low": bool(self.low_excitation)},
            "notes": list(self.notes),
        }

    def flat(self) -> dict[str, str | float | bool | None]:
        """One row ``{column: value}`` for CSV and Markdown tables, in a stable order.

        Columns: ``controller``; ``rms_e_<state>``, ``max_e_<state>`` (states
        ``x, x_dot, y, y_dot, norm``); ``rms_u_<input>``, ``peak_u_<input>`` (``ux, uy,
        norm``); ``tv_rate_<input>``; ``excitation_min``, ``excitation_max``,
        ``excitation_ratio``, ``low_excitation``; then per parameter
        ``final_rel_err_<p>``, ``final_err_<p>`` and ``settle_<band>_<p>`` (band as a
        percentage, ``settle_1pct_omega_z``). Missing values are ``None``.

        Examples
        --------
        >>> from gyroctl import load_scenario, simulate
        >>> r = simulate(load_scenario("benchmark"), "adaptive", t_final=1.0)
        >>> row = run_metrics(r, window=(0.0, 1.0)).flat()
        >>> list(row)[:3], row["low_excitation"], row["settle_5pct_omega_z"] is None
        (['controller', 'rms_e_x', 'rms_e_x_dot'], False, True)
        """
        row: dict[str, str | float | bool | None] = {"controller": self.controller}
        row.update({f"rms_e_{k}": _json(v) for k, v in self.tracking_rms.items()})
        row.update({f"max_e_{k}": _json(v) for k, v in self.tracking_max.items()})
        row.update({f"rms_u_{k}": _json(v) for k, v in self.control_rms.items()})
        row.update({f"peak_u_{k}": _json(v) for k, v in self.control_peak.items()})
        row.update({f"tv_rate_{k}": _json(v) for k, v in self.chattering.items()})
        row.update(excitation_min=_json(self.excitation_min),
                   excitation_max=_json(self.excitation_max),
                   excitation_ratio=_json(self.excitation_ratio),
                   low_excitation=bool(self.low_excitation))
        for p in PARAMETER_NAMES:
            row[f"final_rel_err_{p}"] = _json(self.final_relative_error[p])
            row[f"final_err_{p}"] = _json(self.final_error[p])
            for band, times in self.settling_time.items():
                row[f"settle_{_band_label(band)}_{p}"] = _json(times[p])
        return row


def _json(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def _json_map(d: dict) -> dict:
    return {k: _json(v) for k, v in d.items()}


def _bands(bands: object) -> tuple[float, ...]:
    if isinstance(bands, (str, bytes)) or not isinstance(bands, Sequence) or not bands:
        raise ParameterError("bands", f"expected a non-empty sequence of numbers, got "
                             f"{bands!r}")
    out = []
    for b in bands:
        b = _checks.positive("bands", b)
        if b >= 1.0:
            raise ParameterError("bands", f"relative bands must be in (0, 1), got {b!r}")
        out.append(b)
    if len(set(out)) != len(out):
        raise ParameterError("bands", f"bands must be distinct, got {bands!r}")
    return tuple(out)


def run_metrics(result: SimulationResult, *, window: tuple[float, float] | None = None,
                bands: Sequence[float] = (0.01, 0.05),
                excitation_threshold: float = DEFAULT_EXCITATION_THRESHOLD) -> RunMetrics:
    """The metrics of one run.

    Time-domain metrics (tracking error, control effort, chattering, excitation) are
    taken on ``window``; settling times and final errors on the whole run.

    Parameters
    ----------
    result : SimulationResult
        The run (from :func:`gyroctl.simulate` or a loaded result file).
    window : (t_start, t_end), optional
        Default :func:`default_window`: the last 10 % of the horizon, as
        :func:`rms_tracking_error`.
    bands : sequence of float
        Relative bands of the settling times, each in ``(0, 1)``: the estimate of
        ``p`` has settled when ``|p_hat - p| <= band * |p|`` holds to the end. A
        parameter whose truth is 0 has no relative band: its settling times and
        relative error are ``None`` (with a note); its absolute ``final_error``
        remains.
    excitation_threshold : float
        In ``[0, 1]``; a :class:`LowExcitationWarning` is issued (and
        ``low_excitation`` set) when ``lambda_min / lambda_max`` of the Gram matrix of
        ``X`` on the window is below it. Default
        :data:`DEFAULT_EXCITATION_THRESHOLD` (``1e-3``; why: see there).

    Returns
    -------
    RunMetrics

    Raises
    ------
    ParameterError
        For a bad ``window``, ``bands`` or ``excitation_threshold`` (naming it).

    Warns
    -----
    LowExcitationWarning
        When the regressor does not excite every direction on the window.

    Examples
    --------
    >>> from gyroctl import load_scenario, simulate
    >>> r = simulate(load_scenario("benchmark"), "adaptive", t_final=1.0)
    >>> m = run_metrics(r, window=(0.0, 1.0))
    >>> m.window, m.low_excitation, m.tracking_rms["x"] < 0.1
    ((0.0, 1.0), False, True)
    """
    # A result by what it has (metrics sits below results, which it does not import).
    if not all(hasattr(result, a) for a in ("t", "signals", "estimates", "e")):
        raise ParameterError("result", f"expected a SimulationResult, got "
                             f"{type(result).__name__} {_checks.show(result)}")
    return _run_metrics(result, window=window, bands=bands,
                        excitation_threshold=excitation_threshold, warn=True)


def _run_metrics(result: SimulationResult, *, window: tuple[float, float] | None,
                 bands: Sequence[float], excitation_threshold: float,
                 warn: bool) -> RunMetrics:
    """:func:`run_metrics`; ``warn=False`` leaves the warning to the caller (thread-safe)."""
    t, win = _time_and_window(result.t, window, "result.t")
    bands = _bands(bands)
    threshold = _checks.nonnegative("excitation_threshold", excitation_threshold)
    if threshold > 1.0:
        raise ParameterError("excitation_threshold",
                             f"compares with lambda_min / lambda_max, must be <= 1, got "
                             f"{threshold!r}")
    e = result.e
    u = result.u
    e_all = _with_norm(e)
    u_all = _with_norm(u)
    tracking_rms, tracking_max = rms(t, e_all, win), peak(t, e_all, win)
    control_rms, control_peak = rms(t, u_all, win), peak(t, u_all, win)
    tv = total_variation_rate(t, u, win)

    truth = result.true_values  # at each time: the rate may vary
    notes: list[str] = []
    settling: dict[float, dict[str, float | None]] = {b: {} for b in bands}
    final_error, final_rel = {}, {}
    for p in PARAMETER_NAMES:
        est = np.asarray(result.estimates[p], dtype=float)
        final_error[p] = float(est[-1] - truth[p][-1])
        final_rel[p] = relative_error(float(est[-1]), float(truth[p][-1]))
        if np.any(truth[p] == 0.0):
            notes.append(f"{p}: the truth is 0, so relative bands and the relative error "
                         f"are undefined")
        for b in bands:
            settling[b][p] = relative_settling_time(t, est, truth[p], b)

    if result.scenario.sensing.active:
        notes.append("tracking errors are of the true state; the controller saw it with "
                     "[sensing] noise")
    lo, hi, ratio = _eigenvalue_ratio(excitation_eigenvalues(t, result.X, win))
    low = ratio < threshold
    if low and warn:
        warnings.warn(_excitation_message(result.controller, win, ratio, threshold),
                      LowExcitationWarning, stacklevel=2)
    return RunMetrics(
        controller=result.controller, scenario=result.scenario.name, window=win,
        bands=bands, excitation_threshold=threshold,
        tracking_rms=dict(zip(_STATE_KEYS, map(float, tracking_rms), strict=True)),
        tracking_max=dict(zip(_STATE_KEYS, map(float, tracking_max), strict=True)),
        control_rms=dict(zip(_INPUT_KEYS, map(float, control_rms), strict=True)),
        control_peak=dict(zip(_INPUT_KEYS, map(float, control_peak), strict=True)),
        chattering=dict(zip(INPUT_NAMES, map(float, tv), strict=True)),
        settling_time=settling, final_error=final_error, final_relative_error=final_rel,
        excitation_min=lo, excitation_max=hi, excitation_ratio=ratio, low_excitation=low,
        notes=tuple(notes))


def _excitation_message(controller: str, window: tuple[float, float], ratio: float,
                        threshold: float) -> str:
    return (f"{controller}: the state excites the parameters poorly on the window "
            f"[{window[0]:g}, {window[1]:g}] (lambda_min / lambda_max of its Gram matrix "
            f"= {ratio:.3g} < {threshold:g}); estimates may not converge in every direction "
            f"(use a window covering whole periods of the reference)")


# ------------------------------------------------------------- rate tracking

__all__ += ["RateTracking", "rate_tracking_error", "correlation_delay"]

# Correlation peaks within this fraction of the largest are taken as the same peak
# repeated (a periodic signal's period multiples), and the one nearest zero lag wins.
_ALIAS_TOLERANCE = 1e-2


@dataclass(frozen=True)
class RateTracking:
    """How a rate estimate follows a time-varying true rate (:func:`rate_tracking_error`).

    Attributes
    ----------
    rms : float
        RMS of ``estimate - truth`` over the window (:func:`rms`).
    peak : float
        Largest ``|estimate - truth|`` over the window (:func:`peak`).
    delay : float or None
        Delay of the estimate behind the truth (:func:`correlation_delay`), in units
        of ``t``; positive when the estimate lags. ``None`` when either signal is
        constant on the window.
    window : tuple of float
        The window ``(t_start, t_end)`` used.
    """

    rms: float
    peak: float
    delay: float | None
    window: tuple[float, float]

    def to_dict(self) -> dict:
        """JSON-ready form (``None`` for a missing delay).

        Returns
        -------
        dict
            Keys ``rms``, ``peak``, ``delay``, ``window``.
        """
        return {"rms": self.rms, "peak": self.peak, "delay": self.delay,
                "window": list(self.window)}


def correlation_delay(t: object, estimate: object, truth: object,
                      window: tuple[float, float] | None = None) -> float | None:
    """Delay of ``estimate`` behind ``truth``: the peak of their cross-correlation.

    Both signals are taken on the window (:func:`rms`'s convention), resampled
    linearly onto a uniform grid of as many points (exact when the record is
    uniform and the window edges are samples). For each lag ``k`` up to a quarter
    of the window, the truth's middle half (``truth[n]``, ``n`` in ``[K, n - K)``)
    is correlated with the estimate's samples ``k`` later, both with their means
    over those samples removed: the Pearson correlation ``c(k)``. Every lag then
    sums as many terms, and a delayed copy ``truth(t - d)`` peaks exactly at ``d``
    (``c = 1``; the plain correlation of a finite record is biased towards zero
    lag). The largest ``c(k)``, refined by a parabola through the peak and its two
    neighbours, gives the delay. A periodic signal peaks once per period with
    (nearly) equal heights: peaks within 1 % of the largest count as one, and the
    one nearest zero lag is the delay, so a periodic signal's delay is found modulo
    its period, in about ``(-P/2, P/2]``. A first-order lag of time constant ``tau`` gives
    ``atan(w tau) / w`` on a sine of angular frequency ``w`` (``tau`` when slow) and
    about ``tau ln 2`` (the median of its impulse response) on a step. A ramp has
    no measurable delay this way: delayed, it differs from itself by a constant,
    which the mean removal takes out.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times.
    estimate, truth : array_like, shape (n,)
        The two signals.
    window : (t_start, t_end), optional
        Inside ``[t[0], t[-1]]``; default the whole record.

    Returns
    -------
    float or None
        The delay in units of ``t`` (positive: the estimate lags); ``None`` when
        either signal is constant on the window.

    Raises
    ------
    ParameterError
        For bad times, signals (not 1-D) or window (naming the argument).

    Examples
    --------
    >>> t = np.arange(0.0, 50.0, 0.01)
    >>> round(correlation_delay(t, np.sin(t - 0.3), np.sin(t)), 3)
    0.3
    """
    tw, ew = _windowed(t, estimate, window, "estimate")
    _, vw = _windowed(t, truth, window, "truth")
    for name, y in (("estimate", ew), ("truth", vw)):
        if y.ndim != 1:
            raise ParameterError(name, f"expected a 1-D signal, got shape {y.shape}")
    grid = np.linspace(tw[0], tw[-1], tw.size)
    a = np.interp(grid, tw, ew)
    b = np.interp(grid, tw, vw)
    a, b = a - a.mean(), b - b.mean()
    lag = (grid.size - 1) // 4
    middle = b[lag:grid.size - lag] - b[lag:grid.size - lag].mean()
    if not (np.max(np.abs(a)) > 0.0 and np.max(np.abs(middle)) > 0.0):
        return None
    # Pearson correlation of the estimate's segment at each lag with the truth's middle
    # By FFT and running sums, O(n log n): the direct sums are O(n^2), minutes for a
    # record of 1e5 samples (issue 19); they agree to round-off.
    m, count = middle.size, a.size - middle.size + 1
    size = 1 << int(a.size + m - 1).bit_length()
    cov = np.fft.irfft(np.fft.rfft(a, size) * np.conj(np.fft.rfft(middle, size)),
                       size)[:count]  # [j] = sum_n a[n + j - lag] b[n]
    sums = np.concatenate([[0.0], np.cumsum(a)])
    squares = np.concatenate([[0.0], np.cumsum(a**2)])
    mean = (sums[m:] - sums[:count]) / m
    var = (squares[m:] - squares[:count]) - m * mean**2
    c = np.divide(cov, np.sqrt(np.abs(var)), out=np.zeros_like(cov),
                  where=var > 1e-12 * np.max(var))
    # a periodic signal peaks (all but) equally at each period: take the peak nearest 0
    inner = (c[1:-1] >= c[:-2]) & (c[1:-1] >= c[2:])
    peaks = np.concatenate([[c[0] > c[1]], inner, [c[-1] > c[-2]]])
    candidates = np.flatnonzero(peaks & (c >= c.max() - _ALIAS_TOLERANCE * abs(c.max())))
    if candidates.size == 0:
        candidates = np.array([int(np.argmax(c))])
    i = int(candidates[np.argmin(np.abs(candidates - lag))])
    shift = 0.0
    if 0 < i < c.size - 1:
        den = c[i - 1] - 2.0 * c[i] + c[i + 1]
        if den < 0.0:
            shift = 0.5 * (c[i - 1] - c[i + 1]) / den
    return float((i - lag + shift) * (grid[1] - grid[0]))


def rate_tracking_error(t: object, estimate: object, truth: object,
                        window: tuple[float, float] | None = None) -> RateTracking:
    """RMS, peak and delay of a rate estimate against the true (time-varying) rate.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times.
    estimate : array_like, shape (n,)
        The rate estimate (for example ``omega_z`` of an estimate history).
    truth : array_like, shape (n,)
        The true rate at each time.
    window : (t_start, t_end), optional
        Inside ``[t[0], t[-1]]``; default the whole record (pass one after the
        transient).

    Returns
    -------
    RateTracking
        ``rms`` and ``peak`` of ``estimate - truth`` and the :func:`correlation_delay`.

    Raises
    ------
    ParameterError
        For bad times, signals or window (naming the argument).

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 1001)
    >>> r = rate_tracking_error(t, np.full(1001, 1.5), np.ones(1001))
    >>> r.rms, r.peak, r.delay
    (0.5, 0.5, None)
    """
    tt = _time(t)
    est = _signal(tt, estimate, "estimate")
    tru = _signal(tt, truth, "truth")
    for name, y in (("estimate", est), ("truth", tru)):
        _require_1d(tt, y, name)
    win = _window(tt, window)
    e = est - tru
    return RateTracking(rms=float(rms(tt, e, win)), peak=float(peak(tt, e, win)),
                        delay=correlation_delay(tt, est, tru, win), window=win)

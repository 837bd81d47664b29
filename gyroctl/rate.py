"""The angular rate over time: the ``[rate]`` section and its realised profile.

The paper's plant turns at a constant rate ``Omega_z``. A gyroscope exists to measure
a rate that changes, so a scenario may give the rate as a profile in SI (rad/s, s)
around the base rate ``Omega_0 = [plant] omega_z``:

- ``constant``: ``Omega_z(t) = Omega_0`` (the default; the paper's case);
- ``step``: ``Omega_0``, then ``step_to`` from ``step_time`` on;
- ``ramp``: ``Omega_0`` until ``start``, rising at ``slope`` rad/s^2 until ``end``, then held;
- ``sine``: ``Omega_0 + amplitude * sin(2 pi frequency t)`` (``frequency`` in Hz);
- ``table``: a CSV file of time (s) and rate (rad/s), interpolated linearly and held
  beyond its ends (e.g. a recorded motion).

Only the plant knows the profile: the laws keep estimating a constant rate.

Everything is non-dimensionalised like the plant (:mod:`gyroctl.plant`): a rate
``Omega`` in rad/s is ``Omega / w0``, a time ``t`` in s is ``w0 t``. The realised
:class:`RateProfile` writes the change from the base rate as a piecewise-linear part
(one line ``a + b t`` per piece, the pieces split where the profile jumps or bends)
plus a sine; the simulation restarts its solver at every piece's boundary and every
engine evaluates the same pieces (``gyroctl.kernels.rate_offset``).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import _checks
from ._files import read_user_text
from .errors import HorizonError, ParameterError
from .kernels import rate_offset
from .schema import Range, key

__all__ = ["RATE_PROFILES", "RateSettings", "RateProfile", "rate_profile",
           "read_rate_table", "MAX_TABLE_ROWS", "MAX_TABLE_BYTES", "SAMPLES_PER_PERIOD",
           "model_rate_limit"]

#: The profiles ``[rate] profile`` may name.
RATE_PROFILES = ("constant", "step", "ramp", "sine", "table")
#: The keys each profile needs (the others must not be given).
_PROFILE_KEYS = {"constant": (), "step": ("step_to", "step_time"),
                 "ramp": ("slope", "start", "end"), "sine": ("amplitude", "frequency"),
                 "table": ("file",)}
_ALL_KEYS = ("step_to", "step_time", "slope", "start", "end", "amplitude", "frequency",
             "file")
#: Most rows a rate table may have (each row's piece is a solver restart).
MAX_TABLE_ROWS = 100_000
#: Largest rate table read, in bytes (8 MiB: the most rows at up to 80 characters
#: each). Only a regular file is read: never a device, a FIFO or a directory.
MAX_TABLE_BYTES = 8 * 2**20
# The model neglects the centrifugal terms Omega^2 x, Omega^2 y of the rotating frame:
# the rate must stay below this fraction of the lower natural frequency, so that they
# stay below 1 % of the stiffness.
_MAX_RATE_FRACTION = 0.1
#: Fewest samples per period of a sine rate, of the output grid and (a sampled
#: controller) of the controller's samples: half the Nyquist rate. At 2 (Nyquist) a
#: sine sampled at its zeros vanishes from the samples; at 4 its peaks and zeros are
#: in them. (Steps, ramps and tables need no such rule: the solver restarts at each
#: of their breaks, so their features are integrated exactly however short.)
SAMPLES_PER_PERIOD = 4


@dataclass(frozen=True)
class RateSettings:
    """The ``[rate]`` section: the angular rate over time (SI: rad/s, s, Hz).

    Parameters
    ----------
    profile : str
        One of :data:`RATE_PROFILES`; ``"constant"`` (default) keeps ``[plant] omega_z``.
    step_to : float, optional
        ``step``: the rate (rad/s) from ``step_time`` on.
    step_time : float, optional
        ``step``: when the rate steps (s), ``>= 0``.
    slope : float, optional
        ``ramp``: the rate of change (rad/s^2) between ``start`` and ``end``.
    start, end : float, optional
        ``ramp``: when the ramp starts and ends (s), ``0 <= start < end``.
    amplitude : float, optional
        ``sine``: the amplitude (rad/s), ``>= 0``.
    frequency : float, optional
        ``sine``: the frequency (Hz), ``> 0``.
    file : str, optional
        ``table``: a CSV of time (s) and rate (rad/s) rows, times strictly
        increasing; a first row that is not numbers is a header; at most 100,000
        rows, a regular file of at most 8 MiB. A relative path is
        relative to the configuration file that names it (to the working directory
        where no file names it, as in :func:`~gyroctl.config.scenario_from_dict`); it
        is kept as an absolute path, so a written scenario
        (:func:`~gyroctl.config.scenario_to_toml`, ``<law>_scenario.toml``) names
        the same file from any directory.
    table : tuple, optional
        ``table``: the rows ``((t, rate), ...)`` as read from ``file`` (filled in
        from ``file`` when not given; not a key of the file).
    """

    # Each key of [rate], declared once (gyroctl.schema.key); ``table`` is not a key.
    profile: str = key("constant")
    step_to: float | None = key(None, unit="rad/s", range=Range(
        -1e9, 1e9, "an angular rate in rad/s (and |Omega_z| / w0 at most 0.1 of the lower "
        "natural frequency)"))
    step_time: float | None = key(None, unit="s", range=Range(
        0.0, 1e4, "a time in s (w0 t in the model's time units)"))
    slope: float | None = key(None, unit="rad/s^2", range=Range(
        -1e12, 1e12, "an angular acceleration in rad/s^2"))
    start: float | None = key(None, unit="s", range=Range(0.0, 1e4, "a time in s"))
    end: float | None = key(None, unit="s", range=Range(0.0, 1e4, "a time in s, after start",
                                                         low_open=True))
    amplitude: float | None = key(None, unit="rad/s", range=Range(
        0.0, 1e9, "an angular rate in rad/s (the sine's peak, with omega_z, at most 0.1 of "
        "the lower natural frequency times w0)"))
    frequency: float | None = key(None, unit="Hz", range=Range(
        0.0, 1e9, "in Hz; each period must span at least 4 output intervals and, sampled, 4 "
        "sample times", low_open=True))
    file: str | None = key(None)
    table: tuple | None = None

    def __post_init__(self) -> None:
        _checks.one_of("rate.profile", self.profile, RATE_PROFILES, quoted=True)
        needed = _PROFILE_KEYS[self.profile]
        for name in _ALL_KEYS:
            value = getattr(self, name)
            if name in needed and value is None:
                raise ParameterError(f"rate.{name}", f"profile {self.profile!r} needs it "
                                     f"(it needs {', '.join(needed)})")
            if name not in needed and value is not None:
                raise ParameterError(f"rate.{name}", f"not a key of profile "
                                     f"{self.profile!r}" + (f" (it takes {', '.join(needed)})"
                                                            if needed else " (it takes none)"))
        _checks.coerce(self, "rate.", {
            "step_to": _checks.finite, "step_time": _checks.nonnegative,
            "slope": _checks.finite, "start": _checks.nonnegative, "end": _checks.positive,
            "amplitude": _checks.nonnegative, "frequency": _checks.positive}, optional=True)
        if self.profile == "ramp" and not self.start < self.end:
            raise ParameterError("rate.end", f"the ramp must end after it starts, got start "
                                 f"= {self.start:g} s, end = {self.end:g} s")
        if self.profile == "table":
            if not isinstance(self.file, str) or not self.file:
                raise ParameterError("rate.file", f"expected a file name, got "
                                     f"{_checks.show(self.file)}")
            object.__setattr__(self, "file", _absolute(self.file))
            rows = read_rate_table(self.file) if self.table is None else self.table
            object.__setattr__(self, "table", _table_rows(rows))
        elif self.table is not None:
            raise ParameterError("rate.table", "only profile 'table' has a table")

    @property
    def varies(self) -> bool:
        """Whether the rate changes over time (any profile but ``constant``)."""
        return self.profile != "constant"


def _absolute(file: str) -> str:
    """``file`` as an absolute path (against the working directory if relative)."""
    try:
        return str(Path(file).absolute())
    except (OSError, ValueError):  # no working directory: read_rate_table reports it
        return file


def _table_rows(rows) -> tuple:
    try:
        arr = np.array(rows, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError("rate.file", "expected rows of two numbers (time in s, rate "
                             "in rad/s)") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ParameterError("rate.file", f"expected rows of two numbers (time in s, rate "
                             f"in rad/s), got shape {arr.shape}")
    if arr.shape[0] < 2:
        raise ParameterError("rate.file", f"expected at least 2 rows, got {arr.shape[0]}")
    if arr.shape[0] > MAX_TABLE_ROWS:
        raise ParameterError("rate.file", f"{arr.shape[0]} rows; at most {MAX_TABLE_ROWS} "
                             "(each row's piece restarts the solver)")
    if not np.all(np.isfinite(arr)) or np.max(np.abs(arr)) > _checks.MAX_MAGNITUDE:
        raise ParameterError("rate.file", "every time and rate must be a finite number")
    if arr[0, 0] < 0.0:
        raise ParameterError("rate.file", f"times must be >= 0 s, the first is {arr[0, 0]:g}")
    bad = np.flatnonzero(np.diff(arr[:, 0]) <= 0.0)
    if bad.size:
        raise ParameterError("rate.file", f"times must increase strictly; row {bad[0] + 2} "
                             f"(t = {arr[bad[0] + 1, 0]:g} s) does not")
    return tuple(map(tuple, arr.tolist()))


def read_rate_table(path: str | Path) -> tuple:
    """The rows ``((t, rate), ...)`` of a rate CSV (time in s, rate in rad/s).

    Parameters
    ----------
    path : path
        The CSV file: two columns, a first row that is not numbers is a header; a
        regular file of at most :data:`MAX_TABLE_BYTES` (8 MiB).

    Returns
    -------
    tuple of (float, float)

    Raises
    ------
    ParameterError
        Naming ``rate.file`` for an unreadable file or a malformed row.
    """
    path = Path(path)
    text = read_user_text("rate.file", path, MAX_TABLE_BYTES)
    rows = []
    for i, row in enumerate(csv.reader(text.splitlines())):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 2:
            raise ParameterError("rate.file", f"{path}, line {i + 1}: expected 2 columns "
                                 f"(time in s, rate in rad/s), got {len(row)}")
        try:
            rows.append((float(row[0]), float(row[1])))
        except ValueError:
            if rows or i > 0:
                raise ParameterError("rate.file", f"{path}, line {i + 1}: not numbers: "
                                     f"{_checks.show(','.join(row))}") from None
    return tuple(rows)


@dataclass(frozen=True, eq=False)
class RateProfile:
    """A realised rate profile, non-dimensional: ``Omega_z(t) = base + offset(t)``.

    The offset is ``a[i] + b[i] t`` on piece ``i`` (``breaks[i-1] <= t < breaks[i]``),
    plus ``amplitude sin(omega t)``.

    Attributes
    ----------
    base : float
        ``Omega_0 / w0``.
    breaks : ndarray, shape (n - 1,)
        Where the pieces meet (non-dimensional time).
    a, b : ndarray, shape (n,)
        Each piece's line.
    amplitude, omega : float
        The sine (non-dimensional amplitude and angular frequency).
    """

    base: float
    breaks: np.ndarray
    a: np.ndarray
    b: np.ndarray
    amplitude: float = 0.0
    omega: float = 0.0

    @property
    def varies(self) -> bool:
        """Whether the rate changes over time."""
        return bool(np.any(self.a != 0.0) or np.any(self.b != 0.0)) or self.amplitude != 0.0

    def index(self, t: float) -> int:
        """The piece that contains ``t`` (the later one at a break).

        Parameters
        ----------
        t : float
            Non-dimensional time.

        Returns
        -------
        int
        """
        return int(self._pieces(t))

    def _pieces(self, t) -> np.ndarray:
        # The one rule: piece i holds breaks[i-1] <= t < breaks[i] (the later at a break).
        return np.searchsorted(self.breaks, t, side="right")

    def coefficients(self, index: int) -> np.ndarray:
        """``[a, b, amplitude, omega]`` of piece ``index``: what the kernels read.

        Parameters
        ----------
        index : int
            The piece.

        Returns
        -------
        ndarray, shape (4,)
        """
        return np.array([self.a[index], self.b[index], self.amplitude, self.omega])

    def offset(self, t) -> np.ndarray:
        """``Omega_z(t) - base`` at times ``t`` (non-dimensional).

        Parameters
        ----------
        t : array_like
            Non-dimensional times.

        Returns
        -------
        ndarray
        """
        t = np.asarray(t, dtype=float)
        k = self._pieces(t)
        return rate_offset.python(t, self.a[k], self.b[k], self.amplitude, self.omega)

    def values(self, t) -> np.ndarray:
        """``Omega_z(t)`` (non-dimensional) at times ``t``.

        Parameters
        ----------
        t : array_like
            Non-dimensional times.

        Returns
        -------
        ndarray
        """
        return self.base + self.offset(t)

    def extremes(self, t_final: float) -> tuple[float, float]:
        """The smallest and largest ``Omega_z`` on ``[0, t_final]``.

        Parameters
        ----------
        t_final : float
            Horizon (non-dimensional).

        Returns
        -------
        (float, float)
        """
        knots = np.concatenate([[0.0], self.breaks[self.breaks < t_final], [t_final]])
        ends = np.concatenate([knots, np.nextafter(knots, -np.inf)[1:]])
        k = self._pieces(ends)
        lines = self.base + self.a[k] + self.b[k] * ends
        return float(lines.min() - self.amplitude), float(lines.max() + self.amplitude)

    def boundaries(self, t_final: float) -> np.ndarray:
        """The breaks inside ``(0, t_final)``: where the solver restarts.

        Parameters
        ----------
        t_final : float
            Horizon (non-dimensional).

        Returns
        -------
        ndarray
        """
        return self.breaks[(self.breaks > 0.0) & (self.breaks < t_final)]


def rate_profile(settings: RateSettings, omega_z: float, w0: float) -> RateProfile:
    """Realise ``settings`` around the base rate ``omega_z`` (rad/s) with scale ``w0``.

    Parameters
    ----------
    settings : RateSettings
        The ``[rate]`` section.
    omega_z : float
        The base rate ``[plant] omega_z`` (rad/s).
    w0 : float
        The scaling frequency (rad/s): rates are divided by it, times multiplied.

    Returns
    -------
    RateProfile

    Examples
    --------
    >>> p = rate_profile(RateSettings("step", step_to=150.0, step_time=0.01), 100.0, 1000.0)
    >>> p.values([0.0, 9.9, 10.0]).round(3).tolist()
    [0.1, 0.1, 0.15]
    """
    _checks.instance("settings", settings, RateSettings)
    base = float(omega_z) / w0
    zero = np.zeros(1)
    if settings.profile in ("constant", "sine"):
        breaks, a, b = np.zeros(0), zero, zero
    elif settings.profile == "step":
        breaks = np.array([settings.step_time * w0])
        a, b = np.array([0.0, (settings.step_to - omega_z) / w0]), np.zeros(2)
    elif settings.profile == "ramp":
        t0, t1 = settings.start * w0, settings.end * w0
        slope = settings.slope / w0**2  # rad/s^2 -> per non-dimensional time squared
        breaks = np.array([t0, t1])
        a = np.array([0.0, -slope * t0, slope * (t1 - t0)])
        b = np.array([0.0, slope, 0.0])
    else:  # table: lines between its rows, held beyond its ends
        rows = np.array(settings.table, dtype=float)
        tk, vk = rows[:, 0] * w0, rows[:, 1] / w0 - base
        slopes = np.diff(vk) / np.diff(tk)
        breaks = tk
        a = np.concatenate([[vk[0]], vk[:-1] - slopes * tk[:-1], [vk[-1]]])
        b = np.concatenate([[0.0], slopes, [0.0]])
    amplitude = 0.0 if settings.amplitude is None else settings.amplitude / w0
    omega = 0.0 if settings.frequency is None else 2.0 * math.pi * settings.frequency / w0
    for arr in (breaks, a, b):
        arr.setflags(write=False)
    return RateProfile(base=base, breaks=breaks, a=a, b=b, amplitude=amplitude, omega=omega)


def model_rate_limit(wx2: float, wy2: float) -> float:
    """The largest ``|Omega_z| / w0`` under which the plant's model holds.

    The model neglects the centrifugal terms ``Omega_z^2 x, Omega_z^2 y`` of the
    rotating frame: they stay below 1 % of the stiffness while ``|Omega_z|`` is at
    most ``0.1 sqrt(min(wx2, wy2))`` (the rule ``check_rate`` applies).

    Parameters
    ----------
    wx2, wy2 : float
        The nominal plant's scaled stiffnesses, ``> 0``.

    Returns
    -------
    float
        The limit, non-dimensional (times ``w0`` for rad/s).

    Examples
    --------
    >>> round(model_rate_limit(355.3, 532.9), 3)  # 0.1 sqrt(355.3)
    1.885
    """
    return _MAX_RATE_FRACTION * math.sqrt(min(_checks.positive("wx2", wx2),
                                               _checks.positive("wy2", wy2)))


def check_rate(profile: RateProfile, settings: RateSettings, wx2: float, wy2: float,
               t_final: float) -> None:
    """Refuse a profile under which the plant's model is not valid.

    The model neglects the centrifugal terms ``Omega_z^2 x, Omega_z^2 y`` of the
    rotating frame, which is valid while ``|Omega_z|`` stays well below the natural
    frequencies: at most ``0.1 sqrt(min(wx2, wy2))`` (the neglected terms below 1 % of
    the stiffness).

    Parameters
    ----------
    profile : RateProfile
        The realised profile.
    settings : RateSettings
        Its section (for the key the message names).
    wx2, wy2 : float
        The nominal plant's scaled stiffnesses.
    t_final : float
        Horizon (non-dimensional).

    Raises
    ------
    ParameterError
        Naming the key of the profile that takes the rate too far.
    """
    if not settings.varies:
        return
    low, high = profile.extremes(t_final)
    limit = model_rate_limit(wx2, wy2)
    largest = max(abs(low), abs(high))
    if largest > limit:
        key = {"step": "step_to", "ramp": "slope", "sine": "amplitude",
               "table": "file"}[settings.profile]
        raise HorizonError(f"rate.{key}", f"the rate reaches |Omega_z| / w0 = "
                             f"{largest:.4g} within the horizon, beyond 0.1 "
                             f"sqrt(min(wx2, wy2)) = {limit:.4g}: the model neglects the "
                             "centrifugal terms Omega_z^2 x, Omega_z^2 y, which are then "
                             "no longer small against the stiffness")


def check_resolved(settings: RateSettings, profile: RateProfile, output_step: float,
                   sample_time: float) -> None:
    """Refuse a sine rate that the run cannot resolve.

    The sine's period ``w0 / frequency`` (time units) must span at least
    :data:`SAMPLES_PER_PERIOD` output intervals ``t_final / (n_points - 1)`` (else the
    record, and every metric computed from it, aliases the rate and its estimate)
    and, with a sampled controller, at least as many sample times (its frequency at
    most half the Nyquist rate ``1 / (2 sample_time)``: else the controller's samples
    alias it).

    Parameters
    ----------
    settings : RateSettings
        The ``[rate]`` section.
    profile : RateProfile
        Its realised profile.
    output_step : float
        ``t_final / (n_points - 1)`` (time units).
    sample_time : float
        ``[controller] sample_time`` (0: continuous control).

    Raises
    ------
    ParameterError
        Naming ``rate.frequency`` (a :class:`~gyroctl.errors.HorizonError` when the
        output grid, which the horizon sets, is the limit).
    """
    if settings.profile != "sine" or profile.omega == 0.0:
        return
    period = 2.0 * math.pi / profile.omega
    for step, what, error in ((sample_time, "controller.sample_time", ParameterError),
                              (output_step, "output intervals t_final / (n_points - 1)",
                               HorizonError)):
        if step > 0.0 and period < SAMPLES_PER_PERIOD * step:
            highest = settings.frequency * period / (SAMPLES_PER_PERIOD * step)
            raise error("rate.frequency", f"{settings.frequency:g} Hz has a period of "
                        f"{period:.3g} time units (w0 / frequency), shorter than "
                        f"{SAMPLES_PER_PERIOD} {what} of {step:.3g}: the run cannot "
                        f"resolve it; at most {highest:.3g} Hz with these settings")

"""Allan deviation of a rate estimate: angle random walk and bias instability.

The overlapping Allan deviation ``sigma(tau)`` (IEEE Std 952 / 1431) of a rate
sampled at a fixed rate, computed by ``allantools.oadev`` (``data_type="freq"``),
and its two read-offs:

* **Angle random walk** ``N``: on the ``-1/2`` slope of white rate noise,
  ``sigma(tau) = N / sqrt(tau)``, and ``N`` is ``sigma`` read at ``tau = 1 s``.
  gyroctl's runs last a few seconds (one non-dimensional time unit is ``1 / omega0``,
  1 ms for ``omega0 = 1000 rad/s``), so ``tau = 1 s`` may lie at or beyond the end
  of the computed range, where the estimate has few averages. ``N`` is therefore
  *fitted*: the line ``sigma = N / sqrt(tau)`` (slope fixed at ``-1/2``) through the
  taus of the ``-1/2`` region, and reported as that line's value at ``tau = 1 s``
  (which is ``N`` itself). The region is the longest run of consecutive taus whose
  segment slopes ``d log sigma / d log tau`` all lie within
  :data:`ARW_SLOPE_TOLERANCE` of ``-1/2`` (at least :data:`ARW_MIN_TAUS` taus; the
  run at the smaller taus on a tie); the fit averages ``log(sigma sqrt(tau))`` over
  it, each tau weighted by its number of averaging intervals ``n / m`` (the
  estimator's variance of ``log sigma`` is about ``1 / (3 n / m)``). Without such a
  region ``N`` is ``None``, with the reason.
* **Bias instability** ``B = sigma_min / 0.664`` (``0.664 = sqrt(2 ln 2 / pi)``, the
  flicker floor's factor), read at the flat of the curve, which only a flicker (1/f)
  noise source makes. :func:`bias_instability` is the one decision of what the
  minimum is (``gyroctl allan`` and ``gyroctl datasheet`` both use it): without a
  flicker source (:func:`flicker_source`) the curve has no flat and the minimum,
  interior or not, is only an upper bound; with one, a minimum at the largest tau
  (:attr:`AllanResult.minimum_at_end`: still falling, no flat yet) is an upper bound
  too.

Units: the rate in rad/s and taus in seconds. A non-dimensional rate estimate
``Omega_hat`` sampled every ``dtau`` time units is ``Omega_hat * omega0`` rad/s
sampled at ``omega0 / dtau`` Hz.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from . import _checks
from .errors import ParameterError
from .information import _psd_weight, _trapezoid_weights, information_sum
from .sensing import DIGITAL_SAMPLE_TIME

__all__ = [
    "ARW_MIN_TAUS",
    "ARW_SLOPE_TOLERANCE",
    "BIAS_INSTABILITY_FACTOR",
    "DEFAULT_SAMPLE_TIME",
    "DEFAULT_TEMPERATURE",
    "MIN_SAMPLES",
    "AllanRecorder",
    "AllanResult",
    "BiasInstability",
    "FloorComparison",
    "allan_deviation",
    "bias_instability",
    "flicker_source",
    "physical_overrides",
    "physical_horizon",
    "arw_to_deg_per_sqrt_h",
    "rate_to_deg_per_h",
]

#: ``sqrt(2 ln 2 / pi) = 0.6643``: ``sigma`` of a flicker (bias instability) floor
#: ``B`` is ``0.664 B`` (IEEE Std 952, annex C).
BIAS_INSTABILITY_FACTOR = math.sqrt(2.0 * math.log(2.0) / math.pi)

#: Largest ``|slope + 1/2|`` of a segment of the ``-1/2`` (angle random walk) region.
#: The overlapping estimator's relative error at ``n / m`` averaging intervals is about
#: ``1 / sqrt(3 n / m)``, so a segment's slope between octaves scatters by about
#: ``0.1`` at ``n / m = 100``; ``0.2`` accepts white noise there, and rejects the
#: flicker floor (slope 0), rate random walk (``+1/2``) and quantisation (``-1``).
ARW_SLOPE_TOLERANCE = 0.2

#: Fewest consecutive taus (two segments) that make a ``-1/2`` region.
ARW_MIN_TAUS = 3

#: Fewest samples accepted: octave taus up to ``n / 4`` then give at least 3 taus.
MIN_SAMPLES = 16

# The longest averaging time of the keyword tau lists, in samples: n / 4 (Stable32's
# stop ratio for the overlapping ADEV), beyond which sigma has under 3 degrees of
# freedom.
_STOP_RATIO = 4
_DEG = 180.0 / math.pi


def arw_to_deg_per_sqrt_h(n_rad_per_sqrt_s: float) -> float:
    """Angle random walk in deg/sqrt(h) from rad/sqrt(s): times ``(180 / pi) * 60``.

    Parameters
    ----------
    n_rad_per_sqrt_s : float
        ``N`` in rad/sqrt(s).

    Returns
    -------
    float
        ``N`` in deg/sqrt(h) (``sqrt(3600 s) = 60 sqrt(s)``).

    Examples
    --------
    >>> round(arw_to_deg_per_sqrt_h(1e-3), 6)
    3.437747
    """
    return _checks.finite("n_rad_per_sqrt_s", n_rad_per_sqrt_s) * _DEG * 60.0


def rate_to_deg_per_h(rate_rad_s: float) -> float:
    """A rate (or bias instability) in deg/h from rad/s: times ``(180 / pi) * 3600``.

    Parameters
    ----------
    rate_rad_s : float
        The rate in rad/s.

    Returns
    -------
    float
        The rate in deg/h.

    Examples
    --------
    >>> round(rate_to_deg_per_h(1e-5), 6)
    2.062648
    """
    return _checks.finite("rate_rad_s", rate_rad_s) * _DEG * 3600.0


@dataclass(frozen=True, eq=False)
class AllanResult:
    """The Allan deviation of a rate record and its read-offs (see :mod:`gyroctl.allan`).

    Attributes
    ----------
    tau_s : ndarray
        Averaging times, in s (increasing).
    adev_rad_s : ndarray
        Overlapping Allan deviation at each tau, in rad/s.
    n_samples : int
        Length of the rate record.
    sample_rate_hz : float
        Its sample rate, in Hz.
    arw_rad_per_sqrt_s : float or None
        Angle random walk ``N`` (the fitted ``-1/2`` line at ``tau = 1 s``), in
        rad/sqrt(s); ``None`` without a ``-1/2`` region.
    arw_tau_range_s : tuple of float or None
        ``(tau_first, tau_last)`` of the ``-1/2`` region the fit used, in s.
    arw_reason : str or None
        Why ``N`` is ``None`` (``None`` when it is not).
    bias_instability_rad_s : float
        ``B = sigma_min / 0.664``, in rad/s; an upper bound when ``minimum_at_end``.
    tau_at_minimum_s : float
        The tau of ``sigma_min``, in s.
    minimum_at_end : bool
        ``sigma`` is smallest at the largest tau: still falling, no flat region yet.
    """

    tau_s: np.ndarray
    adev_rad_s: np.ndarray
    n_samples: int
    sample_rate_hz: float
    arw_rad_per_sqrt_s: float | None
    arw_tau_range_s: tuple[float, float] | None
    arw_reason: str | None
    bias_instability_rad_s: float
    tau_at_minimum_s: float
    minimum_at_end: bool

    @property
    def tau_1s_measured(self) -> bool:
        """Whether ``tau = 1 s`` lies inside the computed taus ``[tau_s[0], tau_s[-1]]``."""
        return bool(self.tau_s[0] <= 1.0 <= self.tau_s[-1])

    @property
    def arw_extrapolated(self) -> bool | None:
        """Whether ``tau = 1 s`` lies outside the fitted region (``None`` without ``N``).

        Then ``N`` is the ``-1/2`` line extended to 1 s, not a value read on the curve.
        """
        if self.arw_tau_range_s is None:
            return None
        lo, hi = self.arw_tau_range_s
        return not lo <= 1.0 <= hi

    @property
    def arw_deg_per_sqrt_h(self) -> float | None:
        """``N`` in deg/sqrt(h) (``None`` without a ``-1/2`` region)."""
        if self.arw_rad_per_sqrt_s is None:
            return None
        return arw_to_deg_per_sqrt_h(self.arw_rad_per_sqrt_s)

    @property
    def bias_instability_deg_per_h(self) -> float:
        """``B`` in deg/h."""
        return rate_to_deg_per_h(self.bias_instability_rad_s)

    def to_dict(self) -> dict:
        """JSON-ready form: lists and plain numbers, ``None`` for what is missing.

        Returns
        -------
        dict
            Keys ``tau_s``, ``adev_rad_s``, ``arw_deg_per_sqrt_h``,
            ``bias_instability_deg_per_h``, then ``arw_rad_per_sqrt_s``,
            ``arw_tau_range_s``, ``arw_extrapolated``, ``arw_reason``,
            ``tau_1s_measured``, ``bias_instability_rad_s``, ``tau_at_minimum_s``,
            ``minimum_at_end``, ``n_samples``, ``sample_rate_hz``.
        """
        rng = self.arw_tau_range_s
        return {
            "tau_s": [float(v) for v in self.tau_s],
            "adev_rad_s": [float(v) for v in self.adev_rad_s],
            "arw_deg_per_sqrt_h": self.arw_deg_per_sqrt_h,
            "bias_instability_deg_per_h": self.bias_instability_deg_per_h,
            "arw_rad_per_sqrt_s": self.arw_rad_per_sqrt_s,
            "arw_tau_range_s": None if rng is None else [float(rng[0]), float(rng[1])],
            "arw_extrapolated": self.arw_extrapolated,
            "arw_reason": self.arw_reason,
            "tau_1s_measured": self.tau_1s_measured,
            "bias_instability_rad_s": self.bias_instability_rad_s,
            "tau_at_minimum_s": self.tau_at_minimum_s,
            "minimum_at_end": self.minimum_at_end,
            "n_samples": self.n_samples,
            "sample_rate_hz": self.sample_rate_hz,
        }

    def to_json(self, *, indent: int | None = 2) -> str:
        """:meth:`to_dict` as strict JSON text.

        Parameters
        ----------
        indent : int or None
            As for :func:`json.dumps`.

        Returns
        -------
        str
        """
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)


def _rate(rate: object) -> np.ndarray:
    arr = _checks.array("rate", rate)
    if arr.ndim != 1:
        raise ParameterError("rate", f"expected a 1-D array of rate samples, got shape "
                             f"{arr.shape}")
    if arr.size < MIN_SAMPLES:
        raise ParameterError("rate", f"expected at least {MIN_SAMPLES} samples (for a "
                             f"few averaging times), got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError("rate", "entries must be finite")
    return arr


def _averaging_factors(n: int, taus: object, rate_hz: float) -> np.ndarray:
    """The averaging factors ``m`` (tau = m / rate): a keyword's list or the given taus."""
    m_max = n // _STOP_RATIO
    if isinstance(taus, str):
        if taus == "octave":
            m = 2.0 ** np.arange(int(math.log2(m_max)) + 1)
        elif taus == "decade":
            m = np.array([k * 10.0**e for e in range(int(math.log10(m_max)) + 1)
                          for k in (1, 2, 4)])
        elif taus == "all":
            m = np.arange(1.0, m_max + 1)
        else:
            raise ParameterError("taus", f'expected "octave", "decade", "all" or an array '
                                 f"of averaging times in s, got {taus!r}")
        return np.unique(m[m <= m_max])
    arr = _checks.array("taus", taus, ndim=1, finite_entries=True)
    if arr.size == 0 or np.any(arr <= 0.0):
        raise ParameterError("taus", "expected positive averaging times in s")
    m = np.unique(np.round(arr * rate_hz))
    bad = (m < 1) | (2 * m > n)
    if np.any(bad):
        raise ParameterError("taus", f"averaging times must lie in [1/rate, n/(2 rate)] = "
                             f"[{1 / rate_hz:g}, {n / (2 * rate_hz):g}] s")
    return m


def _arw_fit(tau: np.ndarray, adev: np.ndarray, n: int, rate_hz: float
             ) -> tuple[float | None, tuple[float, float] | None, str | None]:
    """``N`` fitted on the ``-1/2`` region (see the module docstring), its range, or why not."""
    if np.any(adev <= 0.0):
        return None, None, "the Allan deviation vanishes at some tau (a constant rate)"
    slopes = np.diff(np.log(adev)) / np.diff(np.log(tau))
    ok = np.abs(slopes + 0.5) <= ARW_SLOPE_TOLERANCE
    best: tuple[int, int] | None = None  # segments [i, j)
    i = 0
    while i < ok.size:
        if ok[i]:
            j = i
            while j < ok.size and ok[j]:
                j += 1
            if best is None or j - i > best[1] - best[0]:
                best = (i, j)
            i = j
        else:
            i += 1
    if best is None or best[1] - best[0] + 1 < ARW_MIN_TAUS:
        return None, None, (f"no -1/2 slope region: fewer than {ARW_MIN_TAUS} consecutive "
                            f"taus with segment slopes within {ARW_SLOPE_TOLERANCE} of -1/2")
    sel = slice(best[0], best[1] + 1)
    weights = n / (tau[sel] * rate_hz)  # averaging intervals n / m
    log_n = np.sum(weights * (np.log(adev[sel]) + 0.5 * np.log(tau[sel]))) / np.sum(weights)
    return float(np.exp(log_n)), (float(tau[sel][0]), float(tau[sel][-1])), None


def allan_deviation(rate: object, sample_rate_hz: float, *, taus: object = "octave"
                    ) -> AllanResult:
    """Overlapping Allan deviation of a rate record, with ``N`` and ``B`` read off.

    Parameters
    ----------
    rate : array_like, shape (n,)
        The rate (estimate), in rad/s, sampled at a fixed rate after the transient;
        at least :data:`MIN_SAMPLES` finite samples.
    sample_rate_hz : float
        Samples per second, ``> 0``.
    taus : {"octave", "decade", "all"} or array_like
        Averaging times: a keyword's list of averaging factors ``m`` (``1, 2, 4, ...``;
        ``1, 2, 4, 10, 20, 40, ...``; every ``m``) up to ``n / 4`` samples, or averaging
        times in s, each rounded to a whole number of samples within ``[1, n / 2]``.

    Returns
    -------
    AllanResult
        ``sigma(tau)``, the angle random walk fitted on the ``-1/2`` region and the
        bias instability (see :mod:`gyroctl.allan` for how each is read).

    Raises
    ------
    ParameterError
        For a rate that is not a finite 1-D array of at least :data:`MIN_SAMPLES`
        samples, a non-positive sample rate, or bad taus (naming the argument).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> res = allan_deviation(1e-3 * rng.standard_normal(4096), 100.0)
    >>> round(res.arw_rad_per_sqrt_s / 1e-4, 1)  # s / sqrt(fs) = 1e-3 / 10
    1.0
    >>> res.minimum_at_end  # white noise: still falling at the largest tau
    True
    """
    import allantools  # deferred: allantools (0.3 s, with scipy.stats), for the deviation only

    data = _rate(rate)
    fs = _checks.positive("sample_rate_hz", sample_rate_hz)
    m = _averaging_factors(data.size, taus, fs)
    tau_out, adev, _, _ = allantools.oadev(data, rate=fs, data_type="freq", taus=m / fs)
    tau_out = np.asarray(tau_out, dtype=float)
    adev = np.asarray(adev, dtype=float)
    if tau_out.size < 2:
        raise ParameterError("taus", f"gives {tau_out.size} computable averaging time(s); "
                             "at least 2 are needed")
    n_arw, arw_range, reason = _arw_fit(tau_out, adev, data.size, fs)
    k = int(np.argmin(adev))
    return AllanResult(
        tau_s=tau_out, adev_rad_s=adev, n_samples=int(data.size), sample_rate_hz=fs,
        arw_rad_per_sqrt_s=n_arw, arw_tau_range_s=arw_range, arw_reason=reason,
        bias_instability_rad_s=float(adev[k] / BIAS_INSTABILITY_FACTOR),
        tau_at_minimum_s=float(tau_out[k]), minimum_at_end=k == tau_out.size - 1)


@dataclass(frozen=True)
class BiasInstability:
    """What an Allan curve's minimum says of the bias instability (:func:`bias_instability`).

    Attributes
    ----------
    deg_per_h : float or None
        ``B`` read at the flat of the curve, in deg/h; ``None`` without a flat.
    bound_deg_per_h : float
        ``sigma_min / 0.664`` in deg/h (``AllanResult.bias_instability_deg_per_h``):
        ``B`` itself at a flat, else only an upper bound of it.
    kind : str
        ``"flat"`` (``deg_per_h`` is ``B``) or ``"upper_bound"`` (the curve has no flat).
    reason : str or None
        Why the curve has no flat (``None`` at a flat).
    """

    deg_per_h: float | None
    bound_deg_per_h: float
    kind: str
    reason: str | None


def flicker_source(scenario) -> bool:
    """Whether ``scenario``'s noise has a flicker (1/f) source, the one that makes a flat.

    The thermomechanical force, the white disturbance and the pick-off densities are
    white, the held disturbance is white beyond its hold; only ``[sensing]
    flicker_corner > 0`` adds a 1/f part.

    Parameters
    ----------
    scenario : Scenario
        The scenario of the run.

    Returns
    -------
    bool

    Examples
    --------
    >>> from gyroctl import load_scenario
    >>> flicker_source(load_scenario("benchmark-identify"))
    False
    """
    return scenario.sensing.flicker_corner > 0.0


def bias_instability(result: AllanResult, flicker: bool | None = None) -> BiasInstability:
    """Whether the minimum of ``result`` is a bias instability (the one decision).

    With a flicker (1/f) source the bias instability is read at the flat of the curve:
    ``sigma_min / 0.664``, unless the minimum sits at the largest tau (the curve still
    falls: no flat within the run, an upper bound). Without one the curve has no flat
    at all (white noise falls as ``1 / sqrt(tau)``; an interior minimum is the scatter
    of the few averages at the large taus, or a rise of a random walk) and the minimum
    is only an upper bound.

    Parameters
    ----------
    result : AllanResult
        The Allan deviation.
    flicker : bool, optional
        Whether the record's noise has a flicker source (:func:`flicker_source` of the
        run's scenario). ``None``: unknown (a record from elsewhere), only the curve
        judges (an interior minimum is taken for a flat).

    Returns
    -------
    BiasInstability

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> res = allan_deviation(1e-3 * rng.standard_normal(4096), 100.0)
    >>> bi = bias_instability(res, flicker=False)
    >>> bi.kind, bi.deg_per_h is None
    ('upper_bound', True)
    """
    _checks.instance("result", result, AllanResult)
    bound = result.bias_instability_deg_per_h
    where = (f"at tau = {result.tau_at_minimum_s:.3g} s"
             + (", the largest" if result.minimum_at_end else ""))
    if flicker is False:
        return BiasInstability(None, bound, "upper_bound", (
            "no flicker (1/f) noise source ([sensing] flicker_corner = 0): the Allan curve "
            f"has no flat; its minimum, {bound:.3g} deg/h {where}, is only an upper bound"))
    if result.minimum_at_end:
        return BiasInstability(None, bound, "upper_bound", (
            "the Allan deviation still falls at its largest tau: no flat within the run "
            f"(to {result.tau_s[-1]:.3g} s; {bound:.3g} deg/h is only an upper bound)"))
    return BiasInstability(bound, bound, "flat", None)



# ------------------------------------------------- the physical limit on the Allan plot

#: The physical conditions (:func:`physical_overrides`: ``gyroctl allan``'s default and
#: ``gyroctl datasheet``'s conditions): the device at room temperature under its
#: thermomechanical force alone [K] ...
DEFAULT_TEMPERATURE = 300.0
#: ... run by the sampled controller at this sample time (time units; 1.5 us at w0 = 1000
#: rad/s, 667 kHz). Why this value: it is 20 % below the lowest limit that
#: ``examples/sample_time_study.py`` found for the adaptive and sliding laws on both
#: -identify presets (1.88 us), and the composite law runs at it since its sampled step
#: is exact (its prediction-error term diverged under forward Euler beyond about 0.9 us;
#: ``tests/test_composite.py``). A shorter step would buy nothing the noise can show and
#: cost in proportion: 2.7e8 samples per law to tau = 100 s already.
DEFAULT_SAMPLE_TIME = 0.0015
#: Longest averaging time the physical default reaches [s], and the ``--quick`` form's.
PHYSICAL_TAU_MAX_S, QUICK_TAU_MAX_S = 100.0, 1.0
#: Time units left out at the start of a physical run: it starts converged (on the
#: reference, with the ideal gain), so 1 s of gyroscope time (at w0 = 1000) is ample.
PHYSICAL_TRANSIENT = 1000.0
#: Output interval of the rate record (time units; 10 kHz at w0 = 1000 rad/s).
RECORD_DT = 0.1
#: Longest block of the least-squares baseline's estimates (time units) and fewest blocks.
LS_BLOCK, LS_MIN_BLOCKS = 1000.0, 16


def physical_overrides(scenario, *, temperature: float | None = None,
                       sample_time: float | None = None) -> dict:
    """The overrides that put ``scenario`` under the physical conditions (the one definition).

    ``gyroctl allan``'s default and :func:`gyroctl.studies.datasheet.datasheet_conditions`
    both apply them: the thermomechanical force at ``temperature`` (default: the
    scenario's, or :data:`DEFAULT_TEMPERATURE` at 0 K), the sampled controller at
    ``sample_time`` (default: the scenario's, or :data:`DEFAULT_SAMPLE_TIME` for a
    continuous one; the reason for that value is given there), no paper disturbance
    (``matched_std = unmatched_std = psd = 0``), no uncertainty (the nominal device), a
    constant rate (the base ``[plant] omega_z``); the pick-off noise stays as the
    configuration sets it, sampled at the controller's rate. The engine is the caller's.

    Parameters
    ----------
    scenario : Scenario
        The configured scenario.
    temperature : float, optional
        [K], ``>= 0``.
    sample_time : float, optional
        The controller's sample time (time units), ``> 0``.

    Returns
    -------
    dict
        For :meth:`Scenario.with_overrides`.

    Examples
    --------
    >>> from gyroctl import load_scenario
    >>> o = physical_overrides(load_scenario("benchmark-identify"))
    >>> o["controller"], o["disturbance"]["temperature"]
    ({'sample_time': 0.0015}, 300.0)
    """
    T = scenario.disturbance.temperature or DEFAULT_TEMPERATURE
    T = T if temperature is None else _checks.nonnegative("temperature", temperature)
    Ts = scenario.controller.sample_time or DEFAULT_SAMPLE_TIME
    if sample_time is not None:
        Ts = _checks.finite("sample_time", sample_time)
        DIGITAL_SAMPLE_TIME.check("sample_time", Ts)
    out = {"disturbance": {"matched_std": 0.0, "unmatched_std": 0.0, "psd": 0.0,
                           "temperature": T},
           "uncertainty": {"enabled": False}, "rate": {"profile": "constant"},
           "controller": {"sample_time": Ts}}
    if scenario.sensing.active:  # pick-off noise is sampled at the controller's rate
        out["sensing"] = {"sample_time": Ts}
    return out


def physical_horizon(w0: float, tau_max_s: float, transient: float = PHYSICAL_TRANSIENT
                     ) -> float:
    """The horizon (time units) whose record after ``transient`` reaches ``tau_max_s``.

    The overlapping ADEV is computed up to a quarter of the record (the stop ratio 4), so
    the record after the transient is ``4 tau_max`` seconds, ``4 tau_max w0`` time units,
    and 0.1 % more: the record's samples fall on the controller's (every 0.1005 time
    units at the default sample time), so its last tau would otherwise end a hair short.

    Parameters
    ----------
    w0 : float
        [rad/s].
    tau_max_s : float
        The longest averaging time [s].
    transient : float
        Time units left out at the start.

    Returns
    -------
    float

    Examples
    --------
    >>> physical_horizon(1000.0, 100.0)  # 400.4 s of record after 1 s
    401400.0
    """
    return round(_STOP_RATIO * 1.001 * _checks.positive("tau_max_s", tau_max_s) * w0, 6) \
        + transient


def record_taus(n: int, rate_hz: float) -> np.ndarray:
    """The octave taus up to a quarter of the record, and the quarter itself [s]."""
    m_max = n // _STOP_RATIO
    m = 2.0 ** np.arange(int(math.log2(m_max)) + 1)
    return np.unique(np.concatenate([m, [float(m_max)]])) / rate_hz


@dataclass(frozen=True)
class FloorComparison:
    """An estimator's ARW against the thermomechanical floor (:class:`AllanRecorder`).

    Attributes
    ----------
    arw_deg_per_sqrt_h : float or None
        The estimator's angle random walk (``None`` without one).
    floor : ThermalFloor or None
        The floor of the record (``None`` with ``floor_reason``).
    floor_reason : str or None
        Why there is no floor.
    how : str
        How the ARW was measured.
    """

    arw_deg_per_sqrt_h: float | None
    floor: object
    floor_reason: str | None
    how: str

    @property
    def floor_deg_per_sqrt_h(self) -> float | None:
        """The ARW floor [deg/sqrt(h)], or ``None`` (also for an unexcited ``Omega_z``,
        whose floor is infinite)."""
        if self.floor is None or not math.isfinite(self.floor.arw_floor_deg_per_sqrt_h):
            return None
        return self.floor.arw_floor_deg_per_sqrt_h

    @property
    def efficiency(self) -> float | None:
        """``(floor / ARW)^2``: 1 at the floor; ``None`` without either."""
        if self.floor_deg_per_sqrt_h is None or not self.arw_deg_per_sqrt_h:
            return None
        return (self.floor_deg_per_sqrt_h / self.arw_deg_per_sqrt_h) ** 2

    @property
    def efficiency_reason(self) -> str | None:
        """Why :attr:`efficiency` is ``None`` (``None`` when it is not)."""
        if self.floor is None:
            return self.floor_reason
        if self.floor_deg_per_sqrt_h is None:
            return "Omega_z is not excited on this record: no finite floor"
        if not self.arw_deg_per_sqrt_h:
            return "no ARW measured"
        return None

    def to_dict(self) -> dict:
        """``arw_floor_deg_per_sqrt_h``, ``arw_efficiency`` (with reasons) and the floor's
        fields (:meth:`ThermalFloor.to_dict`; ``None`` without a floor).

        Returns
        -------
        dict
        """
        floor = None if self.floor is None else self.floor.to_dict()
        return {"arw_floor_deg_per_sqrt_h": self.floor_deg_per_sqrt_h,
                "arw_floor_reason": self.floor_reason,
                "arw_efficiency": self.efficiency,
                "arw_efficiency_reason": self.efficiency_reason,
                "floor": floor, "arw_how": self.how}


class AllanRecorder:
    """Reduce a long run's output, chunk by chunk, to its Allan record, floor and baseline.

    Consumes ``(t, X, u, omega_hat)`` chunks in time order (a whole record is one chunk)
    and keeps, after ``transient``: the rate estimate (for :func:`allan_deviation`), the
    Fisher information of the state under the force of PSD matrix ``psd``
    (:func:`gyroctl.information.information_sum`, trapezoid across chunk edges) and the
    least-squares baseline's ``Omega_z`` estimate on consecutive blocks of ``block`` time
    units (:func:`gyroctl.baseline.least_squares_identify` on the same ``X`` and ``u``).
    Memory: the rate record and one block.

    Parameters
    ----------
    transient : float
        Time units left out at the start.
    w0 : float
        [rad/s].
    omega_true : float
        The (constant) true rate, non-dimensional.
    psd : ndarray, shape (2, 2), or None
        The force pair's PSD matrix (``None``: no floor, see ``floor_reason``).
    block : float or None
        The baseline's block length (time units); ``None``: no baseline.
    """

    def __init__(self, transient: float, w0: float, omega_true: float, psd, block):

        self.transient, self.w0, self.omega_true = transient, w0, omega_true
        self.W = None if psd is None else _psd_weight(psd)
        self.block = block
        self._rate: list[np.ndarray] = []
        self.F = np.zeros((7, 7))
        self._last: tuple | None = None  # the last kept sample (t, X), for the trapezoid
        self._first_t: float | None = None
        self._block_rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._block_n = 0
        self.ls_estimates: list[float] = []
        self.ls_failures: list[str] = []

    def consume(self, t: np.ndarray, X: np.ndarray, u: np.ndarray, omega_hat: np.ndarray
                ) -> None:
        """Take the next chunk (time order): times, states (4 columns), control, estimate.

        Parameters
        ----------
        t : ndarray, shape (n,)
            Output times (time units), increasing.
        X : ndarray, shape (n, >= 4)
            The plant's state at those times (its first four columns are used).
        u : ndarray, shape (n, 2)
            The control force.
        omega_hat : ndarray, shape (n,)
            The law's Omega_z estimate (non-dimensional).
        """

        keep = t >= self.transient - 1e-9
        if not keep.any():
            return
        t, X, u, om = t[keep], np.asarray(X)[keep, :4], u[keep], omega_hat[keep]
        self._rate.append(np.array(om, dtype=float))
        if self._first_t is None:
            self._first_t = float(t[0])
        if self.W is not None:
            tt, XX = (t, X) if self._last is None else (
                np.concatenate([[self._last[0]], t]), np.vstack([self._last[1], X]))
            self.F += information_sum(_trapezoid_weights(tt), XX, self.W)
        self._last = (float(t[-1]), X[-1].copy())
        self._last_t = float(t[-1])
        if self.block is not None:
            self._blocks(t, X, u)

    def _blocks(self, t, X, u) -> None:
        from .baseline import least_squares_identify  # deferred: scipy

        dt = float(t[1] - t[0]) if len(t) > 1 else RECORD_DT
        per = round(self.block / dt) + 1  # samples per block (its two ends included)
        a = 0
        while a < len(t):
            take = min(len(t) - a, per - self._block_n)
            self._block_rows.append((t[a:a + take], X[a:a + take], u[a:a + take]))
            self._block_n += take
            a += take
            if self._block_n == per:
                bt, bX, bu = (np.concatenate([r[i] for r in self._block_rows]) for i in
                              range(3))
                try:
                    est = least_squares_identify(bt, bX, bu)
                    self.ls_estimates.append(float(est.estimates["omega_z"]))
                except ParameterError as exc:
                    self.ls_failures.append(str(exc))
                self._block_rows, self._block_n = [], 0

    @property
    def duration(self) -> float:
        """Time units of the kept record."""
        return 0.0 if self._first_t is None else self._last_t - self._first_t

    def rate_rad_s(self) -> np.ndarray:
        """The kept rate estimate in rad/s."""
        return np.concatenate(self._rate) * self.w0

    def results(self, dt: float, *, floor_of) -> tuple[AllanResult, FloorComparison,
                                                          FloorComparison | None, float]:
        """The Allan deviation, the law's and the baseline's floor comparisons, the bias.

        Parameters
        ----------
        dt : float
            The record's interval (time units).
        floor_of : callable
            ``floor_of(F, duration)`` -> ``(ThermalFloor or None, reason or None)``.

        Returns
        -------
        (AllanResult, FloorComparison, FloorComparison or None, float)
            The last is the mean error of the estimate [rad/s].
        """
        rate = self.rate_rad_s()
        fs = self.w0 / dt
        res = allan_deviation(rate, fs, taus=record_taus(rate.size, fs))
        floor, reason = floor_of(self.F, self.duration)
        law = FloorComparison(res.arw_deg_per_sqrt_h, floor, reason,
                              "the -1/2 line of the Allan deviation at tau = 1 s")
        ls = None
        if self.block is not None:
            n = len(self.ls_estimates)
            arw = None
            if n >= 2:
                tau_b = self.block / self.w0
                spread = float(np.std(self.ls_estimates, ddof=1)) * self.w0  # rad/s
                arw = arw_to_deg_per_sqrt_h(spread * math.sqrt(tau_b))
            ls = FloorComparison(arw, floor, reason, (
                f"sigma(tau_b) sqrt(tau_b): the spread of {n} least-squares estimates on "
                f"consecutive blocks of tau_b = {self.block / self.w0:g} s (relative "
                f"standard error {1 / math.sqrt(2 * max(n - 1, 1)):.2g})"))
        bias = float(np.mean(rate - self.omega_true * self.w0))
        return res, law, ls, bias


def ls_block(window: float) -> float:
    """The baseline's block (time units): :data:`LS_BLOCK`, or shorter so that a record
    of ``window`` time units holds :data:`LS_MIN_BLOCKS` of them."""
    return min(LS_BLOCK, window / (LS_MIN_BLOCKS + 1))

"""Rate bandwidth of an estimator: sine-fit gains and phases, frequency response, -3 dB.

The analysis half of a rate-bandwidth study. A study drives the gyroscope with a
true rate ``Omega_z(t) = Omega_0 + A sin(2 pi f t)`` at several frequencies, and
for each run passes the true rate ``u`` and the estimate ``y`` after the transient
to :func:`sinusoid_response` (gain and phase at ``f``). :func:`frequency_response`
collects them into a :class:`control.FrequencyResponseData`, :func:`half_power_bandwidth`
reads its -3 dB frequency, and :func:`bandwidth_records` / :func:`bandwidth_rows` give
its JSON and tabular forms. The writers are in :mod:`gyroctl.report`:
:func:`gyroctl.report.figures.bode_figure` draws it and
:func:`gyroctl.report.operation.bandwidth_csv` writes its CSV.

Units: :func:`sinusoid_response` works in the units of ``t`` (``frequency`` in
cycles per unit of ``t``). Everything else is in Hz: a frequency of ``f`` cycles per
non-dimensional time unit is ``f * omega0`` Hz (one unit is ``1 / omega0`` s).

The bandwidth is where the gain has fallen to ``1 / sqrt(2)`` (-3.01 dB) of the gain
at the lowest measured frequency, which stands for the DC gain (1 for an unbiased
estimator): so the lowest frequency must lie well below the bandwidth (at a tenth of
it a first-order lag's gain is already within 0.5 % of its DC gain). Between two
measured frequencies the gain is interpolated linearly in ``(log f, dB)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from . import _checks
from .errors import ParameterError
from .metrics import _signal, _time, _window

__all__ = [
    "HALF_POWER",
    "Bandwidth",
    "SinusoidResponse",
    "half_power_bandwidth",
    "bandwidth_hz",
    "check_responses",
    "bandwidth_records",
    "bandwidth_rows",
    "frequency_response",
    "sinusoid_response",
]

#: The -3 dB gain ratio, ``1 / sqrt(2)``.
HALF_POWER = 1.0 / math.sqrt(2.0)


@dataclass(frozen=True)
class SinusoidResponse:
    """Gain and phase of an output ``y`` relative to a sine input ``u`` at one frequency.

    Attributes
    ----------
    frequency : float
        The frequency fitted, in cycles per unit of ``t``.
    gain : float
        ``|Y| / |U|``: ratio of the fitted amplitudes.
    phase_deg : float
        Phase of ``y`` relative to ``u``, in degrees, in ``(-180, 180]``; negative
        when ``y`` lags.
    input_amplitude, output_amplitude : float
        The fitted amplitudes ``|U|`` and ``|Y|``.
    input_residual, output_residual : float
        RMS of each fit's residual over its amplitude: 0 for a pure sine on a line;
        large for a nonlinear, noisy or unconverged response (``inf`` for a zero
        amplitude).
    """

    frequency: float
    gain: float
    phase_deg: float
    input_amplitude: float
    output_amplitude: float
    input_residual: float
    output_residual: float


def _fit(t: np.ndarray, v: np.ndarray, omega: float) -> tuple[float, float, float]:
    """Amplitude, phase (rad) and relative residual of ``v ~ c0 + c1 t + A sin(w t + p)``."""
    tc = t - 0.5 * (t[0] + t[-1])  # centred: a well-conditioned trend column
    A = np.column_stack([np.ones_like(tc), tc, np.sin(omega * t), np.cos(omega * t)])
    coef, *_ = np.linalg.lstsq(A, v, rcond=None)
    amp = math.hypot(coef[2], coef[3])
    res = float(np.sqrt(np.mean((v - A @ coef) ** 2)))
    rel = res / amp if amp > 0.0 else math.inf
    return amp, math.atan2(coef[3], coef[2]), rel


def sinusoid_response(t: object, y: object, u: object, frequency: float,
                      window: tuple[float, float] | None = None) -> SinusoidResponse:
    """Fit ``u`` and ``y`` to ``c0 + c1 t + a sin(2 pi f t) + b cos(2 pi f t)``.

    Least squares over the samples inside the window (edges included when they are
    samples; none is interpolated); the constant and the trend take
    the rate's offset and a slow drift of the estimate. The gain is ``|Y| / |U|``
    and the phase that of ``y`` minus that of ``u``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times.
    y : array_like, shape (n,)
        The output (the rate estimate).
    u : array_like, shape (n,)
        The input (the true rate), a sine at ``frequency`` (plus a constant).
    frequency : float
        ``f > 0``, in cycles per unit of ``t``.
    window : (t_start, t_end), optional
        The part of the record to fit (after the transient), at least one period
        long; default the whole record.

    Returns
    -------
    SinusoidResponse
        Gain, phase and the fits' relative residuals.

    Raises
    ------
    ParameterError
        For bad times, signals or window, a non-positive frequency, a window
        shorter than one period, or an input without a sine at ``frequency``.

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 1001)
    >>> r = sinusoid_response(t, 0.5 * np.sin(2 * np.pi * t - 0.3), np.sin(2 * np.pi * t), 1.0)
    >>> round(r.gain, 9), round(r.phase_deg, 6), r.output_residual < 1e-12
    (0.5, -17.188734, True)
    """
    f = _checks.positive("frequency", frequency)
    tt = _time(t)
    signals = {"y": _signal(tt, y, "y"), "u": _signal(tt, u, "u")}
    for name, v in signals.items():
        if v.ndim != 1:
            raise ParameterError(name, f"expected a 1-D signal, got shape {v.shape}")
    a, b = _window(tt, window)
    inside = (tt >= a) & (tt <= b)  # the samples themselves: no interpolated edges
    tw, yw, uw = tt[inside], signals["y"][inside], signals["u"][inside]
    if tw.size < 5:
        raise ParameterError("window", f"holds {tw.size} samples; the fit needs at least 5")
    if (tw[-1] - tw[0]) * f < 1.0:
        raise ParameterError("frequency", f"the record (or window) spans {tw[-1] - tw[0]:g}, "
                             f"less than one period 1/f = {1 / f:g}")
    omega = 2.0 * math.pi * f
    amp_u, phase_u, res_u = _fit(tw, uw, omega)
    amp_y, phase_y, res_y = _fit(tw, yw, omega)
    if not amp_u > 1e-12 * max(1.0, float(np.max(np.abs(uw)))):
        raise ParameterError("u", f"has no sine at frequency {f:g} (fitted amplitude "
                             f"{amp_u:g})")
    phase = math.degrees(phase_y - phase_u)
    phase = phase - 360.0 * math.ceil((phase - 180.0) / 360.0)  # into (-180, 180]
    return SinusoidResponse(frequency=f, gain=amp_y / amp_u, phase_deg=phase,
                            input_amplitude=amp_u, output_amplitude=amp_y,
                            input_residual=res_u, output_residual=res_y)


def _frequencies(frequencies_hz: object) -> np.ndarray:
    f = _checks.array("frequencies_hz", frequencies_hz, ndim=1, finite_entries=True)
    if f.size == 0 or np.any(f <= 0.0):
        raise ParameterError("frequencies_hz", "expected positive frequencies")
    if np.any(np.diff(f) <= 0.0):
        raise ParameterError("frequencies_hz", "must be strictly increasing")
    return f


def _gains(gains: object, n: int) -> np.ndarray:
    g = _checks.array("gains", gains, shape=(n,), finite_entries=True)
    if np.any(g < 0.0):
        raise ParameterError("gains", "must be >= 0")
    return g


def frequency_response(frequencies_hz: object, gains: object, phases_deg: object,
                       name: str | None = None):
    """Measured gains and phases as a :class:`control.FrequencyResponseData`.

    Parameters
    ----------
    frequencies_hz : array_like, shape (k,)
        Strictly increasing positive frequencies, in Hz.
    gains : array_like, shape (k,)
        Gains ``>= 0`` at those frequencies.
    phases_deg : array_like, shape (k,)
        Phases in degrees (negative: lag).
    name : str, optional
        The system's name (a law's name: the legend of
        :func:`gyroctl.report.figures.bode_figure`).

    Returns
    -------
    control.FrequencyResponseData
        Response ``gain * exp(1j * radians(phase))`` at ``omega = 2 pi f`` rad/s.

    Raises
    ------
    ParameterError
        For frequencies, gains or phases of the wrong shape or values.

    Examples
    --------
    >>> frd = frequency_response([1.0, 2.0], [1.0, 0.5], [0.0, -90.0], name="adaptive")
    >>> frd.omega / (2 * np.pi), frd.name
    (array([1., 2.]), 'adaptive')
    """
    # deferred: python-control loads scipy.signal (1.9 s)
    import control

    f = _frequencies(frequencies_hz)
    g = _gains(gains, f.size)
    p = _checks.array("phases_deg", phases_deg, shape=(f.size,), finite_entries=True)
    if name is not None:
        _checks.instance("name", name, str)
    return control.FrequencyResponseData(g * np.exp(1j * np.radians(p)), 2.0 * np.pi * f,
                                         name=name)


def _measured(response: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frequencies (Hz), gains and unwrapped phases (deg) of an FRD or of arrays."""
    # deferred: python-control loads scipy.signal (1.9 s)
    import control

    if isinstance(response, control.FrequencyResponseData):
        if response.ninputs != 1 or response.noutputs != 1:
            raise ParameterError("response", "expected a single-input single-output response")
        data = np.asarray(response.frdata).reshape(-1)
        f = np.asarray(response.omega, dtype=float) / (2.0 * np.pi)
        return f, np.abs(data), np.degrees(np.unwrap(np.angle(data)))
    try:
        freq, gain = response  # type: ignore[misc]
    except (TypeError, ValueError):
        raise ParameterError("response", "expected a control.FrequencyResponseData or "
                             f"(frequencies_hz, gains), got {_checks.show(response)}") from None
    f = _frequencies(freq)
    return f, _gains(gain, f.size), np.full(f.size, np.nan)


@dataclass(frozen=True)
class Bandwidth:
    """The -3 dB frequency of a measured response (:func:`half_power_bandwidth`).

    Attributes
    ----------
    hz : float or None
        The bandwidth in Hz; ``None`` when not crossed in the measured range.
    reference_gain : float
        The gain at the lowest measured frequency (the stand-in for the DC gain).
    reference_frequency_hz : float
        That frequency, in Hz.
    reason : str or None
        Why ``hz`` is ``None`` (``None`` when it is not).
    """

    hz: float | None
    reference_gain: float
    reference_frequency_hz: float
    reason: str | None = None


def half_power_bandwidth(response: object) -> Bandwidth:
    """Where the gain falls to ``1 / sqrt(2)`` of its value at the lowest frequency.

    The first measured frequency whose gain is at or below ``g_ref / sqrt(2)``,
    and the one before it, bracket the crossing; it is interpolated linearly in
    ``(log f, dB)`` between them (see :mod:`gyroctl.bandwidth`).

    Parameters
    ----------
    response : control.FrequencyResponseData or (frequencies_hz, gains)
        A measured response (:func:`frequency_response`), or its frequencies in Hz
        (strictly increasing) and gains.

    Returns
    -------
    Bandwidth
        The bandwidth in Hz, or ``None`` with the reason (the gain never falls far
        enough in the measured range, a zero reference gain, a single frequency).

    Raises
    ------
    ParameterError
        For a response that is neither form, or bad frequencies or gains.

    Examples
    --------
    >>> f = np.array([0.01, 0.1, 1.0, 10.0])
    >>> bw = half_power_bandwidth((f, 1 / np.sqrt(1 + f**2)))  # first-order lag, corner at 1 Hz
    >>> round(bw.hz, 3), bw.reason  # 1.0001: the reference is the gain at 0.01 Hz
    (1.0, None)
    """
    f, g, _ = _measured(response)
    ref = float(g[0])
    out = {"reference_gain": ref, "reference_frequency_hz": float(f[0])}
    if f.size < 2:
        return Bandwidth(None, reason="a single frequency: no crossing can be bracketed", **out)
    if ref == 0.0:
        return Bandwidth(None, reason="zero gain at the lowest frequency", **out)
    below = np.flatnonzero(g <= ref * HALF_POWER)
    below = below[below > 0]
    if below.size == 0:
        return Bandwidth(None, reason=(f"the gain stays above 1/sqrt(2) of {ref:.4g} up to "
                                       f"{f[-1]:.4g} Hz: the bandwidth is beyond the "
                                       "measured range"), **out)
    i = int(below[0])
    target = 20.0 * math.log10(ref * HALF_POWER)
    db = 20.0 * np.log10(np.maximum(g[i - 1:i + 1], np.finfo(float).tiny))
    lf = np.log10(f[i - 1:i + 1])
    frac = (db[0] - target) / (db[0] - db[1])
    return Bandwidth(float(10.0 ** (lf[0] + frac * (lf[1] - lf[0]))), **out)


def bandwidth_hz(response: object) -> float | None:
    """The bandwidth in Hz of :func:`half_power_bandwidth` (``None`` when not crossed).

    Parameters
    ----------
    response : control.FrequencyResponseData or (frequencies_hz, gains)
        As for :func:`half_power_bandwidth`.

    Returns
    -------
    float or None

    Examples
    --------
    >>> bandwidth_hz(([1.0, 2.0, 4.0], [1.0, 0.9, 0.8])) is None
    True
    """
    return half_power_bandwidth(response).hz


def check_responses(responses: object) -> Mapping:
    """``responses`` if it is a non-empty mapping of label to frequency response.

    Parameters
    ----------
    responses : mapping of str to control.FrequencyResponseData
        Label (a law's name) -> its measured response.

    Returns
    -------
    Mapping
        ``responses`` itself.

    Raises
    ------
    ParameterError
        For an empty mapping or a value that is not a frequency response.
    """
    # deferred: python-control loads scipy.signal (1.9 s)
    import control

    if not isinstance(responses, Mapping) or not responses:
        raise ParameterError("responses", "expected a non-empty mapping of label to "
                             "control.FrequencyResponseData")
    for name, r in responses.items():
        _checks.instance(f"responses[{name!r}]", r, control.FrequencyResponseData,
                         "a control.FrequencyResponseData")
    return responses


def bandwidth_records(responses: Mapping[str, object]) -> dict[str, dict]:
    """JSON form: ``{law: {bandwidth_hz, frequencies_hz, gain, phase_deg}}``.

    Parameters
    ----------
    responses : mapping of str to control.FrequencyResponseData
        Label (a law's name) -> its measured response.

    Returns
    -------
    dict
        Per label, ``bandwidth_hz`` (``None`` when not crossed) and the lists
        ``frequencies_hz``, ``gain`` and ``phase_deg`` (the response's angle,
        unwrapped along frequency).

    Raises
    ------
    ParameterError
        For an empty mapping or a value that is not a frequency response.

    Examples
    --------
    >>> frd = frequency_response([1.0, 2.0], [1.0, 0.5], [0.0, -45.0])
    >>> bandwidth_records({"adaptive": frd})["adaptive"]["phase_deg"]
    [0.0, -45.0]
    """
    out = {}
    for name, r in check_responses(responses).items():
        f, g, p = _measured(r)
        # 12 digits: the frequencies as given, not as 2 pi f / 2 pi rounds them.
        out[name] = {"bandwidth_hz": bandwidth_hz(r),
                     "frequencies_hz": [float(f"{x:.12g}") for x in f],
                     "gain": g.tolist(), "phase_deg": [round(v, 12) for v in p.tolist()]}
    return out


def bandwidth_rows(responses: Mapping[str, object]) -> list[dict]:
    """One row per law and frequency: ``law, frequency_hz, gain, phase_deg, bandwidth_hz``.

    Parameters
    ----------
    responses : mapping of str to control.FrequencyResponseData
        Label (a law's name) -> its measured response.

    Returns
    -------
    list of dict
        The rows of :func:`bandwidth_records`, flattened (the law's bandwidth repeated).

    Raises
    ------
    ParameterError
        As for :func:`bandwidth_records`.
    """
    rows = []
    for name, rec in bandwidth_records(responses).items():
        for f, g, p in zip(rec["frequencies_hz"], rec["gain"], rec["phase_deg"], strict=True):
            rows.append({"law": name, "frequency_hz": f, "gain": g, "phase_deg": p,
                         "bandwidth_hz": rec["bandwidth_hz"]})
    return rows

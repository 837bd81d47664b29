"""Datasheet units: the one place for the conversions a datasheet row needs.

gyroctl computes in non-dimensional units (:mod:`gyroctl.plant`): a rate ``Omega``
is ``Omega_SI / w0``, a time ``tau = w0 t``, a force ``u = F / (m w0**2 q0)``. A
datasheet speaks degrees, hours, milliseconds and newtons. The angle random walk
(deg/sqrt(h)) and the deg/h of a bias come from :mod:`gyroctl.allan`
(:func:`~gyroctl.allan.arw_to_deg_per_sqrt_h`, :func:`~gyroctl.allan.rate_to_deg_per_h`);
the force scale is the plant's (:attr:`gyroctl.plant.GyroParameters.force_scale`);
this module holds the rest.
"""

from __future__ import annotations

import math

from . import _checks

__all__ = ["DEG_PER_RAD", "rate_to_deg_per_s", "time_to_ms", "white_density"]

#: Degrees per radian, ``180 / pi``.
DEG_PER_RAD = 180.0 / math.pi


def rate_to_deg_per_s(rate_rad_s: float) -> float:
    """A rate in deg/s from rad/s: times ``180 / pi``.

    Parameters
    ----------
    rate_rad_s : float
        The rate (or a density, per sqrt(Hz)), in rad/s.

    Returns
    -------
    float

    Examples
    --------
    >>> round(rate_to_deg_per_s(math.pi), 12)
    180.0
    """
    return _checks.finite("rate_rad_s", rate_rad_s) * DEG_PER_RAD


def time_to_ms(t: float, w0: float) -> float:
    """A non-dimensional time in milliseconds: ``t / w0`` s (one unit is ``1 / w0`` s).

    Parameters
    ----------
    t : float
        Time units.
    w0 : float
        The scaling frequency, rad/s, ``> 0``.

    Returns
    -------
    float

    Examples
    --------
    >>> time_to_ms(32.0, 1000.0)
    32.0
    """
    return _checks.finite("t", t) / _checks.positive("w0", w0) * 1e3


def white_density(n_per_sqrt_s: float) -> float:
    """The one-sided density of white noise whose Allan deviation is ``N / sqrt(tau)``.

    For white noise of one-sided power spectral density ``d**2`` the mean over ``tau``
    has the variance ``d**2 / (2 tau)``, and so has the Allan variance: ``N = d /
    sqrt(2)``, ``d = sqrt(2) N`` (per sqrt(Hz) in the units of ``N`` per sqrt(s)). The
    angle random walk in deg/sqrt(h) is then ``60 d / sqrt(2)`` with ``d`` in
    deg/s/sqrt(Hz); the often quoted ``60 d`` holds for a two-sided density.

    Parameters
    ----------
    n_per_sqrt_s : float
        ``N``, the Allan deviation's ``-1/2`` line at ``tau = 1 s`` (per sqrt(s)).

    Returns
    -------
    float
        ``d``, one-sided, per sqrt(Hz).

    Examples
    --------
    >>> round(white_density(1e-3), 9)
    0.001414214
    """
    return math.sqrt(2.0) * _checks.nonnegative("n_per_sqrt_s", n_per_sqrt_s)

"""The seeded, held random disturbance ``f(t) = B fm(t) + fu(t)`` of eq (7)-(8).

A zero-mean, unit-variance Gaussian sequence is drawn once per hold period (a
zero-order hold), scaled by a standard deviation per channel group: 2 matched
channels ``fm`` (entering through ``B``) and 4 unmatched channels ``fu`` (entering
every state). The same seed always gives the same sequence.

``kind = "white"`` makes the matched channels white noise of power spectral density
``psd`` (``E[fm(t) fm(s)] = psd delta(t - s)`` per channel), realised by the
stated scheme of a held sequence of variance ``psd / hold``: its integral over each
hold interval has variance ``psd hold``, exactly that of the white noise, and the
response converges to the white-noise response as ``hold -> 0`` (the Euler-Maruyama
scheme with step ``hold``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _checks
from .errors import HorizonError, ParameterError
from .schema import Range, key

__all__ = ["DISTURBANCE_KINDS", "DisturbanceSettings", "HeldDisturbance", "held_disturbance",
           "interval_indices", "interval_boundaries", "interval_count"]

#: The kinds of disturbance ``[disturbance] kind`` may name.
DISTURBANCE_KINDS = ("held", "white")


#: Most hold intervals a run may have (each one restarts the solver).
MAX_HOLDS = 1_000_000


@dataclass(frozen=True)
class DisturbanceSettings:
    """The ``[disturbance]`` section.

    Parameters
    ----------
    matched_std : float
        Standard deviation of each matched channel ``fm`` (non-dimensional force), ``>= 0``.
    unmatched_std : float
        Standard deviation of each unmatched channel ``fu``, ``>= 0``.
    hold : float
        Hold period of the zero-order hold (non-dimensional time), ``> 0``.
    seed : int
        Seed of the random sequence, ``>= 0``.
    kind : str
        ``"held"`` (default: the paper's held sequence of standard deviation
        ``matched_std``) or ``"white"`` (white matched noise of PSD ``psd``,
        integrated by the scheme of the module notes with step ``hold``).
    psd : float
        ``kind = "white"``: the power spectral density of each matched channel,
        ``>= 0`` (non-dimensional).
    temperature : float
        Temperature of the device [K], ``>= 0``: it adds the thermomechanical
        (Brownian) force of the plant's own damping, two-sided PSD ``2 k_B T c`` [N^2/Hz]
        per axis with ``c = dxx, dyy`` (:mod:`gyroctl.thermal`), on top of the other
        channels. 0 (the default): none.
    """

    # Each key of [disturbance], declared once (gyroctl.schema.key).
    matched_std: float = key(0.0, unit="m w0^2 q0", range=Range(
        0.0, 1e6, "larger disturbances overflow the gain laws"))
    unmatched_std: float = key(0.0, unit="m w0^2 q0", range=Range(
        0.0, 1e6, "larger disturbances overflow the gain laws"))
    hold: float = key(0.1, unit="1/w0", range=Range(
        1e-6, 1e7, "each hold interval is a solver segment; at most 1e6 of them per run "
        "(t_final / hold)"))
    seed: int = key(0, range=_checks.SEED_RANGE)
    kind: str = key("held")
    psd: float = key(0.0, unit="non-dimensional", range=Range(
        0.0, 1e6, "kind = 'white': the matched channels' power spectral density; larger "
        "disturbances overflow the gain laws"))
    temperature: float = key(0.0, unit="K", range=Range(
        0.0, 1e4, "a temperature in K (the thermomechanical force 2 k_B T c); 0 for none"))

    def __post_init__(self) -> None:
        pre = "disturbance."
        _checks.coerce(self, pre, {"matched_std": _checks.nonnegative,
                                   "unmatched_std": _checks.nonnegative,
                                   "hold": _checks.positive, "seed": _checks.seed,
                                   "psd": _checks.nonnegative,
                                   "temperature": _checks.nonnegative})
        _checks.one_of(pre + "kind", self.kind, DISTURBANCE_KINDS, quoted=True)
        if self.kind == "held" and self.psd > 0.0:
            raise ParameterError(pre + "psd", "only kind = 'white' has a power spectral "
                                 "density (the held sequence has matched_std)")
        if self.kind == "white" and self.matched_std > 0.0:
            raise ParameterError(pre + "matched_std", "kind = 'white' sets the matched "
                                 "channels from psd (std sqrt(psd / hold)); give psd, not "
                                 "matched_std (set matched_std = 0)")

    @property
    def matched_sigma(self) -> float:
        """The standard deviation of the held matched sequence (``sqrt(psd / hold)`` for
        white noise)."""
        if self.kind == "white":
            return math.sqrt(self.psd / self.hold)
        return self.matched_std

    @property
    def active(self) -> bool:
        """Whether any channel is disturbed."""
        return self.matched_sigma > 0.0 or self.unmatched_std > 0.0


@dataclass(frozen=True)
class HeldDisturbance:
    """A realised held disturbance on ``[0, n_holds * hold)``.

    Attributes
    ----------
    hold : float
        Hold period.
    matched : ndarray, shape (n_holds, 2)
        ``fm`` on each hold interval.
    unmatched : ndarray, shape (n_holds, 4)
        ``fu`` on each hold interval.
    """

    hold: float
    matched: np.ndarray
    unmatched: np.ndarray

    @property
    def n_holds(self) -> int:
        return self.matched.shape[0]

    @property
    def alpha_m(self) -> float:
        """Realised bound ``max_t ||fm(t)||``."""
        return float(np.linalg.norm(self.matched, axis=1).max(initial=0.0))

    @property
    def alpha_u(self) -> float:
        """Realised bound ``max_t ||fu(t)||``."""
        return float(np.linalg.norm(self.unmatched, axis=1).max(initial=0.0))

    def _indices(self, t) -> np.ndarray:
        return interval_indices(t, self.hold, self.n_holds)

    def index(self, t: float) -> int:
        """Index of the hold interval containing ``t`` (the last one beyond the end).

        Parameters
        ----------
        t : float
            Non-dimensional time.

        Returns
        -------
        int
            ``k`` such that ``k hold <= t < (k + 1) hold``, clipped to the intervals.
        """
        return int(self._indices(t))

    def boundaries(self, t_final: float) -> np.ndarray:
        """Hold boundaries in ``[0, t_final]``, both ends included.

        Parameters
        ----------
        t_final : float
            End of the horizon (non-dimensional time).

        Returns
        -------
        ndarray
            ``0, hold, 2 hold, ..., t_final``: the times at which the solver restarts.
        """
        return np.concatenate([[0.0], interval_boundaries(self.hold, self.n_holds, t_final),
                               [t_final]])

    def values(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``fm`` (n, 2) and ``fu`` (n, 4) at times ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Non-dimensional times.

        Returns
        -------
        fm : ndarray, shape (n, 2)
            Matched disturbance, entering through ``B``.
        fu : ndarray, shape (n, 4)
            Unmatched disturbance, added to the state derivative.
        """
        idx = self._indices(t)
        return self.matched[idx], self.unmatched[idx]


def interval_indices(t, period: float, n: int) -> np.ndarray:
    """``k`` with ``k period <= t < (k + 1) period`` for each time of ``t``, clipped to
    ``[0, n - 1]``.

    A boundary ``k period`` that round-off puts an ulp below the product starts
    interval ``k`` (where ``floor`` would give ``k - 1``): the one rule of every held
    sequence (disturbance, sensing noise, controller samples).

    Parameters
    ----------
    t : array_like
        Non-dimensional times.
    period : float
        The period.
    n : int
        Number of intervals.

    Returns
    -------
    ndarray of int
    """
    q = np.asarray(t, dtype=float) / period
    k = np.rint(q)
    k = np.where(np.abs(q - k) <= 1e-9 * np.maximum(k, 1.0), k, np.floor(q))
    return np.clip(k, 0, n - 1).astype(int)


def interval_count(t_final: float, period: float) -> int:
    """The number of held intervals of ``period`` that cover ``[0, t_final]``, at least 1
    (a horizon within round-off of ``k period`` has ``k``): the one count of every held
    sequence (disturbance, sensing noise, controller samples).

    Parameters
    ----------
    t_final : float
        Horizon (non-dimensional).
    period : float
        The period.

    Returns
    -------
    int

    Examples
    --------
    >>> interval_count(1.0, 0.25), interval_count(1.1, 0.25)
    (4, 5)
    """
    return max(1, math.ceil(t_final / period - 1e-12))


def interval_boundaries(period: float, n: int, t_final: float) -> np.ndarray:
    """The boundaries ``k period`` (``0 < k < n``) of ``n`` held intervals before
    ``t_final``: where a held sequence jumps, so where the solver restarts.

    Parameters
    ----------
    period : float
        The period.
    n : int
        Number of intervals.
    t_final : float
        Horizon (non-dimensional); boundaries at or after it are left out.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> interval_boundaries(0.25, 4, 0.6)
    array([0.25, 0.5 ])
    """
    k = np.arange(1, n) * period
    return k[k < t_final]


def held_disturbance(settings: DisturbanceSettings, t_final: float) -> HeldDisturbance:
    """Draw the held sequence covering ``[0, t_final]``.

    One standard-normal draw of 6 channels per hold interval from
    ``numpy.random.default_rng(seed)``; the matched pair is scaled by
    ``matched_std``, the unmatched four by ``unmatched_std``. Changing a standard
    deviation rescales the same sequence.

    Parameters
    ----------
    settings : DisturbanceSettings
        Standard deviations, hold period and seed.
    t_final : float
        Horizon to cover (non-dimensional time).

    Returns
    -------
    HeldDisturbance
        ``ceil(t_final / hold)`` hold intervals.

    Raises
    ------
    ParameterError
        If the horizon needs more than ``MAX_HOLDS`` hold intervals.

    Examples
    --------
    >>> d = held_disturbance(DisturbanceSettings(matched_std=1.0, hold=0.5, seed=1), 2.0)
    >>> d.n_holds, float(d.unmatched.max())
    (4, 0.0)
    """
    _checks.instance("settings", settings, DisturbanceSettings)
    t_final = _checks.positive("t_final", t_final)
    n = interval_count(t_final, settings.hold)
    if n > MAX_HOLDS:
        raise HorizonError("disturbance.hold", f"t_final / hold = {n:g} hold intervals; "
                             f"at most {MAX_HOLDS:g} (each restarts the solver)")
    draws = np.random.default_rng(settings.seed).standard_normal((n, 6))
    matched = settings.matched_sigma * draws[:, :2]
    unmatched = settings.unmatched_std * draws[:, 2:]
    matched.setflags(write=False)
    unmatched.setflags(write=False)
    return HeldDisturbance(hold=settings.hold, matched=matched, unmatched=unmatched)

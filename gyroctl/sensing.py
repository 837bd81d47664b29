"""Sensing noise and the sampled-data controller: what the controller sees, and when.

``[sensing]``: the pick-offs are noisy. The controller sees the measured state
``X + n``, where ``n`` is a seeded Gaussian sequence (standard deviation
``position_noise`` on ``x, y`` and ``velocity_noise`` on ``x', y'``) drawn once per
``sample_time`` and held in between; the plant evolves on the true state, and every
metric of tracking is taken on the true state.

``[controller]``: ``sample_time = 0`` (the default, the paper's law) is the
continuous-time controller. A positive ``sample_time`` makes it a sampled-data
controller (:mod:`gyroctl.sampled`): it samples the measured state and the reference
every ``sample_time``, steps its adaptation by forward Euler and holds ``u``
(zero-order hold) until the next sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _checks
from .disturbance import interval_indices
from .errors import HorizonError

__all__ = ["SensingSettings", "ControllerSettings", "SensingNoise", "sensing_noise",
           "MEASURED_NAMES", "MAX_SAMPLES"]

#: Signals of the measured state the controller sees (with ``[sensing]`` noise).
MEASURED_NAMES = ("x_meas", "x_dot_meas", "y_meas", "y_dot_meas")
#: Most noise samples (or controller samples) a run may have: each restarts the solver.
MAX_SAMPLES = 1_000_000


@dataclass(frozen=True)
class SensingSettings:
    """The ``[sensing]`` section: noise on the state the controller measures.

    Parameters
    ----------
    position_noise : float
        Standard deviation of the noise on ``x`` and ``y`` (non-dimensional), ``>= 0``.
    velocity_noise : float
        Standard deviation of the noise on ``x'`` and ``y'`` (non-dimensional), ``>= 0``.
    sample_time : float
        The noise is drawn once per ``sample_time`` (non-dimensional) and held, ``> 0``.
    seed : int
        Seed of the noise sequence, ``>= 0``.
    """

    position_noise: float = 0.0
    velocity_noise: float = 0.0
    sample_time: float = 0.01
    seed: int = 0

    def __post_init__(self) -> None:
        pre = "sensing."
        for key in ("position_noise", "velocity_noise"):
            object.__setattr__(self, key, _checks.nonnegative(pre + key, getattr(self, key)))
        object.__setattr__(self, "sample_time", _checks.positive(pre + "sample_time",
                                                                 self.sample_time))
        object.__setattr__(self, "seed", _checks.seed(pre + "seed", self.seed))

    @property
    def active(self) -> bool:
        """Whether the measurement is noisy."""
        return self.position_noise > 0.0 or self.velocity_noise > 0.0


@dataclass(frozen=True)
class ControllerSettings:
    """The ``[controller]`` section: when the controller acts.

    Parameters
    ----------
    sample_time : float
        ``0`` (default): continuous time, the paper's law. ``> 0``: the controller
        samples every ``sample_time`` (non-dimensional; with ``w0 = 1000`` rad/s one
        unit is 1 ms) and holds ``u`` in between (:mod:`gyroctl.sampled`).
    """

    sample_time: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "sample_time", _checks.nonnegative(
            "controller.sample_time", self.sample_time))

    @property
    def sampled(self) -> bool:
        """Whether the controller is sampled (``sample_time > 0``)."""
        return self.sample_time > 0.0


def sample_count(field: str, t_final: float, sample_time: float) -> int:
    """The number of samples of period ``sample_time`` that cover ``[0, t_final]``.

    Parameters
    ----------
    field : str
        The key of ``sample_time``, for the message.
    t_final, sample_time : float
        Horizon and period (non-dimensional).

    Returns
    -------
    int

    Raises
    ------
    ParameterError
        Beyond :data:`MAX_SAMPLES` (each sample is a solver restart).
    """
    n = max(1, math.ceil(t_final / sample_time - 1e-12))
    if n > MAX_SAMPLES:
        raise HorizonError(field, f"t_final / sample_time = {t_final / sample_time:.3g} "
                             f"samples; at most {MAX_SAMPLES:g} (each restarts the solver)")
    return n


@dataclass(frozen=True)
class SensingNoise:
    """A realised, held measurement noise on ``[0, n * sample_time)``.

    Attributes
    ----------
    sample_time : float
    values : ndarray, shape (n, 4)
        The noise on ``x, x', y, y'`` in each sample interval.
    """

    sample_time: float
    values: np.ndarray

    def index(self, t: float) -> int:
        """The sample interval containing ``t`` (clipped to the intervals).

        Parameters
        ----------
        t : float
            Non-dimensional time.

        Returns
        -------
        int
        """
        return int(interval_indices(t, self.sample_time, self.values.shape[0]))

    def boundaries(self, t_final: float) -> np.ndarray:
        """The sample boundaries inside ``(0, t_final)``.

        Parameters
        ----------
        t_final : float
            Horizon (non-dimensional).

        Returns
        -------
        ndarray
        """
        k = np.arange(1, self.values.shape[0]) * self.sample_time
        return k[k < t_final]

    def at(self, t) -> np.ndarray:
        """The noise at times ``t``, shape ``(n, 4)``.

        Parameters
        ----------
        t : array_like
            Non-dimensional times.

        Returns
        -------
        ndarray
        """
        return self.values[interval_indices(np.atleast_1d(t), self.sample_time,
                                            self.values.shape[0])]


def sensing_noise(settings: SensingSettings, t_final: float) -> SensingNoise:
    """Draw the held noise covering ``[0, t_final]``.

    One standard-normal draw of 4 channels per sample interval from
    ``numpy.random.default_rng(seed)``, scaled by ``position_noise`` on ``x, y`` and
    ``velocity_noise`` on ``x', y'``.

    Parameters
    ----------
    settings : SensingSettings
        The ``[sensing]`` section.
    t_final : float
        Horizon (non-dimensional).

    Returns
    -------
    SensingNoise

    Examples
    --------
    >>> n = sensing_noise(SensingSettings(position_noise=0.1, sample_time=0.5), 2.0)
    >>> n.values.shape, float(abs(n.values[:, 1]).max())
    ((4, 4), 0.0)
    """
    _checks.instance("settings", settings, SensingSettings)
    n = sample_count("sensing.sample_time", t_final, settings.sample_time)
    std = np.array([settings.position_noise, settings.velocity_noise,
                    settings.position_noise, settings.velocity_noise])
    values = std * np.random.default_rng(settings.seed).standard_normal((n, 4))
    values.setflags(write=False)
    return SensingNoise(sample_time=settings.sample_time, values=values)

"""Exceptions raised by gyroctl.

Every user-facing failure is one of these, so the command line can turn it into a
one-line message and a distinct exit code without a traceback.
"""

from __future__ import annotations

__all__ = [
    "GyroctlError",
    "ParameterError",
    "ConfigError",
    "DesignError",
    "MatchingError",
    "DivergenceError",
]


class GyroctlError(Exception):
    """Base class of every error gyroctl raises on purpose."""


class ParameterError(GyroctlError, ValueError):
    """A model or design parameter is out of its valid range.

    Parameters
    ----------
    field : str
        Name of the offending parameter (for example ``"plant.m"``).
    message : str
        What is wrong and what was expected.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"{field}: {message}")


class ConfigError(ParameterError):
    """A scenario file or preset is malformed (unknown key, wrong type or shape).

    Parameters
    ----------
    field : str
        The offending key (for example ``"adaptive.foo"``) or option.
    message : str
        What is wrong and what was expected.
    """


class DesignError(GyroctlError, ValueError):
    """A design cannot be computed (for example a singular ``lambda B``)."""


class MatchingError(DesignError):
    """No gain K* satisfies the matching condition ``A + B K*^T = Am``."""


class DivergenceError(GyroctlError, RuntimeError):
    """A simulation left its bounded region or produced NaN/inf.

    Parameters
    ----------
    controller : str
        Name of the controller being simulated.
    time : float
        Non-dimensional time at which divergence was detected.
    reason : str
        What was detected.
    """

    def __init__(self, controller: str, time: float, reason: str) -> None:
        self.controller = controller
        self.time = time
        self.reason = reason
        super().__init__(
            f"simulation of the {controller} controller diverged at t = {time:.6g}: {reason}"
        )

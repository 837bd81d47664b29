"""Exceptions raised by gyroctl.

Every user-facing failure is one of these, so the command line can turn it into a
one-line message and a distinct exit code without a traceback.
"""

from __future__ import annotations

__all__ = [
    "GyroctlError",
    "ParameterError",
    "ConfigError",
    "HorizonError",
    "DesignError",
    "MatchingError",
    "DivergenceError",
    "NonFiniteSignalError",
    "LawError",
    "WorkBudgetError",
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
        self.message = message
        super().__init__(f"{field}: {message}")

    def __reduce__(self):  # picklable across process pools
        return (type(self), (self.field, self.message))


class ConfigError(ParameterError):
    """A scenario file or preset is malformed (unknown key, wrong type or shape).

    Parameters
    ----------
    field : str
        The offending key (for example ``"adaptive.foo"``) or option.
    message : str
        What is wrong and what was expected.
    """


class HorizonError(ParameterError):
    """A setting out of range for the horizon it runs over (``t_final / sample_time``
    samples, the output grid's resolution): it names the setting, and the command line
    also names the option that set the horizon (``--t-final``, ``--frequencies``).

    Parameters
    ----------
    field : str
        The offending key (for example ``"controller.sample_time"``).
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

    def __reduce__(self):  # picklable across process pools
        return (type(self), (self.controller, self.time, self.reason))


class NonFiniteSignalError(DivergenceError):
    """A law produced NaN or inf from finite inputs: the run diverged there.

    The one place that words this verdict: ``diverged: law '<name>' produced a
    non-finite <signal> at t = <time>``.

    Parameters
    ----------
    controller : str
        Name of the law.
    time : float
        Non-dimensional time of the evaluation that produced it.
    signal : str
        The first non-finite value: an output (``ux``, ``omega_z_hat``) or a state's
        derivative (``dK_ux_x/dt``).
    """

    def __init__(self, controller: str, time: float, signal: str) -> None:
        self.controller = controller
        self.time = time
        self.signal = signal
        self.reason = f"law {controller!r} produced a non-finite {signal}"
        RuntimeError.__init__(self, f"diverged: {self.reason} at t = {time:.6g}")

    def __reduce__(self):  # picklable across process pools
        return (type(self), (self.controller, self.time, self.signal))


class LawError(ParameterError):
    """An identification law's own code raised (a plug-in's bug), at any time.

    ``field`` is ``<law>.<method>`` (``"mylaw.update"``); the message names the
    exception the law raised, which is kept as ``__cause__`` for the traceback
    (``gyroctl --debug``). Built by ``gyroctl.controllers.base.law_failure``.

    Parameters
    ----------
    field : str
        ``<law>.<method>``.
    message : str
        What failed, when, and the exception.
    """

    @property
    def controller(self) -> str:
        """The law's name."""
        return self.field.partition(".")[0]


class WorkBudgetError(GyroctlError, RuntimeError):
    """A simulation used up its work budget before reaching its horizon.

    Raised when the closed loop's right-hand side has been evaluated more than
    ``[simulation] max_evaluations`` times: such a run (a stalled solver, a
    tolerance or boundary layer too fine to resolve) would otherwise run without
    an end. It is not a divergence; the command line exits with 3.

    Parameters
    ----------
    controller : str
        Name of the controller being simulated.
    time : float
        Non-dimensional time the solver had reached.
    evaluations : int
        The budget that was used up.
    """

    def __init__(self, controller: str, time: float, evaluations: int) -> None:
        self.controller = controller
        self.time = time
        self.evaluations = evaluations
        super().__init__(
            f"simulation of the {controller} controller could not be completed: it used "
            f"its work budget of {evaluations} right-hand-side evaluations "
            f"([simulation] max_evaluations) and reached only t = {time:.6g}; loosen the "
            "tolerances, widen the boundary layer or shorten the horizon, or raise "
            "max_evaluations")

    def __reduce__(self):  # picklable across process pools
        return (type(self), (self.controller, self.time, self.evaluations))

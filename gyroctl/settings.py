"""Settings of a closed-loop simulation (the ``[simulation]`` section), and the names of
the core sections of a scenario file (:data:`CORE_SECTIONS`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _checks
from .errors import HorizonError, ParameterError
from .schema import Range, key

__all__ = ["CORE_SECTIONS", "SimulationSettings", "SOLVER_METHODS", "ENGINES",
           "DEFAULT_MAX_EVALUATIONS", "MAX_EVALUATIONS", "MAX_POINTS"]

#: The core sections of a scenario file, declared once: :mod:`gyroctl.config` pairs each
#: with the settings class that declares its keys (and builds them in this order), and
#: no law may take one of these names (:func:`gyroctl.register_controller`). The laws'
#: sections are named after the laws.
CORE_SECTIONS = ("plant", "reference", "simulation", "disturbance", "uncertainty", "rate",
                 "sensing", "controller")

#: ``scipy.integrate.solve_ivp`` methods accepted for ``[simulation] method``.
SOLVER_METHODS = ("BDF", "LSODA", "Radau", "RK45", "RK23", "DOP853")
#: The implicit ones, which are handed the closed loop's exact Jacobian.
IMPLICIT_METHODS = ("BDF", "Radau", "LSODA")

#: How the closed loop is evaluated (``[simulation] engine``).
ENGINES = ("fused", "interconnect", "compiled")

# solve_ivp raises any rtol below 100 eps to that value (with a warning).
_MIN_RTOL = 100 * float(np.finfo(float).eps)
#: Largest number of output times of a run.
MAX_POINTS = 1_000_000
#: Default work budget of a run (right-hand-side evaluations). The shipped presets
#: need at most 161,686 (fei2012-identify, sliding, under the paper's conditions, t = 100),
#: so the default is about 30 times that: a few minutes of work at most.
DEFAULT_MAX_EVALUATIONS = 5_000_000
#: Largest work budget that can be configured.
MAX_EVALUATIONS = 10**12


@dataclass(frozen=True)
class SimulationSettings:
    """How to simulate (all times non-dimensional, in units of ``1 / w0``).

    Parameters
    ----------
    t_final : float
        Horizon, ``> 0``.
    x0 : array_like, shape (4,)
        Initial plant state ``X(0) = [x, x', y, y'](0)``.
    k0_scale : float
        ``K(0) = k0_scale * K*`` of the *nominal* plant.
    method : str
        ``solve_ivp`` method, one of :data:`SOLVER_METHODS`. Default ``"LSODA"``: the
        loops are stiff (closed-loop eigenvalues spread over four decades and the
        boundary layer of the smooth sliding law adds a time constant of
        ``epsilon / rho``), so an explicit method would need millions of steps; of
        the implicit ones, LSODA with the fused engine's exact Jacobian was the
        fastest on both presets (``benchmarks/bench_engines.py``; BDF 1.2-1.5x and
        Radau 2-3x slower on ``fei2012``).
    rtol, atol : float
        Solver tolerances, ``> 0``.
    max_step : float
        Largest solver step, ``> 0`` (``inf`` for no limit).
    n_points : int
        Number of equally spaced output times in ``[0, t_final]``, ``>= 2``.
    divergence_bound : float
        A run stops with :class:`~gyroctl.errors.DivergenceError` when any plant
        state exceeds this in magnitude (or becomes NaN/inf), ``> 0``. It is checked
        on the states the solver accepts (a terminal event of ``solve_ivp``), never
        on the trial stages of a step, which the solver may reject.
    engine : str
        How the closed loop's right-hand side is evaluated, one of :data:`ENGINES`.
        ``"compiled"`` (default) runs the fused loop's equations as numba-compiled
        kernels through :func:`scipy.integrate.odeint` (LSODA, whose step loop is
        Fortran; :mod:`gyroctl.compiled`), 15-100x faster than ``"fused"``; a law
        without compiled kernels (a plug-in), a continuous-time controller with
        ``[sensing]`` noise, and a first run whose kernels are still compiling
        (:mod:`gyroctl.warmup`) go on ``"fused"``, and the result says so
        (``SimulationResult.engine``). ``"fused"`` evaluates the same subsystem
        functions as Python once each, in dependency order, and hands implicit
        solvers the exact Jacobian chained from the subsystems' Jacobians: the choice
        for another solver ``method`` and for debugging a law in Python.
        ``"interconnect"`` integrates the :func:`control.interconnect` system (the
        model of record) with :func:`control.input_output_response` and
        finite-difference Jacobians: the reference the other two are checked against,
        the slowest. All three integrate the same equations.
    max_evaluations : int
        Work budget of one run: the most right-hand-side evaluations of the closed
        loop before the run stops with :class:`~gyroctl.errors.WorkBudgetError`, so
        that every run ends (a stalled solver would otherwise never return). The
        default, :data:`~gyroctl.settings.DEFAULT_MAX_EVALUATIONS`, is far above what the shipped
        presets need.
    """

    # Each key of [simulation], declared once (gyroctl.schema.key).
    t_final: float = key(20.0, unit="1/w0", range=Range(
        1e-6, 1e7, "the horizon must span a few solver steps (shorter ones are below the "
        "step-size control's resolution) and end within the work budget"))
    x0: np.ndarray = key(default_factory=lambda: np.zeros(4), unit="non-dimensional",
                         range=Range(None, 1e6, "an initial state beyond divergence_bound "
                                     "has diverged before it starts", entries=True))
    k0_scale: float = key(0.95, range=Range(-1e3, 1e3, "K(0) = k0_scale K*; larger initial "
                                            "gains overflow the control"))
    method: str = key("LSODA")
    rtol: float = key(1e-6, range=Range(100 * float(np.finfo(float).eps), 0.1, "solve_ivp "
                                        "cannot resolve below 100 eps, and rtol near 1 or "
                                        "above controls no error at all"))
    atol: float = key(1e-9, unit="non-dimensional", range=Range(
        1e-20, 1.0, "below 1e-20 the error test asks for digits the states (of order 1) do "
        "not have; above 1 it resolves nothing"))
    max_step: float = key(0.05, unit="1/w0", range=Range(
        0.0, math.inf, "> 0 (inf for no limit), and at least 1e-9 t_final", low_open=True))
    n_points: int = key(2001, range=Range(2, 1_000_000, "output times, each stored"))
    divergence_bound: float = key(1e6, unit="non-dimensional", range=Range(
        1e-6, 1e100, "beyond 1e100, squares of the states overflow float64 before the bound "
        "is reached"))
    engine: str = key("compiled")
    max_evaluations: int = key(DEFAULT_MAX_EVALUATIONS, range=Range(
        1, 10**12, "right-hand-side evaluations of one run"))

    def __post_init__(self) -> None:
        pre = "simulation."
        _checks.coerce(self, pre, {
            "t_final": _checks.horizon,
            "x0": lambda field, value: _checks.matrix(field, value, (4,)),
            "k0_scale": _checks.finite,
            **dict.fromkeys(("rtol", "atol", "divergence_bound"), _checks.positive),
            "n_points": lambda field, value: _checks.integer(field, value, 2, MAX_POINTS),
            "max_evaluations": lambda field, value: _checks.integer(field, value, 1,
                                                                    MAX_EVALUATIONS)})
        _checks.one_of(pre + "method", self.method, SOLVER_METHODS)
        _checks.one_of(pre + "engine", self.engine, ENGINES)
        if self.rtol < _MIN_RTOL:
            raise ParameterError(pre + "rtol", f"must be >= {_MIN_RTOL:.1e} (100 eps; "
                                 f"solve_ivp cannot go below it), got {self.rtol!r}")
        max_step = self.max_step
        if not (isinstance(max_step, float) and max_step == float("inf")):
            max_step = _checks.positive(pre + "max_step", max_step)
        if max_step < 1e-9 * self.t_final:
            raise HorizonError(pre + "max_step", f"{max_step!r} is below 1e-9 * t_final; "
                                 "such a run would not finish")
        object.__setattr__(self, "max_step", float(max_step))

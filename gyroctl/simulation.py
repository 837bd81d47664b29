"""The interconnected closed loop and its simulation.

The closed loop is built with :func:`control.interconnect` from the named
subsystems of :mod:`gyroctl.systems` and a controller, and integrated with
:func:`control.input_output_response` (``scipy.integrate.solve_ivp``).

The integration is split into segments: at every hold boundary of the disturbance
(so no solver step straddles a jump of the held signal, which a step-size
controller would otherwise have to discover by rejecting steps, and the value at the
segment's right end is the segment's own) and at 50 progress points. Each segment
restarts the solver from the previous segment's final state.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from scipy.integrate import ODEintWarning, odeint, solve_ivp

from . import _checks, warmup
from .blocks import fuse
from .compiled import (
    DISTURBANCE_SLICE,
    OUT_OF_BUDGET,
    RATE_SLICE,
    RUNAWAY,
    RUNAWAY_BOUND,
    direct_call,
    loop_parameters,
    note_not_compiled,
)
from .config import Scenario
from .controllers import DesignContext, get_controller
from .controllers.base import Controller, guard_block, law_call, law_failure
from .controllers.capabilities import member
from .controllers.gainlaw import ESTIMATE_NAMES, GAIN_STATE_NAMES
from .controllers.registry import plugin_files
from .disturbance import HeldDisturbance, held_disturbance, interval_boundaries, interval_indices
from .errors import DivergenceError, GyroctlError, ParameterError, WorkBudgetError
from .kernels import HAVE_NUMBA
from .matching import ideal_gain
from .plant import INPUT_NAMES, STATE_NAMES, plant_matrices
from .rate import RateProfile, rate_profile
from .results import SimulationResult, build_result
from .sampled import run_sampled
from .sensing import (
    MEASURED_NAMES,
    SensingNoise,
    sample_count,
    sensing_noise,
)
from .settings import IMPLICIT_METHODS
from .systems import (
    REFERENCE_NAMES,
    disturbance_block,
    plant_block,
    reference_block,
    sensor_block,
)
from .thermal import held_realisation, thermal_force
from .uncertainty import draw_true_plant

if TYPE_CHECKING:  # python-control is imported where it is used (1.9 s, scipy.signal)
    import control

__all__ = ["ClosedLoop", "build_closed_loop", "run_closed_loop", "simulate",
           "long_run_warning", "work_estimate", "check_work", "WORK_WARNING",
           "WORK_CEILING"]

# Progress points per run (also solver restarts); harmless for accuracy.
_PROGRESS_SEGMENTS = 50


class ClosedLoop:
    """A built closed loop: the interconnected system and what is needed to run it.

    Parameters
    ----------
    scenario : Scenario
        What to simulate (plant, reference, gains, solver, disturbance, uncertainty).
    controller : str
        The registered law that closes the loop (:func:`gyroctl.controller_names`).
    t_final : float, optional
        Horizon (non-dimensional); default ``scenario.simulation.t_final``.
    allow_discontinuous : bool
        Skip the law's refusal of settings the solvers cannot integrate faithfully
        (the sliding law's ``epsilon = 0``), for use with a solver of your own.

    Attributes
    ----------
    system : control.InterconnectedSystem
        Plant, reference, disturbance and controller wired by signal name.
    fused : FusedSystem
        The same blocks joined into one right-hand side with its exact Jacobian
        (:func:`gyroctl.blocks.fuse`).
    engine : str
        ``"fused"``, ``"compiled"`` or ``"interconnect"``: how :func:`run_closed_loop`
        integrates (``[simulation] engine``; ``"fused"`` for a law without compiled
        kernels).
    compiled : CompiledLaw or None
        The law's compiled kernels (``engine = "compiled"``).
    controller : str
    law : Controller
        The registered law.
    context : DesignContext
        What the law's design step saw.
    design : object
        The law's design (e.g. ``AdaptiveDesign``).
    truth, nominal : NondimensionalParameters
        The true plant at the base rate, and the plant the law knows.
    rate : RateProfile
        The true angular rate over time (``[rate]``; constant by default).
    noise : SensingNoise or None
        The measurement noise (``[sensing]``); the law's block then reads the
        measured state ``x_meas ..`` of the ``sensor`` block.
    held : HeldDisturbance or None
    x0 : ndarray
        Initial state of the interconnection: plant ``X``, reference ``Xm``, then the
        law's states (``K^T`` first for the built-in laws).
    state_names, output_names : tuple of str
        Names of the closed loop's states (``<block>_<state>``) and recorded signals.
    t_final : float
    """

    def __init__(self, scenario: Scenario, controller: str, t_final: float | None = None, *,
                 allow_discontinuous: bool = False):
        if not isinstance(scenario, Scenario):
            raise ParameterError("scenario", "expected a Scenario (gyroctl.load_scenario), "
                                 f"got {type(scenario).__name__}")
        law = get_controller(controller, "controller")
        self.law = law
        self.scenario = scenario
        self.controller = law.name
        sim = scenario.simulation
        if t_final is not None:  # numpy scalars of any precision are numbers
            t_final = _checks.horizon("t_final", t_final)
        if t_final is not None and t_final != sim.t_final:
            # The result's scenario is the one that ran, horizon included.
            scenario = scenario.with_overrides({"simulation": {"t_final": float(t_final)}})
            self.scenario = scenario
            sim = scenario.simulation
        self.t_final = sim.t_final
        settings = scenario.settings(law.name)
        if not allow_discontinuous:
            member(law, "check_simulation")(settings)
        ref = scenario.reference
        self.nominal = scenario.plant.nondimensional()
        try:
            self.truth = draw_true_plant(self.nominal, scenario.uncertainty)
        except ParameterError as exc:
            raise ParameterError(
                "uncertainty", f"the drawn true plant (fraction "
                f"{scenario.uncertainty.fraction:g}, seed {scenario.uncertainty.seed}) is not a "
                f"valid plant: {exc}; use a smaller fraction or another seed") from None
        A, B = plant_matrices(self.nominal)
        self.held: HeldDisturbance | None = (
            held_disturbance(scenario.disturbance, self.t_final)
            if scenario.disturbance.active else None)
        self.rate: RateProfile = rate_profile(scenario.rate, scenario.plant.omega_z,
                                              scenario.plant.w0)
        self.noise: SensingNoise | None = (
            sensing_noise(scenario.sensing, self.t_final, w0=scenario.plant.w0,
                          q0=scenario.plant.q0) if scenario.sensing.active else None)
        #: The thermomechanical force (``[disturbance] temperature``, :mod:`gyroctl.thermal`):
        #: stepped exactly by a sampled loop at a constant rate, else held in ``held``.
        self.thermal = thermal_force(scenario, self.truth)
        if self.thermal is not None and held_realisation(scenario):
            self.held = self.thermal.add_to(self.held, scenario.disturbance.hold, self.t_final)
        #: The controller's sample time (``[controller]``; 0: continuous).
        self.sample_time = scenario.controller.sample_time
        K0 = sim.k0_scale * ideal_gain(self.nominal, ref)
        self.context = DesignContext(
            scenario=scenario, nominal=self.nominal, A=A, B=B, reference=ref,
            alpha_m=0.0 if self.held is None else self.held.alpha_m,
            alpha_u=0.0 if self.held is None else self.held.alpha_u, K0=K0)
        self.design = law_call(law, "design", self.context, settings)
        ctrl = law_call(law, "block", self.context, self.design, settings)
        _check_law_block(law, ctrl)
        x0_law = np.asarray(law_call(law, "initial_state", self.context, ctrl), float)
        _check_law_state(law, ctrl, x0_law, self.context)
        ctrl = guard_block(law.name, ctrl)  # a fault mid-run is the law's, said so
        self.x0 = np.concatenate([sim.x0, ref.state(0.0), x0_law])
        self.output_names = STATE_NAMES + REFERENCE_NAMES + INPUT_NAMES \
            + tuple(member(law, "signals")) + ESTIMATE_NAMES \
            + (MEASURED_NAMES if self.noise is not None else ())
        # Divergence is judged on accepted states (_DivergenceEvent), not in the
        # right-hand side, which the solver also evaluates at rejected trial stages.
        self._evaluations = 0
        sensed = ()
        if self.noise is not None:  # the law reads the measured state
            sensed = (sensor_block(self.noise),)
            ctrl = dataclasses.replace(ctrl, inputs=tuple(
                MEASURED_NAMES[STATE_NAMES.index(u)] if u in STATE_NAMES else u
                for u in ctrl.inputs))
        self.blocks = (
            plant_block(self.truth, divergence_bound=None, label=law.name,
                        on_evaluation=self._count_evaluation, rate=self.rate),
            reference_block(ref), disturbance_block(self.held)) + sensed + (ctrl,)
        self.engine = sim.engine
        if self.engine == "compiled" and sim.method != "LSODA":
            # Its kernels judge a runaway state at every evaluation, trial stages
            # included: with another method a rejected stage would stop the run (the
            # false verdict of issue 14), so it integrates with LSODA only.
            note_not_compiled(law.name, f"the compiled engine integrates with LSODA only, "
                              f"and method = {sim.method!r}")
            self.engine = "fused"
        if self.engine == "compiled" and self.noise is not None and self.sample_time == 0.0:
            note_not_compiled(law.name, "the compiled engine does not model [sensing] noise "
                              "for a continuous-time controller")
            self.engine = "fused"
        #: The law's closed loop as compiled kernels (``engine = "compiled"`` only).
        self.compiled = None
        if self.engine == "compiled":
            self._build_compiled(law, settings, ref)
        if self.engine == "interconnect":
            self.system  # noqa: B018 - built now, so that its errors surface now
        #: The same blocks fused into one right-hand side with its exact Jacobian.
        self.fused = fuse(self.blocks, self.output_names, name=f"{law.name}_loop")
        self.state_names = self.fused.state_names
        if len(self.x0) != self.fused.nstates:
            raise ParameterError(f"{law.name}.initial_state",
                                 f"expected {self.fused.nstates - 8} values, got "
                                 f"{len(self.x0) - 8}")

    @functools.cached_property
    def system(self) -> control.InterconnectedSystem:
        """The model of record: the subsystems wired by name with control.interconnect.

        Built when first used (the ``interconnect`` engine builds it with the loop):
        the other engines integrate the same blocks without it.
        """
        import control  # deferred: python-control loads scipy.signal (1.9 s)

        return control.interconnect(
            [b.nlsys() for b in self.blocks], inplist=[], outlist=list(self.output_names),
            outputs=list(self.output_names), name=f"{self.law.name}_loop")

    def _build_compiled(self, law, settings, ref) -> None:
        compiled = member(law, "compiled")(self.context, self.design, settings)
        if compiled is None:
            note_not_compiled(law.name, "its compiled() returns None")
            self.engine = "fused"
            return
        if not HAVE_NUMBA:
            note_not_compiled(law.name, "numba is not installed; its kernels run as Python "
                              "through odeint")
        A, B = plant_matrices(self.truth)
        p = loop_parameters(
            A, np.hstack([B, B, np.eye(4)]), ref.Am, self.scenario.simulation.divergence_bound,
            np.zeros(6), compiled.parameters)
        # Compiled from numba's cache, now, or in the background while this run goes on
        # fused (gyroctl.warmup): no command waits for a compile longer than fused takes.
        n = len(self.x0)
        calls = [(f, (np.zeros(n), 0.0, p, np.zeros(4))) for f in (compiled.rhs,
                                                                  compiled.jacobian)]
        # The continuous kernels, which a background compile puts in the cache (a
        # sampled run's walk compiles the law's step and signals with it, gyroctl.sampled).
        calls.append((compiled.continuous_signals, (np.zeros((2, n)), p)))
        engine, why = warmup.engine_for(law.name, calls,
                                        work_estimate(self.scenario, self.t_final)[0],
                                        plugin_files())
        if engine == "fused":
            note_not_compiled(law.name, why)
            self.engine = "fused"
            return
        self.compiled = compiled
        self._compiled_p = p
        self._compiled_table = None if self.held is None else \
            np.hstack([self.held.matched, self.held.unmatched])
        # The recorded signals by name: plant and reference states, then the law's
        # (the measured state is the sampled loop's own: noise runs only sampled here).
        names = STATE_NAMES + REFERENCE_NAMES + tuple(compiled.signal_names)
        self._compiled_outputs = np.array([names.index(n) for n in self.output_names
                                           if n not in MEASURED_NAMES])

    def compiled_parameters(self, hold_index: int | None) -> np.ndarray:
        """The compiled kernels' parameter vector for the hold interval ``hold_index``.

        Parameters
        ----------
        hold_index : int, dict or None
            The interval of the held disturbance (``None``: no disturbance), or a
            segment's parameters from :meth:`segments` (hold interval and rate piece).

        Returns
        -------
        ndarray
        """
        rate_index = None
        if isinstance(hold_index, dict):  # a segment's parameters (segments)
            hold_index, rate_index = hold_index.get("hold_index"), hold_index.get("rate_index")
        p = self._compiled_p.copy()
        if self._compiled_table is not None and hold_index is not None:
            p[DISTURBANCE_SLICE] = self._compiled_table[hold_index]
        if rate_index is not None:
            p[RATE_SLICE] = self.rate.coefficients(rate_index)
        return p

    def _count_evaluation(self, t: float) -> None:
        # The work budget: every run ends, even one whose solver stalls.
        self._evaluations += 1
        if self._evaluations > self.scenario.simulation.max_evaluations:
            raise WorkBudgetError(self.controller, float(t),
                                  self.scenario.simulation.max_evaluations)

    def _schedules(self) -> list[tuple[str, Callable, Callable]]:
        """``(parameter, boundaries, indices)`` of each piecewise input of the loop.

        ``indices(times)`` gives the interval of each time (an array).
        """
        out = [("hold_index", None if self.held is None else self.held.boundaries,
                None if self.held is None else self.held._indices)]
        if self.rate.varies:
            out.append(("rate_index", self.rate.boundaries, self.rate._pieces))
        if self.noise is not None:
            out.append(("noise_index", self.noise.boundaries, self.noise._indices))
        if self.sample_time > 0.0:
            Ts = self.sample_time
            n = sample_count("controller.sample_time", self.t_final, Ts)
            out.append(("sample_index", lambda T: interval_boundaries(Ts, n, T),
                        lambda t: interval_indices(t, Ts, n)))
        return out

    def segments(self, grid: np.ndarray) -> list[tuple[float, float, dict]]:
        """``(start, end, params)`` of each integration segment.

        Segments end at every hold boundary of the disturbance, every piece of a
        time-varying rate, every sample of the sensing noise and every sample of a
        sampled controller, so that no solver step straddles a jump; ``params`` gives
        the blocks the segment's interval of each (``hold_index``, ``rate_index``,
        ``noise_index``, ``sample_index``; ``hold_index`` is ``None`` without a
        disturbance). The interconnect engine also ends one at each
        of 50 progress points (the fused engine reports progress from its right-hand
        side, so it needs no restarts for it; the compiled engine reports it at the
        end of each segment). The same segments as arrays: :meth:`segment_table`.

        Parameters
        ----------
        grid : ndarray
            The output times; a cut within round-off of one is put exactly on it.

        Returns
        -------
        list of tuple
        """
        edges, columns = self.segment_table(grid)
        columns = [(name, [None] * (len(edges) - 1) if col is None else col.tolist())
                   for name, col in columns.items()]
        return [(float(a), float(b), {name: col[j] for name, col in columns})
                for j, (a, b) in enumerate(zip(edges[:-1].tolist(), edges[1:].tolist(),
                                               strict=True))]

    def segment_table(self, grid: np.ndarray) -> tuple[np.ndarray, dict]:
        """The segments of :meth:`segments` as arrays (vectorised: a million samples).

        Parameters
        ----------
        grid : ndarray
            The output times.

        Returns
        -------
        edges : ndarray
            ``0 = edges[0] < ... < edges[-1] = t_final``; segment ``j`` is
            ``[edges[j], edges[j + 1]]``.
        columns : dict
            Each piecewise input's interval per segment (``hold_index``,
            ``rate_index``, ``noise_index``, ``sample_index``): an int array, or
            ``None`` (``hold_index`` without a disturbance).
        """
        T = self.t_final
        schedules = self._schedules()
        cuts = [] if self.engine in ("fused", "compiled") else [
            np.linspace(0.0, T, _PROGRESS_SEGMENTS + 1)[1:-1]]
        if self.held is not None:
            cuts.append(self.held.boundaries(T)[1:-1])
        for _name, boundaries, _ in schedules[1:]:
            cuts.append(np.asarray(boundaries(T), dtype=float))
        cuts = np.unique(np.concatenate(cuts)) if cuts else np.zeros(0)
        n = len(grid) - 1
        # A cut within round-off of an output time is put exactly on it.
        j = np.rint(cuts / T * n).astype(int)
        cuts = np.unique(np.where(np.abs(grid[j] - cuts) <= 1e-9 * T, grid[j], cuts))
        cuts = cuts[(cuts > 0.0) & (cuts < T)]
        tol = 1e-12 * T  # cuts one ulp apart are one cut
        if np.all(np.diff(cuts, prepend=0.0) > tol):
            kept = cuts.tolist()
        else:  # near-coincident cuts: merge them in order, each against the last kept
            kept = [0.0]
            for c in cuts.tolist():
                if c - kept[-1] > tol:
                    kept.append(c)
            kept = kept[1:]
        edges = [0.0, *kept]
        if T - edges[-1] <= tol:
            edges.pop()
        edges.append(T)
        edges = np.array(edges)
        mids = 0.5 * (edges[:-1] + edges[1:])
        return edges, {name: None if index is None else np.asarray(index(mids), dtype=int)
                       for name, _, index in schedules}


def build_closed_loop(scenario: Scenario, controller: str, t_final: float | None = None, *,
                      allow_discontinuous: bool = False) -> ClosedLoop:
    """Build the closed loop of the registered law ``controller``.

    ``allow_discontinuous=True`` skips the law's refusal of settings that the
    solvers cannot integrate faithfully (the sliding law with ``epsilon = 0``, the
    discontinuous law of eq 24), for use with a solver of your own.

    Parameters
    ----------
    scenario : Scenario
        What to simulate (plant, reference, gains, solver, disturbance, uncertainty).
    controller : str
        The registered law that closes the loop (:func:`gyroctl.controller_names`).
    t_final : float, optional
        Horizon (non-dimensional); default ``scenario.simulation.t_final``.
    allow_discontinuous : bool
        Build the sliding loop even with ``epsilon = 0`` (see :func:`build_closed_loop`).

    Returns
    -------
    ClosedLoop

    Raises
    ------
    ParameterError
        For an unknown controller, a bad horizon, or ``epsilon = 0`` without
        ``allow_discontinuous``.
    DesignError
        If the design cannot be used (no ``P``; singular ``lambda B``).
    """
    return ClosedLoop(scenario, controller, t_final, allow_discontinuous=allow_discontinuous)


#: A command whose runs need more solver steps than this (:func:`work_estimate`,
#: summed over its runs) gets a warning: about 3,000 time units at max_step = 0.05 with
#: the paper's held disturbance, some minutes of work on the default engine (measured:
#: fei2012, adaptive, 200 time units, 6,000 steps by this estimate, in 20 s of CPU).
WORK_WARNING = 1e5
#: A command whose runs need more solver steps than this is refused (days of work).
WORK_CEILING = 1e8
#: Solver steps per period of the fastest oscillation (reference or sine rate), at least.
_STEPS_PER_PERIOD = 10


def work_estimate(scenario: Scenario, t_final: float | None = None) -> tuple[float, str]:
    """The solver steps one run of ``scenario`` needs at least, and the key that drives it.

    The steps are the most of ``t_final / max_step``, 10 steps per period of the
    reference's fastest frequency, of a sine rate and of the plant's Coriolis coupling
    ``2 omega_z``, plus one restart per
    solver segment (rate breaks, sensing and controller samples, disturbance holds).
    A lower bound, so honest: a stiff loop takes smaller steps than these.

    Parameters
    ----------
    scenario : Scenario
        The run's settings.
    t_final : float, optional
        Its horizon (default ``scenario.simulation.t_final``).

    Returns
    -------
    (float, str)
        The steps, and the configuration key of the largest term.
    """
    sim = scenario.simulation
    T = sim.t_final if t_final is None else t_final
    ref = scenario.reference
    rate = rate_profile(scenario.rate, scenario.plant.omega_z, scenario.plant.w0)
    per_period = T * _STEPS_PER_PERIOD / (2.0 * math.pi)
    plant = scenario.plant.nondimensional()
    steps = {"simulation.max_step": T / sim.max_step,
             # the Coriolis coupling 2 omega_z turns the modes at that rate: a rate of
             # 1e9 rad/s (w0 = 1000 rad/s) a million times a time unit
             "plant.omega_z": per_period * 2.0 * abs(plant.omega_z),
             "reference.x_frequency": per_period * ref.x_frequency,
             "reference.y_frequency": per_period * ref.y_frequency,
             "rate.frequency": per_period * rate.omega}
    breaks = {"table": "rate.file", "ramp": "rate.end"}.get(scenario.rate.profile,
                                                             "rate.step_time")
    restarts = {breaks: float(rate.boundaries(T).size)}
    if scenario.sensing.active:
        restarts["sensing.sample_time"] = math.ceil(T / scenario.sensing.sample_time)
    if scenario.controller.sampled:
        restarts["controller.sample_time"] = math.ceil(T / scenario.controller.sample_time)
    if scenario.disturbance.active or held_realisation(scenario):
        restarts["disturbance.hold"] = math.ceil(T / scenario.disturbance.hold)
    terms = {**steps, **restarts}
    return max(steps.values()) + sum(restarts.values()), max(terms, key=terms.get)


def check_work(field: str, steps: float, what: str) -> str | None:
    """Judge a command's estimated work: refuse it beyond :data:`WORK_CEILING`, return
    a warning beyond :data:`WORK_WARNING`, else ``None``.

    Parameters
    ----------
    field : str
        The option or key that drives the size (named by the refusal).
    steps : float
        Solver steps at least, over all the command's runs (:func:`work_estimate`).
    what : str
        The runs, e.g. ``"4 runs of 20 time units"``.

    Returns
    -------
    str or None
        The warning's text.

    Raises
    ------
    ParameterError
        Naming ``field`` beyond the ceiling.
    """
    if steps > WORK_CEILING:
        raise ParameterError(field, f"{what} need an estimated {steps:.3g} solver steps at "
                             f"least, beyond the ceiling of {WORK_CEILING:g}; shorten the "
                             "horizon or run fewer or coarser runs")
    if steps > WORK_WARNING:
        return (f"{what} need an estimated {steps:.3g} solver steps at least (more than "
                f"{WORK_WARNING:g}); this may take very long")
    return None

# A reference at frequency 50 took 2 s per 0.5 time units (sliding), at 100 17 s: the
# cost grows about as t_final * frequency^2; the presets are at 100 * 6.71^2 = 4.5e3.
_LONG_REFERENCE = 2e4


def long_run_warning(loop: ClosedLoop) -> str | None:
    """A warning when the settings of ``loop`` imply a very long run, else ``None``.

    The estimate is coarse: the number of steps that ``max_step`` forces, the
    horizon times the square of the reference's fastest frequency, and for the
    sliding controller the horizon in units of its boundary layer's time constant
    ``epsilon / rho``, which the solver must resolve.

    Parameters
    ----------
    loop : ClosedLoop
        The built loop.

    Returns
    -------
    str or None
        What makes the run long and that ``max_evaluations`` bounds it.
    """
    if not isinstance(loop, ClosedLoop):
        raise ParameterError("loop", f"expected a ClosedLoop, got {type(loop).__name__}")
    sim = loop.scenario.simulation
    budget = f"it stops after [simulation] max_evaluations = {sim.max_evaluations:,}"
    steps, key = work_estimate(loop.scenario, loop.t_final)
    if steps > WORK_WARNING:
        return (f"{loop.controller}: {steps:.3g} solver steps at least (driven by {key}); "
                f"the run may take very long ({budget})")
    ref = loop.scenario.reference
    fastest = max(ref.x_frequency, ref.y_frequency)
    if loop.t_final * fastest**2 > _LONG_REFERENCE:
        return (f"{loop.controller}: a reference at frequency {fastest:g} over t_final = "
                f"{loop.t_final:g}; the run may take very long ({budget})")
    return member(loop.law, "long_run_warning")(loop.scenario.settings(loop.controller),
                                                loop.t_final, budget)


def simulate(scenario: Scenario, controller: str, *, t_final: float | None = None,
             progress: Callable[[float, float], None] | None = None) -> SimulationResult:
    """Simulate one controller on ``scenario``.

    Parameters
    ----------
    scenario : Scenario
        What to simulate (plant, reference, gains, solver, disturbance, uncertainty).
    controller : str
        The registered law that closes the loop (:func:`gyroctl.controller_names`).
    t_final : float, optional
        Horizon (non-dimensional); default ``scenario.simulation.t_final``.
    progress : callable, optional
        Called as ``progress(t_done, t_final)`` after each segment.

    Returns
    -------
    SimulationResult
        Sampled at ``scenario.simulation.n_points`` equally spaced times.

    Raises
    ------
    DivergenceError
        If a state the solver accepts is NaN/inf or exceeds ``divergence_bound``, or
        the solver fails.
    WorkBudgetError
        If the run needs more than ``max_evaluations`` right-hand-side evaluations.

    Examples
    --------
    >>> from gyroctl import load_scenario
    >>> r = simulate(load_scenario("benchmark"), "adaptive", t_final=0.5)
    >>> r.X.shape, r.K.shape
    ((2001, 4), (2001, 2, 4))
    """
    return run_closed_loop(build_closed_loop(scenario, controller, t_final), progress=progress)


def run_closed_loop(loop: ClosedLoop, *,
                    progress: Callable[[float, float], None] | None = None) -> SimulationResult:
    """Simulate a loop built by :func:`build_closed_loop` (see :func:`simulate`).

    Parameters
    ----------
    loop : ClosedLoop
        The built loop; ``loop.engine`` decides how it is integrated.
    progress : callable, optional
        Called as ``progress(t_done, t_final)`` as the integration advances.

    Returns
    -------
    SimulationResult

    Raises
    ------
    DivergenceError
        If a state the solver accepts is NaN/inf or exceeds ``divergence_bound``, or
        the solver fails.
    WorkBudgetError
        If the run needs more than ``max_evaluations`` right-hand-side evaluations.
    """
    if not isinstance(loop, ClosedLoop):
        raise ParameterError("loop", f"expected a ClosedLoop from build_closed_loop, got "
                             f"{type(loop).__name__}")
    if progress is not None and not callable(progress):
        raise ParameterError("progress", f"expected a callable, got {progress!r}")
    if loop.engine == "compiled":  # its kernels may still be compiling (warmup.overlapped)
        warmup.settle(loop.controller)
    if loop.sample_time > 0.0:  # a sampled-data controller
        return run_sampled(loop, progress)
    controller = loop.controller
    sim = loop.scenario.simulation
    T = loop.t_final
    grid = np.linspace(0.0, T, sim.n_points)
    grid_set = set(grid.tolist())
    event = _DivergenceEvent(sim.divergence_bound)
    kwargs = {"rtol": sim.rtol, "atol": sim.atol, "max_step": sim.max_step,
              "events": event}
    loop._evaluations = 0
    # The compiled kernels' [stopped, time, evaluations, budget] (gyroctl.compiled).
    loop._compiled_status = np.array([0.0, 0.0, 0.0, float(sim.max_evaluations)])
    step = {"fused": _fused_segment, "compiled": _compiled_segment,
            "interconnect": _interconnect_segment}[loop.engine]
    x = loop.x0
    times, states, outputs = [], [], []
    start = time.perf_counter()
    for i, (a, b, params) in enumerate(loop.segments(grid)):
        inner = grid[(grid > a) & (grid < b)]
        T_seg = np.concatenate([[a], inner, [b]])
        try:
            seg_x, seg_y = step(loop, T_seg, x, params, sim.method, kwargs, progress)
        except _SolverFailure as exc:  # solve_ivp failed (step size collapse etc.)
            # Only the solver's own failures: an exception of a progress callback
            # propagates as itself.
            raise DivergenceError(controller, exc.time,
                                  f"{exc} (in the segment [{a:.6g}, {b:.6g}])") from None
        if event.reason is not None:
            raise DivergenceError(controller, event.time, event.reason)
        keep = np.array([(j > 0 or i == 0) and t in grid_set for j, t in enumerate(T_seg)])
        times.append(T_seg[keep])
        states.append(seg_x[:, keep])
        outputs.append(seg_y[:, keep])
        x = seg_x[:, -1]
        if not np.all(np.isfinite(x)):
            raise DivergenceError(controller, float(b), "NaN or inf in the state")
        if progress is not None:
            progress(b, T)
    wall = time.perf_counter() - start
    t = np.concatenate(times)
    xs = np.concatenate(states, axis=1).T
    ys = np.concatenate(outputs, axis=1).T
    return build_result(loop, t, xs, ys, wall)




class _SolverFailure(Exception):
    """``solve_ivp`` stopped early; ``time`` is the last time it reached."""

    def __init__(self, message: str, time: float):
        super().__init__(message)
        self.time = time


class _DivergenceEvent:
    """A terminal ``solve_ivp`` event: a plant state leaves ``divergence_bound``.

    ``solve_ivp`` evaluates events on accepted steps only (and on their dense
    output), so a trial stage that the solver rejects is never judged. Evaluating
    it does not change the solution.
    """

    terminal = True
    direction = 0.0

    def __init__(self, bound: float):
        self.bound = bound
        self.reason: str | None = None
        self.time = 0.0

    def __call__(self, t: float, y: np.ndarray) -> float:
        size = float(np.max(np.abs(y[:4])))  # the plant's states come first
        if size <= self.bound:
            return self.bound - size
        if self.reason is None:  # the first accepted state beyond the bound
            self.time = float(t)
            self.reason = ("NaN or inf in the state" if not np.isfinite(size) else
                           f"|state| = {size:.3g} > divergence_bound = {self.bound:g}")
        return -1.0


def _interconnect_segment(loop, T_seg, x, params, method, kwargs, progress):
    try:
        import control  # deferred: python-control loads scipy.signal (1.9 s)

        resp = control.input_output_response(
            loop.system, T_seg, 0.0, x, params=params, return_x=True,
            solve_ivp_method=method, solve_ivp_kwargs=kwargs)
    except GyroctlError:
        raise
    except RuntimeError as exc:  # python-control's report of a failed solve_ivp
        # python-control evaluates every output before any update function, and a
        # NaN never equals itself, so NaN signals surface as an "algebraic loop".
        reason = "NaN or inf in the signals" if "algebraic loop" in str(exc) else str(exc)
        raise _SolverFailure(reason, float(T_seg[0])) from None
    return resp.states, resp.outputs


def _fused_segment(loop, T_seg, x, params, method, kwargs, progress):
    rhs, jac, outputs = loop.fused.bind(params)
    if progress is not None:  # report as the solver passes each 2 % of the horizon
        rhs = _reporting(rhs, progress, T_seg[0], loop.t_final)
    jac_kw = {"jac": jac} if method in IMPLICIT_METHODS else {}
    sol = solve_ivp(rhs, (T_seg[0], T_seg[-1]), x, method=method, t_eval=T_seg,
                    **jac_kw, **kwargs)
    if sol.status == 1:  # the divergence event stopped it
        return sol.y, None
    if sol.status != 0 or sol.y.shape[1] != len(T_seg):
        raise _SolverFailure(f"solve_ivp ({method}) failed: {sol.message}",
                             float(sol.t[-1]) if len(sol.t) else float(T_seg[0]))
    ys = np.column_stack([outputs(t, sol.y[:, j]) for j, t in enumerate(T_seg)])
    return sol.y, ys


def _compiled_segment(loop, T_seg, x, params, method, kwargs, progress):
    c, status, event = loop.compiled, loop._compiled_status, kwargs["events"]
    p = loop.compiled_parameters(params)
    if method == "LSODA":  # odeint: the same LSODA, its step loop in Fortran
        max_step = kwargs["max_step"]
        x = np.ascontiguousarray(x, dtype=float)  # odeint's state arrays: the same type
        if getattr(loop, "_compiled_direct", None) is None:  # once a loop: same types
            loop._compiled_direct = tuple(direct_call(f, x, float(T_seg[0]), p, status)
                                          for f in (c.rhs, c.jacobian))
        rhs, jacobian = loop._compiled_direct
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ODEintWarning)  # reported below, as solve_ivp's
            qs, info = odeint(rhs, x, T_seg, args=(p, status), Dfun=jacobian,
                              rtol=kwargs["rtol"], atol=kwargs["atol"],
                              hmax=0.0 if not np.isfinite(max_step) else max_step,
                              mxstep=_ODEINT_MXSTEP, tcrit=T_seg[-1:], full_output=True)
        ok = info["message"] == "Integration successful."
        # After a failure only the outputs the solver reached are states.
        reached = np.concatenate([[True], info["tcur"] >= T_seg[1:]])
        n_valid = len(T_seg) if ok else int(np.argmin(reached)) if not reached.all() \
            else len(T_seg)
        message = info["message"]
    else:
        sol = solve_ivp(lambda t, q: c.rhs(q, t, p, status), (T_seg[0], T_seg[-1]), x,
                        method=method, t_eval=T_seg, rtol=kwargs["rtol"], atol=kwargs["atol"],
                        max_step=kwargs["max_step"],
                        **({"jac": lambda t, q: c.jacobian(q, t, p, status)}
                           if method in IMPLICIT_METHODS else {}))
        qs, n_valid, message = sol.y.T, sol.y.shape[1], sol.message
        ok = sol.status == 0 and n_valid == len(T_seg)
    loop._evaluations = int(status[2])
    stop = status[1] if status[0] != 0.0 else np.inf
    # Divergence on the states the solver returned, as the other engines' event judges
    # accepted states; the crossing time interpolated between two outputs.
    n_judged = n_valid if not np.isfinite(stop) else int(np.searchsorted(T_seg, stop, "right"))
    size = np.max(np.abs(qs[:n_judged, 0:4]), axis=1)
    beyond = np.flatnonzero(~(size <= event.bound))  # NaN is beyond
    if beyond.size:
        j = int(beyond[0])
        event(T_seg[j], qs[j])  # records the verdict in the event's own words
        if j > 0 and np.isfinite(size[j]):
            event.time = float(T_seg[j - 1] + (T_seg[j] - T_seg[j - 1])
                               * (event.bound - size[j - 1]) / (size[j] - size[j - 1]))
        return qs.T, None
    if status[0] == OUT_OF_BUDGET:
        raise WorkBudgetError(loop.controller, float(status[1]),
                              loop.scenario.simulation.max_evaluations)
    if status[0] == RUNAWAY and np.isfinite(event.bound) and event.bound < RUNAWAY_BOUND:
        # It ran away between two output times: past the bound before it overflowed.
        event.time = float(status[1])
        event.reason = (f"|state| > divergence_bound = {event.bound:g} (beyond "
                        f"{RUNAWAY_BOUND:g} by t = {event.time:.6g}, between two output times)")
        return qs.T, None
    if status[0] == RUNAWAY:
        raise _SolverFailure(f"a state overflowed (|state| > {RUNAWAY_BOUND:g} or NaN)",
                             float(status[1]))
    if not ok:
        raise _SolverFailure(f"{'odeint' if method == 'LSODA' else 'solve_ivp'} ({method}) "
                             f"failed: {message}", float(T_seg[max(n_valid - 1, 0)]))
    qs = np.ascontiguousarray(qs)
    signals = np.hstack([qs[:, 0:8], c.continuous_signals(qs, p)])
    return qs.T, signals[:, loop._compiled_outputs].T


# odeint's limit of steps between two output times (solve_ivp has none; the work
# budget, counted by the kernels, bounds the run).
_ODEINT_MXSTEP = 100_000_000


def _reporting(rhs, progress, t0, t_final):
    step = t_final / _PROGRESS_SEGMENTS
    next_report = [(np.floor(t0 / step) + 1) * step]

    def wrapped(t, q):
        if t >= next_report[0] and t < t_final:
            progress(float(t), t_final)
            next_report[0] = (np.floor(t / step) + 1) * step
        return rhs(t, q)

    return wrapped


def _check_law_block(law, block) -> None:
    """A law's block must be named after it and produce the signals the loop records."""
    if block.name != law.name:
        raise ParameterError(f"{law.name}.block", f"the block must be named {law.name!r}, "
                             f"got {block.name!r}")
    missing = [s for s in INPUT_NAMES + ESTIMATE_NAMES + tuple(member(law, "signals"))
               if s not in block.outputs]
    if missing:
        raise ParameterError(f"{law.name}.block", f"the block has no outputs {missing}")
    allowed = set(STATE_NAMES + REFERENCE_NAMES)
    extra = [u for u in block.inputs if u not in allowed]
    if extra:
        raise ParameterError(f"{law.name}.block", f"inputs {extra} are not signals of the "
                             f"loop (allowed: {', '.join(sorted(allowed))})")


def _check_law_state(law, block, x0, context) -> None:
    """The law's initial state fits its block, is finite, and its equations evaluate."""
    field = f"{law.name}.block"
    if len(set(block.states)) != len(block.states):
        raise ParameterError(field, f"state names repeat: {list(block.states)}")
    if x0.shape != (len(block.states),):
        raise ParameterError(f"{law.name}.initial_state", f"expected {len(block.states)} "
                             f"values, got shape {x0.shape}")
    if not np.all(np.isfinite(x0)):
        raise ParameterError(f"{law.name}.initial_state", "entries must be finite")
    if block.states and not set(block.states) & set(GAIN_STATE_NAMES) \
            and type(law).initial_state is Controller.initial_state:
        warnings.warn(f"{law.name}: no state is named like K^T ({GAIN_STATE_NAMES[0]}, "
                      "...), so every state starts at 0, not at K(0); override "
                      "initial_state to start elsewhere", UserWarning, stacklevel=3)
    u = np.concatenate([context.reference.state(0.0), context.reference.state(0.0)])
    u = np.array([dict(zip(STATE_NAMES + REFERENCE_NAMES, u, strict=True))[n]
                  for n in block.inputs])
    for what, fn, n in (("update", block.update, len(block.states)),
                        ("output", block.output, len(block.outputs))):
        if fn is None or (what == "update" and not block.states):
            continue
        try:
            value = np.asarray(fn(0.0, x0, u, dict(block.params)), dtype=float)
        except GyroctlError:
            raise
        except (Exception, SystemExit) as exc:
            raise law_failure(law.name, what, exc, 0.0) from exc
        if value.shape != (n,):
            raise ParameterError(field, f"its {what} function returns shape {value.shape}, "
                                 f"expected ({n},) (one value per "
                                 f"{'state' if what == 'update' else 'output'})")

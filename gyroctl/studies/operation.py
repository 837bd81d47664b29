"""Studies of the gyroscope in operation: rate bandwidth, Allan deviation, sample time.

:func:`rate_bandwidth` drives a small sinusoidal rate around the base rate at a set of
frequencies and measures, for every registered law, the gain and phase of its
estimate against the true rate (:func:`gyroctl.bandwidth.sinusoid_response`): a
python-control ``FrequencyResponseData`` per law and its -3 dB bandwidth.

:func:`allan_study` runs one long stationary run per law with the scenario's noise
(disturbance and/or sensing noise), takes the rate estimate after the transient and
computes its overlapping Allan deviation (:func:`gyroctl.allan.allan_deviation`):
angle random walk and bias instability, in datasheet units.

:func:`sample_time_limit` finds the largest sample time of a sampled-data law
(:mod:`gyroctl.sampled`) that keeps tracking stable and identifies ``Omega_z``;
:func:`holding_sample_time`, for a run that diverged, the largest below its own at
which the same run holds, and :func:`sample_time_reason` says so in one sentence
(:func:`diverged_at_sample_time`: the studies' failed runs).

All run on the ``compiled`` engine by default (``engine=None`` keeps the
scenario's): their runs are long, thousands of time units.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field

import numpy as np

from .. import _checks, warmup
from ..allan import (
    MIN_SAMPLES,
    RECORD_DT,
    AllanRecorder,
    AllanResult,
    BiasInstability,
    bias_instability,
    flicker_source,
    ls_block,
)
from ..bandwidth import (
    Bandwidth,
    SinusoidResponse,
    bandwidth_records,
    frequency_response,
    half_power_bandwidth,
    sinusoid_response,
)
from ..config import Scenario
from ..controllers import get_controller, resolve_controllers
from ..errors import (
    DivergenceError,
    HorizonError,
    LawError,
    NonFiniteSignalError,
    ParameterError,
    WorkBudgetError,
)
from ..information import floor_from_information, floor_note, floor_reason
from ..metrics import relative_error, rms_tracking_error
from ..plant import INPUT_NAMES
from ..sampled import stream_sampled
from ..sensing import MAX_SAMPLES, streams
from ..settings import DEFAULT_MAX_EVALUATIONS, ENGINES
from ..simulation import build_closed_loop, simulate, work_estimate
from ..thermal import thermal_force
from . import runner
from .conditions import condition_overrides

__all__ = ["RateBandwidth", "rate_bandwidth", "default_frequencies", "AllanStudy",
           "allan_study", "BANDWIDTH_FRACTIONS", "DEFAULT_ALLAN_T_FINAL", "SampleTimeLimit",
           "sample_time_limit", "horizon_overrides", "HOLD_HORIZON", "holding_sample_time",
           "sample_time_reason", "diverged_at_sample_time"]

#: Default test frequencies as fractions of the drive frequency, the lower reference
#: frequency ``min(x_frequency, y_frequency) w0 / 2 pi`` (Hz): the estimate follows
#: the rate up to about the drive frequency (measured on the presets).
BANDWIDTH_FRACTIONS = (0.01, 0.03, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0)
#: Samples of the record per period of the test sine (at least).
_SAMPLES_PER_PERIOD = 40
#: Periods of the test sine in the fitted window, and before it (the transient).
_WINDOW_PERIODS, _SETTLE_PERIODS = 4, 2
#: Time units (at least) before the window and in it.
_SETTLE_TIME, _WINDOW_TIME = 20.0, 20.0
#: Largest output grid of one run.
_MAX_POINTS = 1_000_000
#: Test periods allowed (time units): the longest keeps a run within 6e5 time units;
#: the shortest is sampled 40 times per period within the largest grid.
_LONGEST_PERIOD, _SHORTEST_PERIOD = 1e5, 0.05


def _budget(scenario: Scenario, t_final: float) -> int:
    """The scenario's work budget, scaled from its horizon to ``t_final`` (never less)."""
    sim = scenario.simulation
    return _scaled_budget(sim.max_evaluations, sim.t_final, t_final)


def _scaled_budget(max_evaluations: int, horizon: float, t_final: float) -> int:
    return int(min(10**12, max(max_evaluations,
                               math.ceil(max_evaluations * t_final / horizon))))


def horizon_overrides(data: dict, t_final: float) -> dict:
    """The overrides that load the scenario of ``data`` (:func:`gyroctl.config.scenario_data`)
    on a study's horizon ``t_final``: its work budget scaled as the study scales it.

    Loaded with them, every limit that depends on the horizon (sample counts, hold
    intervals, the rate's extremes) is judged on the horizon that runs, not on the
    file's. Where the file's own horizon or budget is not a positive number the
    overrides are empty, so that loading names the user's key.

    Parameters
    ----------
    data : dict
        The merged keys of a preset and a file, as :func:`gyroctl.config.scenario_data`
        returns them.
    t_final : float
        The study's horizon (time units).

    Returns
    -------
    dict
        ``{"simulation": {"t_final": ..., "max_evaluations": ...}}``, or ``{}``.

    Examples
    --------
    >>> from gyroctl.config import scenario_data
    >>> horizon_overrides(scenario_data("benchmark")[0], 5000.0)["simulation"]["t_final"]
    5000.0
    """
    sim = data.get("simulation", {})
    horizon, budget = sim.get("t_final"), sim.get("max_evaluations", DEFAULT_MAX_EVALUATIONS)
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool)
               and math.isfinite(v) and v > 0 for v in (horizon, budget)):
        return {}
    return {"simulation": {"t_final": float(t_final),
                           "max_evaluations": _scaled_budget(int(budget), horizon, t_final)}}


def default_frequencies(scenario: Scenario) -> tuple[float, ...]:
    """The default test frequencies (Hz): :data:`BANDWIDTH_FRACTIONS` of the drive frequency.

    Parameters
    ----------
    scenario : Scenario
        Its reference and ``w0`` set the drive frequency.

    Returns
    -------
    tuple of float

    Examples
    --------
    >>> from gyroctl import load_scenario
    >>> round(default_frequencies(load_scenario("benchmark"))[-1])
    2440
    """
    ref = scenario.reference
    drive = min(ref.x_frequency, ref.y_frequency) * scenario.plant.w0 / (2.0 * math.pi)
    return tuple(float(f"{c * drive:.4g}") for c in BANDWIDTH_FRACTIONS)


def check_refine(refine: object) -> int:
    """``refine``, the bisection steps of a search (:func:`sample_time_limit`, the
    datasheet's range): an integer from 0 to 10, or raise naming it (the one rule)."""
    return _checks.integer("refine", refine, 0, 10, what="an integer in [0, 10]")


def _engine(engine: str | None, field: str = "engine") -> str | None:
    return None if engine is None else _checks.one_of(field, engine, ENGINES)


@dataclass(frozen=True, eq=False)
class RateBandwidth:
    """The rate bandwidth of each law (:func:`rate_bandwidth`).

    Attributes
    ----------
    scenario : Scenario
        The study's scenario (before the test sines).
    condition : str
        The condition the runs were made under (:mod:`gyroctl.studies.conditions`).
    frequencies_hz : tuple of float
        The test frequencies.
    amplitude_rad_s : float
        The test sine's amplitude about the base rate.
    responses : dict of str to control.FrequencyResponseData
        Per law: ``Omega_hat / Omega_z`` at the test frequencies.
    bandwidth : dict of str to Bandwidth
        Per law: the -3 dB bandwidth (:func:`gyroctl.bandwidth.half_power_bandwidth`).
    fits : dict of str to list of SinusoidResponse
        Per law, per frequency: the fit (its residuals flag a nonlinear response).
    run_seconds : dict of str to float
        Per law: the wall time of its runs.
    failures : dict of str to str
        Per law whose run at some frequency diverged or raised: why (the law is left
        out of ``responses``, ``bandwidth`` and ``fits``).
    engines : dict of str to str
        Per law: the engine its runs went on (:attr:`gyroctl.results.SimulationResult.engine`;
        engines joined by ``+`` if its runs went on several).
    """

    scenario: Scenario
    condition: str
    frequencies_hz: tuple[float, ...]
    amplitude_rad_s: float
    responses: dict
    bandwidth: dict[str, Bandwidth]
    fits: dict[str, list[SinusoidResponse]]
    run_seconds: dict[str, float] = field(default_factory=dict)
    failures: dict[str, str] = field(default_factory=dict)
    engines: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """``{law: {bandwidth_hz, frequencies_hz, gain, phase_deg, ...}}`` (``bandwidth.json``).

        Each law's entry also carries the reason when no bandwidth was found and the
        fits' largest output residual (relative to the amplitude).

        Returns
        -------
        dict
        """
        records = bandwidth_records(self.responses) if self.responses else {}
        for law, rec in records.items():
            rec["reason"] = self.bandwidth[law].reason
            rec["largest_fit_residual"] = max(f.output_residual for f in self.fits[law])
        records.update({law: {"bandwidth_hz": None, "reason": why}
                        for law, why in self.failures.items()})
        return records

    def metadata(self) -> dict:
        """How the study was run (``bandwidth_study.json``).

        Returns
        -------
        dict
        """
        return {"scenario": self.scenario.name, "condition": self.condition,
                "amplitude_rad_s": self.amplitude_rad_s,
                "frequencies_hz": list(self.frequencies_hz),
                "engines": self.engines, "run_seconds": self.run_seconds}


def _recorded(outcomes: list[runner.Outcome]) -> list[dict]:
    """The task functions' dicts, ``{"failure": why}`` for a run that diverged or whose
    law raised: an outcome of the study, recorded, not the end of it."""
    return [o.value if o.error is None else {"failure": str(o.error)} for o in outcomes]


def _bandwidth_task(task: dict, report=None) -> dict:
    """One test frequency of one law, on a worker: plain data in and out."""
    fit, seconds, engine = _bandwidth_run(runner.task_scenario(task), task["law"],
                                          task["frequency"], task["amplitude"], task["settle"])
    return {"fit": fit, "seconds": seconds, "engine": engine}



def _bandwidth_run(scenario: Scenario, law: str, f_hz: float, amplitude: float,
                   settle: float | None) -> tuple[SinusoidResponse, float, str]:
    w0 = scenario.plant.w0
    run, T, window = _bandwidth_scenario(scenario, f_hz, amplitude, settle)
    start = time.perf_counter()
    r = simulate(run, law)
    seconds = time.perf_counter() - start
    try:
        fit = sinusoid_response(r.t, r.estimates["omega_z"], r.omega_z_true, f_hz / w0,
                                window=(T - window, T))
    except ParameterError as exc:
        if exc.field != "u":
            raise
        raise ParameterError("amplitude_rad_s", f"{amplitude:g} rad/s is too small a test "
                             f"sine to measure: the true rate {exc.message}") from None
    return fit, seconds, r.engine


def _bandwidth_scenario(scenario: Scenario, f_hz: float, amplitude: float,
                        settle: float | None) -> tuple[Scenario, float, float]:
    """The run at test frequency ``f_hz``: its scenario, horizon and fitted window."""
    period = scenario.plant.w0 / f_hz  # time units
    t_settle = max(_SETTLE_TIME, _SETTLE_PERIODS * period) if settle is None else settle
    window = period * math.ceil(max(_WINDOW_TIME, _WINDOW_PERIODS * period) / period)
    T = t_settle + window
    n = min(_MAX_POINTS, max(2001, math.ceil(T / period * _SAMPLES_PER_PERIOD) + 1))
    run = scenario.with_overrides({
        "rate": {"profile": "sine", "amplitude": amplitude, "frequency": f_hz},
        "simulation": {"t_final": T, "n_points": n,
                       "max_evaluations": _budget(scenario, T)}})
    return run, T, window


def _work(scenario: Scenario) -> float:

    return work_estimate(scenario)[0]


def _test_frequencies(scenario: Scenario, frequencies_hz: Sequence[float] | None
                      ) -> tuple[float, ...]:
    """The bandwidth study's test frequencies (Hz): checked, sorted, within the periods
    a run can resolve and afford."""
    if frequencies_hz is None:
        return default_frequencies(scenario)
    freqs = tuple(_checks.array("frequencies_hz", frequencies_hz, ndim=1,
                                finite_entries=True).tolist())
    if not freqs or min(freqs) <= 0.0 or len(set(freqs)) != len(freqs):
        raise ParameterError("frequencies_hz", f"expected distinct frequencies > 0 Hz, "
                             f"got {_checks.show(list(freqs))}")
    freqs = tuple(sorted(freqs))
    w0 = scenario.plant.w0
    slow, fast = w0 / freqs[0], w0 / freqs[-1]  # periods, time units
    if slow > _LONGEST_PERIOD:
        raise ParameterError("frequencies_hz", f"{freqs[0]:g} Hz has a period of "
                             f"{slow:.3g} time units: its run would take more than "
                             f"{_WINDOW_PERIODS + _SETTLE_PERIODS} x {_LONGEST_PERIOD:g}; "
                             f"the lowest frequency allowed is {w0 / _LONGEST_PERIOD:.3g} Hz")
    if fast < _SHORTEST_PERIOD:
        raise ParameterError("frequencies_hz", f"{freqs[-1]:g} Hz has a period of "
                             f"{fast:.3g} time units, below {_SHORTEST_PERIOD:g}: the "
                             f"record cannot resolve it; the highest frequency allowed "
                             f"is {w0 / _SHORTEST_PERIOD:.3g} Hz")
    return freqs


def rate_bandwidth(scenario: Scenario, controllers: str | Sequence[str] = "all", *,
                   frequencies_hz: Sequence[float] | None = None,
                   amplitude_rad_s: float | None = None, condition: str = "nominal",
                   engine: str | None = "compiled", settle: float | None = None,
                   workers: int | None = None,
                   progress: Callable[[int, int], None] | None = None,
                   work: Callable[[float, str], None] | None = None,
                   executor: Executor | None = None) -> RateBandwidth:
    """The frequency response of each law's rate estimate to a sinusoidal rate.

    For each frequency ``f`` the plant turns at ``Omega_0 + a sin(2 pi f t)``; each
    run starts on the reference (``x0 = Xm(0)``) with the ideal gain of the nominal
    plant (``k0_scale = 1``), so that under the nominal condition the estimate starts
    at the truth and only the test sine moves it. After a settling time (2 periods,
    at least 20 time units) the estimate and the true rate are fitted over whole
    periods (4, at least 20 time units) with a sine, an offset and a trend; the gain
    and phase of the estimate against the truth make the response.

    Parameters
    ----------
    scenario : Scenario
        The plant, the laws' settings and the solver.
    controllers : str or sequence of str
        Registered laws (``"all"``, ``"both"``, names).
    frequencies_hz : sequence of float, optional
        Test frequencies, Hz (default :func:`default_frequencies`).
    amplitude_rad_s : float, optional
        Amplitude of the test sine, rad/s (default 5 % of ``|omega_z|``, 1 rad/s for a
        zero base rate): small, so that the response is linear.
    condition : str
        The condition of the runs (default ``"nominal"``: the response of the
        estimator itself, not of a disturbance).
    engine : str or None
        The engine of the runs (default ``"compiled"``; None: the scenario's).
    settle : float, optional
        Time units before the fitted window (default above); raise it under the
        ``uncertain`` condition, where the estimate must first converge.
    workers : int, optional
        Worker processes for the runs, an integer >= 1 (default one per CPU; 1 runs
        them in this process), capped to the CPUs and to the runs
        (the rule of every ``--workers``). The numbers do not depend on it.
    progress : callable, optional
        Called as ``progress(done, total)`` after each run.
    work : callable, optional
        Called before any run as ``work(steps, what)`` with the solver steps all the
        runs need at least (:func:`gyroctl.simulation.work_estimate`); it may raise to
        refuse them (the command line's :func:`gyroctl.simulation.check_work`).
    executor : concurrent.futures.Executor, optional
        Run the runs on it (a Dask client's ``get_executor()``) instead of a pool of
        ``workers`` processes.

    Returns
    -------
    RateBandwidth

    Raises
    ------
    ParameterError
        For bad frequencies, amplitude or settings (naming the argument).
    WorkBudgetError
        If a run cannot be completed within its work budget. A run that diverges,
        or whose law raises, is recorded in ``failures`` and the study goes on.
    """
    _checks.instance("scenario", scenario, Scenario)
    laws = resolve_controllers(controllers, "controllers")
    engine = _engine(engine)
    freqs = _test_frequencies(scenario, frequencies_hz)
    omega0 = scenario.plant.omega_z
    amplitude = (0.05 * abs(omega0) if omega0 != 0.0 else 1.0) if amplitude_rad_s is None \
        else _checks.positive("amplitude_rad_s", amplitude_rad_s)
    if settle is not None:
        settle = _checks.nonnegative("settle", settle)
    overrides = condition_overrides(scenario, condition)
    overrides["simulation"] = {"k0_scale": 1.0,
                               "x0": scenario.reference.state(0.0).tolist(),
                               **({"engine": engine} if engine is not None else {})}
    base = scenario.with_overrides(overrides)
    workers = runner.check_workers(workers)
    if work is not None:
        runs = [_bandwidth_scenario(base, f, amplitude, settle) for f in freqs]
        work(len(laws) * sum(_work(run) for run, _, _ in runs),
             f"{len(laws) * len(freqs)} runs of "
             f"{sum(T for _, T, _ in runs) / len(freqs):.3g} time units on average")
    tasks = [runner.make_task(base, law, frequency=f, amplitude=amplitude, settle=settle)
             for law in laws for f in freqs]
    outcomes = iter(_recorded(runner.run_tasks(_bandwidth_task, tasks, executor=executor,
                                               workers=workers, progress=progress,
                                               plan=True)))
    responses, bandwidth, fits, seconds, failures, engines = {}, {}, {}, {}, {}, {}
    for law in laws:
        fits[law], seconds[law], ran = [], 0.0, set()
        for f in freqs:
            outcome = next(outcomes)
            if "failure" in outcome:
                failures.setdefault(law, f"at {f:g} Hz: {outcome['failure']}")
                continue
            fits[law].append(outcome["fit"])
            seconds[law] += outcome["seconds"]
            ran.add(outcome["engine"])
        if ran:
            engines[law] = "+".join(sorted(ran))
        if law in failures:
            del fits[law]
            continue
        responses[law] = frequency_response(freqs, [x.gain for x in fits[law]],
                                            [x.phase_deg for x in fits[law]], name=law)
        bandwidth[law] = half_power_bandwidth(responses[law])
    return RateBandwidth(scenario=base, condition=condition, frequencies_hz=freqs,
                         amplitude_rad_s=amplitude, responses=responses,
                         bandwidth=bandwidth, fits=fits, run_seconds=seconds,
                         failures=failures, engines=engines)


#: Default horizon of the Allan-deviation runs (time units; 5 s at w0 = 1000 rad/s).
DEFAULT_ALLAN_T_FINAL = 5000.0
#: Default output interval of the Allan-deviation runs (time units; 10 kHz at w0 = 1000).
_ALLAN_DT = RECORD_DT


@dataclass(frozen=True, eq=False)
class AllanStudy:
    """The Allan deviation of each law's rate estimate (:func:`allan_study`).

    Attributes
    ----------
    scenario : Scenario
        The scenario of the runs (horizon and output grid set by the study).
    transient : float
        Time units left out at the start.
    results : dict of str to AllanResult
        Per law.
    mean_error_rad_s : dict of str to float
        Per law: the mean of ``Omega_hat - Omega_z`` after the transient (the bias the
        Allan deviation does not show).
    run_seconds : dict of str to float
        Per law: the wall time of its run.
    floors : dict of str to FloorComparison
        Per law: its ARW against the thermomechanical floor of its own record.
    baseline : dict of str to FloorComparison or None
        Per law: the least-squares baseline on the same record (``None``: too short).
    failures : dict of str to str
        Per law whose run diverged or raised: why (left out of the other fields).
    engines : dict of str to str
        Per law: the engine its run went on (``allan.json``'s ``engine``).
    """

    scenario: Scenario
    transient: float
    results: dict[str, AllanResult]
    mean_error_rad_s: dict[str, float]
    run_seconds: dict[str, float]
    floors: dict = field(default_factory=dict)
    baseline: dict = field(default_factory=dict)
    failures: dict[str, str] = field(default_factory=dict)
    engines: dict[str, str] = field(default_factory=dict)

    @property
    def bias_instability(self) -> dict[str, BiasInstability]:
        """Per law: whether its minimum is a bias instability or only an upper bound
        (:func:`gyroctl.allan.bias_instability`, with the flicker source of the runs)."""
        flicker = flicker_source(self.scenario)
        return {law: bias_instability(r, flicker) for law, r in self.results.items()}

    def to_dict(self) -> dict:
        """``{law: AllanResult.to_dict() + bias_instability_kind, bias_instability_reason
        + mean_error_rad_s + the floor's fields + least_squares}`` (``allan.json``; see
        :meth:`gyroctl.allan.FloorComparison.to_dict`). ``bias_instability_deg_per_h``
        is the minimum's ``sigma_min / 0.664``; ``bias_instability_kind`` says whether
        it is the bias instability (``"flat"``) or only an upper bound
        (``"upper_bound"``, with the reason).

        Returns
        -------
        dict
        """
        out = {}
        bias = self.bias_instability
        for law, r in self.results.items():
            floor = self.floors.get(law)
            ls = self.baseline.get(law)
            out[law] = {**r.to_dict(), "bias_instability_kind": bias[law].kind,
                        "bias_instability_reason": bias[law].reason,
                        "mean_error_rad_s": self.mean_error_rad_s[law],
                        **({} if floor is None else floor.to_dict()),
                        "least_squares": None if ls is None else {
                            "arw_deg_per_sqrt_h": ls.arw_deg_per_sqrt_h,
                            "arw_efficiency": ls.efficiency,
                            "arw_efficiency_reason": ls.efficiency_reason,
                            "arw_how": ls.how},
                        "run_seconds": self.run_seconds.get(law),
                        "engine": self.engines.get(law)}
        for law, why in self.failures.items():
            out[law] = {"failure": why, "arw_deg_per_sqrt_h": None,
                        "arw_floor_deg_per_sqrt_h": None, "arw_efficiency": None,
                        "arw_efficiency_reason": f"the run failed: {why}",
                        "run_seconds": self.run_seconds.get(law)}
        return out


def _allan_task(task: dict, report=None) -> dict:
    """One law's long run and its Allan deviation, floor and baseline, on a worker.

    A run that streams (:func:`gyroctl.sensing.streams`: the exact sampled loop) is
    reduced chunk by chunk (:class:`gyroctl.allan.AllanRecorder`, bounded memory); any
    other is simulated whole and reduced in one chunk.
    """
    run = runner.task_scenario(task)
    w0, t0, T = run.plant.w0, task["transient"], run.simulation.t_final
    reason = floor_reason(run)
    start = time.perf_counter()

    def streamed():
        loop = build_closed_loop(run, task["law"])
        if loop.compiled is None:  # a law without compiled kernels: the whole record
            return whole()
        rec = AllanRecorder(t0, w0, loop.truth.omega_z,
                            None if reason else thermal_force(run, loop.truth).psd,
                            ls_block(T - t0))
        names = tuple(loop.compiled.signal_names)
        iu = [names.index(n) for n in INPUT_NAMES]
        iw = names.index("omega_z_hat")
        every = max(1, round(_ALLAN_DT / run.controller.sample_time))
        stream_sampled(loop, every, lambda t, X, z, y: rec.consume(t, X, y[:, iu],
                                                                   y[:, iw]))
        return {"rec": rec, "truth": loop.truth, "dt": every * run.controller.sample_time,
                "engine": loop.engine}

    def whole():
        r = simulate(run, task["law"])
        rec = AllanRecorder(t0, w0, r.truth.omega_z,
                            None if reason else thermal_force(run, r.truth).psd,
                            ls_block(T - t0))
        rec.consume(r.t, r.X, r.u, r.estimates["omega_z"])
        return {"rec": rec, "truth": r.truth, "dt": float(r.t[1] - r.t[0]),
                "engine": r.engine}

    # One law's divergence or failure is an outcome: reported, the others go on (caught
    # here rather than by the runner, to report the run's time too).
    try:
        outcome = streamed() if streams(run) else whole()
    except (DivergenceError, LawError) as exc:
        held = diverged_at_sample_time(exc, run, task["law"], "the Allan run")
        return {"failure": str(exc) + (f"; {held}" if held else ""),
                "seconds": time.perf_counter() - start}
    rec, truth, dt = outcome["rec"], outcome["truth"], outcome["dt"]
    seconds = time.perf_counter() - start
    truth_d = {k: float(getattr(truth, k)) for k in ("wx2", "dxx", "wxy", "dxy", "omega_z",
                                                      "wy2", "dyy")}

    def floor_of(F, duration):
        if reason is not None:
            return None, reason
        return floor_from_information(F, duration, w0=w0, truth=truth_d,
                                      temperature=run.disturbance.temperature,
                                      note=floor_note(run)), None

    res, law_floor, ls, bias = rec.results(dt, floor_of=floor_of)
    return {"result": res, "bias": bias, "seconds": seconds, "floor": law_floor,
            "baseline": ls, "engine": outcome["engine"]}


def allan_study(scenario: Scenario, controllers: str | Sequence[str] = "all", *,
                t_final: float | None = None, transient: float | None = None,
                engine: str | None = "compiled", workers: int | None = None,
                progress: Callable[[int, int], None] | None = None,
                work: Callable[[float, str], None] | None = None,
                executor: Executor | None = None) -> AllanStudy:
    """The overlapping Allan deviation of each law's rate estimate in a long run.

    One run per law on ``scenario`` as given (its disturbance and sensing noise are
    the noise; at least one must be on), starting on the reference with the nominal
    ideal gain, recorded every 0.1 time units; the estimate after ``transient`` is
    converted to rad/s (times ``w0``) at ``w0 / 0.1`` Hz and passed to
    :func:`gyroctl.allan.allan_deviation`.

    Parameters
    ----------
    scenario : Scenario
        The plant, the noise, the laws' settings and the solver.
    controllers : str or sequence of str
        Registered laws.
    t_final : float, optional
        Horizon in time units (default :data:`DEFAULT_ALLAN_T_FINAL`).
    transient : float, optional
        Time units left out at the start (default 10 % of the horizon).
    engine : str or None
        The engine (default ``"compiled"``; None: the scenario's).
    workers : int, optional
        Worker processes, one law each (default one per CPU; 1: this process), capped
        to the CPUs and to the laws (the rule of every ``--workers``).
    progress : callable, optional
        Called as ``progress(done, total)`` after each law's run.
    work : callable, optional
        Called before any run as ``work(steps, what)`` (as in :func:`rate_bandwidth`).
    executor : concurrent.futures.Executor, optional
        Run the runs on it instead of a pool of ``workers`` processes.

    Returns
    -------
    AllanStudy

    Raises
    ------
    ParameterError
        Without any noise in the scenario, or for a bad horizon or transient.
    WorkBudgetError
        If a run cannot be completed within its work budget. A run that diverges,
        or whose law raises, is recorded in ``failures`` and the study goes on.
    """

    _checks.instance("scenario", scenario, Scenario)
    laws = resolve_controllers(controllers, "controllers")
    engine = _engine(engine)
    if not scenario.disturbance.active and not scenario.sensing.active \
            and scenario.disturbance.temperature <= 0.0:  # the thermal force is noise too
        raise ParameterError("disturbance", "the scenario has neither a disturbance nor "
                             "sensing noise: the estimate is noise-free and its Allan "
                             "deviation says nothing; set [disturbance] or [sensing]")
    T = DEFAULT_ALLAN_T_FINAL if t_final is None else _checks.horizon("t_final", t_final)
    t0 = 0.1 * T if transient is None else _checks.nonnegative("transient", transient)
    if t0 >= 0.9 * T:
        raise ParameterError("transient", f"{t0:g} leaves less than 10 % of the horizon "
                             f"t_final = {T:g} to analyse")
    n = round(T / _ALLAN_DT) + 1
    kept = n - math.ceil(t0 / _ALLAN_DT - 1e-9)  # the samples after the transient
    if kept < MIN_SAMPLES:
        field = "t_final" if transient is None or round(T / _ALLAN_DT) + 1 < MIN_SAMPLES \
            else "transient"
        raise ParameterError(field, f"t_final = {T:g} after the transient {t0:g} leaves "
                             f"{max(kept, 0)} samples at {1 / _ALLAN_DT:g} per time unit; "
                             f"the Allan deviation needs at least {MIN_SAMPLES}")
    engine_kw = {"engine": engine} if engine is not None else {}
    streamed = streams(scenario.with_overrides({"simulation": engine_kw}))
    if streamed:  # whole samples (stream_sampled); the rate record is the study's own
        Ts = scenario.controller.sample_time
        if round(T / Ts) * Ts <= t0:  # the whole samples end before the record starts
            raise HorizonError("controller.sample_time", f"{Ts:g} leaves no sample after "
                               f"the transient {t0:g} of the horizon t_final = {T:g}")
        T = round(T / Ts) * Ts
        n = scenario.simulation.n_points
    elif n > _MAX_POINTS:
        raise ParameterError("t_final", f"{T:g} time units at {1 / _ALLAN_DT:g} samples "
                             f"per unit is more than {_MAX_POINTS:g} samples (a longer run "
                             "streams with a sampled controller on the compiled engine, no "
                             "held disturbance: gyroctl allan's physical conditions)")
    run = scenario.with_overrides({"simulation": {
        "t_final": T, "n_points": n, "k0_scale": 1.0, "max_evaluations": _budget(scenario, T),
        "x0": scenario.reference.state(0.0).tolist(), **engine_kw}})
    if work is not None and not streamed:  # a streamed run has no solver steps
        work(len(laws) * _work(run), f"{len(laws)} run(s) of {T:g} time units")
    tasks = [runner.make_task(run, law, transient=t0, walk="stream") for law in laws]
    outcomes = dict(zip(laws, _recorded(runner.run_tasks(
        _allan_task, tasks, executor=executor, workers=runner.check_workers(workers),
        progress=progress, plan=True)), strict=True))
    done = {law: o for law, o in outcomes.items() if "failure" not in o}
    return AllanStudy(scenario=run, transient=t0,
                      results={law: o["result"] for law, o in done.items()},
                      mean_error_rad_s={law: o["bias"] for law, o in done.items()},
                      run_seconds={law: o["seconds"] for law, o in outcomes.items()},
                      floors={law: o["floor"] for law, o in done.items()},
                      baseline={law: o["baseline"] for law, o in done.items()},
                      failures={law: o["failure"] for law, o in outcomes.items()
                                if "failure" in o},
                      engines={law: o["engine"] for law, o in done.items()})


@dataclass(frozen=True)
class SampleTimeLimit:
    """The largest sample time at which a sampled law still works (:func:`sample_time_limit`).

    Attributes
    ----------
    controller : str
        The law.
    scenario : str
        The scenario's name.
    condition : str
        The condition of the runs.
    sample_time : float or None
        The largest sample time found to pass (time units); ``None`` if none of the
        tried ones did.
    failed_at : float or None
        The smallest tried sample time above it that failed (the limit lies between).
    tried : tuple of (float, bool, str)
        Every run: sample time, whether it passed, and why not.
    w0 : float
        The scaling frequency (rad/s): a time unit is ``1 / w0`` s.
    resonance : float
        The plant's lower natural frequency ``sqrt(min(wx2, wy2))`` (non-dimensional).
    t_final : float or None
        The horizon of the runs (time units).
    """

    controller: str
    scenario: str
    condition: str
    sample_time: float | None
    failed_at: float | None
    tried: tuple
    w0: float
    resonance: float
    t_final: float | None = None

    @property
    def sample_rate_hz(self) -> float | None:
        """The sample rate of :attr:`sample_time`, Hz (``w0 / sample_time``)."""
        return None if self.sample_time is None else self.w0 / self.sample_time

    @property
    def samples_per_resonance_period(self) -> float | None:
        """Samples per period of the plant's resonance: ``2 pi / (resonance sample_time)``."""
        if self.sample_time is None:
            return None
        return 2.0 * math.pi / (self.resonance * self.sample_time)

    def to_dict(self) -> dict:
        """JSON-ready form.

        Returns
        -------
        dict
        """
        return {"controller": self.controller, "scenario": self.scenario,
                "condition": self.condition, "sample_time": self.sample_time,
                "sample_time_us": None if self.sample_time is None
                else self.sample_time / self.w0 * 1e6,
                "sample_rate_hz": self.sample_rate_hz,
                "resonance_hz": self.resonance * self.w0 / (2.0 * math.pi),
                "samples_per_resonance_period": self.samples_per_resonance_period,
                "failed_at": self.failed_at, "t_final": self.t_final,
                "tried": [{"sample_time": ts, "passed": ok, "why": why}
                          for ts, ok, why in self.tried]}


def _sampled_verdict(scenario: Scenario, law: str, Ts: float, tolerance: float | None,
                     pickoff: bool = False) -> tuple[bool, str]:
    """Whether ``law`` passes at sample time ``Ts``, and why (one task, in this process:
    each sample time tried depends on the verdicts before it). ``pickoff``: the
    pick-off noise is sampled at ``Ts`` too."""
    overrides = {"controller": {"sample_time": Ts}}
    if pickoff:
        overrides["sensing"] = {"sample_time": Ts}
    task = runner.make_task(scenario.with_overrides(overrides), law, tolerance=tolerance)
    (outcome,) = runner.run_tasks(_sampled_task, [task], workers=1)
    if outcome.diverged:
        return False, f"diverged: {outcome.error}"
    if outcome.failed:  # the law raised: this sample time fails, the search goes on
        return False, f"failed: {outcome.error}"
    return outcome.value  # type: ignore[return-value]


def _sampled_task(task: dict, report=None) -> tuple[bool, str]:
    """The verdict of one sampled run: tracking kept and ``Omega_z`` identified (only
    the first for ``tolerance = None``: the run holds)."""

    tolerance = task["tolerance"]
    try:
        r = simulate(runner.task_scenario(task), task["law"])
    except WorkBudgetError as exc:
        return False, f"diverged: {exc}"
    e, reference = _tracking(r)
    if not e <= _TRACKING_FRACTION * reference:
        return False, (f"tracking lost: rms error {e:.3g} > {_TRACKING_FRACTION:g} of the "
                       f"reference's rms {reference:.3g}")
    if tolerance is None:
        return True, f"holds: rms tracking error {e / reference:.3g} of the reference's rms"
    err = relative_error(float(r.estimates["omega_z"][-1]), float(r.omega_z_true[-1]))
    if err is None or not err <= tolerance:
        return False, f"omega_z error {err:.3g} > {tolerance:g}"
    return True, f"omega_z error {err:.3g}"


#: "Tracking stable": the RMS tracking error over the last 10 % of the horizon at most
#: this fraction of the reference's RMS.
_TRACKING_FRACTION = 0.1


def _tracking(result) -> tuple[float, float]:
    """The RMS tracking error over the last 10 % of ``result`` and the reference's RMS
    (tracking holds while the first is at most :data:`_TRACKING_FRACTION` of the second)."""

    return (rms_tracking_error(result.t, result.e),
            float(np.sqrt(np.mean(np.sum(result.Xm**2, axis=1)))))


def _halve_then_refine(start: float, passes: Callable[[float], bool], refine: int,
                       smallest: float, failed: float | None = None
                       ) -> tuple[float | None, float | None]:
    """The largest value found to pass, by halving and then geometric bisection.

    ``start`` is halved until ``passes``; then the interval between the last failure
    and the first pass is bisected ``refine`` times at its geometric mean. ``failed``
    is a value known to fail above ``start``. Returns ``(passed, failed)``, the last of
    each (``None``: none); ``passed`` is ``None`` once a halving falls below
    ``smallest``. The sample-time limit and the datasheet's range search.
    """
    value = start
    while not passes(value):
        failed, value = value, value / 2.0
        if value < smallest:
            return None, failed
    passed = value
    if failed is not None:
        for _ in range(refine):
            mid = math.sqrt(passed * failed)
            if passes(mid):
                passed = mid
            else:
                failed = mid
    return passed, failed


def sample_time_limit(scenario: Scenario, controller: str, *, tolerance: float = 0.01,
                      condition: str = "nominal", engine: str | None = "compiled",
                      refine: int = 3) -> SampleTimeLimit:
    """The largest controller sample time that keeps tracking and identifies ``Omega_z``.

    A sample time passes when the sampled law's run (``[controller] sample_time``,
    :mod:`gyroctl.sampled`) completes, its RMS tracking error over the last 10 % of the
    horizon is at most 0.1 of the reference's RMS, and its final ``Omega_z`` estimate
    is within ``tolerance`` of the truth. Starting from ``1 / resonance`` (the plant's
    lower natural frequency), the sample time is halved until one passes (or the
    horizon would need more than :data:`gyroctl.sensing.MAX_SAMPLES` samples), then
    the interval between the last failure and the first pass is bisected
    geometrically ``refine`` times (a resolution of ``2 ** (1 / 2 ** refine)``). The
    search assumes that smaller sample times do not do worse.

    Parameters
    ----------
    scenario : Scenario
        The plant, the law's settings, the horizon (``[simulation] t_final``).
    controller : str
        A registered law.
    tolerance : float
        Relative ``Omega_z`` error allowed at the end (default 1 %).
    condition : str
        The condition of the runs (default ``"nominal"``: under the paper's
        disturbance no law identifies ``Omega_z`` to 1 % even in continuous time).
    engine : str or None
        The engine (default ``"compiled"``; None: the scenario's).
    refine : int
        Bisection steps after the first pass, ``>= 0``.

    Returns
    -------
    SampleTimeLimit
    """

    _checks.instance("scenario", scenario, Scenario)
    law = get_controller(controller, "controller").name
    engine = _engine(engine)
    tolerance = _checks.positive("tolerance", tolerance)
    refine = check_refine(refine)
    overrides = condition_overrides(scenario, condition)
    if engine is not None:
        overrides["simulation"] = {"engine": engine}
    base = scenario.with_overrides(overrides)
    nd = base.plant.nondimensional()
    resonance = math.sqrt(min(nd.wx2, nd.wy2))
    smallest = base.simulation.t_final / MAX_SAMPLES
    tried: list[tuple[float, bool, str]] = []

    def verdict(Ts: float) -> bool:
        ok, why = _sampled_verdict(base, law, Ts, tolerance)
        tried.append((Ts, ok, why))
        return ok

    # The search's work, judged up front (gyroctl.warmup.planned): its first runs are
    # short, and a law sent to ``fused`` by them would stay there for the long runs at
    # the finest sample times (halving: about twice the finest run's work in all).
    finest = base.with_overrides({"controller": {"sample_time": smallest}})
    with warmup.planned({law: 2.0 * work_estimate(finest)[0]}):
        passed, failed = _halve_then_refine(1.0 / resonance, verdict, refine, smallest)
    return SampleTimeLimit(law, base.name, condition, passed, failed, tuple(tried),
                           base.plant.w0, resonance, base.simulation.t_final)


#: Horizon (time units) of the runs of :func:`holding_sample_time`: past the start-up
#: transient of a power-on or a converged start, where a sampled law that does not hold
#: at its sample time leaves the divergence bound (within tens of samples on the
#: presets: t = 0.036 for fei2012-identify's composite law at 1.5 us).
HOLD_HORIZON = 100.0


def holding_sample_time(run: Scenario, controller: str, *, t_final: float = HOLD_HORIZON,
                        refine: int = 3) -> SampleTimeLimit:
    """The largest sample time below ``run``'s at which the same run holds.

    For a sampled run that diverged: the same scenario (start, rate, noise, gains) over
    its first ``t_final`` time units, with ``[controller] sample_time`` (and a pick-off
    noise sampled at the controller's rate, at it) halved from the run's own until the
    run holds (it completes and keeps tracking: RMS tracking error over the last 10 %
    at most 0.1 of the reference's, as in :func:`sample_time_limit`), then bisected
    geometrically ``refine`` times between the last failure and the first pass. Only
    runs that hold go the whole horizon: the search costs some seconds.

    Parameters
    ----------
    run : Scenario
        The run that diverged, with ``[controller] sample_time > 0``.
    controller : str
        A registered law.
    t_final : float
        Horizon of the runs (time units; at most the run's own).
    refine : int
        Bisection steps after the first pass.

    Returns
    -------
    SampleTimeLimit
        ``sample_time`` None if no sample time down to ``t_final /``
        :data:`~gyroctl.sensing.MAX_SAMPLES` holds; ``condition`` is ``"as run"``.

    Raises
    ------
    ParameterError
        For a continuous-time run (``sample_time = 0``) or a bad horizon.
    """
    _checks.instance("run", run, Scenario)
    law = get_controller(controller, "controller").name
    refine = check_refine(refine)
    Ts = run.controller.sample_time
    if not Ts > 0.0:
        raise ParameterError("controller.sample_time", "is 0: a continuous-time run has no "
                             "sample time to shorten")
    T = min(_checks.horizon("t_final", t_final), run.simulation.t_final)
    base = run.with_overrides({"simulation": {
        "t_final": T, "n_points": max(2, round(T / _ALLAN_DT) + 1),
        "max_evaluations": _budget(run, T)}})
    pickoff = run.sensing.active and run.sensing.sample_time == Ts
    nd = base.plant.nondimensional()
    smallest = T / MAX_SAMPLES
    tried: list[tuple[float, bool, str]] = []

    def verdict(value: float) -> bool:
        ok, why = _sampled_verdict(base, law, value, None, pickoff)
        tried.append((value, ok, why))
        return ok

    finest = base.with_overrides({"controller": {"sample_time": max(smallest, Ts / 2.0)}})
    with warmup.planned({law: 2.0 * work_estimate(finest)[0]}):
        passed, failed = _halve_then_refine(Ts / 2.0, verdict, refine, smallest, failed=Ts)
    return SampleTimeLimit(law, base.name, "as run", passed, failed, tuple(tried),
                           base.plant.w0, math.sqrt(min(nd.wx2, nd.wy2)), T)


def sample_time_reason(limit: SampleTimeLimit, sample_time: float, run: str = "the run"
                       ) -> str:
    """The sentence that says a law's gains do not hold at a controller's sample time.

    The one wording of it (the datasheet's rows, ``gyroctl allan``): the sample time in
    microseconds and kHz, the key that sets it, and what :func:`holding_sample_time`
    found below it.

    Parameters
    ----------
    limit : SampleTimeLimit
        From :func:`holding_sample_time` on the run that diverged.
    sample_time : float
        The run's ``[controller] sample_time`` (time units).
    run : str
        What the run is called where the sentence is read (``"the turn-on run"``).

    Returns
    -------
    str

    Examples
    --------
    >>> lim = SampleTimeLimit("composite", "s", "as run", 0.00097, 0.00106, (), 1000.0,
    ...                       112.1, 100.0)
    >>> print(sample_time_reason(lim, 0.0015, "the turn-on run"))  # doctest: +NORMALIZE_WHITESPACE
    the composite law's gains do not hold at the controller's sample time of 1.5 us
    (667 kHz, [controller] sample_time = 0.0015): the turn-on run, over its first 100
    time units, holds at 0.97 us (0.00097) and fails at 1.06 us; set [controller]
    sample_time with a margin below 0.00097, or design gains that hold at 1.5 us
    """
    w0 = limit.w0

    def us(ts: float) -> str:
        return f"{ts / w0 * 1e6:.3g} us"

    at = (f"the controller's sample time of {us(sample_time)} ({w0 / sample_time / 1e3:.3g} "
          f"kHz, [controller] sample_time = {sample_time:g})")
    over = f"over its first {limit.t_final:g} time units" if limit.t_final else "shortened"
    if limit.sample_time is None:
        lowest = min((ts for ts, _, _ in limit.tried), default=sample_time)
        return (f"the {limit.controller} law's sampled run diverges at {at}, and {run}, "
                f"{over}, fails at every shorter sample time tried, down to {us(lowest)}: "
                "its gains may not hold in continuous time either")
    return (f"the {limit.controller} law's gains do not hold at {at}: {run}, {over}, holds "
            f"at {us(limit.sample_time)} ({limit.sample_time:.3g}) and fails at "
            f"{us(limit.failed_at)}; set [controller] sample_time with a margin below "
            f"{limit.sample_time:.3g}, or design gains that hold at {us(sample_time)}")


def diverged_at_sample_time(exc: BaseException, run: Scenario, controller: str,
                            name: str = "the run") -> str | None:
    """Why a run that raised ``exc`` diverged, if it is the sample time: the sentence.

    For a sampled run (``[controller] sample_time > 0``) whose state left the
    divergence bound (a :class:`~gyroctl.errors.DivergenceError`, not a law's own
    non-finite output, :class:`~gyroctl.errors.NonFiniteSignalError`):
    :func:`sample_time_reason` of :func:`holding_sample_time` on ``run`` (some seconds
    of runs, only then); else ``None``. The studies' one decision of when to say it
    (the datasheet's turn-on run, every Allan run).

    Parameters
    ----------
    exc : BaseException
        What the run raised.
    run : Scenario
        The run's scenario.
    controller : str
        Its law.
    name : str
        What the run is called where the sentence is read.

    Returns
    -------
    str or None
    """
    if not isinstance(exc, DivergenceError) or isinstance(exc, NonFiniteSignalError) \
            or not run.controller.sampled:
        return None
    return sample_time_reason(holding_sample_time(run, controller),
                              run.controller.sample_time, name)

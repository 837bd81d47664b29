"""The gyroscope's datasheet: the rows of IEEE Std 1431 for every law, under its own noise.

:func:`datasheet` measures, for every registered law (plug-ins included) and for the
least-squares baseline where a row applies, the numbers a Coriolis vibratory gyro's
datasheet gives (:data:`ROWS`, each with its definition and what measured it), under
the conditions of :func:`datasheet_conditions`: the scenario's device at 300 K with
its thermomechanical force, the pick-off noise its ``[sensing]`` section sets, no
paper disturbance, no uncertainty, and a digital controller at a stable sample time
(:data:`DATASHEET_SAMPLE_TIME` unless ``[controller] sample_time`` sets one). Every
run at a constant rate is then one exact compiled loop (:mod:`gyroctl.sampled`).

The measurements, for each law:

* **range**: from the model's limit :func:`gyroctl.rate.model_rate_limit` down, halved
  until a run at ``+R`` and one at ``-R`` both keep tracking (RMS tracking error over
  their last 10 % at most 0.1 of the reference's, as in
  :func:`~gyroctl.studies.operation.sample_time_limit`), then bisected geometrically
  ``refine`` times between the last failure and the first pass;
* **scale factor, nonlinearity, bias**: ``rates`` runs at constant rates evenly over
  ``[-R, R]`` (zero among them), each a power-on from the scenario's own start
  (``[simulation] x0``, ``K(0) = k0_scale K*`` of that rate), ``Omega_hat`` averaged
  over a window after a settling time; the least-squares line through them, and the
  baseline's estimate from the same records (:func:`gyroctl.baseline.least_squares_identify`);
* **turn-on time and peak force**: a power-on run at the base rate, noise off
  (:func:`noise_free`); the peak is the largest ``|u_x|`` or ``|u_y|`` over it and the
  scale-factor runs, in N
  (:attr:`gyroctl.plant.GyroParameters.force_scale`);
* **bandwidth**: :func:`~gyroctl.studies.operation.rate_bandwidth` of the
  continuous-time law with the noise off (see :func:`bandwidth_conditions`);
* **ARW, rate noise density, bias instability**:
  :func:`~gyroctl.studies.operation.allan_study` on the datasheet's conditions.

A run that fails leaves its rows empty with the reason. A law whose sampled turn-on
run (or Allan run) diverges, its state leaving the divergence bound, is not held at
the controller's sample time: the reasons of the rows whose runs diverged say so, with
the sample time, the key ``[controller] sample_time`` and the largest sample time at
which the same run holds over its first 100 time units
(:func:`~gyroctl.studies.operation.diverged_at_sample_time`, searched only then, in
some seconds).

Analysis only: the files are written by :mod:`gyroctl.report.datasheet`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, field
from typing import NamedTuple

import numpy as np

from .. import _checks
from ..allan import (
    DEFAULT_SAMPLE_TIME,
    bias_instability,
    flicker_source,
    physical_overrides,
    rate_to_deg_per_h,
)
from ..baseline import least_squares_identify
from ..config import Scenario
from ..controllers import resolve_controllers
from ..errors import DivergenceError, LawError, ParameterError, WorkBudgetError
from ..metrics import settling_time
from ..rate import model_rate_limit
from ..sensing import MAX_SAMPLES, MAX_STREAM_SAMPLES, MEASURED_NAMES, streams
from ..simulation import simulate, work_estimate
from ..units import rate_to_deg_per_s, time_to_ms, white_density
from . import runner
from .operation import (
    _TRACKING_FRACTION,
    BANDWIDTH_FRACTIONS,
    AllanStudy,
    RateBandwidth,
    _engine,
    _halve_then_refine,
    _tracking,
    allan_study,
    check_refine,
    default_frequencies,
    diverged_at_sample_time,
    rate_bandwidth,
)

__all__ = ["ROWS", "ROW_KEYS", "Row", "BASELINE", "DATASHEET_TEMPERATURE",
           "DATASHEET_SAMPLE_TIME", "DatasheetPlan", "FULL_PLAN", "QUICK_PLAN",
           "datasheet_conditions", "noise_free", "bandwidth_conditions", "Datasheet",
           "datasheet"]


@dataclass(frozen=True)
class Row:
    """One row of the datasheet.

    Attributes
    ----------
    key : str
        Its key in ``datasheet.json``.
    name, unit : str
        As printed.
    definition : str
        What the number is.
    measured_by : str
        The function (and command) that measured it.
    """

    key: str
    name: str
    unit: str
    definition: str
    measured_by: str


#: The rows, in the datasheet's order.
ROWS: tuple[Row, ...] = (
    Row("range_deg_s", "measurement range", "deg/s",
        "the largest |Omega| at which a power-on run at +Omega and one at -Omega both keep "
        "tracking (RMS tracking error over the last 10 % at most 0.1 of the reference's "
        "RMS) and the model holds (|Omega| <= 0.1 sqrt(min(wx2, wy2)) w0, "
        "gyroctl.rate.model_rate_limit): from the model's limit, halved until both runs "
        "track, then bisected",
        "datasheet(): range search, runs of the sampled law at constant rates"),
    Row("scale_factor_error_pct", "scale-factor error", "%",
        "(slope - 1) x 100 of the least-squares line through Omega_hat against Omega at "
        "the scale-factor rates (evenly over the range, zero included), each Omega_hat "
        "the mean over a window after the settling time of a power-on run at that rate",
        "datasheet(): scale-factor runs"),
    Row("scale_factor_nonlinearity_pct_fs", "scale-factor nonlinearity", "% FS",
        "the largest |Omega_hat - line| at the scale-factor rates, in % of the full scale "
        "(the range)", "datasheet(): scale-factor runs"),
    Row("bias_deg_h", "bias at zero rate", "deg/h",
        "Omega_hat of the scale-factor run at Omega = 0 (the mean over its window)",
        "datasheet(): scale-factor run at zero rate"),
    Row("bandwidth_hz", "rate bandwidth (-3 dB)", "Hz",
        "where the gain of Omega_hat to a small sinusoidal rate falls to 1/sqrt(2) of its "
        "value at the lowest test frequency; the continuous-time law, noise off "
        "(bandwidth_conditions)",
        "rate_bandwidth(); gyroctl bandwidth --config datasheet_bandwidth_scenario.toml"),
    Row("arw_deg_per_sqrt_h", "angle random walk", "deg/sqrt(h)",
        "N = sigma(tau) sqrt(tau) of the fitted -1/2 line of the overlapping Allan "
        "deviation of Omega_hat, read at tau = 1 s, in a long run started converged",
        "allan_study(); gyroctl allan --config datasheet_scenario.toml"),
    Row("arw_floor_deg_per_sqrt_h", "ARW floor (information bound)", "deg/sqrt(h)",
        "sigma_min(tau) sqrt(tau) of the Cramer-Rao bound of an unbiased Omega_hat on the "
        "Allan run's own state record, the thermomechanical PSDs as the noise",
        "allan_study() (the information floor)"),
    Row("arw_efficiency", "ARW efficiency", "",
        "(floor / ARW)^2: 1 for an estimator at the bound", "allan_study()"),
    Row("bias_instability_deg_h", "bias instability", "deg/h",
        "sigma_min / 0.664 at the flat of the Allan deviation; only with a flicker (1/f) "
        "source ([sensing] flicker_corner > 0): without one the curve has no flat",
        "allan_study(); gyroctl allan --config datasheet_scenario.toml"),
    Row("rate_noise_density_deg_s_per_sqrt_hz", "rate noise density", "deg/s/sqrt(Hz)",
        "the one-sided density d of the white rate noise of the -1/2 line: d = sqrt(2) N "
        "(gyroctl.units.white_density), so that ARW [deg/sqrt(h)] = 60 d / sqrt(2)",
        "allan_study()"),
    Row("turn_on_time_ms", "turn-on time (1 %)", "ms",
        "from power-on (the scenario's x0 and K(0) = k0_scale K*) at the base rate to the "
        "first time from which Omega_hat stays within 1 % of its final value (the mean "
        "over the run's last 20 %); the sampled law with the noise off (noise_free): the "
        "noise's own spread is the ARW's, and may exceed 1 % of the rate",
        "datasheet(): turn-on run"),
    Row("peak_control_force_n", "peak control force", "N",
        "the largest |u_x| or |u_y| over the turn-on run and the scale-factor runs (full "
        "scale included), times m w0^2 q0", "datasheet(): turn-on and scale-factor runs"),
)

#: The keys of :data:`ROWS`, in order: every law's entry of ``datasheet.json``.
ROW_KEYS = tuple(r.key for r in ROWS)

#: The rows measured on the Allan run (those its :attr:`Row.measured_by` names).
ALLAN_ROWS = tuple(r.key for r in ROWS if r.measured_by.startswith("allan_study()"))

#: The baseline's column (a name no law may take: the registry reserves it).
BASELINE = "least_squares"

#: The datasheet's temperature by default, K.
DATASHEET_TEMPERATURE = 300.0

#: The controller's sample time of the datasheet unless the scenario sets
#: ``[controller] sample_time``: the physical conditions' one value
#: (:data:`gyroctl.allan.DEFAULT_SAMPLE_TIME`, with its reason).
DATASHEET_SAMPLE_TIME = DEFAULT_SAMPLE_TIME

# Output interval of the rate runs (time units): fine enough for the baseline's
# filtered regression (its equation error grows as (w dt)^4) and the turn-on time.
_OUTPUT_STEP = 0.02
# Halvings of the range search below the model's limit before it gives up.
_MAX_HALVINGS = 10
# The Allan runs record every 0.1 time units (operation._ALLAN_DT).
_ALLAN_STEP = 0.1


@dataclass(frozen=True)
class DatasheetPlan:
    """How much a datasheet measures (:data:`FULL_PLAN`, :data:`QUICK_PLAN`).

    Parameters
    ----------
    rates : int
        Scale-factor rates, odd (zero is the middle one), ``>= 3``.
    settle, window : float
        Time units of a rate run before its averaging window, and of the window.
    refine : int
        Geometric bisections of the range search, ``0 .. 10``.
    turn_on_t_final : float
        Horizon of the turn-on run (time units).
    allan_t_final : float
        Horizon of the Allan runs (time units), shortened to what the sampled
        controller allows (:data:`gyroctl.sensing.MAX_SAMPLES` samples).
    bandwidth_fractions : tuple of float or None
        Test frequencies as fractions of the drive frequency, some of
        :data:`~gyroctl.studies.operation.BANDWIDTH_FRACTIONS` (``None``: all of them,
        the bandwidth study's defaults).
    """

    rates: int = 11
    settle: float = 150.0
    window: float = 150.0
    refine: int = 3
    turn_on_t_final: float = 300.0
    allan_t_final: float = 10_000.0
    bandwidth_fractions: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if isinstance(self.rates, bool) or not isinstance(self.rates, int) \
                or self.rates < 3 or self.rates % 2 == 0:
            raise ParameterError("rates", f"expected an odd integer >= 3 (zero is the middle "
                                 f"rate), got {_checks.show(self.rates)}")
        for key in ("settle", "window", "turn_on_t_final", "allan_t_final"):
            object.__setattr__(self, key, _checks.positive(key, getattr(self, key)))
        object.__setattr__(self, "refine", check_refine(self.refine))
        if self.bandwidth_fractions is not None:
            fr = tuple(self.bandwidth_fractions)
            if len(set(fr)) < 2 or not set(fr) <= set(BANDWIDTH_FRACTIONS):
                raise ParameterError("bandwidth_fractions", f"expected at least two of the "
                                     f"bandwidth study's fractions {BANDWIDTH_FRACTIONS}, got "
                                     f"{_checks.show(self.bandwidth_fractions)}")
            object.__setattr__(self, "bandwidth_fractions", tuple(sorted(set(fr))))


#: ``gyroctl datasheet``: 11 rates, windows of 150 after 150 time units, three
#: bisections of the range, the bandwidth study's eleven frequencies, 10 s of Allan run.
FULL_PLAN = DatasheetPlan()
#: ``gyroctl datasheet --quick`` (CI, the docs): 5 rates, shorter runs, no bisection,
#: five test frequencies.
QUICK_PLAN = DatasheetPlan(rates=5, settle=60.0, window=30.0, refine=0,
                           turn_on_t_final=100.0, allan_t_final=500.0,
                           bandwidth_fractions=(0.03, 0.1, 0.3, 1.0, 3.0))


def datasheet_conditions(scenario: Scenario, temperature: float = DATASHEET_TEMPERATURE
                         ) -> Scenario:
    """The conditions of a datasheet: the scenario's device under its own noise only.

    The scenario's device, reference, gains and start, with

    * the thermomechanical force at ``temperature`` (``[disturbance] temperature``);
    * the pick-off noise its ``[sensing]`` section sets (its densities, in SI, sampled
      at the controller's rate);
    * no paper disturbance (``matched_std = unmatched_std = 0``, ``psd = 0``);
    * no uncertainty (the true plant is the nominal one);
    * a constant rate, the base rate ``[plant] omega_z`` (a ``[rate]`` profile is
      dropped: the datasheet sets its own rates);
    * a digital controller: ``[controller] sample_time`` if the scenario sets one,
      else :data:`DATASHEET_SAMPLE_TIME`.

    These are the physical conditions of :func:`gyroctl.allan.physical_overrides`, their
    one definition (``gyroctl allan`` runs under the same).

    Parameters
    ----------
    scenario : Scenario
        The device and its laws' settings.
    temperature : float
        Kelvin, ``>= 0`` (default 300 K).

    Returns
    -------
    Scenario

    Raises
    ------
    ParameterError
        For a bad temperature, or conditions the configuration refuses (naming the key).

    Examples
    --------
    >>> from gyroctl import load_scenario
    >>> c = datasheet_conditions(load_scenario("benchmark-identify"))
    >>> c.disturbance.temperature, c.disturbance.active, c.uncertainty.enabled
    (300.0, False, False)
    >>> c.controller.sample_time
    0.0015
    """
    _checks.instance("scenario", scenario, Scenario)
    return scenario.with_overrides(physical_overrides(scenario, temperature=temperature))


def noise_free(conditions: Scenario) -> Scenario:
    """``conditions`` without the thermomechanical force and the pick-off noise.

    The datasheet's turn-on run: the estimator's own convergence, which the noise would
    hide once its spread exceeds the 1 % band.

    Parameters
    ----------
    conditions : Scenario
        From :func:`datasheet_conditions`.

    Returns
    -------
    Scenario

    Examples
    --------
    >>> from gyroctl import load_scenario
    >>> q = noise_free(datasheet_conditions(load_scenario("benchmark-identify")))
    >>> q.disturbance.temperature, q.sensing.active, q.controller.sample_time
    (0.0, False, 0.0015)
    """
    _checks.instance("conditions", conditions, Scenario)
    return conditions.with_overrides({
        "disturbance": {"temperature": 0.0},
        "sensing": {"position_noise": 0.0, "velocity_noise": 0.0, "position_density": 0.0,
                    "velocity_density": 0.0, "flicker_corner": 0.0, "adc_bits": 0}})


def bandwidth_conditions(conditions: Scenario) -> Scenario:
    """The datasheet's conditions for the rate bandwidth: the continuous law, noise off.

    A sinusoidal rate has no exact sampled step (between samples the sampled loop
    then integrates with the solver, seconds per time unit at microsecond samples), so
    the bandwidth is measured on the continuous-time law (the limit of the sampled one
    as the sample time goes to 0, the same gains) without the thermomechanical force
    and the pick-off noise: it is the estimator's small-signal response, which the
    noise does not change, only blurs.

    Parameters
    ----------
    conditions : Scenario
        From :func:`datasheet_conditions`.

    Returns
    -------
    Scenario

    Examples
    --------
    >>> from gyroctl import load_scenario
    >>> b = bandwidth_conditions(datasheet_conditions(load_scenario("benchmark-identify")))
    >>> b.controller.sample_time, b.disturbance.temperature, b.sensing.active
    (0.0, 0.0, False)
    """
    return noise_free(conditions).with_overrides({"controller": {"sample_time": 0.0}})


class _Floor(NamedTuple):
    floor_deg_per_sqrt_h: float | None
    efficiency: float | None
    reason: str | None


def _arw_floor(allan: AllanStudy, law: str, arw_deg_per_sqrt_h: float | None) -> _Floor:
    """The ARW floor of ``law``'s Allan run (deg/sqrt(h)) and its efficiency (floor / ARW)^2.

    The one place the datasheet takes the information bound from: the floor of the
    Allan study's own state record (issue 22, part 2: ``AllanStudy.floors``, the
    Cramer-Rao bound of the thermomechanical force on that record).
    """
    comparison = allan.floors.get(law)
    if comparison is None:
        return _Floor(None, None, "the Allan run of this law has no floor")
    return _Floor(comparison.floor_deg_per_sqrt_h, comparison.efficiency,
                  comparison.efficiency_reason)


@dataclass(frozen=True, eq=False)
class Datasheet:
    """A measured datasheet (:func:`datasheet`).

    Attributes
    ----------
    scenario : Scenario
        The conditions (:func:`datasheet_conditions`).
    laws : tuple of str
        The laws, in order (the baseline's column, :data:`BASELINE`, comes after).
    quick : bool
        Measured with :data:`QUICK_PLAN`.
    plan : DatasheetPlan
    values : dict of str to dict of str to float or None
        Per column (a law or :data:`BASELINE`): each row of :data:`ROW_KEYS`.
    reasons : dict of str to dict of str to str
        Per column: why a row is ``None`` (rows with a value have no entry).
    caveats : dict of str to dict of str to str
        Per column: what qualifies a row's value (rows without a value have no entry):
        a law whose gains diverge from power-on at the sample time gets its Allan rows
        from a run that starts on the reference with ``K(0) = K*``.
    model_limit_rad_s : float
        The model's rate limit (:func:`gyroctl.rate.model_rate_limit`), rad/s.
    ranges : dict of str to dict
        Per law: ``range_rad_s``, ``limited_by`` (``"model"``, ``"tracking"`` or
        ``None``) and ``tried`` (``[rate_rad_s, passed, why]``).
    scale_factor : dict of str to dict
        Per law: ``rates_rad_s``, ``estimates_rad_s``, ``baseline_rad_s``, ``drift_rad_s``
        (second half of the window's mean minus the first's), ``tracking`` (RMS
        error over the reference's), ``slope``, ``intercept_rad_s`` and
        ``residuals_rad_s`` of the line (``None`` where a run diverged).
    turn_on : dict of str to dict
        Per law: ``t`` (time units), ``estimate_rad_s`` (the turn-on record, thinned),
        ``final_rad_s``, ``time`` (time units or ``None``), ``peak_force_n``.
    bandwidth : RateBandwidth
        The bandwidth study (:func:`bandwidth_conditions`; a law that failed is in its
        ``failures``).
    allan : AllanStudy
        The Allan study on the conditions (likewise).
    baseline_law : str or None
        Whose records the baseline was fitted on.
    allan_t_final : float
        The Allan runs' horizon (time units).
    seconds : dict of str to float
        Wall time of each part.
    """

    scenario: Scenario
    laws: tuple[str, ...]
    quick: bool
    plan: DatasheetPlan
    values: dict[str, dict[str, float | None]]
    reasons: dict[str, dict[str, str]]
    caveats: dict[str, dict[str, str]]
    model_limit_rad_s: float
    ranges: dict[str, dict]
    scale_factor: dict[str, dict]
    turn_on: dict[str, dict]
    bandwidth: RateBandwidth
    allan: AllanStudy
    baseline_law: str | None
    allan_t_final: float
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def columns(self) -> tuple[str, ...]:
        """The laws, then :data:`BASELINE`."""
        return (*self.laws, BASELINE)

    def bias_noise_deg_h(self, law: str) -> float | None:
        """The 1-sigma noise of ``law``'s bias: ``N / sqrt(window)`` (deg/h), its ARW over
        the averaging window of the zero-rate run; ``None`` without an ARW.

        Parameters
        ----------
        law : str
            One of :attr:`laws`.

        Returns
        -------
        float or None
        """
        if law not in self.allan.results:
            return None
        n = self.allan.results[law].arw_rad_per_sqrt_s
        if n is None:
            return None
        return rate_to_deg_per_h(n / math.sqrt(self.plan.window / self.scenario.plant.w0))

    def conditions(self) -> dict:
        """The conditions, JSON-ready (``datasheet.json``'s ``"conditions"``).

        Returns
        -------
        dict
        """
        s = self.scenario
        w0, Ts = s.plant.w0, s.controller.sample_time
        sens = s.sensing
        return {
            "scenario": s.name,
            "temperature_k": s.disturbance.temperature,
            "thermomechanical_force": "white, two-sided PSD 2 k_B T c on each axis (c the "
                                      "plant's dxx, dyy), stepped exactly (Van Loan)",
            "pickoff": {"position_density_m_per_sqrt_hz": sens.position_density,
                        "velocity_density_m_s_per_sqrt_hz": sens.velocity_density,
                        "flicker_corner_hz": sens.flicker_corner,
                        "adc_bits": sens.adc_bits, "adc_full_scale_m": sens.adc_full_scale,
                        "position_noise": sens.position_noise,
                        "velocity_noise": sens.velocity_noise},
            "paper_disturbance": False,
            "uncertainty": False,
            "controller_sample_time": Ts,
            "controller_sample_time_us": Ts / w0 * 1e6,
            "controller_rate_khz": w0 / Ts / 1e3,
            "engine": s.simulation.engine,
            "w0_rad_s": w0,
            "base_rate_deg_s": rate_to_deg_per_s(s.plant.omega_z),
            "model_rate_limit_deg_s": rate_to_deg_per_s(self.model_limit_rad_s),
            "quick": self.quick,
            "plan": {k: (list(v) if isinstance(v, tuple) else v)
                     for k, v in asdict(self.plan).items()},
            "rate_run_horizon": self.plan.settle + self.plan.window,
            "allan_t_final": self.allan_t_final,
            "allan_t_final_s": self.allan_t_final / w0,
            "bandwidth_conditions": "the continuous-time law, noise off",
            "bandwidth_frequencies_hz": list(self.bandwidth.frequencies_hz),
            "baseline_record": self.baseline_law,
            "seconds": dict(self.seconds),
        }

    def to_dict(self) -> dict:
        """``{"conditions": {...}, "laws": {column: {row: value, ..., "reasons": {...},
        "caveats": {...}}}}``.

        Every column (each law, then :data:`BASELINE`) has every key of
        :data:`ROW_KEYS`, ``None`` where the row does not apply, ``"reasons"``: why,
        for each ``None``, and ``"caveats"``: what qualifies a value, where something
        does (usually empty).

        Returns
        -------
        dict
        """
        laws = {c: {**{k: self.values[c][k] for k in ROW_KEYS},
                    "reasons": dict(self.reasons[c]), "caveats": dict(self.caveats[c])}
                for c in self.columns}
        return {"conditions": self.conditions(), "laws": laws}


# ------------------------------------------------------------------ the runs (workers)

def _rate_outcome(task: dict, report=None) -> dict:
    """One power-on run at a constant rate, on a worker: plain data in and out."""
    scenario = runner.task_scenario(task)
    law, T, t0 = task["law"], task["t_final"], task["window_start"]
    w0 = scenario.plant.w0
    run = scenario.with_overrides({
        "plant": {"omega_z": task["rate"]},
        "simulation": {"t_final": T, "n_points": round(T / _OUTPUT_STEP) + 1}})
    start = time.perf_counter()
    try:
        r = simulate(run, law)
    except (DivergenceError, WorkBudgetError, LawError) as exc:  # recorded, the study goes on
        out = {"rate": task["rate"], "diverged": str(exc),
               "seconds": time.perf_counter() - start}
        if task.get("record"):  # the turn-on run: does it hold at a shorter sample time?
            out["sample_time_reason"] = diverged_at_sample_time(exc, run, law,
                                                                "the turn-on run")
        return out
    seconds = time.perf_counter() - start
    est = r.estimates["omega_z"] * w0
    keep = r.t >= t0 - 1e-9
    window = est[keep]
    half = window.size // 2
    e, reference = _tracking(r)
    out = {"rate": task["rate"], "diverged": None, "seconds": seconds,
           "estimate": float(np.mean(window)),
           "drift": float(np.mean(window[half:]) - np.mean(window[:half])),
           "tracking": e / reference,
           "peak_force": float(np.max(np.abs(r.u))) * scenario.plant.force_scale}
    if task.get("baseline"):
        X = r.stack(MEASURED_NAMES) if MEASURED_NAMES[0] in r.names else r.X  # what the law saw
        try:
            ls = least_squares_identify(r.t, X, r.u, window=(float(r.t[keep][0]), T))
            out["baseline"] = ls.estimates["omega_z"] * w0
        except ParameterError as exc:
            out["baseline"] = None
            out["baseline_reason"] = str(exc)
    if task.get("record"):
        step = max(1, int(round(1.0 / _OUTPUT_STEP)) // 10)  # every 0.1 time units
        out["t"] = r.t[::step].tolist()
        out["trace"] = est[::step].tolist()
        last = est[r.t >= 0.8 * T]
        final = float(np.mean(last))
        out["final"] = final
        out["final_std"] = float(np.std(last))
        out["turn_on"] = _turn_on(r.t, est, final, T)
    return out


def _turn_on(t: np.ndarray, est: np.ndarray, final: float, T: float) -> float | None:
    """When ``est`` enters 1 % of ``final`` for good, if before the final 20 %."""

    if final == 0.0:
        return None
    ts = settling_time(t, est, final, 0.01 * abs(final))
    return ts if ts is not None and ts < 0.8 * T else None


def _range_outcome(task: dict, report=None) -> dict:
    """The range search of one law, on a worker (see the module notes)."""
    limit, refine = task["limit"], task["refine"]
    tried: list[list] = []
    ends: dict[float, list[dict]] = {}  # the runs at -R and +R of each passing R

    def tracks(R: float) -> bool:
        for sign in (-1.0, 1.0):
            o = _rate_outcome({**task, "rate": sign * R})
            if o["diverged"]:
                tried.append([sign * R, False, f"failed: {o['diverged']}"])
                return False
            ok = o["tracking"] <= _TRACKING_FRACTION
            tried.append([sign * R, ok, f"rms tracking error {o['tracking']:.3g} of the "
                          f"reference's rms" + ("" if ok else f" > {_TRACKING_FRACTION:g}")])
            if not ok:
                return False
            ends.setdefault(R, []).append(o)
        return True

    def found(R: float | None, by: str | None) -> dict:
        return {"range": R, "limited_by": by, "tried": tried,
                "ends": ends.get(R) if R is not None else None}

    if tracks(limit):
        return found(limit, "model")
    passed, _ = _halve_then_refine(limit / 2.0, tracks, refine, limit / 2.0**_MAX_HALVINGS,
                                   failed=limit)
    return found(None, None) if passed is None else found(passed, "tracking")


# ------------------------------------------------------------------ the study

def _run(function, tasks: list[dict], executor: Executor | None, workers: int | None,
         progress) -> list[dict]:
    """The task functions' values (each records its own failed runs: the range search
    goes on), on the study runner."""
    return [o.result() for o in runner.run_tasks(function, tasks, executor=executor,
                                                 workers=workers, progress=progress,
                                                 plan=True)]


def _temperature(scenario: Scenario, temperature: float | None) -> float:
    if temperature is None:  # the scenario's own, if it sets one
        t = scenario.disturbance.temperature
        return t if t > 0.0 else DATASHEET_TEMPERATURE
    return _checks.nonnegative("temperature", temperature)


def _allan_horizon(conditions: Scenario, wanted: float) -> float:
    """``wanted``, shortened to the samples the sampled controller (and the pick-off
    noise) may take in one run (:data:`gyroctl.sensing.MAX_SAMPLES`, or
    :data:`~gyroctl.sensing.MAX_STREAM_SAMPLES` for a run that streams), on the Allan
    grid."""
    most = MAX_STREAM_SAMPLES if streams(conditions) else MAX_SAMPLES
    caps = [conditions.controller.sample_time * most]
    if conditions.sensing.active:
        caps.append(conditions.sensing.sample_time * most)
    longest = math.floor(min(caps) * (1.0 - 1e-9) / _ALLAN_STEP) * _ALLAN_STEP
    return float(min(wanted, longest))


def _bandwidth_frequencies(base: Scenario, fractions: tuple[float, ...] | None
                           ) -> tuple[float, ...]:
    """The bandwidth study's default test frequencies (Hz) at ``fractions`` (all: None)."""
    return tuple(f for c, f in zip(BANDWIDTH_FRACTIONS, default_frequencies(base), strict=True)
                 if fractions is None or c in fractions)


class _Progress:
    """The study's progress over its parts: ``progress(done, total)`` across them."""

    def __init__(self, progress, total: int) -> None:
        self.progress, self.total, self.done = progress, total, 0

    def part(self):
        if self.progress is None:
            return None
        offset = self.done

        def report(done: int, total: int) -> None:
            self.progress(offset + done, self.total)
        return report

    def finish(self, n: int) -> None:
        self.done += n
        if self.progress is not None:
            self.progress(self.done, self.total)


def datasheet(scenario: Scenario, controllers: str | Sequence[str] = "all", *,
              quick: bool = False, plan: DatasheetPlan | None = None,
              temperature: float | None = None, engine: str | None = "compiled",
              workers: int | None = None, executor: Executor | None = None,
              progress: Callable[[int, int], None] | None = None,
              work: Callable[[float, str], None] | None = None) -> Datasheet:
    """The datasheet of every law under :func:`datasheet_conditions` (module notes).

    Parameters
    ----------
    scenario : Scenario
        The device, its reference and its laws' settings.
    controllers : str or sequence of str
        Registered laws (default ``"all"``: every registered law, plug-ins included).
    quick : bool
        Measure with :data:`QUICK_PLAN` (CI, docs) instead of :data:`FULL_PLAN`.
    plan : DatasheetPlan, optional
        Measure with this plan instead (overrides ``quick``).
    temperature : float, optional
        Kelvin (default: the scenario's ``[disturbance] temperature`` if it sets one,
        else :data:`DATASHEET_TEMPERATURE`).
    engine : str or None
        The engine of the runs (default ``"compiled"``; None: the scenario's).
    workers : int, optional
        Worker processes (default one per CPU; 1: this process), capped as every
        study's (:func:`gyroctl.studies.operation.rate_bandwidth`).
    executor : concurrent.futures.Executor, optional
        Run on it (a Dask client's ``get_executor()``) instead of a local pool.
    progress : callable, optional
        Called as ``progress(done, total)`` after each run (the range search of a law
        counts as one).
    work : callable, optional
        Called before any run as ``work(steps, what)`` with the solver steps of the
        runs (at least); it may raise to refuse them.

    Returns
    -------
    Datasheet

    Raises
    ------
    ParameterError
        For bad arguments or conditions the configuration refuses, naming the key.
    """
    _checks.instance("scenario", scenario, Scenario)
    laws = list(resolve_controllers(controllers, "controllers"))
    engine = _engine(engine)
    if plan is None:
        plan = QUICK_PLAN if quick else FULL_PLAN
    _checks.instance("plan", plan, DatasheetPlan)
    workers = runner.check_workers(workers)
    conditions = datasheet_conditions(scenario, _temperature(scenario, temperature))
    if engine is not None:
        conditions = conditions.with_overrides({"simulation": {"engine": engine}})
    if not conditions.disturbance.temperature > 0.0 and not conditions.sensing.active:
        raise ParameterError("temperature", "is 0 K and the scenario sets no pick-off noise: "
                             "the estimate is noise-free and has no noise rows; give a "
                             "temperature > 0 or set [sensing]")
    nd, w0 = conditions.plant.nondimensional(), conditions.plant.w0
    limit = model_rate_limit(nd.wx2, nd.wy2) * w0 * (1.0 - 1e-9)
    T = plan.settle + plan.window
    # The rate runs' scenario, checked here (its sample count, naming the key).
    rate_base = conditions.with_overrides({"simulation": {
        "t_final": T, "n_points": round(T / _OUTPUT_STEP) + 1}})
    bw_base = bandwidth_conditions(conditions)
    freqs = _bandwidth_frequencies(bw_base, plan.bandwidth_fractions)
    allan_T = _allan_horizon(conditions, plan.allan_t_final)
    if work is not None:

        per_rate = work_estimate(rate_base)[0]
        allan_steps = work_estimate(conditions.with_overrides(
            {"simulation": {"t_final": allan_T, "n_points": 2}}))[0]
        work(len(laws) * ((plan.rates + 3) * per_rate + allan_steps),
             f"{len(laws)} law(s): {plan.rates + 3} runs of {T:g} time units and one of "
             f"{allan_T:g}, and {len(freqs)} bandwidth runs each")
    total = len(laws) * (plan.rates + len(freqs) + 1)  # range (2 rates), rates, turn-on, ...
    ticks = _Progress(progress, total)
    seconds: dict[str, float] = {}

    def task(law: str, **fields) -> dict:
        return runner.make_task(rate_base, law, t_final=T, window_start=plan.settle, **fields)

    # 1. The range of each law.
    start = time.perf_counter()
    outcomes = _run(_range_outcome, [task(law, limit=limit, refine=plan.refine, baseline=True)
                                     for law in laws], executor, workers, ticks.part())
    ticks.finish(len(laws))
    ranges = {law: {"range_rad_s": o["range"], "limited_by": o["limited_by"],
                    "tried": o["tried"]} for law, o in zip(laws, outcomes, strict=True)}
    ends = {law: o["ends"] for law, o in zip(laws, outcomes, strict=True)}
    seconds["range"] = time.perf_counter() - start

    # 2. The scale-factor runs (over each law's range) and the turn-on run.
    start = time.perf_counter()
    tasks, owners = [], []
    for law in laws:
        R = ranges[law]["range_rad_s"]
        if R is not None:  # the range search's runs at -R and +R are the line's ends
            for rate in np.linspace(-R, R, plan.rates)[1:-1]:
                tasks.append(task(law, rate=float(rate), baseline=True))
                owners.append((law, "sf"))
        tasks.append(runner.make_task(noise_free(conditions), law,
                                      rate=conditions.plant.omega_z,
                                      t_final=plan.turn_on_t_final, window_start=0.0,
                                      record=True))
        owners.append((law, "on"))
    outcomes = _run(_rate_outcome, tasks, executor, workers, ticks.part())
    ticks.finish(len(tasks))
    seconds["scale_factor_and_turn_on"] = time.perf_counter() - start
    scale_factor = {law: [] for law in laws}
    turn_on: dict[str, dict] = {}
    for (law, kind), o in zip(owners, outcomes, strict=True):
        if kind == "sf":
            scale_factor[law].append(o)
        else:
            turn_on[law] = o
    for law in laws:
        if ends[law]:
            scale_factor[law] = [ends[law][0], *scale_factor[law], ends[law][1]]

    # 3. The rate bandwidth; 4. the Allan deviation (each records a law that fails).
    start = time.perf_counter()
    bandwidth = rate_bandwidth(bw_base, laws, frequencies_hz=freqs, engine=None,
                               workers=workers, executor=executor, progress=ticks.part())
    ticks.finish(len(laws) * len(freqs))
    seconds["bandwidth"] = time.perf_counter() - start
    start = time.perf_counter()
    allan = allan_study(conditions, laws, t_final=allan_T, engine=None, workers=workers,
                        executor=executor, progress=ticks.part())
    ticks.finish(len(laws))
    seconds["allan"] = time.perf_counter() - start
    failed = {"bandwidth": bandwidth.failures, "allan": allan.failures}

    sheet = _assemble(conditions, laws, plan, limit, ranges, scale_factor, turn_on,
                      bandwidth, allan, failed)
    return Datasheet(scenario=conditions, laws=tuple(laws), quick=plan == QUICK_PLAN,
                     plan=plan, model_limit_rad_s=limit, bandwidth=bandwidth, allan=allan,
                     allan_t_final=allan_T, seconds=seconds, **sheet)


# ------------------------------------------------------------------ the rows

def _line(rates: np.ndarray, estimates: np.ndarray) -> tuple[float, float, np.ndarray]:
    """The least-squares line ``estimate = slope rate + intercept`` and its residuals."""
    slope, intercept = np.polyfit(rates, estimates, 1)
    return float(slope), float(intercept), estimates - (slope * rates + intercept)


def _scale_rows(rates: np.ndarray, estimates: np.ndarray, R: float, values: dict,
                reasons: dict) -> dict:
    slope, intercept, resid = _line(rates, estimates)
    values["scale_factor_error_pct"] = (slope - 1.0) * 100.0
    values["scale_factor_nonlinearity_pct_fs"] = float(np.max(np.abs(resid))) / R * 100.0
    zero = np.flatnonzero(rates == 0.0)
    values["bias_deg_h"] = rate_to_deg_per_h(float(estimates[zero[0]])) if zero.size \
        else None
    if not zero.size:
        reasons["bias_deg_h"] = "no run at zero rate"
    return {"slope": slope, "intercept_rad_s": intercept, "residuals_rad_s": resid.tolist()}


def _assemble(conditions: Scenario, laws: list[str], plan: DatasheetPlan, limit: float,
              ranges: dict, runs: dict, turn_on: dict, bandwidth, allan, failed: dict,
              ) -> dict:
    w0 = conditions.plant.w0
    values = {c: dict.fromkeys(ROW_KEYS) for c in (*laws, BASELINE)}
    reasons: dict[str, dict[str, str]] = {c: {} for c in (*laws, BASELINE)}
    caveats: dict[str, dict[str, str]] = {c: {} for c in (*laws, BASELINE)}
    scale: dict[str, dict] = {}
    baseline_law = None
    flicker = flicker_source(conditions)
    for law in laws:
        v, why = values[law], reasons[law]
        rng = ranges[law]
        R = rng["range_rad_s"]
        on = turn_on[law]
        # A law whose sampled turn-on run diverged: why, where a row's runs diverged.
        held = f"; {on['sample_time_reason']}" if on.get("sample_time_reason") else ""
        # Range, scale factor, bias.
        if R is None:
            why["range_deg_s"] = ("tracking fails at every rate tried, down to "
                                  f"{rate_to_deg_per_s(limit / 2**_MAX_HALVINGS):.4g} deg/s"
                                  + held)
            for k in ("scale_factor_error_pct", "scale_factor_nonlinearity_pct_fs",
                      "bias_deg_h"):
                why[k] = "no range: no scale-factor runs"
        else:
            v["range_deg_s"] = rate_to_deg_per_s(R)
            sf = runs[law]
            diverged = [o for o in sf if o["diverged"]]
            scale[law] = {"rates_rad_s": [o["rate"] for o in sf],
                          "estimates_rad_s": [o.get("estimate") for o in sf],
                          "baseline_rad_s": [o.get("baseline") for o in sf],
                          "drift_rad_s": [o.get("drift") for o in sf],
                          "tracking": [o.get("tracking") for o in sf],
                          "range_rad_s": R}
            if diverged:
                text = (f"the run at {rate_to_deg_per_s(diverged[0]['rate']):.4g} deg/s "
                        f"failed: {diverged[0]['diverged']}")
                for k in ("scale_factor_error_pct", "scale_factor_nonlinearity_pct_fs",
                          "bias_deg_h"):
                    why[k] = text
            else:
                rates = np.array(scale[law]["rates_rad_s"])
                est = np.array(scale[law]["estimates_rad_s"])
                scale[law].update(_scale_rows(rates, est, R, v, why))
                if baseline_law is None and all(o.get("baseline") is not None for o in sf):
                    baseline_law = law
                    bl = np.array(scale[law]["baseline_rad_s"])
                    scale[BASELINE] = {"rates_rad_s": rates.tolist(),
                                       "estimates_rad_s": bl.tolist(), "range_rad_s": R,
                                       "record": law,
                                       **_scale_rows(rates, bl, R, values[BASELINE],
                                                     reasons[BASELINE])}
        # Turn-on, peak force.
        forces = [o["peak_force"] for o in (*runs[law], on) if not o["diverged"]]
        if on["diverged"]:
            why["turn_on_time_ms"] = f"the turn-on run failed: {on['diverged']}{held}"
        elif on["turn_on"] is None:
            why["turn_on_time_ms"] = (
                f"Omega_hat does not stay within 1 % of its final value before the last 20 % "
                f"of the {plan.turn_on_t_final:g} time units of the run (its std over them "
                f"{rate_to_deg_per_s(on['final_std']):.3g} deg/s, the band +-"
                f"{rate_to_deg_per_s(0.01 * abs(on['final'])):.3g} deg/s)"
                if on["final"] != 0.0 else "the base rate is 0: 1 % of it is no band")
        else:
            v["turn_on_time_ms"] = time_to_ms(on["turn_on"], w0)
        if forces:
            v["peak_control_force_n"] = max(forces)
        else:
            why["peak_control_force_n"] = f"every run failed{held}"
        # Bandwidth.
        if law not in bandwidth.bandwidth:
            why["bandwidth_hz"] = f"a bandwidth run failed: {failed['bandwidth'].get(law)}"
        elif bandwidth.bandwidth[law].hz is None:
            why["bandwidth_hz"] = bandwidth.bandwidth[law].reason
        else:
            v["bandwidth_hz"] = bandwidth.bandwidth[law].hz
        # The Allan rows.
        _allan_rows(allan, law, failed["allan"].get(law), flicker, v, why)
        if on.get("sample_time_reason"):  # they held only from the Allan run's start
            for k in ALLAN_ROWS:
                if v[k] is not None:
                    caveats[law][k] = ("measured by the Allan run, which starts on the "
                                       "reference with the true gains (K(0) = K*) and "
                                       "holds; from power-on, "
                                       f"{on['sample_time_reason']}")
    _baseline_reasons(values[BASELINE], reasons[BASELINE], baseline_law)
    for c in values:  # every None has its reason, every value none
        for k in ROW_KEYS:
            if values[c][k] is None:
                reasons[c].setdefault(k, "not measured")
            else:
                reasons[c].pop(k, None)
    return {"values": values, "reasons": reasons, "caveats": caveats, "ranges": ranges,
            "scale_factor": scale,
            "turn_on": {law: {k: turn_on[law].get(k) for k in
                              ("t", "trace", "final", "turn_on", "peak_force", "diverged")}
                        for law in laws},
            "baseline_law": baseline_law}


def _allan_rows(allan: AllanStudy, law: str, diverged: str | None, flicker: bool,
                v: dict, why: dict) -> None:
    if law not in allan.results:
        for k in ALLAN_ROWS:
            why[k] = f"the Allan run failed: {diverged}"
        return
    r = allan.results[law]
    if r.arw_rad_per_sqrt_s is None:
        why["arw_deg_per_sqrt_h"] = why["rate_noise_density_deg_s_per_sqrt_hz"] = r.arw_reason
    else:
        v["arw_deg_per_sqrt_h"] = r.arw_deg_per_sqrt_h
        v["rate_noise_density_deg_s_per_sqrt_hz"] = rate_to_deg_per_s(
            white_density(r.arw_rad_per_sqrt_s))
    floor = _arw_floor(allan, law, v["arw_deg_per_sqrt_h"])
    v["arw_floor_deg_per_sqrt_h"], v["arw_efficiency"] = floor[0], floor[1]
    if floor.reason:
        why["arw_floor_deg_per_sqrt_h"] = why["arw_efficiency"] = floor.reason
    bi = bias_instability(r, flicker)  # the one decision, gyroctl allan's too
    if bi.deg_per_h is None:
        why["bias_instability_deg_h"] = bi.reason
    else:
        v["bias_instability_deg_h"] = bi.deg_per_h


def _baseline_reasons(v: dict, why: dict, law: str | None) -> None:
    if law is None:
        for k in ("scale_factor_error_pct", "scale_factor_nonlinearity_pct_fs", "bias_deg_h"):
            why.setdefault(k, "no law's scale-factor runs completed to fit it on")
    batch = "a batch fit over a record, not a rate output"
    why["range_deg_s"] = ("the baseline does not close the loop: no range of its own "
                          f"(fitted on the {law or 'no'} law's runs, within its range)")
    why["bandwidth_hz"] = f"{batch}: no frequency response"
    for k in ALLAN_ROWS:
        why[k] = f"{batch}: no Allan deviation"
    why["turn_on_time_ms"] = f"{batch}: no turn-on transient"
    why["peak_control_force_n"] = "the baseline applies no force"

"""Comparative study: the identification laws under the paper's four conditions.

Fei & Yang (2012, Section 5) compare the adaptive and the adaptive sliding mode
controllers on one plant under four conditions; gyroctl compares every registered
law the same way. :func:`compare` runs each
``(condition, controller)`` pair with :func:`gyroctl.simulate`, measures it with
:func:`gyroctl.metrics.run_metrics` and, as a classical reference, identifies the
plant from the same closed-loop data by least squares
(:func:`gyroctl.baseline.identify_from_result`). The conditions are fixed overrides
of the user's scenario (:mod:`gyroctl.studies.conditions`).

Everything else (gains, reference, solver, seeds) is the scenario's, the same in
every condition, so the conditions differ only as listed. A controller that
diverges in a condition is recorded as ``diverged`` in the table (robustness is
what the study measures) rather than stopping the study; a design that cannot be
built at all stops it before any run.

The study returns data (:class:`Comparison`, with its JSON form); its tables (text,
Markdown, CSV) and files, and those of a Monte Carlo study, are written by
:mod:`gyroctl.report.studies`.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from .. import _checks
from ..baseline import identify_from_result
from ..config import Scenario
from ..controllers import resolve_controllers
from ..errors import ParameterError
from ..information import THETA_NAMES, RunBound, run_bound
from ..metrics import DEFAULT_EXCITATION_THRESHOLD, LowExcitationWarning, RunMetrics, _run_metrics
from ..plant import PARAMETER_NAMES, NondimensionalParameters
from ..simulation import work_estimate
from ..uncertainty import draw_true_plant
from . import runner
from .conditions import (
    CONDITIONS,
    _conditions,
    condition_overrides,
)

if TYPE_CHECKING:  # pragma: no cover
    from ..results import SimulationResult

__all__ = ["COLUMNS", "LEAST_SQUARES", "Comparison", "compare"]

#: Method name of the least-squares rows (the ``data`` column names the run).
LEAST_SQUARES = "least-squares"

#: Columns of :meth:`Comparison.rows`, in order.
COLUMNS = (
    "condition", "method", "data", "status",
    "rms_e_x", "rms_e_x_dot", "rms_e_y", "rms_e_y_dot", "rms_e_norm", "rms_tracking_error",
    "max_e_norm",
    "omega_z_estimate", "omega_z_truth",
    *(f"final_rel_err_{p}" for p in PARAMETER_NAMES),
    "settle_1pct_omega_z", "settle_5pct_omega_z",
    "rms_u_ux", "rms_u_uy", "rms_u_norm", "peak_u_ux", "peak_u_uy", "peak_u_norm",
    "tv_rate_ux", "tv_rate_uy", "excitation_ratio", "low_excitation",
    "alpha_m", "alpha_u", "ls_residual_rms", "ls_condition_number",
    "crb_note", *(f"crb_{p}" for p in THETA_NAMES), *(f"crb_ratio_{p}" for p in THETA_NAMES),
    "wall_time_s", "divergence_time", "note",
)

# The information-bound columns, filled by _bound_cells (not copied from the metrics).
_BOUND_COLUMNS = ("crb_note", *(f"crb_{p}" for p in THETA_NAMES),
                  *(f"crb_ratio_{p}" for p in THETA_NAMES))

# Metric columns copied from RunMetrics.flat() for a controller row.
_FLAT_COLUMNS = tuple(c for c in COLUMNS[4:] if c not in (
    "rms_tracking_error", "omega_z_estimate", "omega_z_truth", "alpha_m", "alpha_u",
    "ls_residual_rms", "ls_condition_number", "wall_time_s", "divergence_time", "note",
    *_BOUND_COLUMNS))

# Values within this relative distance of the best tie (of the order of the solvers'
# rtol: closer than that, two laws cannot be told apart).
_TIE = 1e-6

# Verdict criteria: name -> (column, what it measures).
_CRITERIA = {"tracking": "rms_e_norm", "omega_z": "final_rel_err_omega_z"}


# ------------------------------------------------------------------ the study

@dataclass(frozen=True, eq=False)
class Comparison:
    """Both controllers (and the least-squares baseline) under several conditions.

    Attributes
    ----------
    scenario : str
        Name of the study's scenario.
    t_final : float
        Horizon of every run.
    conditions : tuple of str
        The conditions, in order.
    controllers : tuple of str
        The controllers, in order.
    overrides : dict of str to dict
        Per condition, the :func:`condition_overrides` applied.
    scenarios : dict of str to Scenario
        Per condition, the scenario that ran.
    truth : dict of str to NondimensionalParameters
        Per condition, the true plant.
    results : dict of (str, str) to SimulationResult
        Per ``(condition, controller)`` that did not diverge, the run.
    metrics : dict of (str, str) to RunMetrics
        The :func:`~gyroctl.metrics.run_metrics` of each run in ``results``.
    divergences : dict of (str, str) to str
        Per ``(condition, controller)`` that diverged, the message.
    table : list of dict
        The rows (see :meth:`rows`).
    engines : dict of str to str
        Per controller, the engine its runs went on (``[simulation] engine``, or
        ``"fused"`` where the compiled engine handed them on).
    failures : dict of (str, str) to str
        Per ``(condition, controller)`` whose law raised (a plug-in's bug,
        :class:`~gyroctl.errors.LawError`), the message; its row's status is
        ``"failed"``.
    """

    scenario: str
    t_final: float
    conditions: tuple[str, ...]
    controllers: tuple[str, ...]
    overrides: dict[str, dict]
    scenarios: dict[str, Scenario]
    truth: dict[str, NondimensionalParameters]
    results: dict[tuple[str, str], SimulationResult]
    metrics: dict[tuple[str, str], RunMetrics]
    divergences: dict[tuple[str, str], str]
    table: list[dict]
    engines: dict[str, str] = field(default_factory=dict)
    failures: dict[tuple[str, str], str] = field(default_factory=dict)

    def rows(self) -> list[dict]:
        """The comparison table: one flat dict per condition and method.

        Per condition, one row per controller (``method`` = ``data`` = the
        controller) and, with the baseline, one least-squares row per controller's
        data (``method = "least-squares"``, ``data`` = the controller whose run it
        identifies; estimates only, so tracking, control and settling columns are
        ``None``). Every row has the keys of :data:`COLUMNS`, in that order:
        ``status`` (``"ok"``, ``"diverged"`` or ``"failed"``), RMS tracking error
        per state and of ``||e||`` on the metrics window (the last 10 %), final
        estimate and truth of ``omega_z``, final relative error of every parameter,
        settling times of ``omega_z`` into 1 % and 5 %, control RMS and peak,
        chattering (``tv_rate``), excitation, realised disturbance bounds, the
        least-squares residual RMS and condition number, the information bound
        (:func:`gyroctl.information.run_bound` of the run's own state record:
        ``crb_note`` says which bound or why there is none, ``crb_<p>`` the bound's
        standard deviation of each parameter, ``crb_ratio_<p>`` the final
        ``|estimate - truth| / crb_<p>``; ``None`` without a finite bound), wall time
        and, for a diverged or failed row, ``divergence_time`` and ``note``. Missing
        values are ``None``; numbers are finite floats.

        Returns
        -------
        list of dict
            A copy; changing it does not change the comparison.
        """
        return [dict(r) for r in self.table]

    def verdicts(self) -> list[dict]:
        """Which controller is better, per condition, on tracking and on ``omega_z``.

        Returns
        -------
        list of dict
            Per condition and criterion (``"tracking"``: ``rms_e_norm``;
            ``"omega_z"``: ``final_rel_err_omega_z``): ``condition``, ``criterion``,
            ``metric``, ``values`` (controller -> value, ``None`` if diverged),
            ``best`` (the controller with the smallest value; ``None`` if none has
            a value or the best tie within a relative 1e-6) and ``ratio`` (the
            runner-up's value over the best's, ``None`` without a best, a runner-up
            or a best > 0).
            Least-squares rows do not compete.
        """
        out = []
        by_key = {(r["condition"], r["method"]): r for r in self.table}
        for cond in self.conditions:
            for criterion, column in _CRITERIA.items():
                values = {c: by_key[(cond, c)][column] for c in self.controllers}
                known = {c: v for c, v in values.items() if v is not None}
                best = ratio = None
                if known:
                    ranked = sorted(known.values())
                    lo = ranked[0]
                    # within a relative 1e-6 of the best is a tie (the solvers' rtol)
                    winners = [c for c, v in known.items() if v <= lo + _TIE * abs(lo)]
                    best = winners[0] if len(winners) == 1 else None
                    if best is not None and len(ranked) > 1 and lo > 0.0:
                        ratio = ranked[1] / lo  # the runner-up over the best
                out.append({"condition": cond, "criterion": criterion, "metric": column,
                            "values": values, "best": best, "ratio": ratio})
        return out

    def to_dict(self) -> dict:
        """A JSON-ready dict: settings, conditions, truths, rows and verdicts.

        Returns
        -------
        dict
            ``scenario``, ``t_final``, ``controllers``, ``conditions`` (condition ->
            its overrides), ``truth`` (condition -> non-dimensional parameters),
            ``engines`` (controller -> the engine that ran), ``rows`` (:meth:`rows`)
            and ``verdicts`` (:meth:`verdicts`).
        """
        return {"scenario": self.scenario, "t_final": self.t_final,
                "controllers": list(self.controllers),
                "conditions": {c: self.overrides[c] for c in self.conditions},
                "truth": {c: self.truth[c].as_dict() for c in self.conditions},
                "engines": dict(self.engines),
                "rows": self.rows(), "verdicts": self.verdicts()}

    def to_json(self) -> str:
        """:meth:`to_dict` as indented JSON (no NaN or infinity), ending in a newline.

        Returns
        -------
        str
            ``json.loads(c.to_json())["rows"] == c.rows()``.
        """
        return _checks.json_text(self.to_dict()) + "\n"  # non-finite as null, flagged


def compare(scenario: Scenario, conditions: Sequence[str] = CONDITIONS, *,
            t_final: float | None = None,
            controllers: str | Sequence[str] = "all",
            progress: Callable[[float, float], None] | None = None,
            baseline: bool = True, executor: Executor | None = None) -> Comparison:
    """Run every controller under every condition and tabulate the comparison.

    Parameters
    ----------
    scenario : Scenario
        The study's scenario; each condition overrides only its uncertainty and
        disturbance (:func:`condition_overrides`).
    conditions : sequence of str
        Names from :data:`~gyroctl.studies.conditions.CONDITIONS` (default all four, in
        the paper's order).
    t_final : float, optional
        Horizon of every run; default ``scenario.simulation.t_final``.
    controllers : str or sequence of str
        Registered laws to compare (default ``"all"``).
    progress : callable, optional
        Called as ``progress(done, total)`` as the study advances, the signature of
        every progress callback in gyroctl: ``done`` is the simulated time of the
        runs so far (run ``k``, 0-based, in the order condition-major then
        controller, covers ``[k T, (k + 1) T)``) and ``total = n_runs * T``.
    baseline : bool
        Whether to add the least-squares rows (default True).
    executor : concurrent.futures.Executor, optional
        Where the runs go (:func:`gyroctl.studies.runner.run_tasks`; used as given
        and not shut down): a process pool, ``distributed.Client(...).get_executor()``
        (:func:`gyroctl.studies.cluster.scheduler_executor`), ... Default: one after
        the other in this process. The numbers are the same either way; ``progress``
        is then called as each run finishes.

    Returns
    -------
    Comparison

    Raises
    ------
    ParameterError
        For an unknown condition or controller, a bad horizon, or a condition whose
        drawn plant is not valid (before any run).
    DesignError
        If a design cannot be used (before any run).

    Warns
    -----
    LowExcitationWarning
        Once, if the state excited the parameters poorly on the metrics window of
        any run (short horizons do).

    Examples
    --------
    >>> import warnings
    >>> from gyroctl import load_scenario
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore")  # 0.1 time units excite poorly
    ...     c = compare(load_scenario("benchmark"), ["nominal"], t_final=0.1,
    ...                 controllers=["adaptive"])
    >>> [(r["condition"], r["method"], r["status"]) for r in c.rows()]
    [('nominal', 'adaptive', 'ok'), ('nominal', 'least-squares', 'ok')]
    """
    if not isinstance(scenario, Scenario):
        raise ParameterError("scenario", f"expected a Scenario, got {type(scenario).__name__}")
    conditions = _conditions(conditions)
    controllers = resolve_controllers(controllers)
    if t_final is not None:
        t_final = _checks.horizon("t_final", t_final)
        scenario = scenario.with_overrides({"simulation": {"t_final": float(t_final)}})
    runner.check_progress(progress)
    overrides = {c: condition_overrides(scenario, c) for c in conditions}
    scenarios = {c: scenario.with_overrides(overrides[c]) for c in conditions}
    truth = _truths(scenario, scenarios)
    keys = [(c, k) for c in conditions for k in controllers]
    # Built before any run, so design errors surface first.
    # The compiled kernels are loaded or compiled by the comparison's whole work.
    loops = dict(zip(keys, runner.prepare(
        [(scenarios[c], k) for c, k in keys],
        {k: len(conditions) * work_estimate(scenario)[0] for k in controllers}), strict=True))
    # Without an executor the runs go one after the other in this process, where
    # progress follows each run's simulated time.
    outcomes = runner.run_tasks(runner.simulate_task,
                                [runner.make_task(scenarios[c], k) for c, k in keys],
                                executor=executor, workers=1 if executor is None else None,
                                progress=progress, weight=scenario.simulation.t_final)
    tally = _Tally(truth, baseline)
    for key, outcome in zip(keys, outcomes, strict=True):
        tally.add(key, outcome)
    tally.close()
    if tally.low:
        warnings.warn(f"{len(tally.low)} of {len(tally.results)} runs excite the parameters "
                      "poorly on the metrics window (see low_excitation in the table)",
                      LowExcitationWarning, stacklevel=2)
    return Comparison(scenario=scenario.name, t_final=scenario.simulation.t_final,
                      conditions=conditions, controllers=controllers, overrides=overrides,
                      scenarios=scenarios, truth=truth, results=tally.results,
                      metrics=tally.metrics, divergences=tally.divergences, table=tally.table,
                      failures=tally.failures,
                      engines={k: loops[(conditions[0], k)].engine for k in controllers})


def _truths(scenario: Scenario, scenarios: dict[str, Scenario]
            ) -> dict[str, NondimensionalParameters]:
    """Per condition, the true plant its runs draw (refused before any run if invalid)."""
    nominal = scenario.plant.nondimensional()
    truth = {}
    for c, s in scenarios.items():
        try:
            truth[c] = draw_true_plant(nominal, s.uncertainty)
        except ParameterError as exc:
            raise ParameterError("uncertainty", f"condition {c!r} draws an invalid plant: "
                                 f"{exc}; use a smaller fraction or another seed") from None
    return truth


class _Tally:
    """The comparison's runs as they are added, in order: results, metrics, the
    recorded divergences and failures, and the table (per condition, its controllers'
    rows, then their least-squares rows)."""

    def __init__(self, truth: dict[str, NondimensionalParameters], baseline: bool):
        self.truth, self.baseline = truth, baseline
        self.results: dict = {}
        self.metrics: dict = {}
        self.divergences: dict = {}
        self.failures: dict = {}
        self.table: list[dict] = []
        self.low: list = []
        self.condition: str | None = None
        self.rows: list[dict] = []
        self.ls_rows: list[dict] = []

    def add(self, key: tuple[str, str], outcome: runner.Outcome) -> None:
        cond, ctrl = key
        if cond != self.condition:
            self.close()
            self.condition = cond
        if outcome.error is not None:  # recorded, and the study goes on
            self._failed(key, outcome)
            return
        result = outcome.value
        self.results[key] = result
        m = _run_metrics(result, window=None, bands=(0.01, 0.05),
                         excitation_threshold=DEFAULT_EXCITATION_THRESHOLD, warn=False)
        self.metrics[key] = m
        if m.low_excitation:
            self.low.append(key)
        self.rows.append(_controller_row(cond, result, m))
        if self.baseline:
            self.ls_rows.append(_baseline_row(cond, result))

    def _failed(self, key: tuple[str, str], outcome: runner.Outcome) -> None:
        cond, ctrl = key
        exc = outcome.error
        diverged = outcome.diverged
        status = "diverged" if diverged else "failed"
        (self.divergences if diverged else self.failures)[key] = str(exc)
        self.rows.append(_failed_row(cond, ctrl, ctrl, status, str(exc),
                                     float(exc.time) if diverged else None,  # type: ignore
                                     self.truth[cond]))
        if self.baseline:
            self.ls_rows.append(_failed_row(cond, LEAST_SQUARES, ctrl, status,
                                            f"no data: {exc}", None, self.truth[cond]))

    def close(self) -> None:
        """End the current condition: its rows go to the table."""
        self.table += self.rows + self.ls_rows
        self.rows, self.ls_rows = [], []


def _finite(v: object) -> float | None:
    if v is None:
        return None
    v = float(v)  # type: ignore[arg-type]
    return v if math.isfinite(v) else None


def _empty_row(condition: str, method: str, data: str, truth: NondimensionalParameters
               ) -> dict:
    row: dict = dict.fromkeys(COLUMNS)
    row.update(condition=condition, method=method, data=data, status="ok",
               omega_z_truth=float(truth.omega_z))
    return row


def _failed_row(condition: str, method: str, data: str, status: str, note: str,
                when: float | None, truth: NondimensionalParameters) -> dict:
    row = _empty_row(condition, method, data, truth)
    row.update(status=status, note=note, divergence_time=when)
    return row


def _controller_row(condition: str, result: SimulationResult, m: RunMetrics) -> dict:
    row = _empty_row(condition, result.controller, result.controller, result.truth)
    flat = m.flat()
    row.update({k: flat[k] for k in _FLAT_COLUMNS})
    # The summary's name for rms_e_norm: one number (metrics.rms_tracking_error).
    row.update(rms_tracking_error=flat["rms_e_norm"],
               omega_z_estimate=_finite(result.estimates["omega_z"][-1]),
               alpha_m=_finite(result.alpha_m), alpha_u=_finite(result.alpha_u),
               wall_time_s=_finite(result.wall_time))
    row.update(_bound_cells(run_bound(result), m.final_error))
    return row


def _baseline_row(condition: str, result: SimulationResult) -> dict:
    row = _empty_row(condition, LEAST_SQUARES, result.controller, result.truth)
    start = time.perf_counter()
    try:
        est = identify_from_result(result)
    except ParameterError as exc:  # too few samples, rank-deficient regression
        row.update(status="failed", note=str(exc))
        return row
    wall = time.perf_counter() - start
    rel = est.relative_errors(result.truth)
    row.update({f"final_rel_err_{p}": _finite(rel[p]) for p in PARAMETER_NAMES})
    row.update(omega_z_estimate=_finite(est.estimates["omega_z"]),
               ls_residual_rms=_finite(est.residual_rms),
               ls_condition_number=_finite(est.condition_number), wall_time_s=wall)
    truth = {p: float(v[-1]) for p, v in result.true_values.items()}
    row.update(_bound_cells(run_bound(result),
                            {p: est.estimates[p] - truth[p] for p in PARAMETER_NAMES}))
    return row


def _bound_cells(bound: RunBound, errors: dict) -> dict:
    """The ``crb_*`` cells of a row: the run's bound and ``|final error| / bound``."""
    cells: dict = {"crb_note": bound.note}
    std = bound.std or {}
    ratio = bound.ratio(errors)
    cells.update({f"crb_{p}": _finite(std.get(p)) for p in THETA_NAMES})
    cells.update({f"crb_ratio_{p}": _finite(ratio.get(p)) for p in THETA_NAMES})
    return cells

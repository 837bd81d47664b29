"""Monte Carlo robustness: many seeded runs of the controllers, summarised.

Run ``i`` draws its own true plant (the ``[uncertainty]`` seed) and its own held
disturbance (the ``[disturbance]`` seed), both derived from ``(seed, i)`` alone, and
every controller runs on the same draws (common random numbers, so the controllers
are compared run by run). Runs are independent tasks of the study runner
(:mod:`gyroctl.studies.runner`): a local process pool by default, or any executor
passed in (a thread pool, the executor of a Dask ``distributed.Client`` from
``client.get_executor()``, ...). A task is plain data (the run's scenario as its
``source`` dict, the controller, the metric options): the worker rebuilds the
scenario, simulates, and sends back only the flat metrics of
:func:`gyroctl.metrics.run_metrics`. Results are stored by run index, never in
completion order, so they are identical whatever the executor and the number of
workers.

Each run also sends back its final estimate errors and its information bound
(:func:`gyroctl.information.run_bound`, from the run's own state record; only with a
white disturbance). Per controller, the summary's ``information`` compares the Monte
Carlo standard deviation of each parameter's final error with the median of the runs'
bounds (the runs' records, hence their bounds, differ a little; the median is robust
to a poorly excited run): ``efficiency = (median bound / std)^2``
(:func:`gyroctl.information.efficiency`). With ``n`` runs the sample variance is
``std^2 chi^2_{n-1} / (n - 1)`` for Gaussian errors, which gives the 90 % confidence
interval of the std and of the efficiency.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass

import numpy as np
from scipy import stats

from .. import _checks
from ..config import Scenario
from ..controllers import resolve_controllers
from ..errors import DivergenceError, GyroctlError, LawError, ParameterError, WorkBudgetError
from ..information import THETA_NAMES, bound_reason, efficiency, run_bound
from ..metrics import DEFAULT_EXCITATION_THRESHOLD, LowExcitationWarning, _run_metrics
from ..metrics import _bands as _check_bands
from ..metrics import _window as _check_window
from ..simulation import simulate, work_estimate
from ..uncertainty import draw_true_plant
from . import runner
from .runner import start_method, task_scenario  # noqa: F401  (start_method: its old home)

__all__ = ["MonteCarloResult", "monte_carlo", "run_seeds", "PERCENTILES"]

#: Percentiles of the summary (``numpy.percentile``, default linear method).
PERCENTILES = (5.0, 50.0, 95.0)

#: Most runs per controller of one study (the runs table holds a row per run).
MAX_RUNS = 100_000

#: Statistics of each summarised metric, in this order.
STATISTICS = ("median", "p5", "p95", "n")


def run_seeds(seed: int, index: int) -> tuple[int, int]:
    """The ``(uncertainty_seed, disturbance_seed)`` of run ``index``.

    The two 32-bit words of ``SeedSequence(seed, spawn_key=(index,)).generate_state(2)``:
    the state of the ``index``-th child of ``numpy.random.SeedSequence(seed).spawn(n)``
    for any ``n > index``. Run ``i``'s seeds depend on ``seed`` and ``i`` only (not
    on the number of runs), and the children of a ``SeedSequence`` are designed to give
    independent streams.

    Parameters
    ----------
    seed : int
        Seed of the study, ``>= 0``.
    index : int
        Run index, ``>= 0``.

    Returns
    -------
    tuple of int
        Two seeds in ``[0, 2**32)``.

    Raises
    ------
    ParameterError
        If ``seed`` or ``index`` is not an integer ``>= 0``.

    Examples
    --------
    >>> run_seeds(0, 0) == run_seeds(0, 0) != run_seeds(0, 1)
    True
    >>> child = np.random.SeedSequence(7).spawn(3)[2]
    >>> run_seeds(7, 2) == tuple(int(w) for w in child.generate_state(2))
    True
    """
    seed = _checks.seed("seed", seed)
    index = _checks.seed("index", index)
    words = np.random.SeedSequence(seed, spawn_key=(index,)).generate_state(2, dtype=np.uint32)
    return int(words[0]), int(words[1])


@dataclass(frozen=True)
class MonteCarloResult:
    """The runs of a Monte Carlo study and their per-controller summary.

    Attributes
    ----------
    scenario : str
        Name of the scenario.
    controllers : tuple of str
    n_runs : int
        Runs per controller.
    seed : int
    t_final : float
        Horizon of every run.
    uncertainty, disturbance : bool
        Which sources were redrawn per run.
    runs : list of dict
        In the order (run index, then controller): ``run``, ``controller``,
        ``uncertainty_seed`` and ``disturbance_seed`` (``None`` when that source is
        not redrawn), ``diverged``, ``divergence`` (the message) and
        ``divergence_time`` (``None`` unless diverged), ``failure`` (the message of a
        law that raised, :class:`~gyroctl.errors.LawError`; else ``None``), and ``metrics``, the
        :meth:`~gyroctl.metrics.RunMetrics.flat` row (``None`` if diverged), and
        ``information`` (``None`` if diverged): ``crb_note`` (which bound, or why
        none) and ``crb`` (parameter -> the run's bound std, ``None`` where
        infinite; ``None`` without a bound).
    summary : dict
        Per controller: ``n_runs``, ``n_diverged``, ``n_failed`` (runs whose law
        raised), ``n_low_excitation`` (runs whose
        regressor was poorly exciting on the window) and ``metrics``: for every
        numeric column of the flat row, ``{"median", "p5", "p95", "n"}`` over the runs
        that did not diverge and where the value exists (``n`` of them; a settling
        time is missing when the estimate never settles, so compare ``n`` with
        ``n_runs``). Percentiles by ``numpy.percentile`` (linear interpolation);
        ``None`` when ``n == 0``. And ``information``: ``crb_note`` (the bound, or
        why there is none) and ``parameters`` (empty without a bound): per parameter
        ``n`` (runs with a finite error and bound), over those runs' final errors
        ``final_err_<p>`` (of the metrics) ``error_mean``, ``error_rms``,
        ``error_std`` (the Monte Carlo std, ``ddof = 1``) and its 90 % confidence
        interval ``error_std_p5``, ``error_std_p95``, over their bounds
        ``crb_median``, ``crb_p5``, ``crb_p95``, then ``efficiency`` (``(crb_median /
        error_std)^2``) and its interval ``efficiency_p5``, ``efficiency_p95``, and
        ``rms_over_crb`` (``error_rms / crb_median``: the bias counts too); ``None``
        where undefined (``n < 2`` for the std). An efficiency above 1 means a
        biased estimate (its spread is below the bound, not its error: compare
        ``rms_over_crb`` with 1).
    """

    scenario: str
    controllers: tuple[str, ...]
    n_runs: int
    seed: int
    t_final: float
    uncertainty: bool
    disturbance: bool
    runs: list[dict]
    summary: dict[str, dict]

    def to_dict(self) -> dict:
        """A JSON-ready dict of everything.

        Examples
        --------
        >>> from concurrent.futures import ThreadPoolExecutor
        >>> from gyroctl import load_scenario
        >>> with ThreadPoolExecutor(1) as pool:
        ...     mc = monte_carlo(load_scenario("benchmark"), "adaptive", 1, t_final=1.0,
        ...                      window=(0.0, 1.0), executor=pool)
        >>> d = mc.to_dict()
        >>> sorted(d["summary"]["adaptive"]), len(d["runs"])
        (['information', 'metrics', 'n_diverged', 'n_failed', 'n_low_excitation', 'n_runs'], 1)
        """
        return {**self.settings(), "runs": [dict(r) for r in self.runs],
                "summary": self.summary}

    def settings(self) -> dict:
        """How the study ran: its fields but the runs and the summary, JSON-ready.

        The head of :meth:`to_dict` and of the summary and runs files.

        Returns
        -------
        dict
            ``scenario``, ``controllers`` (a list), ``n_runs``, ``seed``,
            ``t_final``, ``uncertainty`` and ``disturbance``.
        """
        return {"scenario": self.scenario, "controllers": list(self.controllers),
                "n_runs": self.n_runs, "seed": self.seed, "t_final": self.t_final,
                "uncertainty": self.uncertainty, "disturbance": self.disturbance}

    def summary_rows(self) -> list[dict]:
        """One row per controller and metric: ``controller, metric, median, p5, p95, n``.

        Where the information bound exists, after each controller's metrics, per
        parameter ``p``: ``crb_<p>`` (the runs' bounds) and two statistics of the
        runs as a whole, ``final_err_std_<p>`` and ``efficiency_<p>``, whose
        ``median`` column holds the value and ``p5``, ``p95`` its 90 % confidence
        interval (the runs' final errors are the metric ``final_err_<p>``).

        Examples
        --------
        >>> from concurrent.futures import ThreadPoolExecutor
        >>> from gyroctl import load_scenario
        >>> with ThreadPoolExecutor(1) as pool:
        ...     mc = monte_carlo(load_scenario("benchmark"), "adaptive", 1, t_final=1.0,
        ...                      window=(0.0, 1.0), executor=pool)
        >>> row = mc.summary_rows()[0]
        >>> list(row), row["metric"], row["n"]
        (['controller', 'metric', 'median', 'p5', 'p95', 'n'], 'rms_e_x', 1)
        """
        rows = []
        for c in self.controllers:
            rows += [{"controller": c, "metric": name, **stats}
                     for name, stats in self.summary[c]["metrics"].items()]
            rows += _information_rows(c, self.summary[c]["information"], self.runs)
        return rows

    def run_rows(self) -> list[dict]:
        """One row per run and controller: identifiers, seeds, divergence, flat metrics.

        Every row has the same columns (metrics ``None`` for a diverged run).

        Examples
        --------
        >>> from concurrent.futures import ThreadPoolExecutor
        >>> from gyroctl import load_scenario
        >>> with ThreadPoolExecutor(1) as pool:
        ...     mc = monte_carlo(load_scenario("benchmark"), "adaptive", 2, t_final=1.0,
        ...                      window=(0.0, 1.0), executor=pool)
        >>> [(r["run"], r["diverged"]) for r in mc.run_rows()]
        [(0, False), (1, False)]
        """
        columns: list[str] = []
        for r in self.runs:
            if r["metrics"] is not None:
                columns = [k for k in r["metrics"] if k != "controller"]
                break
        rows = []
        for r in self.runs:
            row = {k: r[k] for k in ("run", "controller", "uncertainty_seed",
                                     "disturbance_seed", "diverged", "divergence", "failure")}
            metrics = r["metrics"] or {}
            row.update({k: metrics.get(k) for k in columns})
            row.update(_information_cells(r.get("information"), columns != []))
            rows.append(row)
        return rows


def _information_cells(info: dict | None, any_ok: bool) -> dict:
    # The runs table's bound columns: every row the same (None for a diverged run).
    if not any_ok:
        return {}
    info = info or {}
    crb = info.get("crb") or {}
    cells = {"crb_note": info.get("crb_note")}
    cells.update({f"crb_{p}": crb.get(p) for p in THETA_NAMES})
    return cells


def _information_rows(controller: str, info: dict, runs: list[dict]) -> list[dict]:
    rows = []
    ok = [r["information"] for r in runs
          if r["controller"] == controller and r.get("information") is not None]
    for p, s in info["parameters"].items():
        values = [v for v in ((i["crb"] or {}).get(p) for i in ok) if v is not None]
        rows.append({"controller": controller, "metric": f"crb_{p}",
                     **_percentiles(np.array(values, dtype=float))})
        for key in ("error_std", "efficiency"):
            name = "final_err_std" if key == "error_std" else key
            rows.append({"controller": controller, "metric": f"{name}_{p}",
                         "median": s[key], "p5": s[f"{key}_p5"], "p95": s[f"{key}_p95"],
                         "n": s["n"]})
    return rows


def _percentiles(values: np.ndarray) -> dict:
    if values.size:
        p5, p50, p95 = (float(v) for v in np.percentile(values, PERCENTILES))
    else:
        p5 = p50 = p95 = None
    return {"median": p50, "p5": p5, "p95": p95, "n": int(values.size)}


def _mc_task(task: dict, report=None) -> dict:
    """Simulate one run on a worker: plain data in, plain data out (picklable).

    ``task`` (:func:`gyroctl.studies.runner.make_task`) holds the run's scenario (seeds
    applied), its ``law`` and ``metrics`` (the keyword options of ``run_metrics``).
    Returns ``{"diverged", "divergence", "divergence_time", "failure", "metrics",
    "information", "error", "engine"}``; a divergence and a law's own failure are
    outcomes recorded by the runner, any other gyroctl error but the work budget's is
    reported in ``error``.
    """
    out = {"diverged": False, "divergence": None, "divergence_time": None, "failure": None,
           "metrics": None, "information": None, "error": None, "engine": None}
    try:
        result = simulate(task_scenario(task), task["law"])
    except (DivergenceError, LawError, WorkBudgetError):
        # An outcome of the run (the runner records it), or, for the work budget, the
        # end of the study: the run could not be completed, so the study cannot be.
        raise
    except GyroctlError as exc:
        out["error"] = f"{type(exc).__name__}: {exc}"
        return out
    # The low-excitation flag is in the metrics; the parent warns once for all runs
    # (warnings.catch_warnings is not thread-safe, so the worker does not warn).
    out["engine"] = result.engine
    out["metrics"] = _run_metrics(result, warn=False, **task["metrics"]).flat()
    out["information"] = _run_information(result)
    return out


def _run_information(result) -> dict:
    """A run's information bound, as plain data (an infinite bound as ``None``)."""
    bound = run_bound(result)
    crb = None if bound.std is None else {
        p: (v if np.isfinite(v) else None) for p, v in bound.std.items()}
    return {"crb_note": bound.note, "crb": crb}


def monte_carlo(scenario: Scenario, controllers: str | Sequence[str] = "all",
                n_runs: int = 32, *, seed: int = 0, t_final: float | None = None,
                uncertainty: bool = True, disturbance: bool = True,
                executor: Executor | None = None, max_workers: int | None = None,
                progress: Callable[[int, int], None] | None = None,
                window: tuple[float, float] | None = None,
                bands: Sequence[float] = (0.01, 0.05),
                excitation_threshold: float = DEFAULT_EXCITATION_THRESHOLD
                ) -> MonteCarloResult:
    """Run every controller ``n_runs`` times over seeded draws and summarise.

    Parameters
    ----------
    scenario : Scenario
        The study's scenario; its other settings are the same in every run.
    controllers : str or sequence of str
        Controllers to run (each on the same draws).
    n_runs : int
        Runs per controller, ``>= 1``.
    seed : int
        Seed of the study, ``>= 0``; run ``i`` uses :func:`run_seeds` ``(seed, i)``.
    t_final : float, optional
        Horizon of every run; default ``scenario.simulation.t_final``.
    uncertainty : bool
        Redraw the true plant per run (``[uncertainty] enabled = true``, the
        scenario's ``fraction``, the run's seed). ``False`` keeps the scenario's
        ``[uncertainty]`` as it is, the same in every run.
    disturbance : bool
        Redraw the held disturbance per run (the run's ``[disturbance] seed``, the
        scenario's standard deviations and hold). The scenario must then have a
        disturbance (``matched_std`` or ``unmatched_std`` > 0): an undisturbed
        scenario is refused rather than given an invented one (the paper's is
        ``matched_std = 1.0``). ``False`` keeps the scenario's ``[disturbance]``.
    executor : concurrent.futures.Executor, optional
        Used as given and not shut down: a ``ThreadPoolExecutor``, a
        ``ProcessPoolExecutor``, ``distributed.Client(...).get_executor()``, ... Its
        workers must be able to import gyroctl. Default: a ``ProcessPoolExecutor``
        of ``max_workers`` processes started as
        :func:`~gyroctl.studies.runner.start_method` says (forked
        from a lone main thread on Linux, else spawned), shut down at the end; a
        script using it needs the ``if __name__ == "__main__":`` guard (for spawn).
    max_workers : int, optional
        Size of the default pool, an integer >= 1 (default: one per CPU); capped to
        the CPUs this process may use and to the number of tasks
        (the rule of every ``--workers``); a single worker runs the tasks in this
        process (:func:`gyroctl.studies.runner.run_tasks`). Only without ``executor``.
    progress : callable, optional
        Called as ``progress(done, total)`` in the calling thread after each task
        finishes (``total = n_runs * len(controllers)``).
    window : (t_start, t_end), optional
        Window of the time-domain metrics of every run, within ``[0, t_final]``;
        default :func:`gyroctl.metrics.default_window` (as
        :func:`gyroctl.metrics.run_metrics`).
    bands : sequence of float
        Relative bands of the settling times, each in ``(0, 1)`` (as
        :func:`gyroctl.metrics.run_metrics`).
    excitation_threshold : float
        In ``[0, 1]``: the smallest accepted ``lambda_min / lambda_max`` of the
        regressor Gram matrix (as :func:`gyroctl.metrics.run_metrics`).

    Returns
    -------
    MonteCarloResult
        Identical, to the last bit, whatever the executor and number of workers.

    Raises
    ------
    ParameterError
        For a bad argument (naming it), ``uncertainty`` with ``fraction = 0``,
        ``disturbance`` on an undisturbed scenario, or a drawn plant that is not valid
        (raised before any run starts).
    DesignError
        If a controller's design cannot be used (checked before any run starts).
    GyroctlError
        If a run fails other than by diverging (diverged runs are recorded, not
        raised, and left out of the statistics).

    Warns
    -----
    LowExcitationWarning
        Once, if the regressor excited poorly on the window in any run.

    Examples
    --------
    Four runs of the adaptive controller, in a thread (fast to start); the default
    process pool gives the same numbers.

    >>> from concurrent.futures import ThreadPoolExecutor
    >>> from gyroctl import load_scenario
    >>> with ThreadPoolExecutor(max_workers=1) as pool:
    ...     mc = monte_carlo(load_scenario("benchmark"), "adaptive", 4, t_final=1.0,
    ...                      window=(0.0, 1.0), executor=pool)
    >>> stats = mc.summary["adaptive"]["metrics"]["rms_e_norm"]
    >>> stats["n"], stats["p5"] <= stats["median"] <= stats["p95"]
    (4, True)
    >>> len({r["uncertainty_seed"] for r in mc.runs})  # a plant per run
    4
    """
    if not isinstance(scenario, Scenario):
        raise ParameterError("scenario", f"expected a Scenario, got {type(scenario).__name__}")
    controllers = resolve_controllers(controllers)
    n_runs = _checks.positive_int("n_runs", n_runs)
    if n_runs > MAX_RUNS:
        raise ParameterError("n_runs", f"at most {MAX_RUNS:,} runs per controller, got "
                             f"{n_runs!r}")
    seed = _checks.seed("seed", seed)
    for name, flag in (("uncertainty", uncertainty), ("disturbance", disturbance)):
        if not isinstance(flag, (bool, np.bool_)):
            raise ParameterError(name, f"expected True or False, got {flag!r}")
    t_final = _checks.horizon("t_final", scenario.simulation.t_final if t_final is None
                              else t_final)
    _check_workers(executor, max_workers, n_runs * len(controllers))
    runner.check_progress(progress)
    options = _metric_options(t_final, window, bands, excitation_threshold)
    _check_sources(scenario, uncertainty, disturbance)

    base = scenario.with_overrides({"simulation": {"t_final": t_final}})
    draws = _Draws(base, seed, uncertainty, disturbance)
    # Design errors surface now, not in a worker; the compiled kernels are loaded or
    # compiled here, judged by the study's whole work (gyroctl.warmup).
    runner.prepare([(base, c) for c in controllers],
                   {c: n_runs * work_estimate(base)[0] for c in controllers})
    outcomes = runner.run_tasks(_mc_task, draws.tasks(n_runs, controllers, options),
                                n_runs * len(controllers), executor=executor,
                                workers=max_workers, field="max_workers", progress=progress)
    runs = [_run_row(record, outcome)
            for record, outcome in zip(draws.records, outcomes, strict=True)]
    reason = bound_reason(base)
    summary = {c: _summarise([r for r in runs if r["controller"] == c], reason)
               for c in controllers}
    low = sum(s["n_low_excitation"] for s in summary.values())
    if low:
        warnings.warn(f"{low} of {len(runs)} runs excite the parameters poorly on the "
                      f"metrics window (see n_low_excitation in the summary)",
                      LowExcitationWarning, stacklevel=2)
    return MonteCarloResult(scenario=scenario.name, controllers=controllers, n_runs=n_runs,
                            seed=seed, t_final=t_final, uncertainty=bool(uncertainty),
                            disturbance=bool(disturbance), runs=runs, summary=summary)


def _check_workers(executor: object, max_workers: object, n_tasks: int) -> None:
    runner.check_executor(executor)
    if max_workers is not None:
        if executor is not None:
            raise ParameterError("max_workers", "sizes the default process pool only; "
                                 "size the executor you pass yourself")
        runner.resolve_workers(max_workers, n_tasks, "max_workers")  # refused now


def _metric_options(t_final: float, window, bands, excitation_threshold) -> dict:
    """The keyword options of every run's ``run_metrics``, checked."""
    options = {"window": None if window is None
               else _check_window(np.array([0.0, t_final]), window),
               "bands": _check_bands(bands),
               "excitation_threshold": _checks.nonnegative("excitation_threshold",
                                                           excitation_threshold)}
    if options["excitation_threshold"] > 1.0:
        raise ParameterError("excitation_threshold", f"must be <= 1, got "
                             f"{excitation_threshold!r}")
    return options


def _check_sources(scenario: Scenario, uncertainty: bool, disturbance: bool) -> None:
    """Refuse to redraw a source the scenario does not have."""
    if uncertainty and scenario.uncertainty.fraction == 0.0:
        raise ParameterError("uncertainty.fraction", "is 0, so every drawn plant is the "
                             "nominal one; set a fraction > 0 or pass uncertainty=False")
    if disturbance and not scenario.disturbance.active:
        raise ParameterError("disturbance.matched_std", "the scenario is undisturbed "
                             "(matched_std = unmatched_std = 0), so there is nothing to "
                             "draw; set one (the paper uses matched_std = 1.0) or pass "
                             "disturbance=False")


class _Draws:
    """The runs' seeded scenarios, made as their tasks are submitted; the records of
    the tasks made so far (run, controller, seeds) in ``records``."""

    def __init__(self, base: Scenario, seed: int, uncertainty: bool, disturbance: bool):
        self.base, self.seed = base, seed
        self.uncertainty, self.disturbance = uncertainty, disturbance
        self.nominal = base.plant.nondimensional()
        self.records: list[dict] = []

    def scenario(self, i: int) -> tuple[Scenario, int, int]:
        """Run ``i``'s scenario and seeds; its drawn plant checked."""
        u_seed, d_seed = run_seeds(self.seed, i)
        overrides: dict[str, dict] = {}
        if self.uncertainty:
            overrides["uncertainty"] = {"enabled": True, "seed": u_seed}
        if self.disturbance:
            overrides["disturbance"] = {"seed": d_seed}
        run = self.base.with_overrides(overrides) if overrides else self.base
        try:
            draw_true_plant(self.nominal, run.uncertainty)
        except ParameterError as exc:
            raise ParameterError("uncertainty", f"run {i} (seed {run.uncertainty.seed}) "
                                 f"draws an invalid plant: {exc}; use a smaller "
                                 "fraction") from None
        return run, u_seed, d_seed

    def tasks(self, n_runs: int, controllers: Sequence[str], options: dict
              ) -> Iterator[dict]:
        # Made as they are submitted, so that memory does not grow with the runs.
        for i in range(n_runs):
            run, u_seed, d_seed = self.scenario(i)
            for c in controllers:
                self.records.append({"run": i, "controller": c,
                                     "uncertainty_seed": u_seed if self.uncertainty else None,
                                     "disturbance_seed": d_seed if self.disturbance else None})
            for c in controllers:
                yield runner.make_task(run, c, metrics=options)


def _run_row(record: dict, outcome: runner.Outcome) -> dict:
    """The runs table's row of one task: its record and what the run gave."""
    if outcome.error is not None:  # diverged, or the law raised: recorded
        exc = outcome.error
        diverged = outcome.diverged
        got = {"engine": None, "diverged": diverged,
               "divergence": str(exc) if diverged else None,
               "divergence_time": float(exc.time) if diverged else None,  # type: ignore
               "failure": None if diverged else str(exc), "metrics": None,
               "information": None}
        return {**record, **got}
    got = outcome.value
    if got["error"] is not None:
        raise GyroctlError(f"run {record['run']} of the {record['controller']} "
                           f"controller failed: {got['error']}")
    return {**record, "engine": got["engine"], "diverged": got["diverged"],
            "divergence": got["divergence"], "divergence_time": got["divergence_time"],
            "failure": got["failure"], "metrics": got["metrics"],
            "information": got.get("information")}


def _summarise(runs: list[dict], reason: str | None = None) -> dict:
    ok = [r["metrics"] for r in runs if r["metrics"] is not None]
    columns = [] if not ok else [
        k for k in ok[0]
        if not any(isinstance(m[k], (str, bool)) for m in ok)]
    metrics = {}
    for k in columns:
        values = np.array([m[k] for m in ok if m[k] is not None], dtype=float)
        if values.size:
            p5, p50, p95 = (float(v) for v in np.percentile(values, PERCENTILES))
        else:
            p5 = p50 = p95 = None
        metrics[k] = {"median": p50, "p5": p5, "p95": p95, "n": int(values.size)}
    return {"n_runs": len(runs), "n_diverged": sum(bool(r["diverged"]) for r in runs),
            "n_failed": sum(r.get("failure") is not None for r in runs),
            "n_low_excitation": sum(bool(m.get("low_excitation")) for m in ok),
            "metrics": metrics, "information": _summarise_information(runs, reason)}


def _summarise_information(runs: list[dict], reason: str | None) -> dict:
    """Per parameter, the Monte Carlo std of the final error against the median bound."""
    done = [r for r in runs if r.get("information") is not None and r["metrics"] is not None]
    if reason is not None:
        return {"crb_note": reason, "parameters": {}}
    note = done[0]["information"]["crb_note"] if done else "no run completed"
    parameters = {}
    for p in THETA_NAMES:
        pairs = [(r["metrics"][f"final_err_{p}"], r["information"]["crb"][p]) for r in done
                 if r["information"]["crb"] is not None
                 and r["metrics"][f"final_err_{p}"] is not None
                 and r["information"]["crb"][p] is not None]
        parameters[p] = _efficiency_stats(np.array(pairs, dtype=float).reshape(-1, 2))
    return {"crb_note": note, "parameters": parameters}


def _efficiency_stats(pairs: np.ndarray) -> dict:
    # pairs: (final error, bound) per run. The std's 90 % interval is that of a Gaussian
    # sample: (n - 1) s^2 / sigma^2 ~ chi^2(n - 1).
    n = pairs.shape[0]
    out = dict.fromkeys(("error_mean", "error_rms", "error_std", "error_std_p5",
                         "error_std_p95", "crb_median", "crb_p5", "crb_p95", "efficiency",
                         "efficiency_p5", "efficiency_p95", "rms_over_crb"))
    out["n"] = n
    if n == 0:
        return out
    err, crb = pairs[:, 0], pairs[:, 1]
    out["error_mean"] = float(err.mean())
    out["error_rms"] = float(np.sqrt(np.mean(err**2)))
    out["crb_p5"], out["crb_median"], out["crb_p95"] = (
        float(v) for v in np.percentile(crb, PERCENTILES))
    if out["crb_median"] > 0.0:
        out["rms_over_crb"] = out["error_rms"] / out["crb_median"]
    if n < 2:
        return out
    std = float(err.std(ddof=1))
    lo, hi = (float(std * np.sqrt((n - 1) / stats.chi2.ppf(q, n - 1))) for q in (0.95, 0.05))
    out.update(error_std=std, error_std_p5=lo, error_std_p95=hi)
    if std > 0.0:
        out.update(efficiency=efficiency(std, out["crb_median"]),
                   efficiency_p5=efficiency(hi, out["crb_median"]),
                   efficiency_p95=efficiency(lo, out["crb_median"]))
    return out

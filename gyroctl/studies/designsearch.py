"""Searching for gain designs that identify the plant, for any registered law.

A *candidate* is one law's section table (``[adaptive]``, ``[sliding]``,
``[composite]``, ...) built from a few design numbers (pole bandwidth, ``M``,
``rho``, ``epsilon``, ``gamma``, ...) through the toolkit's pole placement. A law
takes part in the search through its
:class:`~gyroctl.controllers.capabilities.SearchGrid` capability:

- ``search_grid(quick=False) -> dict``: its documented grid (``quick``: a small
  grid around the chosen designs), and
- ``candidates(grid=None) -> list of (label, table)``: the tables of a grid;

a law without them is not searched (:func:`law_candidates` returns ``[]``). The
grids and the candidates are each law's own; this module only asks for them.
:func:`evaluate` runs a candidate on a shipped preset under one of the study's
conditions (:data:`gyroctl.studies.conditions.CONDITIONS`: nominal, uncertain,
disturbed, both) and measures how fast every estimate enters its :data:`TARGET`
band (:func:`identification_times`); :func:`pick` applies the selection rule.
``examples/design_identifying_gains.py`` runs the documented search and
``docs/identification.rst`` explains the method.

The identification target of the ``*-identify`` presets: at the horizon, and from
:data:`SETTLED_FRACTION` of it on, ``omega_z`` within 1 % and every other plant
parameter within 5 % of the truth.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass

import numpy as np

from ..check import check_design
from ..config import load_scenario
from ..controllers import get_controller, resolve_controllers
from ..controllers.registry import BUILT_IN
from ..design import POLE_SHAPE, bandwidth_poles
from ..errors import DivergenceError, ParameterError
from ..metrics import LowExcitationWarning, run_metrics
from ..plant import PARAMETER_NAMES
from ..simulation import simulate
from . import runner
from .conditions import CONDITIONS, condition_overrides

__all__ = [
    "TARGET",
    "SETTLED_FRACTION",
    "POLE_SHAPE",
    "Candidate",
    "Evaluation",
    "bandwidth_poles",
    "identification_times",
    "searchable_controllers",
    "law_grid",
    "law_candidates",
    "evaluate",
    "pick",
    "candidate_from_section",
    "evaluate_all",
    "SEARCH_GRID",
    "QUICK_GRID",
    "search_grids",
    "search_candidates",
]

#: Relative band of each parameter's estimate that counts as identified.
TARGET: dict[str, float] = {p: 0.05 for p in PARAMETER_NAMES} | {"omega_z": 0.01}

#: Every estimate must be inside its band from this fraction of the horizon on.
SETTLED_FRACTION = 0.8


def identification_times(result) -> dict[str, float | None]:
    """Per parameter, when its estimate enters its :data:`TARGET` band for good.

    :meth:`gyroctl.metrics.Estimates.settling_times` of the run's estimates, each
    parameter into its own band (1 % for ``omega_z``, 5 % for the others).

    Parameters
    ----------
    result : SimulationResult
        A run of any law.

    Returns
    -------
    dict of str to (float or None)
        None for an estimate outside its band at the end.
    """
    estimates = result.estimate_history()
    by_band: dict[float, dict] = {}
    for band in set(TARGET.values()):
        by_band[band] = estimates.settling_times(band)
    return {p: by_band[TARGET[p]][p] for p in PARAMETER_NAMES}


@dataclass(frozen=True)
class Candidate:
    """One design: the table of its controller's section, as in a scenario file.

    Parameters
    ----------
    controller : str
        The registered law (and section) it designs.
    table : tuple of (str, object) pairs
        The keys and values of the section (for example ``poles``, ``Q``, ``M``),
        lists as tuples.
    label : str
        Short description of the design numbers, for tables.
    """

    controller: str
    table: tuple[tuple[str, object], ...]
    label: str

    def __post_init__(self) -> None:
        get_controller(self.controller, "candidate.controller")

    def section(self) -> dict:
        """The section as a scenario-file table (tuples as lists).

        Returns
        -------
        dict
            ``{key: value}`` ready for :meth:`gyroctl.Scenario.with_overrides`.
        """
        return {k: _lists(v) for k, v in self.table}

    def overrides(self) -> dict:
        """``{controller: section}``: what this design changes in a scenario.

        Returns
        -------
        dict
            Overrides that replace the controller's gain (``Kf``/``Ke``) by poles.
        """
        return {self.controller: self.section()}


def _lists(v: object) -> object:
    return [_lists(x) for x in v] if isinstance(v, (tuple, list)) else v


def _tuples(v: object) -> object:
    return tuple(_tuples(x) for x in v) if isinstance(v, (tuple, list)) else v


def searchable_controllers(controllers: object = "all") -> tuple[str, ...]:
    """The laws (of ``controllers``) that provide design-search candidates.

    Parameters
    ----------
    controllers : str or sequence of str
        As :func:`gyroctl.resolve_controllers` (default every registered law).

    Returns
    -------
    tuple of str
        Those whose controller's ``candidates()`` gives at least one design (a law
        without the method, or whose method returns none, is not searched).

    Examples
    --------
    >>> searchable_controllers()[:3]
    ('adaptive', 'sliding', 'composite')
    """
    return tuple(n for n in resolve_controllers(controllers) if law_candidates(n))


def law_grid(controller: str, quick: bool = False) -> dict | None:
    """A law's own search grid (``search_grid(quick)`` of its controller).

    Parameters
    ----------
    controller : str
        A registered law.
    quick : bool
        The small grid instead of the documented one.

    Returns
    -------
    dict or None
        None for a law that declares no grid.
    """
    fn = getattr(get_controller(controller, "controller"), "search_grid", None)
    return None if fn is None else fn(quick)


def law_candidates(controller: str, grid: dict | None = None) -> list[Candidate]:
    """The candidates a law provides for ``grid`` (its documented grid by default).

    Parameters
    ----------
    controller : str
        A registered law.
    grid : dict, optional
        Shaped like the law's ``search_grid()``.

    Returns
    -------
    list of Candidate
        In the law's order; ``[]`` for a law without ``candidates``.

    Raises
    ------
    ParameterError
        If the law's ``candidates`` returns something other than
        ``(label, table)`` pairs.

    Examples
    --------
    >>> [c.label for c in law_candidates("adaptive", {"bandwidths": [4.0],
    ...                                               "gains": [1000.0]})]
    ['a=4 M=1000']
    """
    law = get_controller(controller, "controller")
    fn = getattr(law, "candidates", None)
    if fn is None:
        return []
    out = []
    for item in fn(grid):
        try:
            label, table = item
            pairs = tuple((str(k), _tuples(v)) for k, v in dict(table).items())
        except (TypeError, ValueError):
            raise ParameterError(f"{law.name}.candidates", "expected (label, table) pairs, "
                                 f"got {item!r}") from None
        out.append(Candidate(law.name, pairs, str(label)))
    return out


@dataclass(frozen=True)
class Evaluation:
    """How one candidate did on one preset under one condition.

    Parameters
    ----------
    preset : str
        The preset the candidate was applied to.
    condition : str
        One of :data:`gyroctl.studies.conditions.CONDITIONS`.
    candidate : Candidate
        The design.
    t_final : float
        The horizon.
    check_passed : bool
        Whether ``design-check`` passes on the preset with this design and horizon,
        as shipped (with the preset's disturbance, so ``rho`` must meet Theorem 2).
    relative_error : dict of str to float, or None
        Final relative error of each estimate (None if the run failed).
    settling : dict of str to (float or None), or None
        Per parameter, :func:`~gyroctl.metrics.settling_time` into its
        :data:`TARGET` band (None: not inside it at the end).
    rms_tracking_error : float
        RMS of ``||e||`` over the last 10 % of the horizon (nan if the run failed).
    peak_control : float
        Largest ``||u||`` over the last 10 % of the horizon (nan if the run failed).
    wall_time : float
        Seconds the simulation took.
    failure : str or None
        Why the run failed (divergence), None if it completed.
    """

    preset: str
    condition: str
    candidate: Candidate
    t_final: float
    check_passed: bool
    relative_error: dict[str, float] | None
    settling: dict[str, float | None] | None
    rms_tracking_error: float
    peak_control: float
    wall_time: float
    failure: str | None = None

    @property
    def identification_time(self) -> float | None:
        """The time from which every estimate stays in its band (None if some never does).

        Returns
        -------
        float or None
            ``max`` over the parameters of :attr:`settling`.
        """
        if self.settling is None or any(v is None for v in self.settling.values()):
            return None
        return max(self.settling.values())

    @property
    def meets_target(self) -> bool:
        """Passes design-check and every estimate is in its band from 0.8 T on.

        Returns
        -------
        bool
            The selection requirement of :func:`pick`.
        """
        t_id = self.identification_time
        return (self.check_passed and t_id is not None
                and t_id <= SETTLED_FRACTION * self.t_final + 1e-9)

    def row(self) -> dict[str, object]:
        """One table row: preset, condition, design, verdict and the numbers.

        Returns
        -------
        dict
            ``preset, condition, controller, design, check, meets, t_id``, the
            ``err_<p>`` of every parameter, ``rms_e``, ``peak_u`` and ``wall_s``.
        """
        row: dict[str, object] = {
            "preset": self.preset, "condition": self.condition,
            "controller": self.candidate.controller, "design": self.candidate.label,
            "check": self.check_passed, "meets": self.meets_target,
            "t_id": self.identification_time,
        }
        for p in PARAMETER_NAMES:
            row[f"err_{p}"] = None if self.relative_error is None else self.relative_error[p]
        row.update(rms_e=self.rms_tracking_error, peak_u=self.peak_control,
                   wall_s=self.wall_time, failure=self.failure)
        return row


def evaluate(preset: str, candidate: Candidate, *, condition: str = "nominal",
             t_final: float = 100.0, engine: str | None = None) -> Evaluation:
    """Run ``candidate`` on ``preset`` under ``condition`` and measure identification.

    Parameters
    ----------
    preset : str
        A shipped preset; its section of the candidate's law is replaced by the
        candidate's and its horizon by ``t_final``.
    candidate : Candidate
        The design.
    condition : str, optional
        One of :data:`gyroctl.studies.conditions.CONDITIONS` (default ``"nominal"``), applied by
        :func:`gyroctl.studies.conditions.condition_overrides`.
    t_final : float, optional
        Horizon (default 100).
    engine : str, optional
        ``[simulation] engine`` of the run (default: the preset's).

    Returns
    -------
    Evaluation
        A diverging run is recorded (``failure``), not raised.

    Examples
    --------
    >>> c = law_candidates("adaptive", {"bandwidths": [4.0], "gains": [1000.0]})[0]
    >>> ev = evaluate("benchmark", c, t_final=0.5)
    >>> ev.check_passed, ev.meets_target
    (True, False)
    """
    if condition not in CONDITIONS:
        raise ValueError(f"condition must be one of {CONDITIONS}, got {condition!r}")
    simulation = {"t_final": float(t_final)} | ({} if engine is None else {"engine": engine})
    shipped = load_scenario(preset).with_overrides(
        candidate.overrides() | {"simulation": simulation})
    check_passed = check_design(shipped, candidate.controller).passed
    scenario = shipped.with_overrides(condition_overrides(shipped, condition))
    start = time.perf_counter()
    nan = float("nan")
    try:
        result = simulate(scenario, candidate.controller)
    except DivergenceError as exc:
        return Evaluation(preset, condition, candidate, float(t_final), check_passed, None,
                          None, nan, nan, time.perf_counter() - start, str(exc))
    wall = time.perf_counter() - start
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LowExcitationWarning)
        metrics = run_metrics(result)
    settling = identification_times(result)
    rel = {p: float(metrics.final_relative_error[p]) for p in PARAMETER_NAMES}
    return Evaluation(preset, condition, candidate, float(t_final), check_passed, rel,
                      settling, metrics.tracking_rms["norm"], metrics.control_peak["norm"],
                      wall)


def evaluate_all(jobs: Iterable[tuple[str, Candidate, str, float]], *,
                 engine: str | None = None, workers: int | None = 1,
                 executor: Executor | None = None,
                 progress: Callable[[int, int], None] | None = None) -> list[Evaluation]:
    """:func:`evaluate` of every job, on the study runner (:mod:`gyroctl.studies.runner`).

    Parameters
    ----------
    jobs : iterable of (preset, candidate, condition, t_final)
        The arguments of each :func:`evaluate`.
    engine : str, optional
        ``[simulation] engine`` of every run (default: the presets').
    workers : int, optional
        Worker processes (default 1: this process; None: one per CPU), capped to the
        CPUs and to the jobs (the rule of every ``--workers``).
    executor : concurrent.futures.Executor, optional
        Run on it (a Dask client's ``get_executor()``) instead.
    progress : callable, optional
        Called as ``progress(done, total)`` after each job.

    Returns
    -------
    list of Evaluation
        In the order of ``jobs``, the same whatever the workers. A run that diverges,
        or whose law raises, is recorded (``failure``), not raised.

    Examples
    --------
    >>> from gyroctl.config import preset_dict
    >>> c = candidate_from_section("adaptive", preset_dict("benchmark")["adaptive"])
    >>> [ev.check_passed for ev in evaluate_all([("benchmark", c, "nominal", 0.5)])]
    [True]
    """
    jobs = list(jobs)
    tasks = [runner.make_task(None, candidate.controller, preset=preset, candidate=candidate,
                              condition=condition, t_final=t_final, engine=engine)
             for preset, candidate, condition, t_final in jobs]
    outcomes = runner.run_tasks(_evaluate_task, tasks, executor=executor,
                                workers=runner.check_workers(workers), progress=progress)
    nan = float("nan")
    return [o.value if o.error is None else  # the law raised: recorded as a failure
            Evaluation(preset, condition, candidate, float(t_final), False, None, None, nan,
                       nan, 0.0, str(o.error))
            for (preset, candidate, condition, t_final), o in zip(jobs, outcomes, strict=True)]


def _evaluate_task(task: dict, report=None) -> Evaluation:
    return evaluate(task["preset"], task["candidate"], condition=task["condition"],
                    t_final=task["t_final"], engine=task["engine"])


def pick(evaluations: Sequence[Evaluation]) -> Evaluation | None:
    """The selection rule: the fastest identifier among the designs that meet the target.

    Among the evaluations that :attr:`~Evaluation.meets_target`, the one with the
    smallest :attr:`~Evaluation.identification_time`; ties (within 1 % of the horizon)
    go to the smaller adaptation gain ``M`` (the lesser amplifier of regression
    noise), then to the earlier candidate.

    Parameters
    ----------
    evaluations : sequence of Evaluation
        Evaluations of one controller on one preset under one condition.

    Returns
    -------
    Evaluation or None
        None when no candidate meets the target.
    """
    ok = [ev for ev in evaluations if ev.meets_target]
    if not ok:
        return None
    best = min(ev.identification_time for ev in ok)
    tol = 0.01 * ok[0].t_final
    close = [ev for ev in ok if ev.identification_time <= best + tol]
    return min(close, key=lambda ev: float(np.max(np.abs(ev.candidate.section().get("M",
                                                                                0.0)))))


def search_grids(quick: bool = False, controllers: object = "all") -> dict[str, dict]:
    """Each searchable law's own grid, keyed by law name (asked of the registry).

    Parameters
    ----------
    quick : bool
        The small grids instead of the documented ones.
    controllers : str or sequence of str
        Which laws (default every registered law that declares a grid).

    Returns
    -------
    dict of str to dict
    """
    grids = {n: law_grid(n, quick) for n in searchable_controllers(controllers)}
    return {n: g for n, g in grids.items() if g is not None}


def __getattr__(name: str) -> dict[str, dict]:
    """:data:`SEARCH_GRID` and :data:`QUICK_GRID`, asked of the built-in laws on first use."""
    if name in ("SEARCH_GRID", "QUICK_GRID"):
        value = search_grids(name == "QUICK_GRID", BUILT_IN)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: The documented search (``docs/identification.rst`` explains the ranges): the
#: built-in laws' own grids (``search_grid()`` of each, asked on first use): adaptive
#: pole bandwidths and gains ``M``; sliding gains ``M``, switching gains ``rho`` and
#: boundary layers ``epsilon`` at one pole bandwidth; composite pole bandwidths,
#: ``M``, prediction weights ``gamma`` and filter poles. :func:`search_grids` asks the
#: registry again, so it includes laws registered later.
SEARCH_GRID: dict[str, dict]

#: A small grid around the chosen designs, for a quick check of the search.
QUICK_GRID: dict[str, dict]


def search_candidates(grid: dict | None = None, controllers: object = "all"
                      ) -> dict[str, list[Candidate]]:
    """The candidates of a grid, per law.

    Parameters
    ----------
    grid : dict, optional
        ``{law: that law's grid}``, shaped like :data:`SEARCH_GRID`; a law missing
        from it is not searched. Default: every searchable law's documented grid.
    controllers : str or sequence of str
        Restrict to these laws (default all).

    Returns
    -------
    dict of str to list of Candidate
        ``{"adaptive": [...], "sliding": [...], "composite": [...]}``.

    Examples
    --------
    >>> {k: len(v) for k, v in search_candidates().items()}
    {'adaptive': 35, 'sliding': 36, 'composite': 72}
    """
    names = searchable_controllers(controllers)
    if grid is None:
        return {n: law_candidates(n) for n in names}
    return {n: law_candidates(n, grid[n]) for n in names if n in grid}


def candidate_from_section(controller: str, section: dict, label: str = "") -> Candidate:
    """A :class:`Candidate` from a scenario-file table (e.g. a preset's section).

    Parameters
    ----------
    controller : str
        The registered law the table is for.
    section : dict
        Its keys and values.
    label : str, optional
        Description for tables.

    Returns
    -------
    Candidate
        With the keys in the order given.
    """
    return Candidate(controller, tuple((k, _tuples(v)) for k, v in section.items()), label)

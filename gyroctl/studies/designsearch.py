"""Searching for gain designs that identify the plant.

A *candidate* is one ``[adaptive]`` or ``[sliding]`` table built from a few design
numbers (pole bandwidth, ``M``, ``rho``, ``epsilon``) through the toolkit's pole
placement; :func:`evaluate` runs it on a shipped preset under one of the study's
conditions (:data:`gyroctl.study.CONDITIONS`: nominal, uncertain, disturbed, both)
and measures how fast every estimate enters its :data:`TARGET` band; :func:`pick`
applies the selection rule. ``examples/design_identifying_gains.py`` runs the
documented search and ``docs/identification.rst`` explains the method.

The identification target of the ``*-identify`` presets: at the horizon, and from
:data:`SETTLED_FRACTION` of it on, ``omega_z`` within 1 % and every other plant
parameter within 5 % of the truth.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from ..check import check_design
from ..config import load_scenario
from ..errors import DivergenceError
from ..metrics import LowExcitationWarning, run_metrics, settling_time
from ..plant import PARAMETER_NAMES
from ..controllers import get_controller
from ..simulation import simulate
from .compare import CONDITIONS, condition_overrides

__all__ = [
    "TARGET",
    "SETTLED_FRACTION",
    "POLE_SHAPE",
    "SLIDING_LAMBDA",
    "Candidate",
    "Evaluation",
    "bandwidth_poles",
    "adaptive_candidates",
    "sliding_candidates",
    "evaluate",
    "pick",
    "candidate_from_section",
    "SEARCH_GRID",
    "QUICK_GRID",
    "search_candidates",
]

#: Relative band of each parameter's estimate that counts as identified.
TARGET: dict[str, float] = {p: 0.05 for p in PARAMETER_NAMES} | {"omega_z": 0.01}

#: Every estimate must be inside its band from this fraction of the horizon on.
SETTLED_FRACTION = 0.8

#: Shape of the four real closed-loop poles: ``-a * POLE_SHAPE`` for bandwidth ``a``
#: (distinct, since ``rank B = 2`` allows a pole at most twice).
POLE_SHAPE = (1.0, 1.25, 1.5, 1.75)

#: Sliding surface gain of every sliding candidate: ``lambda B = I``. Only ``lambda B``
#: enters the surface dynamics and the update law (29), so this normalises it and
#: leaves the scale of the identifier to ``M epsilon / rho``.
SLIDING_LAMBDA = ((1.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 1.0))


def bandwidth_poles(bandwidth: float) -> list[float]:
    """Four real poles ``-bandwidth * POLE_SHAPE``.

    Parameters
    ----------
    bandwidth : float
        The slowest pole's magnitude, ``> 0``.

    Returns
    -------
    list of float
        The poles, slowest first.

    Examples
    --------
    >>> bandwidth_poles(4.0)
    [-4.0, -5.0, -6.0, -7.0]
    """
    if not bandwidth > 0.0:
        raise ValueError(f"bandwidth must be > 0, got {bandwidth!r}")
    return [-bandwidth * k for k in POLE_SHAPE]


@dataclass(frozen=True)
class Candidate:
    """One design: the table of its controller's section, as in a scenario file.

    Parameters
    ----------
    controller : {"adaptive", "sliding"}
        Which controller (and section) it designs.
    table : tuple of (str, object) pairs
        The keys and values of the section (``poles``, ``Q``, ``M`` or ``poles``,
        ``lambda``, ``rho``, ``epsilon``, ``M``, ``eta``), lists as tuples.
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


def adaptive_candidates(bandwidths: Iterable[float], gains: Iterable[float]
                        ) -> list[Candidate]:
    """Adaptive designs: poles ``bandwidth_poles(a)``, ``Q = I``, ``M = m I``.

    ``Q`` stays ``I``: scaling ``Q`` scales ``P`` and so acts on the update law (16)
    like scaling ``M``.

    Parameters
    ----------
    bandwidths : iterable of float
        Pole bandwidths ``a``.
    gains : iterable of float
        Adaptation gains ``m``.

    Returns
    -------
    list of Candidate
        Every combination, bandwidth-major.

    Examples
    --------
    >>> [c.label for c in adaptive_candidates([4.0], [1000.0])]
    ['a=4 M=1000']
    """
    gains = list(gains)
    return [Candidate("adaptive", (("poles", tuple(bandwidth_poles(a))), ("Q", 1.0),
                                   ("M", float(m))), f"a={a:g} M={m:g}")
            for a in bandwidths for m in gains]


def sliding_candidates(gains: Iterable[float], rhos: Iterable[float],
                       epsilons: Iterable[float], *, bandwidth: float = 2.0,
                       eta: float = 1.0) -> list[Candidate]:
    """Sliding designs: poles ``bandwidth_poles(bandwidth)``, ``lambda = SLIDING_LAMBDA``.

    Parameters
    ----------
    gains : iterable of float
        Adaptation gains ``M = m I``.
    rhos : iterable of float
        Switching gains ``rho`` (scalar, times I).
    epsilons : iterable of float
        Boundary layers ``epsilon``.
    bandwidth : float, optional
        Pole bandwidth of ``Ke`` (default 2).
    eta : float, optional
        Margin of Theorem 2's bound (default 1, as the presets).

    Returns
    -------
    list of Candidate
        Every combination, ``M``-major.

    Examples
    --------
    >>> [c.label for c in sliding_candidates([300.0], [100.0], [1.0])]
    ['M=300 rho=100 eps=1']
    """
    rhos, epsilons = list(rhos), list(epsilons)
    poles = tuple(bandwidth_poles(bandwidth))
    return [Candidate("sliding", (("poles", poles), ("lambda", SLIDING_LAMBDA),
                                  ("rho", float(r)), ("epsilon", float(e)),
                                  ("M", float(m)), ("eta", float(eta))),
                      f"M={m:g} rho={r:g} eps={e:g}")
            for m in gains for r in rhos for e in epsilons]


@dataclass(frozen=True)
class Evaluation:
    """How one candidate did on one preset under one condition.

    Parameters
    ----------
    preset : str
        The preset the candidate was applied to.
    condition : str
        One of :data:`gyroctl.study.CONDITIONS`.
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
             t_final: float = 100.0) -> Evaluation:
    """Run ``candidate`` on ``preset`` under ``condition`` and measure identification.

    Parameters
    ----------
    preset : str
        A shipped preset; its ``[adaptive]``/``[sliding]`` table is replaced by the
        candidate's and its horizon by ``t_final``.
    candidate : Candidate
        The design.
    condition : str, optional
        One of :data:`gyroctl.study.CONDITIONS` (default ``"nominal"``), applied by
        :func:`gyroctl.study.condition_overrides`.
    t_final : float, optional
        Horizon (default 100).

    Returns
    -------
    Evaluation
        A diverging run is recorded (``failure``), not raised.

    Examples
    --------
    >>> c = adaptive_candidates([4.0], [1000.0])[0]
    >>> ev = evaluate("benchmark", c, t_final=0.5)
    >>> ev.check_passed, ev.meets_target
    (True, False)
    """
    if condition not in CONDITIONS:
        raise ValueError(f"condition must be one of {CONDITIONS}, got {condition!r}")
    shipped = load_scenario(preset).with_overrides(
        candidate.overrides() | {"simulation": {"t_final": float(t_final)}})
    check_passed = check_design(shipped).passed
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
    truth = result.truth.as_dict()
    settling = {p: settling_time(result.t, result.estimates[p], truth[p],
                                 TARGET[p] * abs(truth[p])) for p in PARAMETER_NAMES}
    rel = {p: float(metrics.final_relative_error[p]) for p in PARAMETER_NAMES}
    return Evaluation(preset, condition, candidate, float(t_final), check_passed, rel,
                      settling, metrics.tracking_rms["norm"], metrics.control_peak["norm"],
                      wall)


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
    return min(close, key=lambda ev: float(np.max(np.abs(ev.candidate.section()["M"]))))


#: The documented search (``docs/identification.rst`` explains the ranges): adaptive
#: pole bandwidths and gains ``M``; sliding gains ``M``, switching gains ``rho`` and
#: boundary layers ``epsilon`` at one pole bandwidth.
SEARCH_GRID: dict[str, dict] = {
    "adaptive": {"bandwidths": (1.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0),
                 "gains": (100.0, 300.0, 1000.0, 3000.0, 10000.0)},
    "sliding": {"gains": (100.0, 300.0, 1000.0), "rhos": (10.0, 30.0, 100.0, 300.0),
                "epsilons": (0.3, 1.0, 3.0), "bandwidth": 2.0},
}

#: A small grid around the chosen designs, for a quick check of the search.
QUICK_GRID: dict[str, dict] = {
    "adaptive": {"bandwidths": (2.0, 4.0), "gains": (300.0, 1000.0)},
    "sliding": {"gains": (300.0,), "rhos": (30.0, 100.0), "epsilons": (1.0,),
                "bandwidth": 2.0},
}


def search_candidates(grid: dict | None = None) -> dict[str, list[Candidate]]:
    """The candidates of a grid, per controller.

    Parameters
    ----------
    grid : dict, optional
        Shaped like :data:`SEARCH_GRID` (the default).

    Returns
    -------
    dict of str to list of Candidate
        ``{"adaptive": [...], "sliding": [...]}``.

    Examples
    --------
    >>> {k: len(v) for k, v in search_candidates().items()}
    {'adaptive': 35, 'sliding': 36}
    """
    g = SEARCH_GRID if grid is None else grid
    a, s = g["adaptive"], g["sliding"]
    return {"adaptive": adaptive_candidates(a["bandwidths"], a["gains"]),
            "sliding": sliding_candidates(s["gains"], s["rhos"], s["epsilons"],
                                          bandwidth=s["bandwidth"])}


def candidate_from_section(controller: str, section: dict, label: str = "") -> Candidate:
    """A :class:`Candidate` from a scenario-file table (e.g. a preset's section).

    Parameters
    ----------
    controller : {"adaptive", "sliding"}
        Which controller the table is for.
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

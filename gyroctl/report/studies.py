"""The tables and files of the comparison and Monte Carlo studies.

:func:`comparison_text`, :func:`comparison_markdown` and :func:`comparison_csv`
render a :class:`~gyroctl.studies.compare.Comparison`, :func:`monte_carlo_text` a
:class:`~gyroctl.studies.montecarlo.MonteCarloResult`. :func:`write_comparison` and
:func:`write_monte_carlo` write a study atomically, as :mod:`gyroctl.report.files`
does for single runs: every file is rendered in memory first, then written to a
temporary file and renamed into place; the folder is checked for every file of the
set before any run (:func:`~gyroctl.report.files.check_outputs`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from .. import _checks
from ..config import Scenario, scenario_to_toml
from ..information import THETA_NAMES, bound_reason
from ..plant import PARAMETER_NAMES
from ..report.figures import COMPARISON_FIGURES
from ..studies.compare import COLUMNS, LEAST_SQUARES
from ..studies.conditions import CONDITIONS
from .files import check_outputs, png_bytes, write_named
from .tables import csv_text, fixed_cell, markdown_records

if TYPE_CHECKING:  # pragma: no cover
    from ..studies.compare import Comparison
    from ..studies.montecarlo import MonteCarloResult

__all__ = ["MONTE_CARLO_KEY_METRICS", "comparison_text", "comparison_markdown",
           "comparison_csv", "comparison_files", "write_comparison", "monte_carlo_text",
           "monte_carlo_files", "write_monte_carlo"]

_OTHER_PARAMETERS = tuple(p for p in PARAMETER_NAMES if p != "omega_z")


# ------------------------------------------------------------------ comparison tables

def comparison_csv(comparison: Comparison) -> str:
    """The comparison's rows as CSV: a header of :data:`~gyroctl.studies.compare.COLUMNS`,
    one line per row (``comparison.csv``).

    Numbers are written with ``repr`` (so they read back exactly), ``None`` as an
    empty field and booleans as ``true``/``false``.

    Parameters
    ----------
    comparison : Comparison
        The study (:func:`gyroctl.studies.compare.compare`).

    Returns
    -------
    str
        CSV text (``\\n`` line ends).
    """
    return csv_text(comparison.table, COLUMNS)


def comparison_markdown(comparison: Comparison) -> str:
    """A Markdown report: settings, the conditions, the full table, the verdicts
    (``comparison.md``).

    Parameters
    ----------
    comparison : Comparison
        The study (:func:`gyroctl.studies.compare.compare`).

    Returns
    -------
    str
        Markdown text; numbers in the table to 4 significant digits, ``n/a`` for
        missing values.
    """
    c = comparison
    lines = [f"# gyroctl compare: {c.scenario}", "",
             f"Horizon t_final = {c.t_final:g} (non-dimensional); controllers: "
             f"{', '.join(c.controllers)}; least-squares rows identify the plant "
             "from each controller's closed-loop data.", "", "## Conditions", ""]
    lines += markdown_records([_condition_summary(cond, c.scenarios[cond])
                              for cond in c.conditions])
    lines += ["", "## Results", ""]
    lines += markdown_records(c.table, COLUMNS)
    lines += ["", "## Verdicts", ""]
    lines += markdown_records(
        [{"condition": v["condition"], "criterion": v["criterion"],
          "metric": v["metric"], **v["values"], "best": v["best"], "ratio": v["ratio"]}
         for v in c.verdicts()])
    return "\n".join(lines) + "\n"


def comparison_text(comparison: Comparison) -> str:
    """The table printed by ``gyroctl compare``: a compact subset, within 100 columns.

    Parameters
    ----------
    comparison : Comparison
        The study (:func:`gyroctl.studies.compare.compare`).

    Returns
    -------
    str
        A header, one line per row, the information bound, the verdicts, and a
        legend of the columns.
    """
    c = comparison
    head = (f"{'condition':<9} {'method':<12} {'rms e_x':>9} {'rms e_y':>9} "
            f"{'wz est.':>10} {'err wz':>8} {'t5% wz':>7} {'err p max':>9} "
            f"{'rms |u|':>9} {'wall s':>6}")
    lines = [f"gyroctl compare: {c.scenario}, t_final = {c.t_final:g}", head,
             "-" * len(head)]
    for r in c.table:
        method = _method(r)
        if r["status"] != "ok":
            when = ("" if r["divergence_time"] is None
                    else f" at t = {r['divergence_time']:.4g}")
            lines.append(f"{r['condition']:<9} {method:<12} {r['status']}{when}")
            continue
        others = [r[f"final_rel_err_{p}"] for p in _OTHER_PARAMETERS]
        others = [v for v in others if v is not None]
        cells = ((r["rms_e_x"], 9, 3), (r["rms_e_y"], 9, 3), (r["omega_z_estimate"], 10, 5),
                 (r["final_rel_err_omega_z"], 8, 2), (r["settle_5pct_omega_z"], 7, 3),
                 (max(others) if others else None, 9, 2), (r["rms_u_norm"], 9, 3),
                 (r["wall_time_s"], 6, 2))
        lines.append(f"{r['condition']:<9} {method:<12} "
                     + " ".join(fixed_cell(v, w, d) for v, w, d in cells))
    lines += _bound_text(c)
    lines += ["", "better (smaller) per condition:"]
    for v in c.verdicts():
        ratio = "" if v["ratio"] is None else f" (x {v['ratio']:.3g})"
        lines.append(f"  {v['condition']:<9} {v['criterion']:<8} "
                     f"{v['best'] or 'n/a'}{ratio}")
    omega = c.truth[c.conditions[0]].omega_z  # never perturbed (uncertainty)
    lines += ["",
              "rms e_x, e_y: RMS tracking error on the last 10 % of the horizon; "
              "wz est.: final omega_z",
              f"estimate (truth {omega:.5g}); err wz, err p max: final relative error "
              "of omega_z and the",
              "largest of the other six; t5% wz: time omega_z settles into 5 %; "
              "-: never or n/a;",
              "LS(c): least squares on c's closed-loop data. Every column is in "
              "comparison.csv."]
    return "\n".join(lines) + "\n"


def _method(row: dict) -> str:
    """A row's method as the text table shows it: the law, or ``LS(<law>)``."""
    return row["method"] if row["method"] != LEAST_SQUARES else f"LS({row['data']})"


def _bound_text(c: Comparison) -> list[str]:
    # omega_z's bound per run; a condition without a bound is one line, its reason.
    lines = ["", "information bound of omega_z (Cramer-Rao, from each run's own state "
             "record):", f"{'condition':<9} {'method':<13} {'crb wz':>10} "
             f"{'|err wz|/crb':>12}"]
    for cond in c.conditions:
        reason = bound_reason(c.scenarios[cond])
        if reason is not None:
            lines.append(f"{cond:<9} {reason}")
            continue
        for r in c.table:
            if r["condition"] != cond or r["status"] != "ok":
                continue
            lines.append(f"{cond:<9} {_method(r):<13} {fixed_cell(r['crb_omega_z'], 10)} "
                         f"{fixed_cell(r['crb_ratio_omega_z'], 12)}")
    return lines


def _condition_summary(condition: str, scenario: Scenario) -> dict:
    u, d = scenario.uncertainty, scenario.disturbance
    if not d.active:
        disturbance = "none"
    elif d.kind == "white":
        disturbance = (f"white, matched psd {d.psd:g} (held steps of {d.hold:g}), "
                       f"unmatched std {d.unmatched_std:g} (seed {d.seed})")
    else:
        disturbance = (f"held, matched std {d.matched_std:g}, unmatched std "
                       f"{d.unmatched_std:g}, hold {d.hold:g} (seed {d.seed})")
    return {"condition": condition,
            "true plant": (f"drawn within +-{100 * u.fraction:g} % (seed {u.seed})"
                           if u.enabled and u.fraction > 0.0 else "nominal"),
            "disturbance": disturbance,
            "information bound": bound_reason(scenario) or "Cramer-Rao (exact state)"}


# ------------------------------------------------------------------ Monte Carlo tables

#: Metrics of the printed Monte Carlo summary (all of them are in the files).
MONTE_CARLO_KEY_METRICS = (
    "rms_e_x", "rms_e_y", "rms_e_norm",
    *(f"final_rel_err_{p}" for p in PARAMETER_NAMES),
    "settle_1pct_omega_z", "settle_5pct_omega_z",
    "rms_u_norm", "peak_u_norm", "tv_rate_ux", "tv_rate_uy", "excitation_ratio",
)


def monte_carlo_text(mc: MonteCarloResult) -> str:
    """The summary printed by ``gyroctl monte-carlo``: key metrics, within 100 columns.

    Parameters
    ----------
    mc : MonteCarloResult
        The study (:func:`gyroctl.studies.montecarlo.monte_carlo`).

    Returns
    -------
    str
        A header, divergence counts, and per metric of
        :data:`MONTE_CARLO_KEY_METRICS` the median, 5th and 95th percentiles and
        the number of runs with a value, per controller.
    """
    varied = [n for n, on in (("uncertainty", mc.uncertainty),
                              ("disturbance", mc.disturbance)) if on]
    lines = [f"gyroctl monte-carlo: {mc.scenario}, {mc.n_runs} runs x "
             f"{len(mc.controllers)} controller(s), seed {mc.seed}, t_final = {mc.t_final:g}",
             f"  redrawn per run: {', '.join(varied) or 'nothing'}"]
    lines.append("  " + "; ".join(
        f"{c}: {mc.summary[c]['n_diverged']} diverged, "
        + (f"{mc.summary[c]['n_failed']} failed, " if mc.summary[c].get("n_failed") else "")
        + f"{mc.summary[c]['n_low_excitation']} low excitation" for c in mc.controllers))
    group = f"{'median':>9} {'p5':>9} {'p95':>9} {'n':>4}"
    width = len(group)
    lines.append(f"{'':<22}" + "".join(f"  {c:^{width}}" for c in mc.controllers))
    lines.append(f"{'metric':<22}" + "".join(f"  {group}" for _ in mc.controllers))
    for name in MONTE_CARLO_KEY_METRICS:
        cells = []
        for c in mc.controllers:
            s = mc.summary[c]["metrics"].get(name)
            if s is None:
                cells.append(f"{'-':>9} {'-':>9} {'-':>9} {0:>4}")
            else:
                cells.append(" ".join(fixed_cell(s[k], 9) for k in ("median", "p5", "p95"))
                             + f" {s['n']:>4}")
        lines.append(f"{name:<22}" + "".join(f"  {cell}" for cell in cells))
    lines.append("(settling times: over the runs whose estimate settles, n of them; all "
                 "metrics in the files)")
    lines += _information_text(mc)
    return "\n".join(line.rstrip() for line in lines) + "\n"


def _information_text(mc: MonteCarloResult) -> list[str]:
    # Per parameter and controller: the Monte Carlo std of the final error, the median
    # of the runs' bounds and the efficiency; or, without a bound, why.
    notes = {mc.summary[c]["information"]["crb_note"] for c in mc.controllers}
    params = {c: mc.summary[c]["information"]["parameters"] for c in mc.controllers}
    if not any(params.values()):
        return [f"information bound: {' / '.join(sorted(notes))}"]
    group = f"{'std err':>9} {'crb':>9} {'eff':>8} {'rms/crb':>8} {'n':>4}"
    lines = ["", "information bound (Cramer-Rao, from each run's own state record; crb: "
             "median over runs;", f"  eff = (crb / std err)^2, above 1: a biased estimate; "
             f"rms/crb: RMS error over crb; {'; '.join(sorted(notes))}):",
             f"{'':<22}" + "".join(f"  {c:^{len(group)}}" for c in mc.controllers),
             f"{'parameter':<22}" + "".join(f"  {group}" for _ in mc.controllers)]
    for p in THETA_NAMES:
        cells = []
        for c in mc.controllers:
            s = params[c].get(p) or {"error_std": None, "crb_median": None,
                                     "efficiency": None, "rms_over_crb": None, "n": 0}
            cells.append(f"{fixed_cell(s['error_std'], 9)} {fixed_cell(s['crb_median'], 9)} "
                         f"{fixed_cell(s['efficiency'], 8)} {fixed_cell(s['rms_over_crb'], 8)}"
                         f" {s['n']:>4}")
        lines.append(f"{p:<22}" + "".join(f"  {cell}" for cell in cells))
    return lines


def _mc_markdown(mc: MonteCarloResult, title: str, rows: list[dict]) -> str:
    h = mc.settings()
    lines = [f"# gyroctl monte-carlo: {title}", "",
             f"Scenario {h['scenario']}; {h['n_runs']} runs of "
             f"{', '.join(h['controllers'])}; seed {h['seed']}; t_final = {h['t_final']:g}; "
             f"uncertainty redrawn: {str(h['uncertainty']).lower()}; disturbance redrawn: "
             f"{str(h['disturbance']).lower()}.", ""]
    lines += markdown_records(rows)
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ files

def comparison_files(out: str | os.PathLike, conditions: Sequence[str] = CONDITIONS,
                     plots: bool = True) -> list[Path]:
    """Every file :func:`write_comparison` may write for ``conditions``.

    Parameters
    ----------
    out : path
        The output folder.
    conditions : sequence of str
        The study's conditions.
    plots : bool
        Whether the figures are included.

    Returns
    -------
    list of Path
        ``comparison.md``, ``.csv``, ``.json``, ``comparison_scenario.toml`` and,
        with ``plots``, ``compare_<condition>_<figure>.png`` for each figure of
        :data:`gyroctl.report.figures.COMPARISON_FIGURES`.

    Examples
    --------
    >>> [p.name for p in comparison_files("out", ["nominal"], plots=False)]
    ['comparison.md', 'comparison.csv', 'comparison.json', 'comparison_scenario.toml']
    """
    out = Path(out)
    files = [out / "comparison.md", out / "comparison.csv", out / "comparison.json",
             out / "comparison_scenario.toml"]
    if plots:
        files += [out / f"compare_{c}_{name}.png" for c in conditions
                  for name in COMPARISON_FIGURES]
    return files


def monte_carlo_files(out: str | os.PathLike) -> list[Path]:
    """Every file :func:`write_monte_carlo` writes.

    Parameters
    ----------
    out : path
        The output folder.

    Returns
    -------
    list of Path
        ``montecarlo_summary`` and ``montecarlo_runs``, each as ``.md``, ``.csv``
        and ``.json``, and ``montecarlo_scenario.toml``.
    """
    out = Path(out)
    return [out / f"montecarlo_{part}.{ext}" for part in ("summary", "runs")
            for ext in ("md", "csv", "json")] + [out / "montecarlo_scenario.toml"]


def write_comparison(out: str | os.PathLike, comparison: Comparison, scenario: Scenario, *,
                     plots: bool = True, force: bool = False) -> list[Path]:
    """Write the comparison's tables (and figures) into ``out``; return the paths.

    Parameters
    ----------
    out : path
        The output folder; created if needed.
    comparison : Comparison
        The study.
    scenario : Scenario
        The study's scenario, written as ``comparison_scenario.toml`` (with the
        study's horizon, so ``--config`` on it reproduces the study).
    plots : bool
        Whether to draw the overlay figures: per condition, one PNG per figure of
        :data:`gyroctl.report.figures.COMPARISON_FIGURES` with every controller that did
        not diverge (none if all diverged).
    force : bool
        Whether existing outputs may be overwritten; with it, files of the set that
        this study does not write (figures of a condition not run, or after
        ``plots=False``) are removed, so the folder never mixes two studies.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    OutputError
        If ``out`` is unusable or (without ``force``) an output exists.
    """
    out = Path(out)
    check_outputs(out, _every_comparison_file(out), force)
    if scenario.simulation.t_final != comparison.t_final:
        scenario = scenario.with_overrides({"simulation": {"t_final": comparison.t_final}})
    contents: dict[str, str | bytes] = {
        "comparison.md": comparison_markdown(comparison),
        "comparison.csv": comparison_csv(comparison),
        "comparison.json": comparison.to_json(),
        "comparison_scenario.toml": scenario_to_toml(scenario)}
    if plots:
        for cond in comparison.conditions:
            runs = [comparison.results[(cond, c)] for c in comparison.controllers
                    if (cond, c) in comparison.results]
            if not runs:
                continue
            for name, plot in COMPARISON_FIGURES.items():
                fig = plot(runs, title=f"{comparison.scenario}, condition {cond}")
                contents[f"compare_{cond}_{name}.png"] = png_bytes(fig)
    stale = [p for p in _every_comparison_file(out) if p.name not in contents]
    return write_named(out, contents, stale)


def _every_comparison_file(out: Path) -> list[Path]:
    return comparison_files(out, CONDITIONS, plots=True)


def write_monte_carlo(out: str | os.PathLike, mc: MonteCarloResult, scenario: Scenario, *,
                      force: bool = False) -> list[Path]:
    """Write a Monte Carlo study's summary and runs (Markdown, CSV, JSON) into ``out``.

    Parameters
    ----------
    out : path
        The output folder; created if needed.
    mc : MonteCarloResult
        The study.
    scenario : Scenario
        Its scenario, written as ``montecarlo_scenario.toml`` with the study's
        horizon.
    force : bool
        Whether existing outputs may be overwritten.

    Returns
    -------
    list of Path
        The files written (:func:`monte_carlo_files`).

    Raises
    ------
    OutputError
        If ``out`` is unusable or (without ``force``) an output exists.
    """
    out = Path(out)
    check_outputs(out, monte_carlo_files(out), force)
    if scenario.simulation.t_final != mc.t_final:
        scenario = scenario.with_overrides({"simulation": {"t_final": mc.t_final}})
    summary, runs = mc.summary_rows(), mc.run_rows()
    header = mc.settings()
    texts = {
        "summary.md": _mc_markdown(mc, "summary (median, 5th and 95th percentiles)", summary),
        "summary.csv": csv_text(summary),
        "summary.json": _checks.json_text({**header, "summary": mc.summary}) + "\n",
        "runs.md": _mc_markdown(mc, "runs", runs),
        "runs.csv": csv_text(runs),
        "runs.json": _checks.json_text({**header, "runs": mc.runs}) + "\n",
        "scenario.toml": scenario_to_toml(scenario),
    }
    return write_named(out, {f"montecarlo_{k}": v for k, v in texts.items()})


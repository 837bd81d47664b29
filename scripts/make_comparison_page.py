"""Regenerate the comparative-study page of the docs from ``gyroctl compare``.

Usage (from the repository root)::

    python scripts/make_comparison_page.py [--presets fei2012,fei2012-identify,...]

runs :func:`gyroctl.compare` (both controllers and the least-squares baseline under
the four conditions: nominal, uncertain, disturbed, both) on each preset at its own
horizon, and writes

* ``docs/comparison_report.rst``: per preset, the conditions, a compact table (the
  full one is what ``gyroctl compare`` writes as CSV/JSON) and which controller is
  better per condition;
* ``docs/_static/comparison/<preset>_<condition>_<figure>.png``: the overlay figures
  of the nominal and "both" conditions.

Every file goes to a temporary file next to it and is moved into place, so an
interrupted run leaves the previous version. The numbers are the toolkit's own
output; nothing on the page is typed by hand.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import matplotlib

import gyroctl
from gyroctl import load_scenario
from gyroctl.report.figures import COMPARISON_FIGURES
from gyroctl.report.files import png_bytes, write_atomically
from gyroctl.report.tables import rst_list_table
from gyroctl.studies.compare import compare

ROOT = Path(__file__).resolve().parent.parent
PAGE = "comparison_report.rst"
FIGURES = "_static/comparison"
DEFAULT_PRESETS = ("fei2012", "fei2012-identify", "benchmark-identify")
FIGURE_CONDITIONS = ("nominal", "both")

#: The compact tables, (title, baseline rows?, columns); each column is (key,
#: header, format). Two tables of at most six columns rather than one of nine, so
#: each fits the text column; the least-squares rows only in the identification
#: table (they have no tracking or control of their own).
TABLES = (
    ("Tracking and control effort", False, (
        ("condition", "condition", "{}"),
        ("method", "method", "{}"),
        ("rms_e_norm", "RMS ‖e‖", "{:.3g}"),
        ("rms_u_norm", "RMS ‖u‖", "{:.3g}"),
        ("tv_rate_ux", "chattering (TV/time, ux)", "{:.3g}"),
    )),
    ("Identification", True, (
        ("condition", "condition", "{}"),
        ("method", "method", "{}"),
        ("omega_z_estimate", "omega_z estimate", "{:.5g}"),
        ("final_rel_err_omega_z", "omega_z rel. error", "{:.2g}"),
        ("worst_other", "worst other rel. error", "{:.2g}"),
        ("settle_1pct_omega_z", "omega_z within 1 % from t =", "{:.3g}"),
    )),
)

#: What a cell shows when it has no number: the least-squares rows have no
#: tracking or control of their own ("n/a"), an estimate that never enters its
#: band has no settling time ("never"). Words, not "-": a list-table cell "- -"
#: is a bullet list.
NOT_APPLICABLE = "n/a"
NEVER = "never"


def toml_value(v) -> str:
    """A scalar as TOML writes it (``false``, ``0.0``, ``"text"``)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def toml_overrides(overrides: dict, prefix: str = "") -> list[str]:
    """Nested overrides as TOML dotted keys: ``uncertainty.enabled = false``."""
    lines = []
    for key, value in overrides.items():
        if isinstance(value, dict):
            lines += toml_overrides(value, f"{prefix}{key}.")
        else:
            lines.append(f"{prefix}{key} = {toml_value(value)}")
    return lines


def _label(row: dict) -> str:
    if row["method"] == "least-squares":
        return f"least squares on {row['data']} data"
    return row["method"]


def _cell(row: dict, column: str, fmt: str) -> str:
    if column == "method":
        return _label(row)
    if row.get("status") not in (None, "ok") and column not in ("condition",):
        return row["status"] if column in ("rms_e_norm", "omega_z_estimate") else \
            NOT_APPLICABLE
    if column == "worst_other":
        errs = [row[f"final_rel_err_{p}"] for p in gyroctl.PARAMETER_NAMES if p != "omega_z"]
        errs = [e for e in errs if e is not None]
        return fmt.format(max(errs)) if errs else NOT_APPLICABLE
    value = row.get(column)
    if value is None:
        return NEVER if column.startswith("settle_") else NOT_APPLICABLE
    return fmt.format(value)


def _table(title: str, columns, rows: list[dict]) -> list[str]:
    return rst_list_table([h for _, h, _ in columns],
                          [[_cell(row, c, f) for c, _, f in columns] for row in rows],
                          title=title, escape=False)


def _section(preset: str, comparison, figures: list[str]) -> list[str]:
    title = f"``{preset}``"
    lines = [title, "-" * len(title), "",
             f"{gyroctl.PRESETS[preset]}. Horizon {comparison.t_final:g} time units.", ""]
    lines += ["Conditions (overrides of the preset, as TOML):", ""]
    for cond in comparison.conditions:
        keys = ", ".join(f"``{k}``" for k in toml_overrides(comparison.overrides[cond]))
        lines.append(f"* **{cond}**: {keys or 'none'}")
    lines.append("")
    for title, baseline, columns in TABLES:
        rows = [r for r in comparison.rows() if baseline or r["method"] != "least-squares"]
        lines += _table(f"{preset}: {title.lower()}", columns, rows)
    lines += ["Better (smaller) per condition:", ""]
    for v in comparison.verdicts():
        ratio = "" if v["ratio"] is None else f" (by a factor {v['ratio']:.3g})"
        lines.append(f"* {v['condition']}, {v['criterion']} (``{v['metric']}``): "
                     f"{v['best'] or 'neither'}{ratio}")
    lines.append("")
    for fig, caption, alt in figures:
        lines += [f".. figure:: {fig}", f"   :alt: {alt}", "   :width: 100%", "",
                  f"   {caption}", ""]
    return lines


#: The figures: 150 dpi, a base font large enough that the tick labels of the
#: seven-panel figure stay legible when the figure fills the text column.
FIGURE_DPI = 150
FIGURE_STYLE = {"font.size": 12}
FIGURE_WORDS = {"tracking_error": "Tracking errors e1 and e3",
                "omega_z": "The omega_z estimate against its truth",
                "parameter_errors": "Relative errors of the seven parameters (log scale)"}


def _axes_for(name: str):
    """Axes for one comparison figure; the seven-panel one as four rows of two.

    ``plot_parameter_error_comparison`` takes any eight axes (the eighth holds the
    legend); four rows of two, 8 inches wide, keep each panel's ticks readable in
    the text column, where its own 2x4 layout at 11 inches does not.
    """
    if name != "parameter_errors":
        return None
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 9.5), layout="tight")
    return fig.subplots(4, 2, sharex=True).ravel()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--presets", default=",".join(DEFAULT_PRESETS))
    p.add_argument("--t-final", type=float, default=None,
                   help="horizon override (for trying the command; the page uses each preset's)")
    p.add_argument("--docs", type=Path, default=ROOT / "docs")
    args = p.parse_args(argv)
    presets = [x for x in args.presets.split(",") if x]
    unknown = [x for x in presets if x not in gyroctl.PRESETS]
    if unknown:
        p.error(f"unknown presets {unknown}; available: {', '.join(gyroctl.PRESETS)}")
    rendered: list[tuple[Path, bytes]] = []
    lines = [
        "..  Generated by scripts/make_comparison_page.py; do not edit by hand.",
        "",
        "Comparative study",
        "=================",
        "",
        "Both controllers of the paper, and a classical least-squares identification of",
        "the same closed-loop data (``gyroctl.baseline``, from ``X`` and ``u`` only), under",
        "the paper's four conditions. Produced by ``gyroctl compare`` (the same numbers,",
        "with every column, are in the ``comparison.csv`` and ``comparison.json`` it",
        "writes) and regenerated with::",
        "",
        "    python scripts/make_comparison_page.py",
        "",
        f"gyroctl {gyroctl.__version__}. Relative errors are final values at the horizon;",
        "\"worst other\" is the largest final relative error of the six parameters other",
        "than omega_z; the settling time is the first time after which the estimate stays",
        "within 1 % of the truth (\"never\": not within the horizon); \"n/a\": the",
        "least-squares rows have no tracking or control of their own.",
        "",
    ]
    for preset in presets:
        scenario = load_scenario(preset)
        t0 = time.perf_counter()
        comparison = compare(scenario, t_final=args.t_final)
        wall = time.perf_counter() - t0
        figures = []
        for cond in FIGURE_CONDITIONS:
            runs = [comparison.results[(cond, c)] for c in comparison.controllers
                    if (cond, c) in comparison.results]
            for name, plot in COMPARISON_FIGURES.items():
                if not runs:
                    continue
                with matplotlib.rc_context(FIGURE_STYLE):
                    axes = _axes_for(name)
                    fig = plot(runs, ax=axes, title=f"{preset}, condition {cond}")
                    if axes is not None:  # time axis under the last panel of each column
                        for i, a in enumerate(axes[:7]):
                            last = i >= 5
                            a.set_xlabel("time" if last else "", fontsize="small")
                            a.xaxis.set_tick_params(labelbottom=last)
                    png = png_bytes(fig, dpi=FIGURE_DPI)
                rel = f"{FIGURES}/{preset}_{cond}_{name}.png"
                rendered.append((args.docs / rel, png))
                what = FIGURE_WORDS[name]
                names = ", ".join(r.controller for r in runs)
                figures.append((rel, f"{what}, ``{preset}``, condition {cond} ({names}).",
                                f"Line plot of {what.lower()} against time for "
                                f"{names} on preset {preset}, condition {cond}"))
        lines += _section(preset, comparison, figures)
        print(f"{preset}: {wall:.1f} s", file=sys.stderr)
    rendered.append((args.docs / PAGE, ("\n".join(lines) + "\n").encode()))
    write_atomically(args.docs, rendered)  # the page and its files, all or nothing
    print(args.docs / PAGE)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Regenerate the reproduction report of the docs: claim by claim, with its figures.

Usage (from the repository root)::

    python scripts/make_reproduction_report.py

runs :func:`gyroctl.studies.reproduction.reproduction_report` on the ``fei2012`` preset at
its own horizon and writes

* ``docs/reproduction_report.rst``: the page (run settings, the table "the paper
  claims / we measured / holds?", the numbers behind each verdict);
* ``docs/_static/reproduction/tracking_error.png`` and ``omega_z.png``: the norm of
  the tracking error and the estimate of omega_z, both controllers overlaid, under
  the paper's conditions and the nominal ones.

Every file is written to a temporary file next to it and moved into place, so an
interrupted run leaves the previous version. ``--json`` and ``--markdown`` also
write those forms of the report. ``--preset`` and ``--t-final`` exist for trying
the command out (the test suite runs it on a short horizon); the committed page is
the default run, and ``tests/test_reproduction.py`` checks that it is current.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from gyroctl import load_scenario
from gyroctl.report.files import png_bytes, write_file
from gyroctl.report.reproduction import reproduction_markdown, reproduction_rst
from gyroctl.studies.reproduction import ReproductionReport, reproduction_report

ROOT = Path(__file__).resolve().parent.parent
PAGE = "reproduction_report.rst"
FIGURES = "_static/reproduction"

_COLORS = {"adaptive": "tab:blue", "sliding": "tab:orange"}
_LABELS = {"adaptive": "adaptive control", "sliding": "adaptive sliding mode control"}
_CONDITIONS = (("paper", "paper's conditions (uncertainty and disturbance)"),
               ("nominal", "nominal (no uncertainty, no disturbance)"))


def _figure(nrows: int):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 2.6 * nrows + 0.6), layout="constrained")
    return fig, np.atleast_1d(fig.subplots(nrows, 1, sharex=True))


def _png(fig) -> bytes:
    return png_bytes(fig, dpi=150, metadata={"Software": None})


def tracking_figure(report: ReproductionReport):
    """``||e(t)||`` of both controllers, log scale, one axes per condition."""
    fig, axes = _figure(len(_CONDITIONS))
    for ax, (cond, title) in zip(axes, _CONDITIONS, strict=True):
        for c, r in report.results[cond].items():
            if isinstance(r, str):
                continue
            enorm = np.linalg.norm(r.e, axis=1)
            ax.semilogy(r.t, np.maximum(enorm, 1e-12), lw=0.7, color=_COLORS[c],
                        label=_LABELS[c])
        ax.set_title(title, fontsize=10)
        ax.set_ylabel("||e|| = ||X - Xm||")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time (non-dimensional)")
    return fig


def omega_figure(report: ReproductionReport):
    """The estimate of omega_z of both controllers and the truth, one axes per condition.

    Symmetric-log scale, linear within the truth's magnitude: the sliding estimate
    swings by orders of magnitude more than the adaptive one.
    """
    fig, axes = _figure(len(_CONDITIONS))
    for ax, (cond, title) in zip(axes, _CONDITIONS, strict=True):
        truth = None
        for c, r in report.results[cond].items():
            if isinstance(r, str):
                continue
            truth = r.truth.omega_z
            ax.plot(r.t, r.estimates["omega_z"], lw=0.7, color=_COLORS[c], label=_LABELS[c])
        if truth is not None:
            ax.axhline(truth, color="k", ls="--", lw=0.8, label="truth")
            lin = max(abs(truth), 1e-12)
            ax.set_yscale("symlog", linthresh=lin)
            # decade ticks outside the linear band only (inside it they overlap 0)
            lo, hi = ax.get_ylim()
            top = max(abs(lo), abs(hi), 10 * lin)
            decades = 10.0 ** np.arange(np.ceil(np.log10(2 * lin)), np.log10(top) + 1)
            ax.set_yticks(np.concatenate([-decades[::-1], [0.0], decades]))
            ax.set_ylim(lo, hi)
        ax.set_title(title, fontsize=10)
        ax.set_ylabel("omega_z estimate (symlog)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time (non-dimensional)")
    return fig


def write_report(report: ReproductionReport, docs: Path, *, json_path: Path | None = None,
                 markdown_path: Path | None = None) -> list[Path]:
    """Write the page and the figures under ``docs`` (and the optional forms)."""
    written = []
    page = docs / PAGE
    write_file(page, reproduction_rst(report).encode())
    written.append(page)
    for name, make in (("tracking_error.png", tracking_figure), ("omega_z.png", omega_figure)):
        path = docs / FIGURES / name
        write_file(path, _png(make(report)))
        written.append(path)
    if json_path is not None:
        write_file(json_path, report.to_json().encode())
        written.append(json_path)
    if markdown_path is not None:
        write_file(markdown_path, reproduction_markdown(report).encode())
        written.append(markdown_path)
    return written


def main(argv: list[str] | None = None) -> int:
    """Run the report and write the files; returns the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--preset", default="fei2012", help="preset to judge (fei2012)")
    parser.add_argument("--t-final", type=float, default=None,
                        help="horizon (default: the preset's own)")
    parser.add_argument("--docs", type=Path, default=ROOT / "docs",
                        help="documentation directory to write into (docs/)")
    parser.add_argument("--json", type=Path, default=None, help="also write the JSON form")
    parser.add_argument("--markdown", type=Path, default=None,
                        help="also write the Markdown form")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    args = parser.parse_args(argv)

    runs = ("paper/adaptive", "paper/sliding", "nominal/adaptive", "nominal/sliding")

    def progress(done: float, total: float) -> None:
        k = round(4 * done / total)  # a run ends at a multiple of total / 4
        if abs(4 * done / total - k) < 1e-9 and k > 0:
            print(f"  {runs[k - 1]}: done", file=sys.stderr)

    start = time.perf_counter()
    report = reproduction_report(load_scenario(args.preset), t_final=args.t_final,
                                 progress=None if args.quiet else progress)
    written = write_report(report, args.docs, json_path=args.json,
                           markdown_path=args.markdown)
    if not args.quiet:
        for c in report.claims:
            print(f"{c.verdict:>15}  {c.key}", file=sys.stderr)
        for path in written:
            print(f"wrote {path}", file=sys.stderr)
        print(f"{time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

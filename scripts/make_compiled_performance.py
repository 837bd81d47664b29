"""Write the compiled engine's table and figure of docs/performance.rst from the benchmark.

The numbers are those of ``benchmarks/bench_compiled.py --scaling --json FILE``; this
script only formats them (nothing here is typed by hand)::

    python benchmarks/bench_compiled.py --scaling --json benchmarks/compiled.json
    python scripts/make_compiled_performance.py benchmarks/compiled.json

It writes ``docs/performance_compiled.inc`` (included by ``docs/performance.rst``) and
``docs/_static/performance/compiled_scaling.png``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
INC = ROOT / "docs" / "performance_compiled.inc"
PNG = ROOT / "docs" / "_static" / "performance" / "compiled_scaling.png"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    rule = "  ".join("=" * w for w in widths)
    lines = [rule, "  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)), rule]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    return lines + [rule, ""]


def _s(v) -> str:
    return "-" if v is None else f"{v:.3g}"


def page(report: dict) -> str:
    out = [".. Written by scripts/make_compiled_performance.py from benchmarks/compiled.json;",
           "   do not edit by hand.", ""]
    if "single" in report:
        out += ["One run of ``fei2012``, 20 time units (s; ratio = fused / compiled):", ""]
        rows = [[case, _s(r["fused_s"]), _s(r["compiled_s"]), f"{r['ratio']:.1f}",
                 f"{r['target']:g}", _s(r.get("straightforward_s"))]
                for case, r in report["single"].items()]
        out += _table(["case", "fused", "compiled", "ratio", "target", "straightforward"], rows)
    if "compile_s" in report:
        first = report["compile_s"]["first process (empty cache)"]
        second = report["compile_s"]["second process (cached)"]
        out += ["First compiled run of each law in a fresh process (s): empty numba cache "
                + ", ".join(f"{k} {v:.1f}" for k, v in first.items()) + "; cached "
                + ", ".join(f"{k} {v:.2f}" for k, v in second.items()) + ".", ""]
    extra = []
    if "process" in report:
        p = report["process"]
        extra.append(["gyroctl simulate, sliding, 60 units, whole process (s)",
                      f"{p['gyroctl_fused_s']:.2f}", f"{p['gyroctl_compiled_s']:.2f}",
                      f"straightforward {p['straightforward_s']:.2f}: "
                      f"{p['ratio']:.1f}x (target 8)"])
    if "monte_carlo" in report:
        m = report["monte_carlo"]
        extra.append([f"Monte Carlo, sliding disturbed, {m['compiled_runs']} runs, 2 "
                      f"processes, {m.get('start_method', 'spawn')}ed pool (runs/s)",
                      f"{m['fused_runs_per_s']:.3f}", f"{m['compiled_runs_per_s']:.3f}",
                      f"{m['ratio']:.1f}x (target 15)"])
        if "compiled_spawn_runs_per_s" in m:
            extra.append(["the compiled study again, on a spawned pool (runs/s)",
                          f"{m['fused_runs_per_s']:.3f}",
                          f"{m['compiled_spawn_runs_per_s']:.3f}",
                          f"{m['spawn_ratio']:.1f}x"])
    if "design_search" in report:
        d = report["design_search"]
        extra.append([f"design search, {d['compiled']['runs']} runs of 100 units (s)",
                      f"{d['fused']['seconds']:.1f}", f"{d['compiled']['seconds']:.1f}",
                      f"{d['ratio']:.1f}x (target 10), same designs: {d['same_designs']}"])
    if extra:
        out += _table(["study", "fused", "compiled", "ratio"], extra)
    if report.get("load"):
        out += ["The machine's load average (1 minute) before and after each part of the "
                "benchmark, for the other work on the shared machine: "
                + "; ".join(f"{k.replace('_', ' ')} {a:.1f} to {b:.1f}"
                            for k, (a, b) in report["load"].items())
                + f" ({report['cpus']} cores).", ""]
    for prof in report.get("profile", []):
        out += [f"Where a compiled run's time goes ({prof['case']}, 20 units, ``odeint`` "
                f"alone {prof['odeint_s']:.3f} s): {prof['rhs_calls']} right-hand sides x "
                f"{prof['rhs_us']:.2f} us = {prof['rhs_s']:.3f} s (each call crosses from "
                f"Fortran through Python into compiled code), {prof['jac_calls']} Jacobians "
                f"x {prof['jac_us']:.2f} us = {prof['jac_s']:.3f} s, LSODA itself and the "
                f"crossings {prof['solver_and_glue_s']:.3f} s (in detail: "
                f"``benchmarks/PROFILE.md``).", ""]
    sc = report.get("scaling")
    if sc:
        out += ["Time per run against the horizon (sliding, nominal) and against the number "
                "of hold intervals (sliding, disturbed, 20 units), and Monte Carlo "
                "throughput against the number of worker processes (sliding, disturbed, "
                "20 units):", ""]
        out += _table(["T", "fused (s)", "compiled (s)", "compiled floor (s)"],
                      [[T, _s(r.get("fused_s")), _s(r["compiled_s"]), _s(r.get("floor_s"))]
                       for T, r in sc["horizon"].items()])
        out += _table(["hold intervals", "fused (s)", "compiled (s)", "compiled floor (s)"],
                      [[n, _s(r["fused_s"]), _s(r["compiled_s"]), _s(r.get("floor_s"))]
                       for n, r in sc["holds"].items()])
        out += ["The compiled floor is the compiled engine's solver calls alone, timed the "
                "same way (best of the same repeats, the same runs): ``odeint`` over each "
                "segment with the compiled right-hand side and Jacobian, the segments and "
                "their parameter vectors prepared before the clock starts. It leaves out "
                "what the engine does in Python around each segment (the parameter "
                "vector, the divergence verdict, the output signals, the result); it "
                "keeps LSODA and each call's crossing from Fortran into the kernels.", ""]
        out += _table(["workers", "fused (runs/s)", "compiled (runs/s)"],
                      [[w, _s(r["fused_runs_per_s"]), _s(r["compiled_runs_per_s"])]
                       for w, r in sc["workers"].items()])
        out += [".. figure:: _static/performance/compiled_scaling.png", "   :width: 100%", "",
                "   Log-log: seconds per run against T and against the number of hold "
                "intervals, runs per second against workers; the dashed line is the "
                "compiled floor (above); the dotted lines grow in proportion (slope 1) "
                "from the compiled engine's first point.", ""]
    return "\n".join(out)


def markdown(report: dict) -> str:
    """The README's table of the single runs (printed, to paste)."""
    lines = ["| case (fei2012, 20 time units) | straightforward | fused | compiled | "
             "fused / compiled (target) |", "| --- | --- | --- | --- | --- |"]
    for case, r in report.get("single", {}).items():
        lines.append(f"| {case.replace('-', ', ')} | {_s(r.get('straightforward_s'))} s | "
                     f"{_s(r['fused_s'])} s | {_s(r['compiled_s'])} s | "
                     f"**{r['ratio']:.1f}x** ({r['target']:g}x) |")
    return "\n".join(lines)


def figure(report: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sc = report["scaling"]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, key, xlabel in ((axes[0], "horizon", "horizon T"),
                            (axes[1], "holds", "hold intervals")):
        xs = [float(k) for k in sc[key]]
        for engine, style, label in (("fused_s", "o-", "fused"), ("compiled_s", "s-", "compiled"),
                                     ("floor_s", "^--", "compiled floor")):
            pts = [(x, r[engine]) for x, r in zip(xs, sc[key].values(), strict=True)
                   if r.get(engine) is not None]
            if pts:
                ax.loglog(*zip(*pts, strict=True), style, label=label)
        x0, y0 = xs[0], sc[key][next(iter(sc[key]))]["compiled_s"]
        ax.loglog(xs, [y0 * x / x0 for x in xs], "k:", label="slope 1")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("s per run")
        ax.legend()
    ws = [int(k) for k in sc["workers"]]
    for engine, style in (("fused_runs_per_s", "o-"), ("compiled_runs_per_s", "s-")):
        axes[2].loglog(ws, [r[engine] for r in sc["workers"].values()], style,
                       label=engine.split("_")[0])
    axes[2].loglog(ws, [sc["workers"]["1"]["compiled_runs_per_s"] * w for w in ws], "k:",
                   label="slope 1")
    axes[2].set_xlabel("worker processes")
    axes[2].set_ylabel("runs per second")
    axes[2].legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    report = json.loads(Path(argv[0] if argv else ROOT / "benchmarks" / "compiled.json")
                        .read_text(encoding="utf-8"))
    INC.write_text(page(report), encoding="utf-8")
    print(markdown(report))
    if report.get("scaling"):
        figure(report, PNG)
    print(f"wrote {INC.relative_to(ROOT)}" + (f" and {PNG.relative_to(ROOT)}"
                                              if report.get("scaling") else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())

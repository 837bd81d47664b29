"""The sample-time study: the largest controller sample time per law and preset.

For each preset of ``--presets`` (default both ``*-identify`` presets; ``--preset P``
runs ``P-identify`` alone) and every registered law,
:func:`gyroctl.studies.operation.sample_time_limit` finds the largest ``[controller]
sample_time`` at which the sampled law still tracks (RMS tracking error over the last
10 % of the horizon at most 0.1 of the reference's) and identifies ``Omega_z`` within
1 % at the end of the horizon, under the nominal condition. It halves the sample time
from one over the plant's lower natural frequency until a run passes, then bisects
``--refine`` times. The table gives the limit in time units and in microseconds
(``w0 = 1000 rad/s``: one time unit is 1 ms), as a sample rate in kHz and in samples
per period of the plant's resonance; the figure draws each tried run's ``Omega_z``
error against its sample time, the limit marked; ``sample_time.json`` holds it all.
The runs use the ``compiled`` engine, whose sampled-data loop numba compiles once per
law and process (not cached on disk, :mod:`gyroctl.sampled`: most of a short study's
cost). A horizon below 20 time units (a smoke test) starts the runs converged
(``x0 = Xm(0)``, ``k0_scale = 1``): from the preset's start no law identifies
``Omega_z`` that fast, and the search would halve the sample time down to a million
samples. For example::

    python examples/sample_time_study.py --out figs
    python examples/sample_time_study.py --presets fei2012-identify --t-final 50 --out figs
"""

from __future__ import annotations

import argparse
import json
import math
import re
import time
from pathlib import Path

import gyroctl
from gyroctl.studies.operation import sample_time_limit

TOLERANCE = 0.01
#: Below this horizon (time units) the run is a smoke test: the runs start converged.
SMOKE_HORIZON = 20.0
# The tried records say the Omega_z error only in words ("omega_z error 0.00123").
_ERROR = re.compile(r"omega_z error ([-+0-9.eE]+|nan|inf)")


def tried_errors(limit) -> list[tuple[float, bool, float | None]]:
    """``(sample time, passed, Omega_z error or None)`` of every tried run."""
    out = []
    for Ts, ok, why in limit.tried:
        m = _ERROR.search(why)
        out.append((Ts, ok, float(m.group(1)) if m else None))
    return out


def study_figure(limits: dict, t_final: float | None):
    """Per preset: each law's Omega_z error against sample time (us), limits marked."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.5 * len(limits), 4.2), layout="tight")
    axes = fig.subplots(1, len(limits), squeeze=False)[0]
    for ax, (preset, laws) in zip(axes, limits.items(), strict=True):
        for k, (law, lim) in enumerate(laws.items()):
            color = f"C{k}"
            us = 1e6 / lim.w0  # one time unit in microseconds
            rows = sorted(tried_errors(lim))
            ok = [(ts * us, e) for ts, p, e in rows if p]
            bad = [(ts * us, e) for ts, p, e in rows if not p and e is not None]
            lost = [ts * us for ts, p, e in rows if not p and e is None]
            if ok:
                ax.plot(*zip(*ok, strict=True), "o", color=color, label=f"{law}: passed")
            if bad:
                ax.plot(*zip(*bad, strict=True), "x", color=color, ms=8,
                        label=f"{law}: error > 1 %")
            if lost:  # tracking lost or diverged: no error to show, drawn at the top
                ax.plot(lost, [1.5 ** k] * len(lost), "^", color=color, mfc="none",
                        label=f"{law}: tracking lost or diverged")
            if lim.sample_time is not None:
                ax.axvline(lim.sample_time * us, color=color, ls=":", lw=1.2)
        ax.axhline(TOLERANCE, color="k", ls="--", lw=0.8, label="1 % tolerance")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylim(top=4.0)
        ax.set_xlabel("controller sample time (us)")
        ax.set_ylabel("relative Omega_z error at the end")
        horizon = "" if t_final is None else f", t_final = {t_final:g}"
        ax.set_title(f"{preset}{horizon}")
        ax.legend(fontsize="x-small")
    fig.suptitle("Largest sample time per law (dotted lines)")
    return fig


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--presets", default="benchmark-identify,fei2012-identify",
                       help="comma-separated presets (default "
                            "benchmark-identify,fei2012-identify)")
    which.add_argument("--preset", default=None, choices=["benchmark", "fei2012"],
                       help="one plant: runs the preset <plant>-identify alone")
    parser.add_argument("--t-final", type=float, default=None,
                        help="horizon of each run (default: the preset's, 100)")
    parser.add_argument("--refine", type=int, default=3,
                        help="bisection steps after the first pass (default 3)")
    parser.add_argument("--out", type=Path, default=Path("."),
                        help="folder for the PNG and sample_time.json")
    args = parser.parse_args(argv)
    presets = [f"{args.preset}-identify"] if args.preset else args.presets.split(",")
    smoke = args.t_final is not None and args.t_final < SMOKE_HORIZON
    args.out.mkdir(parents=True, exist_ok=True)

    limits: dict[str, dict] = {}
    seconds: dict[str, dict[str, float]] = {}
    print(f"{'preset':<19} {'law':<10} {'Ts':>9} {'Ts (us)':>8} {'rate (kHz)':>10} "
          f"{'per period':>10} {'fails at':>9} {'runs':>4} {'cost (s)':>8}")
    for preset in presets:
        scenario = gyroctl.load_scenario(preset)
        if args.t_final is not None:
            sim = {"t_final": args.t_final}
            if smoke:
                sim.update(k0_scale=1.0, x0=scenario.reference.state(0.0).tolist())
            scenario = scenario.with_overrides({"simulation": sim})
        limits[preset], seconds[preset] = {}, {}
        for law in gyroctl.controller_names():
            start = time.perf_counter()
            lim = sample_time_limit(scenario, law, tolerance=TOLERANCE, refine=args.refine)
            seconds[preset][law] = time.perf_counter() - start
            limits[preset][law] = lim
            d = lim.to_dict()
            if lim.sample_time is None:
                cells = f"{'none':>9} {'-':>8} {'-':>10} {'-':>10}"
            else:
                cells = (f"{lim.sample_time:>9.4g} {d['sample_time_us']:>8.4g} "
                         f"{lim.sample_rate_hz / 1e3:>10.4g} "
                         f"{lim.samples_per_resonance_period:>10.3g}")
            fails = "-" if lim.failed_at is None else f"{lim.failed_at:.4g}"
            print(f"{preset:<19} {law:<10} {cells} {fails:>9} {len(lim.tried):>4} "
                  f"{seconds[preset][law]:>8.1f}", flush=True)
    for preset, laws in limits.items():
        lim = next(iter(laws.values()))
        print(f"{preset}: lower resonance of the plant "
              f"{lim.resonance * lim.w0 / (2 * math.pi) / 1e3:.4g} kHz "
              f"(w0 = {lim.w0:g} rad/s: 1 time unit = {1e3 / lim.w0:g} ms)")

    study_figure(limits, args.t_final).savefig(args.out / "sample_time_study.png", dpi=150)
    record = {"tolerance": TOLERANCE, "t_final": args.t_final, "refine": args.refine,
              "results": {p: {law: {**lim.to_dict(), "run_seconds": seconds[p][law]}
                              for law, lim in laws.items()} for p, laws in limits.items()}}
    (args.out / "sample_time.json").write_text(json.dumps(record, indent=2) + "\n",
                                               encoding="utf-8")
    print(f"wrote {args.out / 'sample_time_study.png'} and {args.out / 'sample_time.json'}")


if __name__ == "__main__":
    main()

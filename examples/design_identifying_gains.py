"""The search behind the ``*-identify`` presets: gain designs that identify the plant.

Evaluates a grid of pole-placed designs of each controller (``gyroctl.designsearch``)
on the literal presets' plants, nominal (no uncertainty, no disturbance), at the
horizon; prints every candidate's final relative errors, its identification time
(from when on every estimate stays in its band: 1 % for omega_z, 5 % for the other
parameters) and the RMS tracking error and peak control over the last 10 %; picks,
per preset and controller, the fastest identifier that passes design-check and is
inside every band from 0.8 T on (ties: smaller peak control). Then runs the chosen
designs under the four conditions (nominal, uncertain, disturbed, both), prints
the chosen tables as TOML and saves a figure of the search.

    python examples/design_identifying_gains.py                 # the documented search
    python examples/design_identifying_gains.py --quick --jobs 2
"""

from __future__ import annotations

import argparse
import json
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from gyroctl import PARAMETER_NAMES
from gyroctl.designsearch import (
    QUICK_GRID,
    SEARCH_GRID,
    TARGET,
    evaluate,
    pick,
    search_candidates,
)
from gyroctl.study import CONDITIONS


def _run(job):
    preset, candidate, condition, t_final = job
    return evaluate(preset, candidate, condition=condition, t_final=t_final)


def run_all(jobs, n_jobs):
    out = []
    with ProcessPoolExecutor(max_workers=n_jobs) if n_jobs > 1 else _Serial() as pool:
        for i, ev in enumerate(pool.map(_run, jobs), 1):
            out.append(ev)
            print(f"  {i}/{len(jobs)} {ev.preset} {ev.condition} {ev.candidate.controller} "
                  f"{ev.candidate.label}: {'meets' if ev.meets_target else 'misses'} "
                  f"({ev.wall_time:.1f} s)", flush=True)
    return out


class _Serial:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def map(self, fn, items):
        return map(fn, items)


def _fmt(v, spec=".1e"):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return format(v, spec) if isinstance(v, float) else str(v)


def print_table(rows, title):
    cols = (["design", "check", "meets", "t_id"] + [f"err_{p}" for p in PARAMETER_NAMES]
            + ["rms_e", "peak_u", "wall_s"])
    specs = {"t_id": ".1f", "wall_s": ".1f"}
    print(f"\n{title}")
    cells = [[_fmt(r[c], specs.get(c, ".1e")) for c in cols] for r in rows]
    widths = [max(len(c), *(len(x[i]) for x in cells)) for i, c in enumerate(cols)]
    print("  ".join(c.rjust(w) for c, w in zip(cols, widths, strict=True)))
    for x, r in zip(cells, rows, strict=True):
        line = "  ".join(v.rjust(w) for v, w in zip(x, widths, strict=True))
        print(line + (f"  ({r['failure'][:60]})" if r["failure"] else ""))


def save_figure(search, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = sorted(search)
    fig, axes = plt.subplots(len(keys), 1, figsize=(10, 2.6 * len(keys)), squeeze=False)
    for ax, key in zip(axes[:, 0], keys, strict=True):
        evs = search[key]
        # worst error relative to its band: <= 1 means every estimate is identified
        worst = [max(ev.relative_error[p] / t for p, t in TARGET.items())
                 if ev.relative_error else math.nan for ev in evs]
        ax.bar(range(len(evs)), [w if math.isfinite(w) else 0.0 for w in worst],
               color=["tab:green" if ev.meets_target else "tab:red" for ev in evs])
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_yscale("log")
        ax.set_xticks(range(len(evs)), [ev.candidate.label for ev in evs], rotation=90,
                      fontsize=6)
        ax.set_ylabel("worst err / band")
        ax.set_title(f"{key[0]}, {key[1]} (green: meets the target)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--preset", action="append", choices=["fei2012", "benchmark"],
                        help="plant(s) to design for (default both)")
    parser.add_argument("--controller", action="append", choices=["adaptive", "sliding"],
                        help="controller(s) (default both)")
    parser.add_argument("--t-final", type=float, default=100.0, help="horizon (default 100)")
    parser.add_argument("--quick", action="store_true", help="a 4 + 2 candidate grid")
    parser.add_argument("--jobs", type=int, default=1, help="parallel processes (default 1)")
    parser.add_argument("--no-conditions", action="store_true",
                        help="skip running the chosen designs under the four conditions")
    parser.add_argument("--json", type=Path, help="write every evaluation row to this file")
    parser.add_argument("--out", type=Path, default=Path("."), help="folder for the PNG")
    args = parser.parse_args(argv)
    presets = args.preset or ["fei2012", "benchmark"]
    controllers = args.controller or ["adaptive", "sliding"]
    grid = search_candidates(QUICK_GRID if args.quick else SEARCH_GRID)

    jobs = [(p, c, "nominal", args.t_final) for p in presets for ctl in controllers
            for c in grid[ctl]]
    print(f"evaluating {len(jobs)} runs (nominal, t_final = {args.t_final:g}) ...",
          flush=True)
    evs = run_all(jobs, args.jobs)
    search = {}
    for ev in evs:
        search.setdefault((ev.preset, ev.candidate.controller), []).append(ev)
    chosen = {}
    for key in sorted(search):
        print_table([ev.row() for ev in search[key]], f"{key[0]} / {key[1]} (nominal)")
        best = pick(search[key])
        chosen[key] = best
        print(f"chosen: {best.candidate.label} (t_id = {best.identification_time:.2f})"
              if best else "chosen: none meets the target")

    rows = [ev.row() for ev in evs]
    found = {k: v for k, v in chosen.items() if v is not None}
    if found and not args.no_conditions:
        cjobs = [(p, ev.candidate, cond, args.t_final) for (p, _), ev in found.items()
                 for cond in CONDITIONS]
        print(f"\nrunning the chosen designs under {list(CONDITIONS)} ...", flush=True)
        cevs = run_all(cjobs, args.jobs)
        rows += [ev.row() for ev in cevs if ev.condition != "nominal"]
        for key in sorted(found):
            print_table([ev.row() | {"design": ev.condition} for ev in cevs
                         if (ev.preset, ev.candidate.controller) == key],
                        f"{key[0]} / {key[1]}: chosen design {found[key].candidate.label}")

    for preset in presets:
        print(f"\n# chosen tables for gyroctl/presets/{preset}-identify.toml")
        for ctl in controllers:
            ev = chosen.get((preset, ctl))
            if ev is None:
                print(f"# [{ctl}]: no candidate meets the target")
                continue
            print(f"[{ctl}]")
            for k, v in ev.candidate.section().items():
                print(f"{k} = {json.dumps(v)}")
    if args.json:
        clean = [{k: None if isinstance(v, float) and not math.isfinite(v) else v
                  for k, v in r.items()} for r in rows]
        args.json.write_text(json.dumps(clean, indent=1, allow_nan=False))
    args.out.mkdir(parents=True, exist_ok=True)
    save_figure(search, args.out / "design_search.png")


if __name__ == "__main__":
    main()

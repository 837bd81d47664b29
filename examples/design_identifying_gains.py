"""The search behind the ``*-identify`` presets: gain designs that identify the plant.

Evaluates a grid of pole-placed designs of each law that provides candidates
(``gyroctl.studies.designsearch``: adaptive, sliding and composite, and any
registered law with ``search_grid``/``candidates``) on the literal presets' plants,
nominal (no uncertainty, no disturbance), at the horizon; prints every candidate's
final relative errors, its identification time (from when on every estimate stays in
its band: 1 % for omega_z, 5 % for the other parameters) and the RMS tracking error
and peak control over the last 10 %; picks, per preset and law, the fastest
identifier that passes design-check and is inside every band from 0.8 T on (ties
within 1 % of T: the smaller M). Then runs the chosen designs under the four
conditions (nominal, uncertain, disturbed, both), prints the chosen tables as TOML
and saves a figure of the search.

    python examples/design_identifying_gains.py                 # the documented search
    python examples/design_identifying_gains.py --controller composite --jobs 2
    python examples/design_identifying_gains.py --quick --jobs 2
    python examples/design_identifying_gains.py --measure --jobs 2   # the shipped designs
    python examples/design_identifying_gains.py --engine compiled --scheduler tcp://HOST:8786

``--measure`` skips the search and measures the designs shipped in the ``*-identify``
presets, for every law: the time each estimate enters its band for good (nominal)
and the final relative errors under the paper's conditions (``both``: +-10 % plant
and the unit-variance held disturbance), the table of docs/identification.rst.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from gyroctl import PARAMETER_NAMES
from gyroctl.config import preset_dict
from gyroctl.studies.conditions import CONDITIONS
from gyroctl.studies.designsearch import (
    TARGET,
    candidate_from_section,
    evaluate_all,
    pick,
    search_candidates,
    search_grids,
    searchable_controllers,
)
from gyroctl.studies.runner import study_executor

#: Set by main: the runs' [simulation] engine and the Dask scheduler (--engine, --scheduler).
OPTIONS = {"engine": None, "scheduler": None}


def run_all(jobs, n_jobs):
    def progress(done, total):
        print(f"  {done}/{total} runs done", end="\r", flush=True)

    # With --scheduler the runs go to the Dask cluster's workers, else a pool of --jobs.
    with study_executor(OPTIONS["scheduler"]) as executor:
        out = evaluate_all(jobs, engine=OPTIONS["engine"], executor=executor,
                           workers=None if executor is not None else n_jobs,
                           progress=progress)
    for i, ev in enumerate(out, 1):
        print(f"  {i}/{len(jobs)} {ev.preset} {ev.condition} {ev.candidate.controller} "
              f"{ev.candidate.label}: {'meets' if ev.meets_target else 'misses'} "
              f"({ev.wall_time:.1f} s)", flush=True)
    return out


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


def _json_rows(rows):
    return [{k: None if isinstance(v, float) and not math.isfinite(v) else v
             for k, v in r.items()} for r in rows]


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


def measure_shipped(presets, controllers, t_final, n_jobs):
    """The ``*-identify`` presets' own designs: nominal settling, errors under ``both``."""
    order = ["omega_z"] + [p for p in PARAMETER_NAMES if p != "omega_z"]
    jobs = [(f"{p}-identify", candidate_from_section(law, preset_dict(f"{p}-identify")[law],
                                                     "shipped"), cond, t_final)
            for p in presets for law in controllers for cond in ("nominal", "both")]
    evs = {(ev.preset, ev.candidate.controller, ev.condition): ev
           for ev in run_all(jobs, n_jobs)}
    print(f"\nnominal: time from which each estimate stays in its band (omega_z 1 %, "
          f"others 5 %), t_final = {t_final:g}")
    print(f"{'preset':<20}{'law':<11}{'t_id':>7}" + "".join(f"{p:>9}" for p in order))
    for (preset, law, cond), ev in evs.items():
        if cond == "nominal":
            print(f"{preset:<20}{law:<11}{_fmt(ev.identification_time, '.1f'):>7}"
                  + "".join(f"{_fmt(ev.settling[p], '.1f'):>9}" for p in order))
    print("\nboth (+-10 % plant, seed 2012; unit-variance matched disturbance, hold 0.1, "
          "seed 2012): final relative errors")
    print(f"{'preset':<20}{'law':<11}" + "".join(f"{p:>9}" for p in order))
    for (preset, law, cond), ev in evs.items():
        if cond == "both":
            print(f"{preset:<20}{law:<11}"
                  + "".join(f"{_fmt(ev.relative_error and ev.relative_error[p]):>9}"
                            for p in order))
    return [ev.row() for ev in evs.values()]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--preset", action="append", choices=["fei2012", "benchmark"],
                        help="plant(s) to design for (default both)")
    parser.add_argument("--controller", action="append", choices=searchable_controllers(),
                        help="law(s) to search (default every law with a grid)")
    parser.add_argument("--t-final", type=float, default=100.0, help="horizon (default 100)")
    parser.add_argument("--quick", action="store_true",
                        help="each law's small grid around its chosen designs")
    parser.add_argument("--jobs", type=int, default=1, help="parallel processes (default 1)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run on a Dask cluster: the scheduler's address (tcp://HOST:8786)")
    parser.add_argument("--engine", choices=["fused", "compiled", "interconnect"],
                        help="[simulation] engine of every run (default: the presets')")
    parser.add_argument("--no-conditions", action="store_true",
                        help="skip running the chosen designs under the four conditions")
    parser.add_argument("--measure", action="store_true",
                        help="measure the designs shipped in the *-identify presets instead")
    parser.add_argument("--json", type=Path, help="write every evaluation row to this file")
    parser.add_argument("--out", type=Path, default=Path("."), help="folder for the PNG")
    args = parser.parse_args(argv)
    OPTIONS.update(engine=args.engine, scheduler=args.scheduler)
    presets = args.preset or ["fei2012", "benchmark"]
    controllers = args.controller or list(searchable_controllers())
    if args.measure:
        rows = measure_shipped(presets, controllers, args.t_final, args.jobs)
        if args.json:
            args.json.write_text(json.dumps(_json_rows(rows), indent=1, allow_nan=False))
        return
    grid = search_candidates(search_grids(args.quick, controllers), controllers)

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
        args.json.write_text(json.dumps(_json_rows(rows), indent=1, allow_nan=False))
    args.out.mkdir(parents=True, exist_ok=True)
    save_figure(search, args.out / "design_search.png")


if __name__ == "__main__":
    main()

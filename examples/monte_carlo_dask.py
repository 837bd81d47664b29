"""Monte Carlo robustness of both controllers, locally and (if installed) on Dask.

Runs ``--n-runs`` seeded draws of the plant uncertainty and the disturbance for each
controller, first on the default local process pool, then, when ``dask.distributed``
is importable, on a local Dask cluster through ``Client.get_executor()`` passed as
``executor=`` (the same code runs on a remote cluster: give ``Client`` its address).
Both give the same numbers. Prints the median and 5/95 percentiles of a few metrics,
writes every statistic and every run as CSV, and a box plot of two metrics as PNG.

    python examples/monte_carlo_dask.py --preset benchmark --t-final 2 --n-runs 32

Dask is not a dependency of gyroctl: ``pip install "dask[distributed]"`` to try it.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import gyroctl
from gyroctl.studies.montecarlo import MonteCarloResult, monte_carlo

SHOWN = ("rms_e_norm", "rms_u_norm", "tv_rate_ux", "final_rel_err_omega_z")
PLOTTED = ("rms_e_norm", "final_rel_err_omega_z")


def show_progress(done: int, total: int) -> None:
    """One progress line on stderr, rewritten in place."""
    print(f"\r  {done}/{total} runs", end="\n" if done == total else "", file=sys.stderr,
          flush=True)


def print_summary(mc: MonteCarloResult) -> None:
    print("| controller | metric | median | p5 | p95 | n |")
    print("|---|---|---|---|---|---|")
    for row in mc.summary_rows():
        if row["metric"] in SHOWN:
            cells = [f"{row[k]:.3g}" if row[k] is not None else "-"
                     for k in ("median", "p5", "p95")]
            print(f"| {row['controller']} | {row['metric']} | " + " | ".join(cells)
                  + f" | {row['n']} |")
    for c in mc.controllers:
        s = mc.summary[c]
        print(f"{c}: {s['n_diverged']} of {s['n_runs']} runs diverged, "
              f"{s['n_low_excitation']} poorly excited on the metrics window")


def write_csv(rows: list[dict], path: Path) -> None:
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def box_plot(mc: MonteCarloResult, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 3.4), layout="tight")
    for ax, metric in zip(fig.subplots(1, len(PLOTTED)), PLOTTED, strict=True):
        data = [[r["metrics"][metric] for r in mc.runs
                 if r["controller"] == c and not r["diverged"]
                 and r["metrics"][metric] is not None] for c in mc.controllers]
        ax.boxplot(data, whis=(5, 95))
        ax.set_xticks(range(1, len(mc.controllers) + 1), mc.controllers)
        ax.set_title(metric)
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{mc.n_runs} runs on {mc.scenario}, t_final = {mc.t_final:g} "
                 f"(whiskers 5/95 %)")
    fig.savefig(path, dpi=150)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="benchmark", help="scenario preset (default benchmark)")
    parser.add_argument("--t-final", type=float, default=1.0, help="horizon (default 1)")
    parser.add_argument("--out", type=Path, default=Path("."), help="folder for CSV and PNG")
    parser.add_argument("--n-runs", type=int, default=32, help="runs per controller (32)")
    parser.add_argument("--workers", type=int, default=None,
                        help="local processes (default: the CPUs)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the study (0)")
    args = parser.parse_args(argv)
    scenario = gyroctl.load_scenario(args.preset)
    args.out.mkdir(parents=True, exist_ok=True)

    print(f"local process pool: {args.n_runs} runs per controller, t_final = {args.t_final:g}")
    local = monte_carlo(scenario, "all", args.n_runs, seed=args.seed,
                        t_final=args.t_final, max_workers=args.workers,
                        progress=show_progress)
    print_summary(local)
    write_csv(local.summary_rows(), args.out / "monte_carlo_summary.csv")
    write_csv(local.run_rows(), args.out / "monte_carlo_runs.csv")
    box_plot(local, args.out / "monte_carlo_boxplot.png")
    print(f"wrote {args.out / 'monte_carlo_summary.csv'}, monte_carlo_runs.csv and "
          f"monte_carlo_boxplot.png")

    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        print("dask.distributed is not installed: skipping the Dask part "
              '(pip install "dask[distributed]" to run it)')
        return
    # Any concurrent.futures.Executor works unchanged; a Client's is one. gyroctl
    # leaves it open: closing it is the owner's business (here the with-block).
    with LocalCluster(n_workers=2, threads_per_worker=1) as cluster, Client(cluster) as client:
        print(f"Dask: {client}")
        on_dask = monte_carlo(scenario, "all", args.n_runs, seed=args.seed,
                              t_final=args.t_final, executor=client.get_executor(),
                              progress=show_progress)
    same = on_dask.runs == local.runs and on_dask.summary == local.summary
    print(f"Dask results identical to the local ones: {same}")
    if not same:
        raise SystemExit("the Dask results differ from the local ones")


if __name__ == "__main__":  # required where the default process pool spawns its workers
    main()

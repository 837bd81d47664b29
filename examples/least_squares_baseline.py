"""A classical baseline: least squares on the closed loop's own data.

Simulates each controller on a preset (nominal plant, no disturbance, by default a
short horizon), identifies the plant from the sampled ``X`` and ``u`` alone with
batch and recursive least squares on filtered regressors (:mod:`gyroctl.baseline`),
and prints the estimates against the truth and the controller's own estimates at the
final time. Saves the omega_z estimates over time (RLS against the adaptive law) as
``least_squares_<controller>.png``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from matplotlib.figure import Figure

import gyroctl
from gyroctl.baseline import identify_from_result, recursive_least_squares

NOMINAL = {"disturbance": {"matched_std": 0.0}, "uncertainty": {"enabled": False}}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--preset", default="benchmark", help="scenario preset (default benchmark)")
    parser.add_argument("--t-final", type=float, default=2.0, help="horizon (default 2)")
    parser.add_argument("--out", type=Path, default=Path("."), help="folder for the PNGs")
    parser.add_argument("--disturbed", action="store_true",
                        help="keep the preset's disturbance and uncertainty")
    parser.add_argument("--controllers", nargs="+", default=list(gyroctl.controller_names()),
                        choices=gyroctl.controller_names(), help="controllers to simulate")
    args = parser.parse_args(argv)
    scenario = gyroctl.load_scenario(args.preset)
    if not args.disturbed:
        scenario = scenario.with_overrides(NOMINAL)
    args.out.mkdir(parents=True, exist_ok=True)
    for controller in args.controllers:
        result = gyroctl.simulate(scenario, controller, t_final=args.t_final)
        truth = result.truth.as_dict()
        own = result.final_estimates()["nondimensional"]
        try:
            batch = identify_from_result(result)
            rls = recursive_least_squares(result.t, result.X, result.u, window=batch.window)
        except gyroctl.ParameterError as exc:  # e.g. too short a horizon to excite all
            print(f"{controller}: no least-squares estimate: {exc}")
            batch = rls = None
        print(f"\n{controller} on {args.preset}, t = {result.t[-1]:g}"
              + ("" if batch is None else
                 f" (LS window {batch.window[0]:g} to {batch.window[1]:g}, "
                 f"condition number {batch.condition_number:.3g}, "
                 f"residual rms {batch.residual_rms:.3g} of {batch.target_rms:.3g})"))
        print(f"{'parameter':>9} {'truth':>13} {'batch LS':>13} {'RLS':>13} {controller:>13}")
        for name in gyroctl.PARAMETER_NAMES:
            ls = "" if batch is None else f"{batch.estimates[name]:13.6g}"
            rl = "" if rls is None else f"{rls.final()[name]:13.6g}"
            print(f"{name:>9} {truth[name]:13.6g} {ls:>13} {rl:>13} {own[name]:13.6g}")
        fig = Figure(figsize=(7, 3.2), layout="tight")
        ax = fig.subplots()
        ax.plot(result.t, result.estimates["omega_z"], lw=0.8, label=f"{controller} law")
        if rls is not None:
            ax.plot(rls.t, rls.estimates["omega_z"], lw=0.8, label="recursive least squares")
        ax.axhline(truth["omega_z"], color="k", ls="--", lw=0.8, label="truth")
        ax.set_ylim(*sorted((-0.5 * truth["omega_z"], 2.0 * truth["omega_z"])))
        ax.set_xlabel("time (non-dimensional)")
        ax.set_ylabel("omega_z estimate")
        ax.legend(loc="best", fontsize=8)
        ax.grid(True, alpha=0.3)
        path = args.out / f"least_squares_{controller}.png"
        fig.savefig(path, dpi=150)
        print(f"saved {path}")


if __name__ == "__main__":
    main()

"""Beyond the paper: a gain design under which both controllers identify omega_z.

Simulates ``identifying_design.toml`` (next to this script) on a preset and prints
the relative error of every final estimate against the truth; saves the omega_z
estimate of each controller as a figure.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gyroctl
from gyroctl.plotting import plot_omega_estimate

DESIGN = Path(__file__).with_name("identifying_design.toml")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--preset", default="benchmark", help="scenario preset (default benchmark)")
    parser.add_argument("--t-final", type=float, default=None, help="horizon (default 100)")
    parser.add_argument("--out", type=Path, default=Path("."), help="folder for the PNGs")
    args = parser.parse_args(argv)
    scenario = gyroctl.load_scenario(args.preset, DESIGN)
    report = gyroctl.check_design(scenario)
    print(f"design-check: {'all checks passed' if report.passed else 'FAILED'}")
    args.out.mkdir(parents=True, exist_ok=True)
    for controller in gyroctl.CONTROLLERS:
        result = gyroctl.simulate(scenario, controller, t_final=args.t_final)
        errors = result.summary()["relative_estimate_error"]
        print(f"{controller:>9} at t = {result.t[-1]:g}: relative errors "
              + ", ".join(f"{k} {v:.1e}" for k, v in errors.items()))
        path = args.out / f"identification_{controller}.png"
        plot_omega_estimate(result).savefig(path, dpi=110)


if __name__ == "__main__":
    main()

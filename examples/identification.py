"""Beyond the paper: the ``*-identify`` presets, whose designs identify the plant.

Simulates ``<preset>-identify`` (the literal preset's plant with the gains of
``examples/design_identifying_gains.py``, docs/identification.rst) under one of the
study's conditions (default nominal: no uncertainty, no disturbance), prints the
relative error of every final estimate against the truth and the time from which
each stays in its band (1 % for omega_z, 5 % for the others), and saves the omega_z
estimate of each controller as a figure.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gyroctl
from gyroctl.metrics import settling_time
from gyroctl.report.figures import plot_omega_estimate
from gyroctl.studies.conditions import CONDITIONS, condition_overrides
from gyroctl.studies.designsearch import TARGET


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--preset", default="benchmark", choices=["benchmark", "fei2012"],
                        help="plant; runs the preset <plant>-identify (default benchmark)")
    parser.add_argument("--condition", default="nominal", choices=CONDITIONS,
                        help="study condition (default nominal)")
    parser.add_argument("--t-final", type=float, default=None, help="horizon (default 100)")
    parser.add_argument("--out", type=Path, default=Path("."), help="folder for the PNGs")
    args = parser.parse_args(argv)
    shipped = gyroctl.load_scenario(f"{args.preset}-identify")
    report = gyroctl.check_design(shipped)
    print(f"design-check of {shipped.name}: "
          f"{'all checks passed' if report.passed else 'FAILED'}")
    scenario = shipped.with_overrides(condition_overrides(shipped, args.condition))
    args.out.mkdir(parents=True, exist_ok=True)
    for controller in gyroctl.controller_names():
        result = gyroctl.simulate(scenario, controller, t_final=args.t_final)
        errors = result.summary()["relative_estimate_error"]
        truth = result.truth.as_dict()
        settle = {p: settling_time(result.t, result.estimates[p], truth[p],
                                   TARGET[p] * abs(truth[p])) for p in TARGET}
        print(f"{controller:>9} ({args.condition}) at t = {result.t[-1]:g}: relative errors "
              + ", ".join(f"{k} {v:.1e}" for k, v in errors.items()))
        print(" " * 10 + "in band from t = "
              + ", ".join(f"{k} {'-' if v is None else format(v, '.1f')}"
                          for k, v in settle.items()))
        path = args.out / f"identification_{controller}.png"
        plot_omega_estimate(result).savefig(path, dpi=150)


if __name__ == "__main__":
    main()

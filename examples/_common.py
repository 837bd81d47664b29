"""Shared command line of the example scripts: ``--preset``, ``--t-final``, ``--out``."""

from __future__ import annotations

import argparse
from pathlib import Path

import gyroctl


def run(doc: str, controllers, plot, stem: str, argv=None) -> list[Path]:
    """Simulate ``controllers`` and save ``plot(result)`` as ``<out>/<stem>_<controller>.png``."""
    parser = argparse.ArgumentParser(description=doc)
    parser.add_argument("--preset", default="fei2012", help="scenario preset (default fei2012)")
    parser.add_argument("--t-final", type=float, default=None, help="horizon (default: preset)")
    parser.add_argument("--out", type=Path, default=Path("."), help="folder for the PNGs")
    args = parser.parse_args(argv)
    scenario = gyroctl.load_scenario(args.preset)
    args.out.mkdir(parents=True, exist_ok=True)
    written = []
    for controller in controllers:
        result = gyroctl.simulate(scenario, controller, t_final=args.t_final)
        path = args.out / f"{stem}_{controller}.png"
        plot(result).savefig(path, dpi=150)
        print(f"{path}: {controller}, t_final = {result.t[-1]:g}, "
              f"rms tracking error = {result.summary()['rms_tracking_error']:.3g}, "
              f"omega_z estimate = {result.estimates['omega_z'][-1]:.5g} "
              f"(truth {result.truth.omega_z:.5g})")
        written.append(path)
    return written

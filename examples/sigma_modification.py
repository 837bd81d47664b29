"""Beyond the paper: the sigma-modification bounds the estimates where the plain law wanders.

Parameter drift needs a disturbance and a regressor that is not persistently exciting.
Here the reference moves only the x axis (``y_amplitude = 0``), so the y directions of
K are not excited, and the unit-variance matched disturbance pushes them around. The
plain law (16) integrates that noise: ``||K - K*||`` creeps up and the omega_z estimate
wanders. The sigma-modification ``K^T' = ... - sigma M (K^T - K^T(0))`` leaks the
estimate back towards its initial value, so it stays bounded, at the price of a bias
towards ``K(0)``.

Measured (benchmark device, examples/identifying_design.toml, 400 time units; run with
``--preset benchmark --t-final 400``): the largest omega_z error over the run is 14.9x
the truth with the plain law, 3.3x with sigma = 0.01 and 1.2x with sigma = 0.1. The
gain as a whole drifts only slowly: ``||K - K*|| / ||K*||`` creeps from 0.044 at
t = 100 to 0.051 at t = 400 with the plain law and stays at 0.050 (the 5 % offset of
K(0) = 0.95 K*, the bias the leakage pulls towards) with sigma = 0.1. With the paper's
two-frequency reference (persistently exciting) the plain law does not drift, and
sigma only adds that bias.

Run: ``python examples/sigma_modification.py [--preset P] [--t-final T] [--out DIR]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import gyroctl

HERE = Path(__file__).resolve().parent
SIGMAS = (0.0, 0.01, 0.1)


def gain_error(result: gyroctl.SimulationResult) -> np.ndarray:
    """``||K(t) - K*|| / ||K*||`` (Frobenius)."""
    diff = (result.K - result.K_star).reshape(len(result.t), -1)
    return np.linalg.norm(diff, axis=1) / np.linalg.norm(result.K_star)


def main(argv=None) -> list[Path]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--preset", default="benchmark")
    parser.add_argument("--t-final", type=float, default=400.0)
    parser.add_argument("--out", type=Path, default=Path("."))
    args = parser.parse_args(argv)
    scenario = gyroctl.load_scenario(args.preset, HERE / "identifying_design.toml").with_overrides({
        "reference": {"y_amplitude": 0.0},
        "uncertainty": {"enabled": False},
        "disturbance": {"matched_std": 1.0, "hold": 0.1},
        "simulation": {"t_final": args.t_final, "n_points": 2001},
    })
    fig = Figure(figsize=(7.0, 5.0))
    ax_k, ax_w = fig.subplots(2, 1, sharex=True)
    for sigma in SIGMAS:
        r = gyroctl.simulate(scenario.with_overrides({"adaptive": {"sigma": sigma}}), "adaptive")
        dk = gain_error(r)
        w_err = np.abs(r.estimates["omega_z"] - r.truth.omega_z) / abs(r.truth.omega_z)
        label = "plain law (16)" if sigma == 0.0 else f"sigma = {sigma:g}"
        ax_k.plot(r.t, dk, label=label)
        ax_w.semilogy(r.t, np.maximum(w_err, 1e-6), label=label)
        print(f"sigma = {sigma:<5g} ||K - K*||/||K*||: at T/4 {dk[len(dk) // 4]:.3g}, "
              f"at T {dk[-1]:.3g}; max omega_z error {w_err.max():.3g} x truth")
    ax_k.set_ylabel("||K - K*|| / ||K*||")
    ax_k.legend()
    ax_w.set_ylabel("|omega_z error| / omega_z")
    ax_w.set_xlabel("t (non-dimensional)")
    fig.suptitle("adaptive controller, x-only reference, unit-variance matched disturbance")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "sigma_modification.png"
    fig.savefig(path, dpi=150)
    print(path)
    return [path]


if __name__ == "__main__":
    main()

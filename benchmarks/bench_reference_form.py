"""Benchmark: the reference model integrated with the plant against its closed form.

gyroctl integrates ``Xm' = Am Xm`` (eq 6) along with the plant instead of evaluating
``Xm(t)`` in closed form. This script measures why: the same fused loop (same blocks,
LSODA, the exact Jacobian, rtol 1e-6, atol 1e-9, the same segments), once with each
form of the reference, on ``fei2012``; it prints the right-hand-side evaluations and
wall times of both. Run::

    python benchmarks/bench_reference_form.py [--t-final T]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.integrate import solve_ivp

import gyroctl
from gyroctl.blocks import fuse
from gyroctl.simulation import build_closed_loop
from gyroctl.systems import reference_block

CASES = {"nominal": {"uncertainty": {"enabled": False}, "disturbance": {"matched_std": 0.0}},
         "paper's conditions": {}}


def run(scenario, controller, integrated: bool):
    loop = build_closed_loop(scenario, controller)
    if not integrated:  # swap in the closed form; the reference's states go away
        blocks = list(loop.blocks)
        blocks[1] = reference_block(scenario.reference, integrated=False)
        loop.blocks = tuple(blocks)
        loop.fused = fuse(loop.blocks, loop.output_names, name=loop.fused.name)
        loop.x0 = loop.x0[[i for i in range(len(loop.x0)) if not 4 <= i < 8]]
    sim = scenario.simulation
    grid = np.linspace(0.0, sim.t_final, sim.n_points)
    x = loop.x0
    t0 = time.perf_counter()
    for a, b, params in loop.segments(grid):  # as gyroctl's run_closed_loop integrates
        rhs, jac, _ = loop.fused.bind(params)
        sol = solve_ivp(rhs, (a, b), x, method=sim.method, jac=jac, rtol=sim.rtol,
                        atol=sim.atol, max_step=sim.max_step)
        x = sol.y[:, -1]
    return loop.fused.n_rhs, time.perf_counter() - t0, x


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--t-final", type=float, default=2.0)
    args = p.parse_args(argv)
    print(f"fei2012, {args.t_final:g} time units, fused engine, LSODA with the exact Jacobian")
    print(f"{'controller':<9} {'condition':<19} {'integrated rhs':>14} {'closed-form rhs':>15} "
          f"{'ratio':>6} {'integrated s':>12} {'closed-form s':>13}")
    for controller in ("adaptive", "sliding"):
        for name, overrides in CASES.items():
            scenario = gyroctl.load_scenario("fei2012").with_overrides(
                {**overrides, "simulation": {"t_final": args.t_final}})
            n_i, w_i, _ = run(scenario, controller, True)
            n_c, w_c, _ = run(scenario, controller, False)
            print(f"{controller:<9} {name:<19} {n_i:>14d} {n_c:>15d} {n_c / n_i:>6.1f} "
                  f"{w_i:>12.2f} {w_c:>13.2f}", flush=True)


if __name__ == "__main__":
    main()

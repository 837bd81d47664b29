"""Benchmark: gyroctl's default simulation path against a plain-numpy baseline.

Both integrate the same closed loop with the same solver, tolerances and segments
(``solve_ivp``, restarted at the same points); the baseline calls a hand-written
right-hand side directly (finite-difference Jacobians), gyroctl runs its default
path (the fused blocks with their exact Jacobian). The ratio is what the block
machinery and the exact Jacobian cost or save against bare numpy. For the
comparison with the straightforward python-control path see ``bench_engines.py``.
Run: ``python benchmarks/bench_simulation.py [--t-final T] [--repeat N]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.integrate import solve_ivp

import gyroctl
from gyroctl.controllers.sliding import switching_direction
from gyroctl.simulation import build_closed_loop


def baseline(loop, grid):
    """The same loop with a numpy right-hand side, the same segments and solver."""
    sim = loop.scenario.simulation
    if getattr(loop.scenario, loop.controller).sigma != 0.0:
        raise SystemExit("bench_simulation's baseline has no sigma-modification")
    A, B = gyroctl.plant_matrices(loop.truth)
    ref = loop.scenario.reference
    d = loop.design
    table = None if loop.held is None else np.hstack([loop.held.matched, loop.held.unmatched])
    # Everything constant is computed once, as gyroctl's controllers do.
    if loop.controller == "adaptive":
        gain = d.M @ B.T @ d.P
    else:
        gain = d.M @ B.T @ d.lambda_.T
        W = d.switching_matrix()
        lam_acl = d.lambda_ @ d.Acl

    def rhs(t, q, f):
        # The state is gyroctl's: [X, Xm, K^T, z], the reference integrated with the plant.
        X, Xm = q[0:4], q[4:8]
        K = q[8:16].reshape(2, 4)
        e = X - Xm
        if loop.controller == "adaptive":
            u = K @ X + d.Kf @ e
            dK = -np.outer(gain @ e, X)
            extra = ()
        else:
            s = d.lambda_ @ e - q[16:18]
            u = K @ X + d.Ke @ e - W @ switching_direction(s, d.epsilon)
            dK = -np.outer(gain @ s, X)
            extra = (lam_acl @ e,)
        return np.concatenate([A @ X + B @ (u + f[:2]) + f[2:], ref.Am @ Xm, dK.reshape(8),
                               *extra])

    x = loop.x0
    for a, b, params in loop.segments(grid):
        k = params["hold_index"]
        f = np.zeros(6) if table is None else table[k]
        sol = solve_ivp(rhs, (a, b), x, args=(f,), method=sim.method, rtol=sim.rtol,
                        atol=sim.atol, max_step=sim.max_step)
        x = sol.y[:, -1]
    return x


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--t-final", type=float, default=1.0)
    p.add_argument("--repeat", type=int, default=1)
    args = p.parse_args()
    print(f"{'preset':<10} {'controller':<9} {'baseline s':>10} {'gyroctl s':>10} {'ratio':>6}"
          f"  {'max |state diff|':>16}")
    for preset in ("fei2012", "benchmark"):
        scenario = gyroctl.load_scenario(preset)
        for controller in ("adaptive", "sliding"):
            tb, tg = [], []
            for _ in range(args.repeat):
                loop = build_closed_loop(scenario, controller, args.t_final)
                grid = np.linspace(0.0, args.t_final, scenario.simulation.n_points)
                t0 = time.perf_counter()
                xb = baseline(loop, grid)
                tb.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                r = gyroctl.simulate(scenario, controller, t_final=args.t_final)
                tg.append(time.perf_counter() - t0)
            xg = np.concatenate([r.X[-1], r.K[-1].reshape(8)])
            xb = np.concatenate([xb[0:4], xb[8:16]])  # X and K^T of [X, Xm, K^T, z]
            diff = np.max(np.abs(xg - xb) / np.maximum(1.0, np.abs(xb)))
            print(f"{preset:<10} {controller:<9} {min(tb):>10.2f} {min(tg):>10.2f} "
                  f"{min(tg) / min(tb):>6.2f}  {diff:>16.2e}")


if __name__ == "__main__":
    main()

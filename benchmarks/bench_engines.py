"""Benchmark: the default simulation path against the straightforward python-control path.

The *straightforward* path is the one a python-control user writes first (issue 5):
the plant and the reference model as ``StateSpace`` objects, the controller as an
``nlsys``, the held disturbance as a static ``nlsys`` looked up by time, all joined
by ``control.interconnect`` and integrated in one call of
``control.input_output_response`` with LSODA and scipy's finite-difference
Jacobian (``max_step`` = the hold period when disturbed, so no hold is skipped).

The *default* path is ``gyroctl.simulate`` as shipped (``[simulation] engine``,
``method``), which integrates hold interval by hold interval.

Both use rtol 1e-6, atol 1e-9, the same plant, gains and disturbance realisation
(``fei2012``; nominal = no disturbance and no uncertainty; disturbed = the preset's
unit-variance matched disturbance, hold ``--hold``). Printed per case: wall time of
both, their ratio, right-hand-side evaluations (counted at the controller's update
function, which every closed-loop evaluation calls once), peak Python memory
(tracemalloc, from a second, untimed run), and the largest relative difference of
the final states, for the plant state X and the gain K separately
(``max |a - b| / max |b|``).

Run::

    python benchmarks/bench_engines.py                  # the four cases, 20 time units
    python benchmarks/bench_engines.py --t-final 2 --cases adaptive-nominal
    python benchmarks/bench_engines.py --monte-carlo 64 # also the Monte Carlo throughput
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import tracemalloc
import warnings

import control
import numpy as np

import gyroctl
from gyroctl.controllers.adaptive import adaptive_block, design_adaptive_gains
from gyroctl.controllers.sliding import design_sliding_gains, sliding_block
from gyroctl.disturbance import held_disturbance
from gyroctl.matching import ideal_gain
from gyroctl.simulation import build_closed_loop, run_closed_loop
from gyroctl.systems import disturbance_block

CASES = ("adaptive-nominal", "adaptive-disturbed", "sliding-nominal", "sliding-disturbed")


def scenario_for(case: str, hold: float, t_final: float) -> gyroctl.Scenario:
    """The fei2012 scenario of one benchmark case."""
    disturbed = case.endswith("disturbed")
    return gyroctl.load_scenario("fei2012").with_overrides({
        "uncertainty": {"enabled": False},
        "disturbance": {"matched_std": 1.0 if disturbed else 0.0, "hold": hold},
        "simulation": {"t_final": t_final},
    })


def _counted(sys_: control.NonlinearIOSystem, counter: list[int]) -> None:
    update = sys_.updfcn

    def wrapped(t, x, u, params):
        counter[0] += 1
        return update(t, x, u, params)

    sys_.updfcn = wrapped


def straightforward(scenario: gyroctl.Scenario, controller: str):
    """Final state [X, K] and RHS count of the straightforward path."""
    sim = scenario.simulation
    ref = scenario.reference
    plant = scenario.plant.nondimensional()
    A, B = gyroctl.plant_matrices(plant)
    gyro = control.ss(A, np.hstack([B, B, np.eye(4)]), np.eye(4), np.zeros((4, 8)),
                      name="gyro", inputs=["ux", "uy", "fm1", "fm2", "fu1", "fu2", "fu3", "fu4"],
                      states=list(gyroctl.STATE_NAMES), outputs=list(gyroctl.STATE_NAMES))
    reference = control.ss(ref.Am, np.zeros((4, 0)), np.eye(4), np.zeros((4, 0)),
                           name="reference", states=["r1", "r2", "r3", "r4"],
                           outputs=["xm", "xm_dot", "ym", "ym_dot"])
    held = held_disturbance(scenario.disturbance, sim.t_final) \
        if scenario.disturbance.active else None
    K0 = sim.k0_scale * ideal_gain(plant, ref)
    if controller == "adaptive":
        ctrl = adaptive_block(design_adaptive_gains(ref.Am, B, scenario.adaptive), B, ref).nlsys()
        xc = K0.reshape(8)
    else:
        ctrl = sliding_block(design_sliding_gains(ref.Am, B, scenario.sliding), B, ref).nlsys()
        xc = np.concatenate([K0.reshape(8), np.zeros(2)])
    counter = [0]
    _counted(ctrl, counter)
    loop = control.interconnect([gyro, reference, disturbance_block(held).nlsys(), ctrl],
                                inplist=[], outlist=list(gyroctl.STATE_NAMES))
    x0 = np.concatenate([sim.x0, ref.state(0.0), xc])
    max_step = scenario.disturbance.hold if held is not None else np.inf
    resp = control.input_output_response(
        loop, np.linspace(0.0, sim.t_final, sim.n_points), 0.0, x0, return_x=True,
        solve_ivp_method="LSODA",
        solve_ivp_kwargs={"rtol": sim.rtol, "atol": sim.atol, "max_step": max_step})
    xf = resp.states[:, -1]
    return np.concatenate([xf[0:4], xf[8:16]]), counter[0]


def default(scenario: gyroctl.Scenario, controller: str):
    """Final state [X, K] and RHS count of gyroctl's default path."""
    loop = build_closed_loop(scenario, controller)
    counter = [0]
    for block in loop.blocks:  # count at the controller's update, as above
        if block.name == controller:
            update = block.update

            def wrapped(t, x, u, params, _update=update):
                counter[0] += 1
                return _update(t, x, u, params)

            object.__setattr__(block, "update", wrapped)
    loop = _rebuilt(loop)
    r = run_closed_loop(loop)
    return np.concatenate([r.X[-1], r.K[-1].reshape(8)]), counter[0]


def _rebuilt(loop):
    # The fused system captured the block functions when built; rebuild it so the
    # counting wrapper is the one called (the interconnect path rebuilds its nlsys).
    from gyroctl.blocks import fuse

    loop.fused = fuse(loop.blocks, loop.output_names, name=loop.fused.name)
    loop.system = control.interconnect([b.nlsys() for b in loop.blocks], inplist=[],
                                       outlist=list(loop.output_names))
    return loop


def measure(fn, *args):
    """Result and wall time of ``fn(*args)``, then its peak memory from a second run.

    tracemalloc slows allocation-heavy Python several times over, so the timed run
    does not trace; the traced run only gives the peak.
    """
    t0 = time.perf_counter()
    out = fn(*args)
    wall = time.perf_counter() - t0
    tracemalloc.start()
    fn(*args)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return out, wall, peak


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _mc_task(args):
    source, seed = args
    scenario = gyroctl.scenario_from_dict(source)
    scenario = scenario.with_overrides({"disturbance": {"seed": seed}})
    loop = build_closed_loop(scenario, "sliding")
    run_closed_loop(loop)
    return seed


def monte_carlo_throughput(n_runs: int, hold: float, t_final: float, n_straight: int,
                           workers: int) -> None:
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    scenario = scenario_for("sliding-disturbed", hold, t_final)
    t0 = time.perf_counter()
    for seed in range(n_straight):
        straightforward(scenario.with_overrides({"disturbance": {"seed": seed}}), "sliding")
    straight_rate = n_straight / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
        list(pool.map(_mc_task, [(scenario.to_dict(), seed) for seed in range(n_runs)]))
    rate = n_runs / (time.perf_counter() - t0)
    print(f"\nMonte Carlo, sliding disturbed, {t_final:g} time units:"
          f" straightforward {straight_rate:.4f} runs/s ({n_straight} runs one after another),"
          f" default {rate:.4f} runs/s ({n_runs} runs, {workers} processes),"
          f" ratio {rate / straight_rate:.1f}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--t-final", type=float, default=20.0)
    p.add_argument("--hold", type=float, default=0.1, help="hold period of the disturbance")
    p.add_argument("--cases", default=",".join(CASES))
    p.add_argument("--monte-carlo", type=int, default=0, metavar="N",
                   help="also measure the throughput of N disturbed sliding runs")
    p.add_argument("--straight-runs", type=int, default=2,
                   help="straightforward runs timed for the Monte Carlo baseline")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--accuracy", action="store_true",
                   help="also compare both final X with a default-path run at rtol 1e-10, "
                        "atol 1e-13 (which of the two is off when they disagree)")
    args = p.parse_args(argv)
    # The estimates are outputs nobody reads in the straightforward loop.
    warnings.filterwarnings("ignore", message="Unused output")
    cases = [c for c in args.cases.split(",") if c]
    for c in cases:
        if c not in CASES:
            p.error(f"unknown case {c!r}; expected some of {', '.join(CASES)}")
    print(f"gyroctl {gyroctl.__version__}, control {control.__version__}, "
          f"t_final {args.t_final:g}, hold {args.hold:g}")
    head = (f"{'case':<19} {'straight s':>10} {'default s':>10} {'ratio':>6} "
            f"{'straight rhs':>12} {'default rhs':>11} {'straight MB':>11} {'default MB':>10} "
            f"{'rel diff X':>10} {'rel diff K':>10}")
    print(head)
    for case in cases:
        controller = case.split("-")[0]
        scenario = scenario_for(case, args.hold, args.t_final)
        (xs, ns), ws, ms = measure(straightforward, scenario, controller)
        (xd, nd), wd, md = measure(default, scenario, controller)
        print(f"{case:<19} {ws:>10.2f} {wd:>10.2f} {ws / wd:>6.1f} {ns:>12d} {nd:>11d} "
              f"{ms / 1e6:>11.1f} {md / 1e6:>10.1f} {rel(xd[:4], xs[:4]):>10.1e} "
              f"{rel(xd[4:], xs[4:]):>10.1e}", flush=True)
        if args.accuracy:
            tight = scenario.with_overrides({"simulation": {"rtol": 1e-10, "atol": 1e-13}})
            xt, _ = default(tight, controller)
            print(f"{'':<19} error of X against rtol 1e-10: straightforward "
                  f"{rel(xs[:4], xt[:4]):.1e}, default {rel(xd[:4], xt[:4]):.1e}", flush=True)
    if args.monte_carlo:
        monte_carlo_throughput(args.monte_carlo, args.hold, args.t_final, args.straight_runs,
                               args.workers)
    return 0


if __name__ == "__main__":
    sys.exit(main())

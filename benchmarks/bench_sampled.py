"""Benchmark: the sampled controller's Python loop against its compiled loop.

One sampled run of ``benchmark-identify`` (``engine = "compiled"``, constant rate, so the
exact path) per law, ``Ts = 1e-4`` and ``T = 20`` by default (2e5 samples): the wall
time per sample of run_sampled's Python loop (the law's kernels called from Python)
and of the compiled loop (``gyroctl.sampled._sampled_walk``), side by side, with the
compiled loop's compile time (its first run in this process) apart.

Run::

    python benchmarks/bench_sampled.py [--laws sliding adaptive] [--ts 1e-4] [--t-final 20]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # this checkout's gyroctl

import numpy as np  # noqa: E402

import gyroctl  # noqa: E402
from gyroctl import sampled  # noqa: E402
from gyroctl.simulation import build_closed_loop  # noqa: E402


def _timed(loop, python: bool) -> tuple[float, object]:
    """Wall time and result of one run, by the Python loop or the compiled one."""
    saved = sampled.HAVE_NUMBA
    sampled.HAVE_NUMBA = saved and not python
    try:
        start = time.perf_counter()
        result = sampled.run_sampled(loop)
        return time.perf_counter() - start, result
    finally:
        sampled.HAVE_NUMBA = saved


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--laws", nargs="+", default=["sliding"])
    parser.add_argument("--ts", type=float, default=1e-4)
    parser.add_argument("--t-final", type=float, default=20.0)
    args = parser.parse_args(argv)
    s = gyroctl.load_scenario("benchmark-identify").with_overrides({
        "controller": {"sample_time": args.ts},
        "simulation": {"t_final": args.t_final, "engine": "compiled"}})
    print(f"benchmark-identify, Ts = {args.ts:g}, T = {args.t_final:g}, "
          f"numba {sampled.HAVE_NUMBA}")
    print(f"{'law':10} {'samples':>9} {'python us/sample':>17} {'compiled us/sample':>19} "
          f"{'ratio':>7} {'compile s':>10} {'max|dX|/max|X|':>15}")
    for law in args.laws:
        warm = s.with_overrides({"simulation": {"t_final": 10 * args.ts}})
        _timed(build_closed_loop(warm, law), python=True)  # the kernels, from disk
        t_first, _ = _timed(build_closed_loop(warm, law), python=False)  # compiles the loop
        loop = build_closed_loop(s, law)
        t_compiled, a = _timed(loop, python=False)
        n = loop._evaluations
        t_python, b = _timed(build_closed_loop(s, law), python=True)
        err = np.max(np.abs(a.X - b.X)) / np.max(np.abs(b.X))
        print(f"{law:10} {n:9d} {1e6 * t_python / n:17.2f} {1e6 * t_compiled / n:19.3f} "
              f"{t_python / t_compiled:7.1f} {t_first:10.2f} {err:15.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

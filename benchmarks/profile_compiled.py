"""Profile: where one compiled run's time goes (the numbers of ``benchmarks/PROFILE.md``).

One run of ``fei2012`` (rtol 1e-6, atol 1e-9, 20 time units, sliding law by default),
split into

- the whole run (``build_closed_loop`` + ``run_closed_loop``), against the ``fused``
  engine's (best of ``--repeat`` each);
- ``odeint`` alone over the run's segments (the compiled floor of
  ``bench_compiled.py``): what is left is the engine's Python around each segment
  (parameter vector, divergence verdict, output signals, the result);
- inside ``odeint``: its counts of right-hand sides and Jacobians, each call's cost
  from Python and inside compiled code (a compiled loop calling it), the cost of a
  trivial compiled function called from Python (the crossing), and the rest
  (LSODA itself and ``odeint``'s own call glue).

Run from the repository root::

    PYTHONPATH=. python benchmarks/profile_compiled.py [--case sliding-disturbed]
"""

from __future__ import annotations

import argparse
import sys
import timeit
from pathlib import Path

import numba
import numpy as np
from scipy.integrate import odeint

from gyroctl.compiled import direct_call
from gyroctl.simulation import build_closed_loop, run_closed_loop

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_compiled import _engine, floor_time  # noqa: E402
from bench_engines import scenario_for  # noqa: E402


def _best(function, repeat: int, number: int = 1) -> float:
    return min(timeit.repeat(function, number=number, repeat=repeat)) / number


@numba.njit
def _trivial(q, t, p, status):
    return -q


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default="sliding-nominal")
    ap.add_argument("--t-final", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    law = args.case.split("-")[0]
    s = scenario_for(args.case, 0.1, args.t_final)
    comp, fused = _engine(s, "compiled"), _engine(s, "fused")
    run_closed_loop(build_closed_loop(comp, law))  # warm
    whole = _best(lambda: run_closed_loop(build_closed_loop(comp, law)), args.repeat)
    fused_s = _best(lambda: run_closed_loop(build_closed_loop(fused, law)),
                    max(1, args.repeat // 2))
    floor = floor_time(comp, law, args.repeat)
    loop = build_closed_loop(comp, law)
    sim, c = comp.simulation, loop.compiled
    grid = np.linspace(0.0, loop.t_final, sim.n_points)
    segments = loop.segments(grid)
    # Counts: odeint over each segment, as the engine and floor_time call it.
    status = np.array([0.0, 0.0, 0.0, 1e12])
    hmax = sim.max_step if np.isfinite(sim.max_step) else 0.0
    x, nfe, nje, nst = loop.x0, 0, 0, 0
    for a, b, k in segments:
        T_seg = np.concatenate([[a], grid[(grid > a) & (grid < b)], [b]])
        qs, info = odeint(c.rhs, x, T_seg, args=(loop.compiled_parameters(k), status),
                          Dfun=c.jacobian, rtol=sim.rtol, atol=sim.atol, hmax=hmax,
                          mxstep=10**8, tcrit=T_seg[-1:], full_output=True)
        x = qs[-1]
        nfe, nje = nfe + int(info["nfe"][-1]), nje + int(info["nje"][-1])
        nst += int(info["nst"][-1])
    p = loop.compiled_parameters(segments[0][2])
    q, n = loop.x0 + 0.01, 20000
    rhs, jac = (direct_call(f, q, 0.0, p, status) for f in (c.rhs, c.jacobian))
    triv = direct_call(_trivial, q, 0.0, p, status)
    per_call = {
        "rhs_python_us": _best(lambda: rhs(q, 0.0, p, status), 3, n) * 1e6,
        "jac_python_us": _best(lambda: jac(q, 0.0, p, status), 3, n) * 1e6,
        "trivial_python_us": _best(lambda: triv(q, 0.0, p, status), 3, n) * 1e6,
    }
    crhs, cjac = c.rhs, c.jacobian

    @numba.njit
    def inner(q, p, status, n, which):
        # The kernels inline into this loop: a state that changes at every call keeps
        # the compiler from hoisting their work out of it.
        acc = 0.0
        for _ in range(n):
            q[0] += 1e-300
            acc += crhs(q, 0.0, p, status)[0] if which == 0 else cjac(q, 0.0, p, status)[0, 0]
        return acc

    inner(q, p, status, 1, 0)
    inner(q, p, status, 1, 1)
    m = 200000
    per_call["rhs_compiled_us"] = _best(lambda: inner(q, p, status, m, 0), 3) / m * 1e6
    per_call["jac_compiled_us"] = _best(lambda: inner(q, p, status, m, 1), 3) / m * 1e6
    qs = np.ascontiguousarray(np.tile(loop.x0, (sim.n_points, 1)))
    signals = _best(lambda: c.signals(qs, p), args.repeat)
    rhs_s = nfe * per_call["rhs_python_us"] * 1e-6
    jac_s = nje * per_call["jac_python_us"] * 1e-6
    print(f"{args.case}, {args.t_final:g} time units, {len(segments)} segment(s); "
          f"best of {args.repeat}")
    print(f"  fused engine, whole run           {fused_s * 1e3:8.1f} ms")
    print(f"  compiled engine, whole run        {whole * 1e3:8.1f} ms   "
          f"(fused / compiled {fused_s / whole:.1f}x)")
    print(f"  odeint alone over the segments    {floor * 1e3:8.1f} ms   "
          f"(the engine's Python around the segments {(whole - floor) * 1e3:.1f} ms; "
          f"the output signals of {sim.n_points} points alone {signals * 1e3:.1f} ms)")
    print(f"  inside odeint: {nst} steps, {nfe} right-hand sides, {nje} Jacobians")
    print(f"    right-hand sides  {nfe} x {per_call['rhs_python_us']:.2f} us = "
          f"{rhs_s * 1e3:.1f} ms (compiled work {per_call['rhs_compiled_us']:.2f} us a "
          f"call: {nfe * per_call['rhs_compiled_us'] * 1e-3:.1f} ms)")
    print(f"    Jacobians         {nje} x {per_call['jac_python_us']:.2f} us = "
          f"{jac_s * 1e3:.1f} ms (compiled work {per_call['jac_compiled_us']:.2f} us a "
          f"call: {nje * per_call['jac_compiled_us'] * 1e-3:.1f} ms)")
    print(f"    crossing into compiled code (a trivial kernel from Python) "
          f"{per_call['trivial_python_us']:.2f} us a call: "
          f"{(nfe + nje) * per_call['trivial_python_us'] * 1e-3:.1f} ms")
    print(f"    LSODA itself and odeint's call glue (the rest) "
          f"{(floor - rhs_s - jac_s) * 1e3:.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())

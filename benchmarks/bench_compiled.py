"""Benchmark: the compiled engine against the fused engine and the straightforward path.

Side by side in one run, on this machine, for the targets of issue 12:

- one run of ``fei2012`` (20 time units, rtol 1e-6, atol 1e-9): sliding and adaptive,
  nominal and disturbed (hold 0.1), the ``fused`` and ``compiled`` engines and the
  straightforward python-control path (``bench_engines.straightforward``); the
  compiled engine's compile time is measured apart, in a fresh process with an
  empty numba cache, and the runs are timed after it (both engines: the best of
  ``--repeat`` runs and of as many more as fit in a second, the machine may be shared);
- ``gyroctl simulate`` of 60 time units of the literal sliding loop, whole process
  (``--no-plots``), against the straightforward path in its own process;
- a Monte Carlo of ``--mc-runs`` disturbed sliding runs on 2 processes, fused
  against compiled (the same number of runs, unless ``--mc-fused-runs``), whole
  studies on the study's own pool (the compiled one the median of three studies),
  and the compiled study again on a pool of spawned interpreters;
- the design search of ``examples/design_identifying_gains.py`` on its quick grid
  (``--search full`` for the documented one), fused against compiled, and whether
  the chosen designs agree;
- for the performance page (``--scaling``): time per run against the horizon T
  (10, 20, 50, 100, 200), against the number of hold intervals, and Monte Carlo
  throughput against the number of workers (1, 2); with each run's compiled floor
  (``floor_time``: the solver calls alone, timed the same way).

``--json FILE`` writes every number; ``scripts/make_compiled_performance.py`` turns that
file into the table and figure of ``docs/performance.rst``.

Run::

    python benchmarks/bench_compiled.py                      # the targets
    python benchmarks/bench_compiled.py --scaling --json benchmarks/compiled.json
    python benchmarks/bench_compiled.py --search full ...   # the documented 142-run search

Run it with the worktree's ``gyroctl`` first on the path (``PYTHONPATH=.``): a script's
own directory, not the current one, starts ``sys.path``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from types import SimpleNamespace

import numpy as np

import gyroctl
from gyroctl.compiled import direct_call
from gyroctl.simulation import build_closed_loop, run_closed_loop
from gyroctl.studies.runner import start_method

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_engines import scenario_for, straightforward  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CASES = ("sliding-nominal", "adaptive-nominal", "sliding-disturbed", "adaptive-disturbed")
#: Seconds each engine's single runs take at least (best of as many runs as fit).
SINGLE_MIN_TOTAL = 1.0
TARGETS = {"sliding-nominal": 15.0, "adaptive-nominal": 15.0, "sliding-disturbed": 10.0,
           "adaptive-disturbed": 10.0}


def _engine(scenario, engine):
    return scenario.with_overrides({"simulation": {"engine": engine}})


def time_run(scenario, controller, repeat=1, min_total=0.0):
    """Best wall time of building and running the loop, and the result.

    At least ``repeat`` runs, and more until they have taken ``min_total`` seconds:
    on a shared machine a short run needs more tries than a long one to meet a
    quiet moment.
    """
    best, result, total, n = np.inf, None, 0.0, 0
    while n < repeat or total < min_total:
        t0 = time.perf_counter()
        result = run_closed_loop(build_closed_loop(scenario, controller))
        elapsed = time.perf_counter() - t0
        best, total, n = min(best, elapsed), total + elapsed, n + 1
    return best, result


def floor_time(scenario, controller, repeat=1) -> float:
    """Best wall time of the compiled engine's solver calls alone: the compiled floor.

    The run's segments and parameter vectors are prepared before the clock starts;
    timed is ``odeint`` over each segment, with the compiled right-hand side and
    Jacobian, the engine's tolerances and output times, as ``_compiled_segment``
    calls it. What the engine adds per segment in Python (the parameter vector, the
    divergence verdict, the output signals, assembling the result) is left out;
    the crossings from Fortran into the compiled kernels stay in.
    """
    from scipy.integrate import odeint

    loop = build_closed_loop(scenario, controller)
    run_closed_loop(loop)  # warm; a sound run
    sim, c = scenario.simulation, loop.compiled
    grid = np.linspace(0.0, loop.t_final, sim.n_points)
    segments = [(np.concatenate([[a], grid[(grid > a) & (grid < b)], [b]]),
                 loop.compiled_parameters(k)) for a, b, k in loop.segments(grid)]
    hmax = sim.max_step if np.isfinite(sim.max_step) else 0.0
    best = np.inf
    for _ in range(repeat):
        status = np.array([0.0, 0.0, 0.0, float(sim.max_evaluations)])
        x = loop.x0
        t0 = time.perf_counter()
        for T_seg, p in segments:
            x = odeint(c.rhs, x, T_seg, args=(p, status), Dfun=c.jacobian, rtol=sim.rtol,
                       atol=sim.atol, hmax=hmax, mxstep=10**8, tcrit=T_seg[-1:])[-1]
        best = min(best, time.perf_counter() - t0)
    return best


def compile_time() -> dict:
    """Seconds to compile the kernels of every built-in law in a fresh process."""
    code = ("import time, gyroctl\n"
            "s = gyroctl.load_scenario('fei2012').with_overrides("
            "{'simulation': {'engine': 'compiled'}})\n"
            "out = {}\n"
            "for law in ('adaptive', 'sliding', 'composite'):\n"
            "    t0 = time.perf_counter(); gyroctl.simulate(s, law, t_final=0.01)\n"
            "    out[law] = time.perf_counter() - t0\n"
            "print(repr(out))\n")
    result = {}
    with tempfile.TemporaryDirectory() as cache:
        for label in ("first process (empty cache)", "second process (cached)"):
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            out = subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                 capture_output=True, text=True).stdout
            result[label] = eval(out.strip().splitlines()[-1])  # a dict literal we printed
    return result


def single_runs(t_final: float, repeat: int, with_straightforward: bool) -> dict:
    out = {}
    for case in CASES:
        controller = case.split("-")[0]
        s = scenario_for(case, 0.1, t_final)
        fused_t, fused = time_run(_engine(s, "fused"), controller, repeat, SINGLE_MIN_TOTAL)
        time_run(_engine(s, "compiled"), controller)  # warm (loads the cached kernels)
        comp_t, comp = time_run(_engine(s, "compiled"), controller, repeat, SINGLE_MIN_TOTAL)
        row = {"fused_s": fused_t, "compiled_s": comp_t, "ratio": fused_t / comp_t,
               "target": TARGETS[case],
               "dX": float(np.max(np.abs(comp.X[-1] - fused.X[-1])) / np.max(np.abs(fused.X))),
               "omega_z_hat": [float(fused.estimates["omega_z"][-1]),
                               float(comp.estimates["omega_z"][-1])]}
        if with_straightforward:
            t0 = time.perf_counter()
            straightforward(s, controller)
            row["straightforward_s"] = time.perf_counter() - t0
        out[case] = row
        print(f"{case:20s} fused {fused_t:8.3f} s  compiled {comp_t:8.4f} s  "
              f"ratio {row['ratio']:5.1f} (target {row['target']:g})"
              + (f"  straightforward {row['straightforward_s']:8.2f} s "
                 f"({row['straightforward_s'] / comp_t:.0f}x)" if with_straightforward else "")
              + f"  dX {row['dX']:.1e}", flush=True)
    return out


_STRAIGHT_60 = """
import sys
sys.path.insert(0, {bench!r})
from bench_engines import scenario_for, straightforward
straightforward(scenario_for("sliding-disturbed", 0.1, 60.0).with_overrides(
    {{"disturbance": {{"matched_std": 1.0}}}}), "sliding")
"""


def whole_process(t_final: float = 60.0) -> dict:
    """``gyroctl simulate`` of the literal sliding loop, whole process, against the
    straightforward path in its own process (the preset as shipped, disturbed)."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for engine in ("compiled", "fused"):
            cfg = Path(tmp) / f"{engine}.toml"
            cfg.write_text(f'[simulation]\nengine = "{engine}"\n', encoding="utf-8")
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "gyroctl", "simulate", "--preset", "fei2012",
                            "--config", str(cfg), "--controller", "sliding", "--t-final",
                            str(t_final), "--no-plots", "--force", "--out",
                            str(Path(tmp) / engine)], check=True, capture_output=True)
            out[f"gyroctl_{engine}_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", _STRAIGHT_60.format(
            bench=str(Path(__file__).resolve().parent))], check=True, capture_output=True)
        out["straightforward_s"] = time.perf_counter() - t0
    out["ratio"] = out["straightforward_s"] / out["gyroctl_compiled_s"]
    out["target"] = 8.0
    print(f"\ngyroctl simulate sliding {t_final:g} units (whole process): compiled "
          f"{out['gyroctl_compiled_s']:.2f} s, fused {out['gyroctl_fused_s']:.2f} s, "
          f"straightforward {out['straightforward_s']:.2f} s; straightforward / compiled "
          f"{out['ratio']:.1f} (target 8)", flush=True)
    return out


def monte_carlo_rate(engine: str, n_runs: int, workers: int, controller: str = "sliding",
                     t_final: float = 20.0, start: str | None = None) -> float:
    """Runs per second of a Monte Carlo of disturbed runs on ``workers`` processes.

    The whole study, its pool's start-up and shut-down included. By default the
    study's own pool (``max_workers=workers``: what ``gyroctl monte-carlo --workers``
    runs, started as ``runner.start_method()`` says); ``start="spawn"`` times a
    pool of freshly spawned interpreters instead (what a parent with threads gets).
    """
    s = _engine(scenario_for(f"{controller}-disturbed", 0.1, t_final), engine)
    options = dict(uncertainty=False, disturbance=True)
    t0 = time.perf_counter()
    if start is None:
        gyroctl.monte_carlo(s, [controller], n_runs, max_workers=workers, **options)
    else:
        with ProcessPoolExecutor(workers, mp_context=get_context(start)) as pool:
            gyroctl.monte_carlo(s, [controller], n_runs, executor=pool, **options)
    return n_runs / (time.perf_counter() - t0)


def design_search(full: bool) -> dict:
    from gyroctl.studies.designsearch import evaluate, pick, search_candidates, search_grids

    grid = search_candidates(search_grids(not full, ("adaptive", "sliding")),
                             ("adaptive", "sliding"))
    out = {}
    for engine in ("compiled", "fused"):
        t0 = time.perf_counter()
        chosen = {}
        for preset in ("fei2012", "benchmark"):
            for law, candidates in grid.items():
                evs = [evaluate(preset, c, t_final=100.0, engine=engine) for c in candidates]
                best = pick(evs)
                chosen[f"{preset}/{law}"] = None if best is None else best.candidate.label
        out[engine] = {"seconds": time.perf_counter() - t0, "chosen": chosen,
                       "runs": 2 * sum(len(c) for c in grid.values())}
    out["ratio"] = out["fused"]["seconds"] / out["compiled"]["seconds"]
    out["same_designs"] = out["fused"]["chosen"] == out["compiled"]["chosen"]
    out["target"] = 10.0
    print(f"\ndesign search ({'documented' if full else 'quick'} grid, "
          f"{out['compiled']['runs']} runs of 100 units): fused {out['fused']['seconds']:.1f} s,"
          f" compiled {out['compiled']['seconds']:.1f} s, ratio {out['ratio']:.1f} (target 10);"
          f" same chosen designs: {out['same_designs']}", flush=True)
    return out


def scaling(repeat: int) -> dict:
    out = {"horizon": {}, "holds": {}, "workers": {}}
    case = "sliding-nominal"
    for T in (10.0, 20.0, 50.0, 100.0, 200.0):
        s = scenario_for(case, 0.1, T)
        row = {"compiled_s": time_run(_engine(s, "compiled"), "sliding", repeat)[0],
               "floor_s": floor_time(_engine(s, "compiled"), "sliding", repeat)}
        if T <= 50.0:  # the fused engine's longer runs would take minutes
            row["fused_s"] = time_run(_engine(s, "fused"), "sliding")[0]
        out["horizon"][f"{T:g}"] = row
        print(f"T = {T:5g}: " + ", ".join(f"{k} {v:.3f}" for k, v in row.items()), flush=True)
    for hold in (2.0, 1.0, 0.5, 0.2, 0.1, 0.05):
        s = scenario_for("sliding-disturbed", hold, 20.0)
        n = int(round(20.0 / hold))
        row = {"compiled_s": time_run(_engine(s, "compiled"), "sliding", repeat)[0],
               "floor_s": floor_time(_engine(s, "compiled"), "sliding", repeat),
               "fused_s": time_run(_engine(s, "fused"), "sliding")[0]}
        out["holds"][str(n)] = row
        print(f"{n:4d} hold intervals: " + ", ".join(f"{k} {v:.3f}" for k, v in row.items()),
              flush=True)
    for workers in (1, 2):
        row = {"compiled_runs_per_s": monte_carlo_rate("compiled", 16, workers),
               "fused_runs_per_s": monte_carlo_rate("fused", 4 * workers, workers)}
        out["workers"][str(workers)] = row
        print(f"{workers} worker(s): " + ", ".join(f"{k} {v:.3f}" for k, v in row.items()),
              flush=True)
    return out


def profile(case: str = "sliding-nominal", t_final: float = 20.0) -> dict:
    """Where a compiled run's time goes: kernel calls from odeint, and the rest."""
    import timeit

    from scipy.integrate import odeint

    controller = case.split("-")[0]
    s = _engine(scenario_for(case, 0.1, t_final), "compiled")
    loop = build_closed_loop(s, controller)
    run_closed_loop(loop)  # warm
    c, p = loop.compiled, loop.compiled_parameters(None)
    status = np.array([0.0, 0.0, 0.0, 1e12])
    T = np.linspace(0.0, t_final, s.simulation.n_points)
    # The compiled versions themselves, as the engine hands them to odeint.
    c = SimpleNamespace(**{name: direct_call(getattr(c, name), loop.x0, 0.0, p, status)
                           for name in ("rhs", "jacobian")})
    t0 = time.perf_counter()
    _, info = odeint(c.rhs, loop.x0, T, args=(p, status), Dfun=c.jacobian,
                     rtol=s.simulation.rtol, atol=s.simulation.atol,
                     hmax=s.simulation.max_step, mxstep=10**8, full_output=True)
    total = time.perf_counter() - t0
    q, n = loop.x0.copy(), 20000
    rhs_us = timeit.timeit(lambda: c.rhs(q, 0.0, p, status), number=n) / n * 1e6
    jac_us = timeit.timeit(lambda: c.jacobian(q, 0.0, p, status), number=n) / n * 1e6
    nfe, nje = int(info["nfe"][-1]), int(info["nje"][-1])
    out = {"case": case, "odeint_s": total, "rhs_calls": nfe, "rhs_us": rhs_us,
           "jac_calls": nje, "jac_us": jac_us,
           "rhs_s": nfe * rhs_us * 1e-6, "jac_s": nje * jac_us * 1e-6}
    out["solver_and_glue_s"] = total - out["rhs_s"] - out["jac_s"]
    print(f"\nprofile, {case} {t_final:g} units, compiled, odeint alone {total:.3f} s: "
          f"{nfe} right-hand sides x {rhs_us:.2f} us = {out['rhs_s']:.3f} s, {nje} "
          f"Jacobians x {jac_us:.2f} us = {out['jac_s']:.3f} s, LSODA and the "
          f"Fortran-to-Python calls {out['solver_and_glue_s']:.3f} s", flush=True)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--t-final", type=float, default=20.0)
    p.add_argument("--repeat", type=int, default=3, help="runs timed (best of)")
    p.add_argument("--no-straightforward", action="store_true")
    p.add_argument("--mc-runs", type=int, default=64)
    p.add_argument("--mc-fused-runs", type=int, default=None,
                   help="the fused engine's Monte Carlo runs (default: --mc-runs)")
    p.add_argument("--search", choices=["quick", "full", "none"], default="quick")
    p.add_argument("--skip", action="append", default=[],
                   choices=["compile", "single", "process", "mc"])
    p.add_argument("--scaling", action="store_true", help="also the performance-page data")
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    report = {"cpus": os.cpu_count(), "numba": gyroctl.kernels.HAVE_NUMBA, "load": {}}

    def section(name, measure):
        # Each section's numbers are written as soon as they are measured, with the
        # machine's load average around it (a shared machine's other work shows there).
        before = os.getloadavg()[0]
        report[name] = measure()
        report["load"][name] = [before, os.getloadavg()[0]]
        if args.json:
            args.json.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")

    def mc():
        # The compiled study lasts seconds, so a moment of the shared machine's other
        # work moves it by 10 %: the median of three studies. The fused one lasts a
        # minute and a half and averages that out in one.
        n_fused = args.mc_fused_runs or args.mc_runs
        fused = monte_carlo_rate("fused", n_fused, 2)
        studies = [monte_carlo_rate("compiled", args.mc_runs, 2) for _ in range(3)]
        comp = float(np.median(studies))
        spawned = monte_carlo_rate("compiled", args.mc_runs, 2, start="spawn")
        print(f"\nMonte Carlo, sliding disturbed, 2 processes ({start_method()} pool): fused "
              f"{fused:.3f} runs/s ({n_fused} runs), compiled {comp:.3f} runs/s "
              f"({args.mc_runs} runs; median of " + ", ".join(f"{r:.3f}" for r in studies)
              + f"), ratio {comp / fused:.1f} (target 15); compiled on a spawned pool "
              f"{spawned:.3f} runs/s, ratio {spawned / fused:.1f}", flush=True)
        return {"fused_runs_per_s": fused, "compiled_runs_per_s": comp, "ratio": comp / fused,
                "target": 15.0, "compiled_runs": args.mc_runs, "fused_runs": n_fused,
                "compiled_studies_runs_per_s": studies, "start_method": start_method(),
                "compiled_spawn_runs_per_s": spawned, "spawn_ratio": spawned / fused}

    if "compile" not in args.skip:
        section("compile_s", compile_time)
        print("compile time (s):", report["compile_s"], flush=True)
    if "single" not in args.skip:
        section("single", lambda: single_runs(args.t_final, args.repeat,
                                              not args.no_straightforward))
    if "mc" not in args.skip:
        section("monte_carlo", mc)
    section("profile", lambda: [profile("sliding-nominal", args.t_final),
                                profile("adaptive-nominal", args.t_final)])
    if args.search != "none":
        section("design_search", lambda: design_search(args.search == "full"))
    if args.scaling:
        section("scaling", lambda: scaling(args.repeat))
    if "process" not in args.skip:  # last: the straightforward path's minutes
        section("process", whole_process)
    return 0


if __name__ == "__main__":
    sys.exit(main())

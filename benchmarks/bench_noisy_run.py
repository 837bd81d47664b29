"""Benchmark: the cost of a long noisy run per unit of simulated time, side by side.

Today's ``gyroctl allan`` path: the paper's held disturbance (unit variance, hold 0.1: a
solver restart at every hold), its default engine (``compiled``, LSODA through odeint),
one output every 0.1 time units. The exact path of issue 22:
the thermomechanical force at 300 K stepped exactly (Van Loan) in the sampled engine's
compiled loop under the physical conditions (gyroctl.allan.physical_overrides), the same
output grid: by the tables walk (run_sampled), by the streamed chunk loop alone
(stream_sampled, gyroctl allan's path), and streamed with gyroctl allan's recorder (the
rate record, the floor's information and the least-squares baseline). Both on
``benchmark-identify``, nominal plant, each law; the compiled loop timed after its
compilation (a warm-up run).

Wall and CPU time are both reported: on a shared machine the CPU time of the process
(``time.process_time``, one thread) is the robust measure of the cost. The default
``--ts`` is ``gyroctl allan``'s physical default (0.0015, 667 kHz).
``--commands`` also times the whole commands of issue 22's budgets in fresh processes
(default settings: two workers on two cores): ``gyroctl allan --quick`` (tau = 1 s) and
``gyroctl datasheet --quick`` (targets <= 1 min), ``gyroctl allan`` (tau = 100 s, 401400
time units, three laws, <= 5 min) and ``gyroctl datasheet`` (<= 10 min), each on
``--preset`` (``--only NAME ...`` picks some, ``--no-runs`` skips the per-unit runs);
``--json FILE`` writes every number.

Run::

    python benchmarks/bench_noisy_run.py [--laws adaptive] [--t-final 500] [--ts 0.0015]
    python benchmarks/bench_noisy_run.py --laws adaptive sliding --commands --json noisy.json
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # this checkout's gyroctl

import gyroctl  # noqa: E402
from gyroctl.allan import physical_overrides  # noqa: E402
from gyroctl.simulation import simulate  # noqa: E402


def _cases(preset: str, T: float, Ts: float) -> dict:
    base = gyroctl.load_scenario(preset)
    grid = {"t_final": T, "n_points": round(T / 0.1) + 1, "k0_scale": 1.0}
    today = base.with_overrides({"uncertainty": {"enabled": False},
                                 "disturbance": {"matched_std": 1.0, "hold": 0.1},
                                 "simulation": {**grid, "engine": "compiled"}})
    # the record every `every` samples (as gyroctl allan's): output times on samples, so
    # every step is one Ts (a grid off the samples would split steps into many lengths)
    every = max(1, round(0.1 / Ts))
    n_out = max(1, round(T / (every * Ts)))
    exact = base.with_overrides(physical_overrides(base, sample_time=Ts)).with_overrides({
        "simulation": {"t_final": n_out * every * Ts, "n_points": n_out + 1, "k0_scale": 1.0,
                       "engine": "compiled", "max_evaluations": 10**12}})
    return {"today (held, restarts)": today, "exact sampled (300 K)": exact,
            "streamed (allan's path)": (exact, every, False),
            "streamed + Allan recorder": (exact, every, True)}


def _streamed(scenario, law: str, every: int, record: bool) -> float:
    """The streamed run (with ``record``: reduced by gyroctl allan's recorder, the rate
    record, floor and least-squares baseline); returns the walk's own wall time."""
    from gyroctl.allan import AllanRecorder, ls_block
    from gyroctl.plant import INPUT_NAMES
    from gyroctl.sampled import stream_sampled
    from gyroctl.simulation import build_closed_loop
    from gyroctl.thermal import thermal_force

    loop = build_closed_loop(scenario, law)
    if not record:
        return stream_sampled(loop, every, lambda *chunk: None)
    T = scenario.simulation.t_final
    rec = AllanRecorder(0.1 * T, scenario.plant.w0, loop.truth.omega_z,
                        thermal_force(scenario, loop.truth).psd, ls_block(0.9 * T))
    names = tuple(loop.compiled.signal_names)
    iu, iw = [names.index(n) for n in INPUT_NAMES], names.index("omega_z_hat")
    return stream_sampled(loop, every, lambda t, X, z, y: rec.consume(t, X, y[:, iu],
                                                                      y[:, iw]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="benchmark-identify")
    ap.add_argument("--laws", nargs="+", default=["adaptive"])
    ap.add_argument("--t-final", type=float, default=500.0)
    ap.add_argument("--ts", type=float, default=0.0015)  # 0.01 diverges (adaptive, k0 = 1)
    ap.add_argument("--commands", action="store_true",
                    help="also time gyroctl allan --quick and gyroctl allan (fresh processes)")
    ap.add_argument("--only", nargs="+", metavar="COMMAND",
                    help="with --commands: only these (e.g. 'allan --quick')")
    ap.add_argument("--no-runs", action="store_true", help="skip the per-unit runs")
    ap.add_argument("--json", metavar="FILE", help="write the numbers as JSON")
    args = ap.parse_args(argv)
    cases = _cases(args.preset, args.t_final, args.ts)
    report = {"preset": args.preset, "t_final": args.t_final, "ts": args.ts,
              "load_average": os.getloadavg()[0], "per_unit_s": {}, "ratio": {},
              "commands": {}}
    for law in [] if args.no_runs else args.laws:
        simulate(cases["exact sampled (300 K)"].with_overrides(
            {"simulation": {"t_final": 1.0, "n_points": 11}}), law)  # compile once
        _streamed(cases["exact sampled (300 K)"].with_overrides(  # and the streamed walk
            {"simulation": {"t_final": 300 * args.ts}}), law, 1, False)
        per_unit, cpu_unit = {}, {}
        for name, case in cases.items():
            start, cpu = time.perf_counter(), time.process_time()
            if isinstance(case, tuple):
                walk = _streamed(case[0], law, case[1], case[2])
                T = case[0].simulation.t_final
                if not case[2]:
                    report.setdefault("walk_per_unit_s", {})[law] = walk / T
                    report.setdefault("walk_per_sample_s", {})[law] = walk / T * args.ts
                    print(f"{law:10s} {'  the walk alone':26s} {walk / T * 1e3:9.3f} ms per "
                          f"time unit ({walk / T * args.ts * 1e9:.0f} ns per sample)")
            else:
                simulate(case, law)
                T = case.simulation.t_final
            per_unit[name] = (time.perf_counter() - start) / T
            cpu_unit[name] = (time.process_time() - cpu) / T
            print(f"{law:10s} {name:26s} {per_unit[name] * 1e3:9.3f} ms per time unit "
                  f"(CPU {cpu_unit[name] * 1e3:.3f} ms)")
        a, b, c, d = per_unit.values()
        ca, cb, cc, cd = cpu_unit.values()
        print(f"{law:10s} ratio {a / b:.1f}x (tables), {a / c:.1f}x (streamed), {a / d:.1f}x "
              f"(streamed + recorder); CPU time {ca / cb:.1f}x, {ca / cc:.1f}x, {ca / cd:.1f}x "
              "(target 15x)")
        report["per_unit_s"][law] = per_unit
        report.setdefault("cpu_per_unit_s", {})[law] = cpu_unit
        report["ratio"][law] = {"tables": a / b, "streamed": a / c, "recorded": a / d,
                                "cpu_tables": ca / cb, "cpu_streamed": ca / cc,
                                "cpu_recorded": ca / cd}
    if args.commands:
        for name, cmd, extra, target in (("allan --quick", "allan", ["--quick"], 60.0),
                                         ("datasheet --quick", "datasheet", ["--quick"], 60.0),
                                         ("allan", "allan", [], 300.0),
                                         ("datasheet", "datasheet", [], 600.0)):
            if args.only and name not in args.only:
                continue
            with tempfile.TemporaryDirectory() as out:
                argv_ = [sys.executable, "-m", "gyroctl", cmd, "--preset", args.preset,
                         *extra, "--out", out]
                start = time.perf_counter()
                before = resource.getrusage(resource.RUSAGE_CHILDREN)
                done = subprocess.run(argv_, capture_output=True, text=True,
                                      env={**os.environ, "PYTHONPATH": str(
                                          Path(__file__).resolve().parent.parent)})
                seconds = time.perf_counter() - start
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
                table = json.loads((Path(out) / f"{cmd}.json").read_text()) \
                    if done.returncode == 0 else None
            report["commands"][name] = {"seconds": seconds, "cpu_s": cpu, "target_s": target,
                                        "returncode": done.returncode,
                                        "load_average": os.getloadavg(), cmd: table}
            print(f"gyroctl {name:18s} {seconds:8.1f} s wall, {cpu:8.1f} s CPU (target "
                  f"{target:g} s), exit {done.returncode}, load {os.getloadavg()[0]:.1f}")
            sys.stdout.write(done.stdout)
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2, default=str) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark: what a user gets with the default settings (issue 21), side by side.

Every gyroctl run here uses the defaults (no engine override: ``compiled``, from a warm
numba cache; compilation is measured apart, per law, in a fresh process with an empty
cache). "Today's default" is the same command with ``[simulation] engine = "fused"``,
the default before issue 21. Printed, with the targets of issue 21:

- fused: the ``fused`` engine's CPU seconds per solver step that ``work_estimate``
  counts, per law, on both presets (20 time units, as shipped), after a warm-up call:
  the calibration of ``gyroctl.warmup.FUSED_SECONDS_PER_STEP``;
- first: the README's first command (``design-check`` then ``simulate --controller
  both``, default policy) on an empty numba cache, whole commands (target 9 s);
- compile: the first compiled run of each built-in law in a fresh interpreter with an
  empty ``NUMBA_CACHE_DIR`` (CPU and wall seconds; target 3 s each);
- ``gyroctl simulate`` of 60 time units of the literal ``fei2012`` sliding loop, whole
  process (``--no-plots``), against the straightforward python-control path in its
  own process (target 25x); nominal (the issue's table) and as shipped (disturbed);
- the same in one process after a warm-up call (target 80x);
- ``gyroctl monte-carlo --preset fei2012 --runs 32 --workers 2``, the whole command,
  against today's default (target 10x);
- the 142-run design search of ``examples/design_identifying_gains.py`` (documented
  grid) against today's default (target 15x), and whether the chosen designs agree.

Every run's final Omega_z estimate is compared with the straightforward path's (1e-3
relative). Run with the worktree first on the path::

    PYTHONPATH=. python benchmarks/bench_defaults.py [--json FILE] [--skip-search]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

TARGETS = {"compile_s": 3.0, "whole_process": 25.0, "in_process": 80.0,
           "monte_carlo": 10.0, "design_search": 15.0}

_COMPILE = """
import json, time, gyroctl
s = gyroctl.load_scenario('fei2012')
out = {}
for law in ('adaptive', 'sliding', 'composite'):
    w, c = time.perf_counter(), time.process_time()
    r = gyroctl.simulate(s, law, t_final=0.01)
    out[law] = {'wall_s': time.perf_counter() - w, 'cpu_s': time.process_time() - c,
                'engine': r.engine}
print(json.dumps(out))
"""

_STRAIGHT = """
import json, sys, time
sys.path.insert(0, {here!r})
from bench_engines import scenario_for, straightforward
s = scenario_for({case!r}, 0.1, 60.0)
{extra}
t0 = time.perf_counter()
final, _ = straightforward(s, "sliding")
seconds = time.perf_counter() - t0
import gyroctl
omega = gyroctl.estimates_from_gain(final[4:12].reshape(2, 4), s.reference)["omega_z"]
print(json.dumps({{"seconds": seconds, "omega_z": float(omega)}}))
"""


_FUSED = """
import json, time, gyroctl
from gyroctl.simulation import work_estimate
out = {}
for preset in ('fei2012', 'benchmark'):
    s = gyroctl.load_scenario(preset).with_overrides({'simulation': {'engine': 'fused'}})
    gyroctl.simulate(s, 'adaptive', t_final=0.5)  # imports and first-call costs
    for law in ('adaptive', 'sliding', 'composite'):
        steps, _ = work_estimate(s)
        c = time.process_time()
        gyroctl.simulate(s, law)
        out[preset + '/' + law] = {'steps': steps, 'cpu_s': time.process_time() - c}
print(json.dumps(out))
"""


def _json_of(argv, env=None) -> dict:
    out = subprocess.run(argv, check=True, capture_output=True, text=True, env=env).stdout
    return json.loads(out.strip().splitlines()[-1])


def compile_cost() -> dict:
    """Per law: the first compiled run in a fresh process on an empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, GYROCTL_COMPILE="wait")
        out = _json_of([sys.executable, "-c", _COMPILE], env)
    for law, row in out.items():
        print(f"compile {law:10s} cpu {row['cpu_s']:6.2f} s  wall {row['wall_s']:6.2f} s  "
              f"(target {TARGETS['compile_s']:g} s)", flush=True)
    return out


def fused_cost() -> dict:
    """Per law and preset: the fused engine's CPU seconds per estimated solver step."""
    from gyroctl import warmup

    out = _json_of([sys.executable, "-c", _FUSED])
    for key, row in out.items():
        law = key.split("/")[1]
        row["ms_per_step"] = 1e3 * row["cpu_s"] / row["steps"]
        print(f"fused {key:20s} {row['cpu_s']:6.2f} s CPU for {row['steps']:.0f} steps: "
              f"{row['ms_per_step']:5.2f} ms a step (warmup uses "
              f"{1e3 * warmup.FUSED_SECONDS_PER_STEP[law]:g})", flush=True)
    return out


def first_command() -> dict:
    """The README's first command (pip excluded) on an empty numba cache."""
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "cache"))
        env.pop("GYROCTL_COMPILE", None)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "gyroctl", "design-check"], check=True,
                       capture_output=True, env=env)
        done = subprocess.run([sys.executable, "-m", "gyroctl", "simulate", "--controller",
                               "both", "--out", str(Path(tmp) / "out"), "--force"],
                              check=True, capture_output=True, text=True, env=env)
        seconds = time.perf_counter() - t0
        engines = {law: json.loads((Path(tmp) / "out" / f"{law}_summary.json").read_text()
                                   )["engine"] for law in ("adaptive", "sliding")}
    notes = [line for line in done.stderr.splitlines() if "note" in line]
    print(f"first command  {seconds:6.2f} s (target 9 s); engines {engines}; "
          f"{len(notes)} note(s)", flush=True)
    return {"seconds": seconds, "engines": engines, "notes": notes}


def _gyroctl(args, tmp, engine=None, env=None) -> float:
    argv = [sys.executable, "-m", "gyroctl", *args]
    if engine is not None:
        cfg = Path(tmp) / f"{engine}.toml"
        cfg.write_text(f'[simulation]\nengine = "{engine}"\n', encoding="utf-8")
        argv[4:4] = ["--config", str(cfg)]
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, capture_output=True,
                   env=None if env is None else {**os.environ, **env})
    return time.perf_counter() - t0


def _summary_omega(out_dir: Path) -> float:
    data = json.loads((out_dir / "sliding_summary.json").read_text())
    return float(data["final_estimates"]["nondimensional"]["omega_z"]), data["engine"]


def whole_process() -> dict:
    """``gyroctl simulate`` 60 units of sliding, whole process, against the straightforward
    path in its own process; nominal and as shipped."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        # The straightforward path's scenarios (bench_engines.scenario_for): the nominal
        # plant, undisturbed or under the paper's held disturbance (hold 0.1).
        nominal = Path(tmp) / "nominal.toml"
        nominal.write_text("[disturbance]\nmatched_std = 0.0\nunmatched_std = 0.0\n"
                           "[uncertainty]\nenabled = false\n", encoding="utf-8")
        disturbed = Path(tmp) / "disturbed.toml"
        disturbed.write_text("[disturbance]\nmatched_std = 1.0\n"
                             "hold = 0.1\n[uncertainty]\nenabled = false\n", encoding="utf-8")
        for case, extra, config in (
                ("sliding-nominal", "", ["--config", str(nominal)]),
                ("sliding-disturbed",
                 "s = s.with_overrides({'disturbance': {'matched_std': 1.0}})",
                 ["--config", str(disturbed)])):
            d = Path(tmp) / case
            args = ["simulate", "--preset", "fei2012", *config, "--controller", "sliding",
                    "--t-final", "60", "--no-plots", "--force", "--out", str(d)]
            _gyroctl(args, tmp, env={"GYROCTL_COMPILE": "wait"})  # the cache warm after it
            seconds = min(_gyroctl(args, tmp) for _ in range(2))
            omega, engine = _summary_omega(d)
            straight = _json_of([sys.executable, "-c", _STRAIGHT.format(
                here=str(HERE), case=case, extra=extra)])
            row = {"gyroctl_s": seconds, "engine": engine,
                   "straightforward_s": straight["seconds"],
                   "ratio": straight["seconds"] / seconds,
                   "omega_z": [omega, straight["omega_z"]],
                   "agree": abs(omega - straight["omega_z"]) <= 1e-3 * max(
                       abs(straight["omega_z"]), 1e-300)}
            out[case] = row
            print(f"whole process {case:18s} gyroctl {seconds:6.2f} s ({engine}), "
                  f"straightforward {straight['seconds']:6.2f} s: {row['ratio']:5.1f}x "
                  f"(target {TARGETS['whole_process']:g}); omega_z agree {row['agree']}",
                  flush=True)
    return out


def in_process() -> dict:
    """The same runs in one process after a warm-up call."""
    from bench_engines import scenario_for, straightforward

    import gyroctl

    out = {}
    for case in ("sliding-nominal", "sliding-disturbed"):
        s = scenario_for(case, 0.1, 60.0)
        if case.endswith("disturbed"):
            s = s.with_overrides({"disturbance": {"matched_std": 1.0}})
        s = s.with_overrides({"simulation": {"engine": gyroctl.load_scenario(
            "fei2012").simulation.engine}})  # the preset's default engine
        gyroctl.simulate(s, "sliding", t_final=0.5)  # warm-up
        best, r = float("inf"), None
        for _ in range(3):
            t0 = time.perf_counter()
            r = gyroctl.simulate(s, "sliding")
            best = min(best, time.perf_counter() - t0)
        t0 = time.perf_counter()
        final, _ = straightforward(s, "sliding")
        straight = time.perf_counter() - t0
        a = float(r.estimates["omega_z"][-1])
        b = float(gyroctl.estimates_from_gain(final[4:12].reshape(2, 4),
                                              s.reference)["omega_z"])
        row = {"gyroctl_s": best, "engine": r.engine, "straightforward_s": straight,
               "ratio": straight / best, "omega_z": [a, b],
               "agree": abs(a - b) <= 1e-3 * abs(b)}
        out[case] = row
        print(f"in process    {case:18s} gyroctl {best:6.3f} s ({r.engine}), "
              f"straightforward {straight:6.2f} s: {row['ratio']:5.1f}x "
              f"(target {TARGETS['in_process']:g}); omega_z agree {row['agree']}", flush=True)
    return out


def monte_carlo() -> dict:
    """``gyroctl monte-carlo --preset fei2012 --runs 32 --workers 2``, the whole command."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        # Compilation is reported apart: a first command fills this tree's numba cache
        # (GYROCTL_COMPILE=wait: compiled in it, not left to a background compile that
        # starts as it ends and would still be running, on a CPU, in the next command).
        _gyroctl(["monte-carlo", "--preset", "fei2012", "--runs", "1", "--workers", "1",
                  "--t-final", "1", "--out", str(Path(tmp) / "warm")], tmp,
                 env={"GYROCTL_COMPILE": "wait"})
        for label, engine in (("default", None), ("today (fused)", "fused")):
            args = ["monte-carlo", "--preset", "fei2012", "--runs", "32", "--workers", "2",
                    "--out", str(Path(tmp) / label.split()[0])]
            out[label] = _gyroctl(args, tmp, engine)
            print(f"monte-carlo {label:14s} {out[label]:7.1f} s", flush=True)
    out["ratio"] = out["today (fused)"] / out["default"]
    print(f"monte-carlo: {out['ratio']:.1f}x (target {TARGETS['monte_carlo']:g})", flush=True)
    return out


def design_search() -> dict:
    """The documented 142-run search, default against today's default."""
    from gyroctl.studies.designsearch import evaluate, pick, search_candidates, search_grids

    laws = ("adaptive", "sliding")
    grid = search_candidates(search_grids(False, laws), laws)
    out = {}
    for label, engine in (("default", None), ("today (fused)", "fused")):
        t0 = time.perf_counter()
        chosen = {}
        for preset in ("fei2012", "benchmark"):
            for law, candidates in grid.items():
                evs = [evaluate(preset, c, t_final=100.0, engine=engine) for c in candidates]
                best = pick(evs)
                chosen[f"{preset}/{law}"] = None if best is None else best.candidate.label
        out[label] = {"seconds": time.perf_counter() - t0, "chosen": chosen,
                      "runs": 2 * sum(len(c) for c in grid.values())}
        print(f"design search {label:14s} {out[label]['seconds']:7.1f} s "
              f"({out[label]['runs']} runs)", flush=True)
    out["ratio"] = out["today (fused)"]["seconds"] / out["default"]["seconds"]
    out["same_designs"] = out["default"]["chosen"] == out["today (fused)"]["chosen"]
    print(f"design search: {out['ratio']:.1f}x (target {TARGETS['design_search']:g}); same "
          f"designs {out['same_designs']}", flush=True)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", type=Path, help="write every number to this file")
    p.add_argument("--skip-search", action="store_true", help="leave out the design search")
    p.add_argument("--only", choices=("fused", "first", "compile", "whole", "inprocess",
                                      "mc", "search"),
                   action="append", help="run only these sections")
    args = p.parse_args(argv)
    sections = {"fused": fused_cost, "first": first_command, "compile": compile_cost,
                "whole": whole_process, "inprocess": in_process,
                "mc": monte_carlo, "search": design_search}
    chosen = args.only or [k for k in sections if not (k == "search" and args.skip_search)]
    report = {"cpus": os.cpu_count(), "load_before": os.getloadavg(), "targets": TARGETS}
    for name in chosen:
        report[name] = sections[name]()
    report["load_after"] = os.getloadavg()
    if args.json:
        args.json.write_text(json.dumps(report, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

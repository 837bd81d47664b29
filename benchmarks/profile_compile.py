"""Profile: where the compiled engine's first run goes on an empty numba cache.

For each built-in law, a fresh interpreter with its own empty ``NUMBA_CACHE_DIR``
(a new temporary directory) and ``GYROCTL_COMPILE=wait`` (compile whatever the work)
imports numba and gyroctl, builds the law's loop on ``fused`` (``setup``: python-control's
import and the law's design, one-time costs that are not compilation), then times

- the first compiled run (``build_closed_loop`` + ``run_closed_loop`` of ``fei2012``,
  nominal, ``--t-final`` units): numba compiles the law's right-hand side, Jacobian
  and signals kernels in it;
- a second run in the same process (warm: the compiled code in memory).

Inside the first run numba's event API (:mod:`numba.core.event`) splits the time:
every ``numba:run_pass`` event is a compiler pass of one function, nested when
typing one function compiles another; each pass is charged its own time only
(``exclusive``: minus the passes nested in it and minus the LLVM time inside it),
and every ``numba:llvm_lock`` event (numba holds the LLVM lock around each call
into LLVM: parsing, optimising, code generation, linking) is charged to "LLVM".
The passes are grouped as

- typing: ``nopython_type_inference``, ``partial_type_inference`` and the typed
  rewrites that re-type (``InlineOverloads``, ``NopythonRewrites``, ...);
- untyped: bytecode analysis, IR building, untyped inlining (``InlineInlinables``)
  and the untyped rewrites;
- lowering: ``native_lowering``/``NativeLowering`` and the rest of the backend
  without LLVM (numba building the LLVM IR in Python);
- LLVM: the LLVM lock's time.

All of these are CPU seconds of the process (`time.process_time`): on a shared
machine its wall time measures the other processes as well.

It also counts the functions compiled (``numba:compile`` events: one per dispatcher
and signature, overloads' implementations included) and, with ``--top``, lists the
functions whose passes took the longest.

Run from the repository root::

    PYTHONPATH=. python benchmarks/profile_compile.py [--laws sliding] [--repeat 2]
    PYTHONPATH=. NUMBA_OPT=0 python benchmarks/profile_compile.py
    python benchmarks/profile_compile.py --trees /tmp/orig . --repeat 3

``--trees`` compares source trees (e.g. one from ``git archive``): the trees take
turns, law by law, so that they meet the same load on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LAWS = ("adaptive", "sliding", "composite")

TYPING = ("type_inference", "InlineOverloads", "NopythonRewrites", "PreLowerStripPhis",
          "NopythonTypeInference", "PartialTypeInference", "nopython_rewrites",
          "inline_overloads", "AnnotateTypes", "annotate_types", "IRLegalization",
          "ir_legalization", "ParforPass", "DeadCodeElimination", "dead_code_elimination")
LOWERING = ("lowering", "Lowering", "NoPythonBackend", "nopython_backend",
            "cpython_wrapper")


def _group(pass_name: str) -> str:
    if any(key in pass_name for key in LOWERING):
        return "lowering"
    if any(key in pass_name for key in TYPING):
        return "typing"
    return "untyped"


def clock() -> float:
    """CPU seconds of this process: the machine is shared, its wall time is not ours."""
    return time.process_time()


def child(law: str, t_final: float, top: int) -> dict:
    """One law's first and second run in this (fresh) process, with the split."""
    t_import = time.perf_counter()
    import numba  # noqa: F401
    from numba.core import event

    import gyroctl
    from gyroctl.simulation import build_closed_loop, run_closed_loop
    t_import = time.perf_counter() - t_import

    stack: list[list] = []  # [name, start, child time, llvm time]
    passes: dict[str, float] = defaultdict(float)
    per_function: dict[str, float] = defaultdict(float)
    llvm_function: dict[str, float] = defaultdict(float)
    llvm = [0.0, 0]
    compiled: Counter = Counter()

    class Passes(event.Listener):
        def on_start(self, ev):
            stack.append([ev.data["name"], clock(), 0.0])

        def on_end(self, ev):
            name, start, inner = stack.pop()
            elapsed = clock() - start
            own = elapsed - inner
            pass_name, _, function = name.partition(" [")
            passes[pass_name] += own
            per_function[function.rstrip("]")] += own
            if stack:
                stack[-1][2] += elapsed

    class Llvm(event.Listener):
        def on_start(self, ev):
            self.start = clock()

        def on_end(self, ev):
            elapsed = clock() - self.start
            llvm[0] += elapsed
            llvm[1] += 1
            if stack:  # not the enclosing pass's own time
                stack[-1][2] += elapsed
                llvm_function[stack[-1][0].partition(" [")[2].rstrip("]")] += elapsed

    class Compiles(event.Listener):
        def on_start(self, ev):
            d = ev.data["dispatcher"]
            compiled[getattr(d, "__qualname__", None) or getattr(
                getattr(d, "py_func", None), "__qualname__", repr(d))] += 1

        def on_end(self, ev):
            pass

    scenario = gyroctl.load_scenario("fei2012").with_overrides({
        "uncertainty": {"enabled": False},
        "simulation": {"engine": "compiled", "t_final": t_final}})
    listeners = {"numba:run_pass": Passes(), "numba:llvm_lock": Llvm(),
                 "numba:compile": Compiles()}
    for kind, listener in listeners.items():
        event.register(kind, listener)
    # The one-time costs that are not compilation, paid first: python-control's import
    # and the law's design (a loop built on ``fused``, not run).
    t_setup = time.perf_counter()
    build_closed_loop(scenario.with_overrides({"simulation": {"engine": "fused"}}), law)
    t_setup = time.perf_counter() - t_setup
    t0, c0 = time.perf_counter(), clock()
    first = run_closed_loop(build_closed_loop(scenario, law))
    t_first, c_first = time.perf_counter() - t0, clock() - c0
    for kind, listener in listeners.items():
        event.unregister(kind, listener)
    t0 = time.perf_counter()
    run_closed_loop(build_closed_loop(scenario, law))
    t_second = time.perf_counter() - t0
    groups: dict[str, float] = defaultdict(float)
    for name, seconds in passes.items():
        groups[_group(name)] += seconds
    groups["LLVM"] = llvm[0]
    accounted = sum(groups.values())
    return {"law": law, "import_s": t_import, "setup_s": t_setup, "first_s": t_first,
            "first_cpu_s": c_first,
            "second_s": t_second, "groups": dict(groups), "not_in_numba_s": c_first - accounted,
            "llvm_calls": llvm[1], "functions_compiled": sum(compiled.values()),
            "compiles": compiled.most_common(top),
            "passes": sorted(passes.items(), key=lambda kv: -kv[1])[:top],
            "per_function": sorted(per_function.items(), key=lambda kv: -kv[1])[:top],
            "llvm_function": sorted(llvm_function.items(), key=lambda kv: -kv[1])[:top],
            "final_state": [float(v[-1]) for v in first.states.values()]}


def run_child(law: str, t_final: float, top: int, env_extra: dict, tree=ROOT) -> dict:
    with tempfile.TemporaryDirectory() as cache:
        # GYROCTL_COMPILE=wait: the run compiles, whatever the work (gyroctl.warmup's
        # policy would send a short run to ``fused`` instead, compiling nothing).
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(tree),
               "GYROCTL_COMPILE": "wait", **env_extra}
        out = subprocess.run([sys.executable, __file__, "--child", law, "--t-final",
                              str(t_final), "--top", str(top)], env=env,
                             capture_output=True, text=True, cwd=ROOT)
    if out.returncode:
        raise RuntimeError(out.stderr)
    return json.loads(out.stdout.strip().splitlines()[-1])


def compare_trees(args) -> int:
    """``--trees``: the first run of every law in every tree, interleaved."""
    import statistics

    with open("/proc/loadavg") as f:
        print("load average:", f.read().strip())
    runs: dict = defaultdict(list)
    for _ in range(args.repeat):
        for law in args.laws:
            for spec in args.trees:
                tree, _, setting = spec.partition("@")
                extra = dict([setting.split("=", 1)]) if setting else {}
                r = run_child(law, args.t_final, 0, extra, Path(tree).resolve())
                runs[law, spec].append((r["first_cpu_s"], r["first_s"]))
    for law in args.laws:
        for spec in args.trees:
            cpu, wall = zip(*runs[law, spec], strict=True)
            print(f"{law:10s} {spec:40s} CPU min {min(cpu):6.2f} s median "
                  f"{statistics.median(cpu):6.2f} s   wall min {min(wall):6.2f} s median "
                  f"{statistics.median(wall):6.2f} s")
    with open("/proc/loadavg") as f:
        print("load average:", f.read().strip())
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--laws", nargs="+", default=list(LAWS))
    ap.add_argument("--t-final", type=float, default=0.5)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--top", type=int, default=8)
    ap.add_argument("--json", help="write every measurement to this file")
    ap.add_argument("--trees", nargs="+", metavar="DIR",
                    help="compare source trees (each a directory holding gyroctl; "
                         "DIR@NAME=VALUE sets an environment variable): every law in "
                         "every tree, the trees alternating, --repeat rounds; the "
                         "smallest and the median CPU and wall time")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.child, args.t_final, args.top)))
        return 0
    if args.trees:
        return compare_trees(args)
    with open("/proc/loadavg") as f:
        print("load average:", f.read().strip())
    rows = []
    for _ in range(args.repeat):
        for law in args.laws:
            r = run_child(law, args.t_final, args.top, {})
            rows.append(r)
            g = r["groups"]
            print(f"{law:10s} first run {r['first_s']:6.2f} s wall, {r['first_cpu_s']:6.2f} s CPU"
                  f" (typing {g.get('typing', 0):5.2f}"
                  f"  untyped {g.get('untyped', 0):5.2f}  lowering {g.get('lowering', 0):5.2f}"
                  f"  LLVM {g.get('LLVM', 0):5.2f}  rest {r['not_in_numba_s']:5.2f})"
                  f"  warm {r['second_s']:.3f} s  import {r['import_s']:.2f} s"
                  f"  setup {r['setup_s']:.2f} s"
                  f"  functions compiled {r['functions_compiled']}", flush=True)
            if args.top:
                print("    passes:", ", ".join(f"{n} {s:.2f}" for n, s in r["passes"]))
                print("    functions:", ", ".join(f"{n} {s:.2f}" for n, s in r["per_function"]))
                print("    LLVM by function:", ", ".join(f"{n} {s:.2f}"
                                                    for n, s in r["llvm_function"]))
                print("    compiles:", ", ".join(f"{n} x{c}" for n, c in r["compiles"]))
    with open("/proc/loadavg") as f:
        print("load average:", f.read().strip())
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

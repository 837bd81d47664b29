"""A/B check of a change to the compiled kernels: the same numbers, the same speed.

Two source trees of gyroctl (``--a`` and ``--b``, each a directory holding the
``gyroctl`` package; e.g. ``git archive HEAD gyroctl | tar -x -C /tmp/orig`` and
the worktree), each in its own interpreters with its own warm numba cache:

- numbers: the final state of a 20-unit compiled run of every built-in law on
  both presets (``fei2012``, ``benchmark``), nominal, and the largest relative
  difference between A and B (relative to the largest entry of the state);
- speed: a warm compiled run of every law (``fei2012``, 20 units, nominal), the best
  of ``--repeat`` runs in one process, A and B alternating over ``--rounds``
  processes each, so both meet the same load; wall and CPU time (``/cpu``: the
  process's own, less sensitive to the other users of a shared machine).

With ``--cases all`` the numbers also cover the disturbed and uncertain plant, the
leakage (``sigma = 0.1``) and a sine rate profile, 5 units each: every branch of the
kernels. ``--cache-a DIR`` keeps A's numba cache between runs.

Run::

    python benchmarks/compile_ab.py --a /tmp/orig --b . [--rounds 3] [--cases all]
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

LAWS = ("adaptive", "sliding", "composite")
PRESETS = ("fei2012", "benchmark")


#: The further cases of the numbers (``--cases all``), 5 time units each: every branch
#: of the kernels (held disturbance and uncertain plant, leakage, a time-varying rate).
EXTRA = {
    "both": lambda s, law: _both(s),
    "sigma": lambda s, law: {law: {"sigma": 0.1}},
    "sine-rate": lambda s, law: {"rate": {"profile": "sine", "amplitude": 0.2 * abs(
        s.plant.omega_z) + 1.0, "frequency": 5.0}},
}


def _both(s):
    from gyroctl.studies.conditions import condition_overrides

    return condition_overrides(s, "both")


def _final(r) -> list:
    return [float(v[-1]) for v in r.states.values()] + [
        float(v[-1]) for v in r.signals.values()]


def child(mode: str, repeat: int, cases: str = "nominal") -> dict:
    import numpy as np

    import gyroctl
    from gyroctl.simulation import build_closed_loop, run_closed_loop

    out = {"file": gyroctl.__file__}
    for preset in PRESETS if mode == "states" else ("fei2012",):
        base = gyroctl.load_scenario(preset)
        s = base.with_overrides({"simulation": {"engine": "compiled", "t_final": 20.0}})
        for law in LAWS:
            r = run_closed_loop(build_closed_loop(s, law))  # compiles or loads the cache
            if mode == "states":
                out[f"{preset}/{law}"] = _final(r)
                for name, make in (EXTRA.items() if cases == "all" else ()):
                    o = make(base, law)
                    o.setdefault("simulation", {}).update(engine="compiled", t_final=5.0)
                    out[f"{preset}/{law}/{name}"] = _final(run_closed_loop(
                        build_closed_loop(base.with_overrides(o), law)))
                continue
            best, best_cpu = np.inf, np.inf
            for _ in range(repeat):
                t0, c0 = time.perf_counter(), time.process_time()
                run_closed_loop(build_closed_loop(s, law))
                best = min(best, time.perf_counter() - t0)
                best_cpu = min(best_cpu, time.process_time() - c0)
            out[law], out[f"{law}/cpu"] = best, best_cpu
    return out


def run(tree: str, cache: str, mode: str, repeat: int, cases: str = "nominal") -> dict:
    # GYROCTL_COMPILE=wait: every run on the compiled engine; under the default (auto) a
    # law may run on fused while its kernels compile in the background, which differs.
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(Path(tree).resolve()),
               GYROCTL_COMPILE="wait")
    p = subprocess.run([sys.executable, __file__, "--child", mode, "--repeat", str(repeat),
                        "--cases", cases],
                       env=env, capture_output=True, text=True, cwd=tempfile.gettempdir())
    if p.returncode:
        raise RuntimeError(p.stderr)
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--a", required=True)
    ap.add_argument("--b", required=True)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--skip-states", action="store_true")
    ap.add_argument("--cases", choices=("nominal", "all"), default="nominal",
                    help="all: also the disturbed and uncertain plant, leakage and a "
                         "time-varying rate (5 units each)")
    ap.add_argument("--cache-a", help="A's numba cache (kept: A compiles once)")
    ap.add_argument("--cache-b", help="B's numba cache (kept)")
    args = ap.parse_args(argv)
    import numpy as np

    with tempfile.TemporaryDirectory() as ta, tempfile.TemporaryDirectory() as tb:
        ca, cb = args.cache_a or ta, args.cache_b or tb
        caches = {"A": (args.a, ca), "B": (args.b, cb)}
        states = {k: run(tree, cache, "states", 1, args.cases)
                  for k, (tree, cache) in caches.items()}
        print("A:", states["A"].pop("file"), " B:", states["B"].pop("file"))
        if not args.skip_states:
            worst = 0.0
            for key in states["A"]:
                a, b = np.array(states["A"][key]), np.array(states["B"][key])
                d = float(np.max(np.abs(a - b)) / np.max(np.abs(a)))
                worst = max(worst, d)
                print(f"  {key:30s} max |B - A| / max |A| = {d:.3g}"
                      f"{'  (bit for bit)' if np.array_equal(a, b) else ''}")
            print(f"  worst {worst:.3g}")
        with open("/proc/loadavg") as f:
            print("load average:", f.read().strip())
        keys = [*LAWS, *(f"{law}/cpu" for law in LAWS)]
        best = {k: {key: np.inf for key in keys} for k in caches}
        for i in range(args.rounds):
            for k, (tree, cache) in caches.items():
                r = run(tree, cache, "warm", args.repeat)
                for key in keys:
                    best[k][key] = min(best[k][key], r[key])
                print(f"  round {i} {k}: " + "  ".join(
                    f"{law} {r[law] * 1e3:6.1f} ms (CPU {r[law + '/cpu'] * 1e3:6.1f})"
                    for law in LAWS), flush=True)
        for key in keys:  # the CPU time: the machine is shared
            print(f"  warm {key:14s} A {best['A'][key] * 1e3:6.1f} ms  "
                  f"B {best['B'][key] * 1e3:6.1f} ms  B/A {best['B'][key] / best['A'][key]:.3f}")
        with open("/proc/loadavg") as f:
            print("load average:", f.read().strip())
    return 0


if __name__ == "__main__":
    if "--child" in sys.argv:
        ap = argparse.ArgumentParser()
        ap.add_argument("--child")
        ap.add_argument("--repeat", type=int, default=10)
        ap.add_argument("--cases", default="nominal")
        a = ap.parse_args()
        print(json.dumps(child(a.child, a.repeat, a.cases)))
        sys.exit(0)
    sys.exit(main())

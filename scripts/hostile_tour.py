"""A hostile-but-realistic tour of gyroctl (issue 14): inputs, arguments, API calls, kills.

Run from the repository root::

    python scripts/hostile_tour.py            # the full tour (several minutes on 2 cores)
    python scripts/hostile_tour.py --quick    # a subset (about a minute)

It tries

- generated configurations: every numeric, integer, array and gain key of
  ``gyroctl.config.schema()`` set to NaN, +-inf, 0, a negative number, 1e308, a
  subnormal, huge integers (beyond float, more than 4,300 digits), wrong types and
  shapes and deeply nested arrays, each through ``design-check`` and a short
  ``simulate``;
- every solver method and engine on loops that do not diverge (false divergences);
- command-line arguments (horizons, run counts, workers, seeds, output folders);
- public API calls with arguments of the wrong type;
- SIGINT, SIGTERM and SIGKILL during ``simulate``, ``compare`` and ``monte-carlo``,
  and two concurrent ``--force`` writers,

and counts what must never happen: tracebacks, exit-1 crashes (1 means "a design
check failed"), internal errors (exit 4), runs past the time bound, false
divergences, orphaned processes and temporary files left behind. It exits 0 when
every count is 0.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# TOML spellings of hostile values.
HUGE = "1" + "0" * 400          # beyond float64
HUGER = "1" + "0" * 5000        # more than Python's 4300-digit int conversion limit
NESTED = "[" * 600 + "1.0" + "]" * 600
VALUES = {
    "nan": "nan", "inf": "inf", "-inf": "-inf", "zero": "0", "zero_float": "0.0",
    "negative": "-1.5", "1e308": "1e308", "-1e308": "-1e308", "subnormal": "5e-324",
    "tiny": "1e-300", "1e150": "1e150", "int_huge": HUGE, "int_4301_digits": HUGER,
    "int64_max": "9223372036854775807", "string": '"abc"', "bool": "true",
    "empty_array": "[]", "vector": "[1.0, 2.0]", "matrix": "[[1.0, 2.0], [3.0, 4.0]]",
    "nested_600": NESTED, "table": "{ a = 1 }", "array_of_strings": '["a", "b"]',
    "array_nan": "[nan, nan, nan, nan]", "array_huge": f"[{HUGE}, 1, 1, 1]",
}
QUICK_VALUES = ("nan", "inf", "zero", "negative", "1e308", "subnormal", "int_huge",
                "int_4301_digits", "string", "matrix", "nested_600")


class _Timeout(BaseException):
    """A run went past the time bound (not an Exception: gyroctl must not catch it)."""


def _alarm(signum, frame):
    raise _Timeout()


def run_main(argv: list[str], bound: float) -> dict:
    """``gyroctl.cli.main(argv)`` in this process: exit code, stderr, time, escapes."""
    from gyroctl.cli import main

    err, out = io.StringIO(), io.StringIO()
    outcome = {"argv": argv[:6], "code": None, "escaped": None, "timeout": False}
    signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, bound)
    start = time.perf_counter()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            outcome["code"] = main(argv)
    except _Timeout:
        outcome["timeout"] = True
    except BaseException as exc:  # a traceback the user would see
        outcome["escaped"] = "".join(traceback.format_exception_only(type(exc), exc))[:300]
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    outcome["seconds"] = time.perf_counter() - start
    text = err.getvalue()
    outcome["traceback_printed"] = "Traceback (most recent call last)" in text
    outcome["stderr"] = text[-400:]
    return outcome


def _config_case(args: tuple) -> list[dict]:
    section, key, value_name, text, bound = args[:5]
    horizon = args[5] if len(args) > 5 else "0.05"
    folder = Path(tempfile.mkdtemp(prefix="gyroctl-tour-"))
    cfg = folder / "case.toml"
    cfg.write_text(f"[{section}]\n{key} = {text}\n", encoding="utf-8")
    results = []
    for command in (["design-check", "--config", str(cfg)],
                    ["simulate", "--config", str(cfg), "--t-final", horizon, "--no-plots",
                     "--force", "--out", str(folder / "out")]):
        r = run_main(command, bound)
        r["case"] = f"{section}.{key} = {value_name} ({command[0]})"
        r["command"] = command[0]
        results.append(r)
    _remove_tree(folder)
    return results


def _remove_tree(folder: Path) -> None:
    import shutil

    shutil.rmtree(folder, ignore_errors=True)


def _methods_case(args: tuple[str, str, str, float]) -> dict:
    method, engine, controller, bound = args
    folder = Path(tempfile.mkdtemp(prefix="gyroctl-tour-"))
    cfg = folder / "m.toml"
    cfg.write_text(f'[simulation]\nmethod = "{method}"\nengine = "{engine}"\n', "utf-8")
    r = run_main(["simulate", "--controller", controller, "--t-final", "0.5", "--config",
                  str(cfg), "--no-plots", "--out", str(folder / "out")], bound)
    r["case"] = f"{method}/{engine}/{controller}"
    r["command"] = "simulate"
    r["false_divergence"] = r["code"] == 3
    _remove_tree(folder)
    return r


def config_cases(quick: bool, bound: float) -> list[tuple]:
    from gyroctl.config import schema

    names = QUICK_VALUES if quick else tuple(VALUES)
    cases = []
    for section, keys in schema().items():
        for key, kind in keys.items():
            if kind in ("string", "boolean"):
                chosen = ("zero", "string", "nested_600") if quick else (
                    "zero", "nan", "int_huge", "string", "bool", "matrix", "nested_600")
            else:
                chosen = names
            for name in chosen:
                cases.append((section, key, name, VALUES[name], bound))
    return cases


def edge_cases(bound: float) -> list[tuple]:
    """Every numeric key at the edges of its admissible range (valid, extreme values)."""
    from gyroctl._checks import RANGES

    cases = []
    for name, rng in RANGES.items():
        section, key = name.split(".")
        if key in ("seed", "max_evaluations", "n_points"):
            continue  # no effect on how long a run takes, beyond what is measured
        edges = [v for v in (rng.low, rng.high) if v is not None and math.isfinite(v)
                 and not (rng.low_open and v == rng.low) and not (rng.high_open and v == rng.high)]
        if rng.entries:
            edges = [v for v in (rng.high, -rng.high if rng.high else None) if v]
        for v in edges:
            text = repr(float(v)) if not isinstance(v, int) else str(v)
            if key in ("x0", "Kf", "Ke", "lambda", "poles"):
                continue  # shapes of their own: covered by the generated configurations
            cases.append((section, key, f"edge {text}", text, bound, "0.5"))
    return cases


def cli_cases(tmp: Path) -> list[list[str]]:
    dangling = tmp / "dangling"
    with contextlib.suppress(FileExistsError):
        dangling.symlink_to(tmp / "nowhere" / "at-all")
    ro = tmp / "readonly"
    ro.mkdir(exist_ok=True)
    ro.chmod(0o500)
    fast = ["--t-final", "0.05"]
    out = str(tmp / "o")
    cases = [
        ["simulate", "--out", ""],
        ["simulate", "--out", "   "],
        ["simulate", *fast, "--no-plots", "--out", "x" * 5000],
        ["simulate", *fast, "--no-plots", "--out", str(tmp / ("y" * 300))],
        ["compare", *fast, "--no-plots", "--out", "/proc/x"],
        ["compare", *fast, "--no-plots", "--out", "/sys/x"],
        ["compare", *fast, "--no-plots", "--out", str(dangling)],
        ["monte-carlo", *fast, "--runs", "2", "--out", "x" * 5000],
        ["simulate", *fast, "--no-plots", "--out", str(ro / "sub")],
        ["simulate", "--t-final", "nan", "--out", out],
        ["simulate", "--t-final", "inf", "--out", out],
        ["simulate", "--t-final", "-1", "--out", out],
        ["simulate", "--t-final", "0", "--out", out],
        ["simulate", "--t-final", "1e-300", "--out", out],
        ["simulate", "--t-final", "1e308", "--out", out],
        ["simulate", "--t-final", "abc", "--out", out],
        ["simulate", "--controller", "pid", "--out", out],
        ["simulate", "--preset", "nope", "--out", out],
        ["simulate", "--config", str(tmp / "missing.toml"), "--out", out],
        ["simulate", "--config", str(tmp), "--out", out],
        ["design-check", "--config", "/dev/null"],
        ["design-check", "--config", "/bin/sh"],
        ["monte-carlo", *fast, "--runs", "0", "--out", out],
        ["monte-carlo", *fast, "--runs", "-5", "--out", out],
        ["monte-carlo", *fast, "--runs", str(10**30), "--out", out],
        ["monte-carlo", *fast, "--runs", "2", "--seed", "-1", "--out", out],
        ["monte-carlo", *fast, "--runs", "2", "--seed", str(10**30), "--out", out],
        ["monte-carlo", *fast, "--runs", "2", "--workers", "0", "--out", out],
        ["monte-carlo", *fast, "--runs", "2", "--workers", "1000", "--force", "--out", out],
        ["monte-carlo", *fast, "--runs", "2", "--workers", "1", "--force", "--out", out],
        ["compare", *fast, "--scenarios", "", "--out", out],
        ["compare", *fast, "--scenarios", "nominal,nominal", "--out", out],
        ["compare", *fast, "--scenarios", "foo", "--out", out],
        ["bandwidth", "--frequencies", "nan", "--out", out],
        ["bandwidth", "--frequencies", "inf,1", "--out", out],
        ["bandwidth", "--frequencies", "1e308", "--out", out],
        ["bandwidth", "--frequencies", ",,,", "--out", out],
        ["bandwidth", "--frequencies", "1e-300", "--out", out],
        ["bandwidth", "--amplitude", "nan", "--out", out],
        ["bandwidth", "--amplitude", "1e308", "--out", out],
        ["bandwidth", "--out", ""],
        ["allan", "--t-final", "nan", "--out", out],
        ["allan", "--t-final", "1e308", "--out", out],
        ["allan", "--t-final", "100", "--transient", "-1", "--out", out],
        ["allan", "--t-final", "100", "--transient", "inf", "--out", out],
        ["allan", "--t-final", "0.001", "--out", out],
        ["presets", "show", "nope"],
        ["presets", "list", "extra"],
        ["presets", "show"],
        ["nonsense"],
        [],
        ["--debug"],
    ]
    return cases


def _cli_case(args: tuple[list[str], float]) -> dict:
    argv, bound = args
    r = run_main(argv, bound)
    r["case"] = " ".join(a if len(a) < 40 else a[:20] + "..." for a in argv)
    r["command"] = argv[0] if argv else ""
    return r


def api_cases() -> list[tuple[str, object]]:
    """Public calls with arguments of the wrong type: only gyroctl errors may result."""
    import numpy as np

    import gyroctl as g
    from gyroctl import design, metrics

    s = g.load_scenario("benchmark")
    bad = [None, 5, "abc", 1.5, [1, 2], {"a": 1}, object(), np.float32(1.0), float("nan")]
    calls: list[tuple[str, object]] = []
    for b in bad:
        calls += [
            (f"check_design({b!r})", lambda b=b: g.check_design(b)),
            (f"simulate({b!r}, 'adaptive')", lambda b=b: g.simulate(b, "adaptive")),
            (f"simulate(s, {b!r})", lambda b=b: g.simulate(s, b)),
            (f"simulate(s, 'adaptive', t_final={b!r})",
             lambda b=b: g.simulate(s, "adaptive", t_final=b)),
            (f"build_closed_loop({b!r}, 'adaptive')",
             lambda b=b: g.build_closed_loop(b, "adaptive")),
            (f"run_closed_loop({b!r})", lambda b=b: g.run_closed_loop(b)),
            (f"run_metrics({b!r})", lambda b=b: g.run_metrics(b)),
            (f"load_scenario({b!r})", lambda b=b: g.load_scenario(b)),
            (f"load_scenario(config={b!r})", lambda b=b: g.load_scenario(config=b)),
            (f"scenario_from_dict({b!r})", lambda b=b: g.scenario_from_dict(b)),
            (f"scenario_to_toml({b!r})", lambda b=b: g.scenario_to_toml(b)),
            (f"s.with_overrides({b!r})", lambda b=b: s.with_overrides(b)),
            (f"AdaptiveSettings(poles={b!r})", lambda b=b: g.AdaptiveSettings(poles=b)),
            (f"AdaptiveSettings(Kf={b!r})", lambda b=b: g.AdaptiveSettings(Kf=b)),
            (f"SlidingSettings(Ke={b!r})", lambda b=b: g.SlidingSettings(Ke=b)),
            (f"SimulationSettings(t_final={b!r})", lambda b=b: g.SimulationSettings(t_final=b)),
            (f"SimulationSettings(method={b!r})", lambda b=b: g.SimulationSettings(method=b)),
            (f"DisturbanceSettings(hold={b!r})", lambda b=b: g.DisturbanceSettings(hold=b)),
            (f"UncertaintySettings(fraction={b!r})",
             lambda b=b: g.UncertaintySettings(fraction=b)),
            (f"ReferenceModel({b!r}, 1, 1, 1)", lambda b=b: g.ReferenceModel(b, 1.0, 1.0, 1.0)),
            (f"is_hurwitz({b!r})", lambda b=b: g.is_hurwitz(b)),
            (f"solve_lyapunov({b!r}, I)", lambda b=b: g.solve_lyapunov(b, np.eye(4))),
            (f"place_gain({b!r}, B, poles)",
             lambda b=b: g.place_gain(b, np.zeros((4, 2)), [-1, -2, -3, -4])),
            (f"matching_gain({b!r}, B, Am)",
             lambda b=b: g.matching_gain(b, np.zeros((4, 2)), np.eye(4))),
            (f"ideal_gain({b!r}, ref)", lambda b=b: g.ideal_gain(b, s.reference)),
            (f"plant_matrices({b!r})", lambda b=b: g.plant_matrices(b)),
            (f"draw_true_plant({b!r}, settings)",
             lambda b=b: g.draw_true_plant(b, s.uncertainty)),
            (f"held_disturbance({b!r}, 1.0)", lambda b=b: g.held_disturbance(b, 1.0)),
            (f"monte_carlo(s, 'adaptive', {b!r})",
             lambda b=b: g.monte_carlo(s, "adaptive", b, t_final=0.05)),
            (f"compare(s, {b!r})", lambda b=b: g.compare(s, b, t_final=0.05)),
            (f"rho_bound({b!r}, ...)",
             lambda b=b: design.rho_bound(b, np.eye(2, 4), 1.0, 1.0, 1.0)),
            (f"metrics.rms({b!r}, y)", lambda b=b: metrics.rms(b, [1.0, 2.0])),
            (f"GyroParameters(m={b!r}, ...)", lambda b=b: g.GyroParameters(
                m=b, dxx=1e-6, dyy=1e-6, dxy=0.0, kxx=60.0, kyy=90.0, kxy=1.0, omega_z=100.0)),
        ]
    # numpy scalars of any precision are numbers: these calls must succeed
    for t in (np.float16, np.float32, np.float64, np.longdouble, np.int8, np.int32, np.int64,
              np.uint64):
        value = t(1) if np.issubdtype(t, np.integer) else t(0.05)
        calls += [
            (f"{NUMPY_TAG} simulate(s, 'adaptive', t_final={t.__name__})",
             lambda v=value: g.simulate(s, "adaptive", t_final=v)),
            (f"{NUMPY_TAG} ReferenceModel({t.__name__}(1), ...)",
             lambda t=t: g.ReferenceModel(t(1), 6.71, 1.2, 5.11)),
            (f"{NUMPY_TAG} SimulationSettings(t_final={t.__name__})",
             lambda v=value: g.SimulationSettings(t_final=v)),
            (f"{NUMPY_TAG} monte_carlo(s, 'adaptive', n, t_final={t.__name__})",
             lambda t=t, v=value: g.monte_carlo(
                 s, "adaptive", t(2) if np.issubdtype(t, np.integer) else 2,
                 t_final=v, executor=_inline())),
        ]
    return calls


NUMPY_TAG = "[numpy scalar]"


def _inline():
    from concurrent.futures import ThreadPoolExecutor

    return ThreadPoolExecutor(max_workers=1)


def _api_chunk(indices: list[int]) -> list[dict]:
    """Run the API calls with these indices; a non-gyroctl exception counts."""
    import warnings

    from gyroctl.errors import GyroctlError

    calls = api_cases()
    out = []
    for i in indices:
        name, call = calls[i]
        r = {"case": name, "command": "api", "code": 0, "escaped": None, "timeout": False,
             "traceback_printed": False, "numpy_scalar_refused": False}
        start = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                call()
        except GyroctlError:
            r["code"] = 2
            r["numpy_scalar_refused"] = name.startswith(NUMPY_TAG)
        except Exception as exc:  # noqa: BLE001 - what the tour measures
            r["escaped"] = f"{type(exc).__name__}: {str(exc)[:200]}"
        r["seconds"] = time.perf_counter() - start
        out.append(r)
    return out


# --- kills --------------------------------------------------------------------------


def _descendants(pid: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as fh:
                ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(int(entry))
    found, todo = set(), [pid]
    while todo:
        p = todo.pop()
        for c in children.get(p, []):
            if c not in found:
                found.add(c)
                todo.append(c)
    return found


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _read_pty(master: int, until: bytes | None, timeout: float) -> bytes:
    import select

    text, end = b"", time.time() + timeout
    while time.time() < end and (until is None or until not in text):
        ready, _, _ = select.select([master], [], [], 0.1)
        if ready:
            try:
                chunk = os.read(master, 4096)
            except OSError:  # EIO: the command has ended
                break
            if not chunk:
                break
            text += chunk
    return text


def kill_case(command: list[str], sig: int, after: float, tmp: Path) -> dict:
    """Signal ``command`` once it is at work; count what outlives it or is left behind.

    Its stderr is a pseudo-terminal, so its progress line shows when it runs: the
    signal is sent then (a study's workers up), not while Python still imports numpy.
    """
    import pty

    out = tmp / f"kill-{command[0]}-{sig}"
    argv = [sys.executable, "-m", "gyroctl", *command, "--out", str(out)]
    master, slave = pty.openpty()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=slave,
                            start_new_session=True, cwd=tmp)
    text = _read_pty(master, b"%" if command[0] != "monte-carlo" else b"", 120.0)
    family = _descendants(proc.pid)
    deadline = time.time() + 120.0
    while command[0] == "monte-carlo" and len(family) < 3 and time.time() < deadline:
        time.sleep(0.2)
        family |= _descendants(proc.pid)
    time.sleep(after)
    family |= _descendants(proc.pid)
    if sig == signal.SIGINT:  # Ctrl-C reaches the whole foreground process group
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    try:
        proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    text += _read_pty(master, None, 1.0)
    os.close(master)
    os.close(slave)
    orphans = set(family)
    deadline = time.time() + 10.0
    while orphans and time.time() < deadline:
        orphans = {p for p in orphans if _alive(p)}
        time.sleep(0.2)
    for p in orphans:  # leave nothing running after the tour
        with contextlib.suppress(OSError):
            os.kill(p, signal.SIGKILL)
    temps = [p.name for p in out.rglob("*.tmp")] if out.exists() else []
    err = text.decode(errors="replace")
    name = signal.Signals(sig).name
    return {"case": f"{name} during {command[0]}", "command": "kill", "code": proc.returncode,
            "escaped": None, "timeout": False,
            "traceback_printed": "Traceback (most recent call last)" in err,
            "orphans": len(orphans), "processes": len(family), "temp_files": len(temps),
            "stderr": err[-300:]}


def concurrent_writers(tmp: Path) -> list[dict]:
    out = tmp / "concurrent"
    argv = [sys.executable, "-m", "gyroctl", "simulate", "--controller", "adaptive",
            "--t-final", "0.5", "--force", "--out", str(out)]
    procs = [subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp)
             for _ in range(2)]
    results = []
    for p in procs:
        _, err = p.communicate(timeout=300)
        text = err.decode(errors="replace")
        results.append({"case": "two concurrent --force writers", "command": "writers",
                        "code": p.returncode, "escaped": None, "timeout": False,
                        "traceback_printed": "Traceback" in text, "stderr": text[-300:],
                        "temp_files": 0})
    temps = list(out.rglob("*.tmp"))
    results[-1]["temp_files"] = len(temps)
    summary = out / "adaptive_summary.json"
    try:
        json.loads(summary.read_text())
    except (OSError, ValueError):
        results[-1]["code"] = -1
    return results


# --- the tour -------------------------------------------------------------------------


def _laws() -> tuple[str, ...]:
    import gyroctl

    return gyroctl.controller_names()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a subset, about a minute")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--bound", type=float, default=None,
                        help="time bound per run in seconds (default 60; 30 with --quick)")
    parser.add_argument("--no-kills", action="store_true", help="skip the kill cases")
    parser.add_argument("--json", metavar="FILE", help="write every outcome as JSON")
    args = parser.parse_args(argv)
    bound = args.bound or (30.0 if args.quick else 60.0)
    start = time.perf_counter()
    outcomes: list[dict] = []
    tmp = Path(tempfile.mkdtemp(prefix="gyroctl-tour-"))
    from gyroctl.settings import ENGINES, SOLVER_METHODS

    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        cfg = config_cases(args.quick, bound)
        print(f"configurations: {len(cfg)} x (design-check, simulate)", flush=True)
        for rs in pool.map(_config_case, cfg, chunksize=4):
            outcomes += rs
        if not args.quick:
            edges = edge_cases(bound)
            print(f"keys at the edges of their ranges: {len(edges)}", flush=True)
            for rs in pool.map(_config_case, edges):
                outcomes += rs
        methods = [(m, e, c, bound) for m in SOLVER_METHODS for e in ENGINES
                   for c in _laws() if e != "compiled" or m == "LSODA"
                   if not (args.quick and (e == "interconnect" or c == "sliding"))
                   or m == "DOP853"]
        print(f"solver methods on loops that do not diverge: {len(methods)}", flush=True)
        outcomes += list(pool.map(_methods_case, methods))
        clis = cli_cases(tmp)
        print(f"command-line arguments: {len(clis)}", flush=True)
        outcomes += list(pool.map(_cli_case, [(c, bound) for c in clis]))
        n_api = len(api_cases())
        print(f"API calls with wrong types: {n_api}", flush=True)
        chunks = [list(range(i, n_api, args.jobs)) for i in range(max(1, args.jobs))]
        for rs in pool.map(_api_chunk, chunks):
            outcomes += rs
    if not args.no_kills:
        kills = []
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            kills += [
                (["simulate", "--controller", "sliding", "--t-final", "50"], sig, 1.0),
                (["compare", "--t-final", "20", "--no-plots"], sig, 1.0),
                (["monte-carlo", "--runs", "8", "--workers", "2", "--t-final", "20"], sig, 1.0),
            ]
        if args.quick:
            kills = [k for k in kills if k[0][0] == "monte-carlo" or k[1] == signal.SIGTERM]
        print(f"kills: {len(kills)}, and two concurrent --force writers", flush=True)
        for command, sig, after in kills:
            outcomes.append(kill_case(command, sig, after, tmp))
        outcomes += concurrent_writers(tmp)
    with contextlib.suppress(OSError):
        (tmp / "readonly").chmod(0o700)
    _remove_tree(tmp)

    counts = {
        "tracebacks": sum(bool(o.get("escaped") or o.get("traceback_printed"))
                          for o in outcomes),
        "exit-1 crashes": sum(o.get("code") == 1 and o.get("command") != "design-check"
                              for o in outcomes),
        "internal errors (exit 4)": sum(o.get("code") == 4 for o in outcomes),
        "runs past the bound": sum(bool(o.get("timeout")) for o in outcomes),
        "false divergences": sum(bool(o.get("false_divergence")) for o in outcomes),
        "orphaned processes": sum(o.get("orphans", 0) for o in outcomes),
        "temporary files left": sum(o.get("temp_files", 0) for o in outcomes),
        "numpy scalars refused": sum(bool(o.get("numpy_scalar_refused")) for o in outcomes),
        "failed writers": sum(o.get("command") == "writers" and o.get("code") != 0
                              for o in outcomes),
    }
    exit2 = sum(o.get("code") == 2 for o in outcomes)
    print(f"\n{len(outcomes)} cases in {time.perf_counter() - start:.0f} s "
          f"({exit2} clean exit-2 errors)")
    for name, n in counts.items():
        print(f"  {name:<28} {n}")
    bad = [o for o in outcomes if o.get("escaped") or o.get("traceback_printed")
           or (o.get("code") == 1 and o.get("command") != "design-check")
           or o.get("code") == 4 or o.get("timeout") or o.get("false_divergence")
           or o.get("orphans") or o.get("temp_files") or o.get("numpy_scalar_refused")
           or (o.get("command") == "writers" and o.get("code") != 0)]
    for o in bad[:40]:
        detail = o.get("escaped") or o.get("stderr", "").strip().splitlines()[-1:] or ""
        print(f"  FAIL {o['case']}: code {o.get('code')}, {o.get('seconds', 0):.1f} s: "
              f"{detail}")
    if args.json:
        Path(args.json).write_text(json.dumps(outcomes, indent=1, default=str))
    return 0 if not any(counts.values()) else 1


if __name__ == "__main__":
    sys.exit(main())

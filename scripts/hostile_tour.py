"""A hostile-but-realistic tour of gyroctl (issue 14): inputs, arguments, API calls, kills.

Run from the repository root::

    python scripts/hostile_tour.py            # the full tour (about 10 minutes on 2 cores)
    python scripts/hostile_tour.py --quick    # a subset (about two and a half minutes)
    python scripts/hostile_tour.py --quick --only tables,scheduler   # some new families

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

and the newer seams (issue 19; ``--only FAMILY,...`` runs just these families):

- tables: ``[rate] profile = "table"`` with empty, header-only, NaN/inf/huge,
  non-monotonic, duplicate, one-row, 100,000-row and non-UTF-8 files, a directory,
  ``/dev/zero`` (under a memory limit), a missing file, a relative path, and the
  ``<law>_scenario.toml`` that ``simulate`` writes, reloaded from another folder;
- sensing: ``[sensing]`` and ``[controller] sample_time`` against the horizon (1.5e-5
  with ``--t-final 0.2`` must run), and rate sines the run cannot resolve (refused);
- operation: ``bandwidth`` and ``allan`` with hostile ``--frequencies``,
  ``--amplitude``, ``--t-final``, ``--transient``, ``--condition``, ``--engine`` and
  ``--workers`` (those in their own watched process group: never more workers than
  CPUs);
- controller: duplicate ``--controller`` spellings on every command (the verdicts
  must agree);
- scheduler: ``--scheduler`` on ``compare`` and ``monte-carlo`` with loopback or
  malformed addresses only (exit 2 naming ``--scheduler`` within 10 s);
- config files: ``--config`` on ``/dev/zero``, a FIFO, a directory, a 50 MB file, a
  non-UTF-8 file and TOML bombs, under a memory limit and a short bound;
- messages: a user error must name the option or key the user set;
- announcements: ``bandwidth --frequencies 0.01`` and ``allan --t-final 99999`` must
  warn up front or refuse (a run silent after 10 s counts),

and counts what must never happen: tracebacks, exit-1 crashes (1 means "a design
check failed"), internal errors (exit 4), runs past the time bound, false
divergences, orphaned processes and temporary files left behind, and for the newer
seams wrong verdicts, errors naming a key the user did not set, slow failures,
workers beyond the CPUs, unbounded reads, silent long runs and ``--controller``
inconsistencies. It exits 0 when every count is 0.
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


# The up-front work warning (gyroctl.simulation.check_work): a run it announced as long
# and that is still at work at the bound is long work, announced, not a hang.
_WORK_WARNING = "solver steps at least"


def _announced(outcome: dict, text: str) -> None:
    """A run past the bound that the work estimate warned of counts as announced."""
    if outcome.get("timeout") and _WORK_WARNING in text:
        outcome["timeout"] = False
        outcome["announced"] = True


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
    _announced(outcome, text)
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
    from gyroctl.config import ranges
    from gyroctl.controllers import controller_names

    cases = []
    laws = set(controller_names())
    core = {k: r for k, r in ranges().items() if k.split(".")[0] not in laws}
    for name, rng in core.items():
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
    from gyroctl import metrics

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
             lambda b=b: g.rho_bound(b, np.eye(2, 4), 1.0, 1.0, 1.0)),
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
    # a study's two workers up (a forked pool has no resource tracker: two processes)
    while command[0] == "monte-carlo" and len(family) < 2 and time.time() < deadline:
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


# --- the newer seams (issue 19) ----------------------------------------------------------
#
# Each case is a dict: ``family``, ``case`` (its name), ``argv`` and what it must do:
# ``expect`` (the acceptable exit codes), ``names`` (an exit-2 message must name one
# of them: the option or key the user set), ``blames_not`` (keys it must not blame),
# ``max_seconds`` (it must end sooner), ``workers_limit`` (at most that many worker
# processes at once), ``memory`` (an address-space limit: the run must not read
# without bound), ``announce`` (seconds after which a run still going must have
# warned on stderr), ``cwd``, and ``mode`` ("main": gyroctl.cli.main in a tour
# worker; "process": ``python -m gyroctl`` in its own process group, watched).
# :func:`classify` turns an outcome and its case into the labels of what went wrong.

#: Labels of the new counts, in the summary's order.
SEAM_DEFECTS = ("wrong verdicts", "errors naming the wrong key", "slow failures",
                "workers beyond the CPUs", "unbounded reads", "silent long runs")
#: Loopback only: the tour never contacts another address.
SCHEDULERS = ("tls://127.0.0.1:1", "ucx://127.0.0.1:1", "tcp://127.0.0.1:1", "inproc://x",
              "", "garbage", "tcp://127.0.0.1:99999")
QUICK_SCHEDULERS = ("tcp://127.0.0.1:1", "inproc://x", "", "garbage", "tcp://127.0.0.1:99999")
SPELLINGS = ("both,all", "all,adaptive", "adaptive,adaptive")
MORE_SPELLINGS = ("adaptive", "both,both", "all,all", "sliding,both", " adaptive , sliding ")
MEMORY = 1536 * 2**20       # address space of a run that must not read without bound
ANNOUNCE = 10.0             # seconds within which a long run must have warned
FAST = ["--t-final", "0.05"]
# Cheap runs of the operation commands (a bandwidth frequency with a 40-unit run, a
# 20-unit Allan run), one law each unless the case says otherwise.
BANDWIDTH_RUN = ["--frequencies", "150"]
ALLAN_RUN = ["--t-final", "20"]


def _cpus() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _seam(family: str, case: str, argv: list[str], **spec) -> dict:
    return {"family": family, "case": case, "argv": argv, "mode": "main", **spec}


def classify(outcome: dict, spec: dict) -> list[str]:
    """What went wrong in ``outcome`` for the case ``spec`` (labels of SEAM_DEFECTS).

    The old counts (tracebacks, exit 1 and 4, runs past the bound) are counted from
    the outcome itself; these are the new ones.
    """
    defects = []
    code = outcome.get("code")
    text = outcome.get("stderr") or ""
    clean = (code in (0, 2, 3) and not outcome.get("escaped")
             and not outcome.get("traceback_printed") and not outcome.get("timeout"))
    expect = spec.get("expect")
    if clean and expect is not None and code not in expect and not outcome.get("stopped"):
        defects.append("wrong verdicts")
    if code == 2:
        names = spec.get("names") or ()
        errors = [line for line in text.splitlines() if "error" in line] or [text]
        last = errors[-1]
        if (names and not any(n in last for n in names)) or any(
                b in last for b in spec.get("blames_not", ())):
            defects.append("errors naming the wrong key")
    if spec.get("max_seconds") is not None and outcome.get("seconds", 0.0) > spec["max_seconds"]:
        defects.append("slow failures")
    if spec.get("workers_limit") is not None and outcome.get("workers", 0) > spec["workers_limit"]:
        defects.append("workers beyond the CPUs")
    if spec.get("memory") or spec.get("unbounded_if_timeout"):
        if (outcome.get("timeout") or "MemoryError" in text
                or (isinstance(code, int) and code < 0) or code == 4 and "Memory" in text):
            defects.append("unbounded reads")
    if spec.get("announce") is not None and outcome.get("silent"):
        defects.append("silent long runs")
    return defects


def _group(pgid: int) -> list[int]:
    """The live processes of process group ``pgid``."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if len(fields) > 2 and fields[0] != "Z" and fields[2] == str(pgid):
            found.append(int(entry))
    return found


def _workers_of(pgid: int) -> int:
    """Worker processes of the command leading group ``pgid`` (not its resource tracker)."""
    n = 0
    for pid in _group(pgid):
        if pid == pgid:
            continue
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as fh:
                if b"resource_tracker" in fh.read():
                    continue
        except OSError:
            continue
        n += 1
    return n


def _end_group(pgid: int) -> int:
    """SIGKILL every process of the group until none is left; how many were left."""
    left = _group(pgid)
    deadline = time.time() + 10.0
    while left and time.time() < deadline:
        with contextlib.suppress(OSError):
            os.killpg(pgid, signal.SIGKILL)
        time.sleep(0.05)
        left = _group(pgid)
    return len(left)


def run_process(argv: list[str], bound: float, *, cwd: str | None = None,
                memory: int | None = None, workers_limit: int | None = None,
                announce: float | None = None) -> dict:
    """``python -m gyroctl argv`` in its own process group, watched until ``bound``.

    With ``memory`` the command runs under that address-space limit (``setrlimit`` in
    ``preexec_fn``). With ``workers_limit`` the group is watched every 10 ms and ended
    as soon as it has more worker processes than that (a fork bomb stays a few dozen
    processes). With ``announce`` a run still going after that many seconds is
    stopped, ``silent`` unless it wrote a warning on stderr.
    """
    import resource

    def limit() -> None:  # in the child, before exec
        if memory is not None:
            resource.setrlimit(resource.RLIMIT_AS, (memory, memory))

    err = tempfile.TemporaryFile()
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "gyroctl", *argv], stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=err, cwd=cwd,
                            start_new_session=True, preexec_fn=limit)
    outcome = {"argv": argv[:6], "code": None, "escaped": None, "timeout": False,
               "stopped": False, "silent": False, "workers": 0}
    while proc.poll() is None:
        elapsed = time.perf_counter() - start
        if workers_limit is not None:
            outcome["workers"] = max(outcome["workers"], _workers_of(proc.pid))
            if outcome["workers"] > workers_limit:
                outcome["stopped"] = True
                break
        if announce is not None and elapsed > announce:
            err.seek(0)
            outcome["silent"] = "warning" not in err.read().decode(errors="replace").lower()
            outcome["stopped"] = True
            break
        if elapsed > bound:
            outcome["timeout"] = True
            break
        time.sleep(0.01 if workers_limit is not None else 0.05)
    outcome["seconds"] = time.perf_counter() - start
    if proc.poll() is not None:  # it ended by itself: what of its group outlives it?
        deadline = time.time() + 5.0
        while _group(proc.pid) and time.time() < deadline:
            time.sleep(0.1)
        outcome["orphans"] = len(_group(proc.pid))
    _end_group(proc.pid)  # leave nothing running after the case
    proc.wait()
    outcome["code"] = proc.returncode
    if outcome["stopped"] or outcome["timeout"]:
        outcome["code"] = None  # ended by the tour: no verdict of its own
    err.seek(0)
    text = err.read().decode(errors="replace")
    err.close()
    outcome["traceback_printed"] = "Traceback (most recent call last)" in text
    _announced(outcome, text)
    if outcome["stopped"] or outcome["timeout"] or outcome.get("announced"):
        text += (f"\n[tour: ended after {outcome['seconds']:.1f} s"
                 + (f", {outcome['workers']} workers seen" if outcome["workers"] else "")
                 + (", nothing on stderr" if outcome["silent"] else "") + "]")
    outcome["stderr"] = text[-600:]
    return outcome


def _seam_case(spec: dict) -> dict:
    """Run one case of the newer seams and classify it."""
    bound = spec["bound"]
    if spec.get("reload"):
        return _reload_case(spec)
    if spec["mode"] == "process":
        r = run_process(spec["argv"], bound, cwd=spec.get("cwd"), memory=spec.get("memory"),
                        workers_limit=spec.get("workers_limit"), announce=spec.get("announce"))
    else:
        here = os.getcwd()
        try:
            if spec.get("cwd"):
                os.chdir(spec["cwd"])
            r = run_main(spec["argv"], bound)
        finally:
            os.chdir(here)
    r["case"] = f"[{spec['family']}] {spec['case']}"
    r["command"] = spec["argv"][0] if spec["argv"] else ""
    r["family"] = spec["family"]
    for key in ("spelling",):
        if key in spec:
            r[key] = spec[key]
    r["defects"] = classify(r, spec)
    return r


def _reload_case(spec: dict) -> dict:
    """``simulate`` in the table's folder, then its ``<law>_scenario.toml`` from elsewhere."""
    first = dict(spec, reload=False, case=spec["case"] + " (first run)")
    r = _seam_case(first)
    if r["code"] == 0:
        again = dict(spec, reload=False, argv=spec["again"], cwd=spec["again_cwd"])
        r = _seam_case(again)
    r["case"] = f"[{spec['family']}] {spec['case']}"
    return r


def _config_text(folder: Path, name: str, text: str) -> str:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def table_cases(quick: bool, tmp: Path, bound: float) -> list[dict]:
    """``[rate] profile = "table"`` with hostile CSV files."""
    root = tmp / "tables"
    root.mkdir(exist_ok=True)
    good = b"t,rate\n0,5\n0.00001,5.5\n0.00002,5\n"
    files = {  # name: (contents, expected exit codes, in --quick)
        "good": (good, (0,), True),
        "empty": (b"", (2,), True),
        "header only": (b"t,rate\n", (2,), True),
        "nan": (b"0,5\n1,nan\n", (2,), True),
        "inf": (b"0,5\n1,inf\n", (2,), False),
        "huge": (b"0,5\n1,1e300\n", (2,), True),
        "beyond float": (b"0,5\n1," + b"9" * 400 + b"\n", (2,), False),
        "rate beyond the model": (b"0,5\n0.00001,1e5\n", (2,), False),
        "non-monotonic": (b"0,5\n1,6\n0.5,7\n", (2,), True),
        "duplicate times": (b"0,5\n1,6\n1,7\n", (2,), False),
        "negative time": (b"-1,5\n1,6\n", (2,), False),
        "one row": (b"0,5\n", (0, 2), True),
        "three columns": (b"0,5,1\n1,6,1\n", (2,), False),
        "semicolons": (b"0;5\n1;6\n", (2,), False),
        "100000 rows": ("".join(f"{i * 1e-7:.7g},{5 + (i % 7) * 0.01:g}\n"
                                for i in range(100_000)).encode(), (0, 2), True),
        "100001 rows": ("".join(f"{i * 1e-7:.7g},5\n" for i in range(100_001)).encode(),
                        (2,), False),
        "non-UTF-8": (b"t,r\xe9\xff\n0,5\n1,6\n", (2,), True),
        "binary": (bytes(range(256)) * 8, (2,), False),
        "UTF-8 BOM": (b"\xef\xbb\xbft,rate\n0,5\n1,6\n", (0,), False),
    }
    cases = []
    sim = ["simulate", "--controller", "adaptive", "--t-final", "0.05", "--no-plots", "--force"]
    for i, (name, (data, expect, in_quick)) in enumerate(files.items()):
        if quick and not in_quick:
            continue
        folder = root / f"c{i}"
        folder.mkdir(exist_ok=True)
        (folder / "rate.csv").write_bytes(data)
        cfg = _config_text(folder, "case.toml",
                           f'[rate]\nprofile = "table"\nfile = "{folder / "rate.csv"}"\n')
        t_final = "0.5" if name.startswith("100000") and not quick else "0.05"
        argv = [*sim, "--t-final", t_final, "--config", cfg, "--out", str(folder / "out")]
        cases.append(_seam(family="tables", case=name, argv=argv, expect=expect,
                           names=("rate.file",), bound=bound))
    (root / "adir").mkdir(exist_ok=True)
    specials = {  # name: (file = ..., expected, in --quick, own process under a memory limit)
        "a directory": (str(root / "adir"), (2,), True, False),
        "/dev/zero": ("/dev/zero", (2,), True, True),
        "a missing file": (str(root / "no" / "such.csv"), (2,), True, False),
        "an empty name": ("", (2,), False, False),
        "/dev/null": ("/dev/null", (2,), False, False),
    }
    for name, (file, expect, in_quick, own) in specials.items():
        if quick and not in_quick:
            continue
        folder = root / f"s{len(cases)}"
        folder.mkdir(exist_ok=True)
        cfg = _config_text(folder, "case.toml", f'[rate]\nprofile = "table"\nfile = "{file}"\n')
        argv = [*sim, "--config", cfg, "--out", str(folder / "out")]
        cases.append(_seam(family="tables", case=name, argv=argv, expect=expect,
                           names=("rate.file",), bound=min(bound, 30.0),
                           **({"mode": "process", "memory": MEMORY} if own else {})))
    # a relative file name: relative to the configuration file, wherever the run starts
    rel = root / "relative"
    rel.mkdir(exist_ok=True)
    (rel / "rate.csv").write_bytes(good)
    _config_text(rel, "case.toml", '[rate]\nprofile = "table"\nfile = "rate.csv"\n')
    elsewhere = root / "elsewhere"
    elsewhere.mkdir(exist_ok=True)
    cases.append(_seam("tables", "a relative path, run from another folder",
                       [*sim, "--config", str(rel / "case.toml"), "--out", str(rel / "o1")],
                       expect=(0,), names=("rate.file",), cwd=str(elsewhere), bound=bound))
    if not quick:
        cases.append(_seam("tables", "a relative path and a relative --config",
                           [*sim, "--config", "relative/case.toml", "--out",
                            str(rel / "o2")], expect=(0,), names=("rate.file",),
                           cwd=str(root), bound=bound))
    # the scenario simulate writes must reload, from another working folder
    for variant, config in (("relative --config", "case.toml"),
                            ("absolute --config", str(rel / "case.toml"))):
        if quick and variant.startswith("absolute"):
            continue
        out = f"reload-{variant[:3]}"
        cases.append(_seam(
            "tables", f"reloading adaptive_scenario.toml ({variant}) from another folder",
            [*sim, "--config", config, "--out", out], cwd=str(rel), reload=True,
            again=[*sim, "--config", str(rel / out / "adaptive_scenario.toml"), "--out",
                   str(elsewhere / out)], again_cwd=str(elsewhere),
            expect=(0,), names=("rate.file",), bound=bound))
    return cases


def sensing_cases(quick: bool, tmp: Path, bound: float) -> list[dict]:
    """[sensing] and sampled control: hostile values and their interaction with the horizon."""
    root = tmp / "sensing"
    root.mkdir(exist_ok=True)
    sim = ["simulate", "--controller", "adaptive", "--no-plots", "--force"]
    rows = [  # name, TOML, --t-final, expected, names, in --quick
        # Issue 19's case is --t-final 1 (66,667 samples, about 35 s on the Python loop);
        # 0.2 was refused the same way (judged on the preset's t_final = 20) and runs in
        # the tour's time bound.
        ("sample_time 1.5e-5 with --t-final 0.2", "[controller]\nsample_time = 1.5e-5\n",
         "0.2", (0,), ("controller.sample_time", "--t-final"), True),  # 13,333 samples
        ("sample_time 1e-9 with --t-final 1", "[controller]\nsample_time = 1e-9\n", "1",
         (2,), ("controller.sample_time", "--t-final"), True),
        ("sample_time 5e-324", "[controller]\nsample_time = 5e-324\n", "0.05", (2,),
         ("controller.sample_time",), False),
        ("sample_time longer than the run", "[controller]\nsample_time = 10.0\n", "0.05",
         (0, 2, 3), ("controller.sample_time",), True),
        ("sample_time nan", "[controller]\nsample_time = nan\n", "0.05", (2,),
         ("controller.sample_time",), False),
        ("sample_time -1", "[controller]\nsample_time = -1.0\n", "0.05", (2,),
         ("controller.sample_time",), False),
        ("sensing every 1e-9 with --t-final 1",
         "[sensing]\nposition_noise = 0.01\nsample_time = 1e-9\n", "1", (2,),
         ("sensing.sample_time", "--t-final"), True),
        # 3,333 held noise samples, each a solver restart (20 s at 0.2 on an idle machine)
        ("sensing every 1.5e-5 with --t-final 0.05",
         "[sensing]\nposition_noise = 0.01\nsample_time = 1.5e-5\n", "0.05", (0, 3),
         ("sensing.sample_time", "--t-final"), False),
        ("noise 1e300", "[sensing]\nposition_noise = 1e300\n", "0.05", (2, 3),
         ("sensing.position_noise",), True),
        ("noise nan", "[sensing]\nvelocity_noise = nan\n", "0.05", (2,),
         ("sensing.velocity_noise",), False),
        ("noise -1", "[sensing]\nposition_noise = -1.0\n", "0.05", (2,),
         ("sensing.position_noise",), False),
        ("seed beyond int64", f"[sensing]\nposition_noise = 0.01\nseed = {HUGE}\n", "0.05",
         (2,), ("sensing.seed",), True),
        ("sampled and sensed", "[sensing]\nposition_noise = 0.01\nsample_time = 0.01\n"
         "[controller]\nsample_time = 0.001\n", "0.5", (0, 3), (), False),
        ("rate sine at 1e9 Hz", '[rate]\nprofile = "sine"\namplitude = 1.0\nfrequency = 1e9\n',
         "0.05", (2,), ("rate.frequency",), True),
        ("rate sine at 1e300 Hz",
         '[rate]\nprofile = "sine"\namplitude = 1.0\nfrequency = 1e300\n', "0.05", (2,),
         ("rate.frequency",), False),
        ("rate sine at 1e6 Hz with a sampled law",
         '[rate]\nprofile = "sine"\namplitude = 1.0\nfrequency = 1e6\n'
         "[controller]\nsample_time = 0.01\n", "0.05", (2, 3), ("rate.frequency",), False),
    ]
    cases = []
    for i, (name, text, t_final, expect, names, in_quick) in enumerate(rows):
        if quick and not in_quick:
            continue
        cfg = _config_text(root, f"c{i}.toml", text)
        cases.append(_seam("sensing", name, [*sim, "--t-final", t_final, "--config", cfg,
                                             "--out", str(root / f"o{i}")],
                           expect=expect, names=names, bound=bound))
    return cases


def operation_cases(quick: bool, tmp: Path, bound: float) -> list[dict]:
    """``bandwidth`` and ``allan``: hostile options; worker counts watched in their own process."""
    out = str(tmp / "operation")
    common = ["--controller", "adaptive", "--force", "--out", out]
    bw, al = ["bandwidth", *common], ["allan", *common]
    cases = []

    def add(name, argv, expect, names, quick_too, **spec):
        if quick_too or not quick:
            cases.append(_seam("operation", name, argv, expect=expect, names=names,
                               bound=spec.pop("bound", bound), **spec))

    one = ["--workers", "1"]
    for f, expect, q in (("0", (2,), True), ("-1", (2,), False), ("1e9", (2,), True),
                         ("nan", (2,), False), ("1e-300", (2,), False), ("150,150", (2,), True),
                         ("abc", (2,), False), ("1e308", (2,), False), ("150,nan", (2,), True),
                         ("", (2,), False), ("150;300", (2,), False)):
        add(f"bandwidth --frequencies {f!r}", [*bw, *one, "--frequencies", f], expect,
            ("--frequencies",), q)
    for a, expect, q in (("0", (2,), True), ("-1", (2,), False), ("nan", (2,), True),
                         ("inf", (2,), False), ("1e308", (2,), True), ("1e-300", (0, 2), False),
                         ("1e6", (2,), False)):
        add(f"bandwidth --amplitude {a}", [*bw, *one, *BANDWIDTH_RUN, "--amplitude", a],
            expect, ("--amplitude",), q)
    for t, expect, q in (("0", (2,), True), ("-1", (2,), False), ("nan", (2,), False),
                         ("inf", (2,), True), ("1e-6", (2,), True), ("1e308", (2,), False),
                         ("1e7", (2,), True), ("0.5", (0, 2), False)):
        add(f"allan --t-final {t}", [*al, *one, "--t-final", t], expect, ("--t-final",), q,
            blames_not=("simulation.n_points", "simulation.t_final"))
    for t0, expect, q in (("-1", (2,), True), ("nan", (2,), False), ("inf", (2,), False),
                          ("20", (2,), True), ("1e308", (2,), False), ("0", (0,), False)):
        add(f"allan --t-final 20 --transient {t0}", [*al, *one, *ALLAN_RUN, "--transient", t0],
            expect, ("--transient",), q)
    for cmd, run in (("bandwidth", [*bw, *BANDWIDTH_RUN]), ("allan", [*al, *ALLAN_RUN])):
        add(f"{cmd} --condition garbage", [*run, *one, "--condition", "garbage"], (2,),
            ("--condition",), cmd == "bandwidth")
        add(f"{cmd} --engine garbage", [*run, *one, "--engine", "garbage"], (2,),
            ("--engine",), cmd == "allan")
        for engine in ("compiled", "fused", "interconnect", "scenario"):
            add(f"{cmd} --engine {engine}", [*run, *one, "--engine", engine], (0,), (),
                engine == "fused")
        for condition in ("uncertain", "disturbed", "both"):
            if cmd == "bandwidth":
                add(f"bandwidth --condition {condition}", [*run, *one, "--condition",
                                                           condition], (0, 3), (),
                    condition == "both")
        # worker counts: in their own process, watched (never more workers than CPUs)
        for w, expect, q in (("0", (2,), cmd == "allan"), ("-1", (2,), False),
                             ("100000", (0, 2), True), (str(10**29), (0, 2), cmd == "bandwidth"),
                             ("abc", (2,), cmd == "allan"), ("2", (0,), False)):
            add(f"{cmd} --workers {w}", [*run, "--workers", w], expect, ("--workers",),
                q, mode="process",
                workers_limit=_cpus(), bound=min(bound, 60.0))
    return cases


def controller_cases(quick: bool, tmp: Path, bound: float) -> list[dict]:
    """Duplicate --controller spellings on every command: the verdicts must agree."""
    root = tmp / "spellings"
    runs = {
        "design-check": ["design-check"],
        "simulate": ["simulate", *FAST, "--no-plots", "--force"],
        "compare": ["compare", *FAST, "--scenarios", "nominal", "--no-plots", "--force"],
        "monte-carlo": ["monte-carlo", *FAST, "--runs", "1", "--workers", "1", "--force"],
        "bandwidth": ["bandwidth", *BANDWIDTH_RUN, "--workers", "1", "--force"],
        "allan": ["allan", *ALLAN_RUN, "--workers", "1", "--force"],
    }
    spellings = SPELLINGS if quick else SPELLINGS + MORE_SPELLINGS
    cases = []
    for i, spelling in enumerate(spellings):
        for command, argv in runs.items():
            out = [] if command == "design-check" else ["--out", str(root / f"{i}-{command}")]
            cases.append(_seam("controller", f"{command} --controller {spelling!r}",
                               [*argv, "--controller", spelling, *out], expect=None,
                               names=("--controller",), spelling=spelling, bound=bound))
    return cases


def _verdict(outcome: dict) -> str:
    code = outcome.get("code")
    if outcome.get("escaped") or outcome.get("timeout") or code not in (0, 1, 2, 3):
        return "broken"
    return "refused" if code == 2 else "accepted"


def controller_inconsistencies(outcomes: list[dict]) -> dict[str, dict[str, str]]:
    """The spellings some commands accept and others refuse: ``{spelling: {command: verdict}}``."""
    verdicts: dict[str, dict[str, str]] = {}
    for o in outcomes:
        if o.get("family") == "controller":
            verdicts.setdefault(o["spelling"], {})[o["command"]] = _verdict(o)
    return {s: v for s, v in verdicts.items() if len(set(v.values())) > 1}


def scheduler_cases(quick: bool, tmp: Path, bound: float) -> list[dict]:
    """--scheduler with unreachable or malformed addresses (loopback only)."""
    out = tmp / "schedulers"
    runs = {"monte-carlo": ["monte-carlo", *FAST, "--runs", "2", "--controller", "adaptive",
                            "--force"],
            "compare": ["compare", *FAST, "--scenarios", "nominal", "--controller", "adaptive",
                        "--no-plots", "--force"]}
    cases = []
    for command, argv in runs.items():
        for i, address in enumerate(SCHEDULERS):
            if quick and (address not in QUICK_SCHEDULERS
                          or command == "compare" and address != "tcp://127.0.0.1:1"):
                continue
            cases.append(_seam("scheduler", f"{command} --scheduler {address!r}",
                               [*argv, "--scheduler", address, "--out",
                                str(out / f"{command}-{i}")],
                               expect=(2,), names=("--scheduler",), max_seconds=10.0,
                               mode="process", bound=12.0))
    return cases


def config_file_cases(quick: bool, tmp: Path, bound: float) -> list[dict]:
    """--config naming what is not a small text file: each read must stay bounded."""
    root = tmp / "configs"
    root.mkdir(exist_ok=True)
    fifo = root / "fifo.toml"
    with contextlib.suppress(FileExistsError):
        os.mkfifo(fifo)
    (root / "adir.toml").mkdir(exist_ok=True)
    big = root / "big.toml"
    with open(big, "wb") as fh:  # 50 MB: comment lines, then one key
        line = b"# " + b"x" * 1021 + b"\n"
        fh.write(line * (50 * 1024))
        fh.write(b"[simulation]\nt_final = 0.05\n")
    (root / "latin1.toml").write_bytes(b"# r\xe9glage\n[simulation]\nt_final = 0.05\n")
    depth = 100_000
    (root / "inline-bomb.toml").write_text("a = " + "{b = " * depth + "1" + "}" * depth + "\n")
    (root / "dotted-bomb.toml").write_text("[" + ".".join(["a"] * depth) + "]\nb = 1\n")
    (root / "array-bomb.toml").write_text("a = " + "[" * depth + "]" * depth + "\n")
    (root / "headers.toml").write_text("".join(f"[t{i}]\n" for i in range(200_000)))
    files = {  # name: (path, in --quick)
        "/dev/zero": ("/dev/zero", True),
        "a FIFO nobody writes": (str(fifo), True),
        "a directory": (str(root / "adir.toml"), True),
        "a 50 MB file": (str(big), True),
        "a non-UTF-8 file": (str(root / "latin1.toml"), True),
        "a TOML bomb of nested inline tables": (str(root / "inline-bomb.toml"), True),
        "a TOML bomb of a dotted header": (str(root / "dotted-bomb.toml"), False),
        "a TOML bomb of nested arrays": (str(root / "array-bomb.toml"), False),
        "200,000 tables": (str(root / "headers.toml"), False),
        "/dev/urandom": ("/dev/urandom", False),
    }
    cases = []
    for name, (path, in_quick) in files.items():
        if quick and not in_quick:
            continue
        expect = (0, 2) if name.startswith("a 50 MB") else (2,)
        names = ("--config", path)
        cases.append(_seam("config files", f"design-check --config {name}",
                           ["design-check", "--controller", "adaptive", "--config", path],
                           expect=expect, names=names, mode="process", memory=MEMORY,
                           unbounded_if_timeout=True, bound=15.0))
        if name in ("/dev/zero", "a FIFO nobody writes") and not quick:
            cases.append(_seam("config files", f"simulate --config {name}",
                               ["simulate", *FAST, "--config", path, "--out",
                                str(root / "out")], expect=expect, names=names,
                               mode="process", memory=MEMORY, unbounded_if_timeout=True,
                               bound=15.0))
    return cases


def message_cases(quick: bool, tmp: Path, bound: float) -> list[dict]:
    """User errors: the message must name the option or key the user set."""
    root = tmp / "messages"
    root.mkdir(exist_ok=True)
    out = ["--force", "--out", str(root / "o")]
    one = ["--controller", "adaptive", "--workers", "1"]
    rows = [  # name, argv, names, blames_not, in --quick
        ("allan --t-final 1e-6", ["allan", *one, "--t-final", "1e-6", *out], ("--t-final",),
         ("simulation.n_points",), True),
        ("allan --t-final 1e-300", ["allan", *one, "--t-final", "1e-300", *out],
         ("--t-final",), ("simulation.",), False),
        ("allan --t-final 100 --transient 95",
         ["allan", *one, "--t-final", "100", "--transient", "95", *out], ("--transient",),
         ("simulation.",), True),
        ("bandwidth --frequencies 1e-9", ["bandwidth", *one, "--frequencies", "1e-9", *out],
         ("--frequencies",), ("simulation.", "rate."), True),
        ("bandwidth --frequencies 1e5", ["bandwidth", *one, "--frequencies", "1e5", *out],
         ("--frequencies",), ("simulation.", "rate."), False),
        ("bandwidth --amplitude 1e5", ["bandwidth", *one, *BANDWIDTH_RUN, "--amplitude", "1e5",
                                       *out], ("--amplitude",), ("rate.",), True),
        ("design-check --controller adaptive,adaptive",
         ["design-check", "--controller", "adaptive,adaptive"], ("--controller",),
         (), True),
        ("monte-carlo --runs 0", ["monte-carlo", *FAST, "--runs", "0", *out], ("--runs",), (),
         False),
        ("simulate --t-final 1e7 with sensing noise",
         ["simulate", "--controller", "adaptive", "--t-final", "1e7", "--no-plots", "--config",
          _config_text(root, "noise.toml", "[sensing]\nposition_noise = 0.01\n"), *out],
         ("--t-final", "sensing.sample_time"), ("simulation.n_points",), False),
    ]
    return [_seam("messages", name, argv, expect=(2,), names=names, blames_not=blames,
                  bound=bound)
            for name, argv, names, blames, in_quick in rows if in_quick or not quick]


def announcement_cases(quick: bool, tmp: Path, bound: float) -> list[dict]:
    """Big work: a warning up front, or a refusal; a silent long run counts.

    A run still going after ``ANNOUNCE`` seconds without a warning on stderr is a
    silent long run (it is ended then).
    """
    out = tmp / "announce"
    one = ["--controller", "adaptive", "--workers", "1"]
    rows = [
        ("bandwidth --frequencies 0.01", ["bandwidth", *one, "--frequencies", "0.01"]),
        ("allan --t-final 99999", ["allan", *one, "--t-final", "99999"]),
    ]
    if not quick:
        rows += [("bandwidth --frequencies 0.01 (all laws, a pool)",
                  ["bandwidth", "--frequencies", "0.01"]),
                 ("allan --t-final 99999 (all laws, a pool)", ["allan", "--t-final", "99999"]),
                 ("bandwidth --frequencies 0.01,0.02,0.05", ["bandwidth", *one, "--frequencies",
                                                             "0.01,0.02,0.05"])]
    return [_seam("announcements", name, [*argv, "--force", "--out", str(out / f"{i}")],
                  expect=(0, 2), names=(), mode="process", announce=ANNOUNCE, bound=bound,
                  workers_limit=_cpus())
            for i, (name, argv) in enumerate(rows)]


#: The families of the newer seams, in the order they run.
SEAM_FAMILIES = {"tables": table_cases, "sensing": sensing_cases,
                 "operation": operation_cases, "controller": controller_cases,
                 "scheduler": scheduler_cases, "config files": config_file_cases,
                 "messages": message_cases, "announcements": announcement_cases}


def seam_cases(quick: bool, tmp: Path, bound: float) -> list[dict]:
    """Every case of the newer seams (``--quick``: a subset of each family)."""
    return [c for make in SEAM_FAMILIES.values() for c in make(quick, tmp, bound)]


# --- the tour -------------------------------------------------------------------------


def _laws() -> tuple[str, ...]:
    import gyroctl

    return gyroctl.controller_names()


def older_cases(pool, args, bound: float, tmp: Path) -> list[dict]:
    """The cases of issue 14: configurations, solver methods, arguments, API calls."""
    from gyroctl.settings import ENGINES, SOLVER_METHODS

    outcomes: list[dict] = []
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
    return outcomes


def failures(o: dict) -> list[str]:
    """The counts one outcome adds to (the --controller inconsistencies aside)."""
    out = []
    if o.get("escaped") or o.get("traceback_printed"):
        out.append("tracebacks")
    if o.get("code") == 1 and o.get("command") != "design-check":
        out.append("exit-1 crashes")
    if o.get("code") == 4:
        out.append("internal errors (exit 4)")
    for key, name in (("timeout", "runs past the bound"), ("false_divergence",
                      "false divergences"), ("orphans", "orphaned processes"),
                      ("temp_files", "temporary files left"),
                      ("numpy_scalar_refused", "numpy scalars refused")):
        if o.get(key):
            out.append(name)
    if o.get("command") == "writers" and o.get("code") != 0:
        out.append("failed writers")
    return out + list(o.get("defects", ()))


def tally(outcomes: list[dict]) -> dict[str, int]:
    """The summary's counts: each must be 0."""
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
    for name in SEAM_DEFECTS:
        counts[name] = sum(name in o.get("defects", ()) for o in outcomes)
    counts["--controller inconsistencies"] = len(controller_inconsistencies(outcomes))
    return counts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a subset, about two minutes")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--bound", type=float, default=None,
                        help="time bound per run in seconds (default 60; 30 with --quick)")
    parser.add_argument("--no-kills", action="store_true", help="skip the kill cases")
    parser.add_argument("--only", metavar="FAMILIES",
                        help="run only these comma-separated families of the newer seams ("
                        + ", ".join(SEAM_FAMILIES) + "), not the older cases")
    parser.add_argument("--json", metavar="FILE", help="write every outcome as JSON")
    args = parser.parse_args(argv)
    bound = args.bound or (30.0 if args.quick else 60.0)
    start = time.perf_counter()
    outcomes: list[dict] = []
    tmp = Path(tempfile.mkdtemp(prefix="gyroctl-tour-"))
    only = None if args.only is None else [f.strip() for f in args.only.split(",")]
    if only is not None and not set(only) <= set(SEAM_FAMILIES):
        parser.error(f"--only: families are {', '.join(SEAM_FAMILIES)}")
    # The cases in their own processes mostly wait (on a scheduler, a FIFO, a time
    # bound): they run in a pool of their own, alongside the others.
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool, \
            ProcessPoolExecutor(max_workers=max(1, args.jobs)) as waits:
        seams = [c for c in seam_cases(args.quick, tmp, bound)
                 if only is None or c["family"] in only]
        families = {f: sum(c["family"] == f for c in seams) for f in SEAM_FAMILIES}
        print("newer seams: " + ", ".join(f"{f} {n}" for f, n in families.items() if n),
              flush=True)
        watched = waits.map(_seam_case, [c for c in seams if c["mode"] == "process"])
        inline = pool.map(_seam_case, [c for c in seams if c["mode"] != "process"])
        if only is None:
            outcomes += older_cases(pool, args, bound, tmp)
            print(f"  (older cases done at {time.perf_counter() - start:.0f} s)", flush=True)
        outcomes += list(inline) + list(watched)
        print(f"  (newer seams done at {time.perf_counter() - start:.0f} s)", flush=True)
    if not args.no_kills and only is None:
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

    counts = tally(outcomes)
    exit2 = sum(o.get("code") == 2 for o in outcomes)
    print(f"\n{len(outcomes)} cases in {time.perf_counter() - start:.0f} s "
          f"({exit2} clean exit-2 errors)")
    for name, n in counts.items():
        print(f"  {name:<32} {n}")
    announced = [o for o in outcomes if o.get("announced")]
    if announced:  # not a defect: warned of up front, stopped by the tour at its bound
        print(f"  (announced long runs, stopped at the bound: {len(announced)}: "
              + "; ".join(str(o.get("case")) for o in announced[:5]) + ")")
    bad = [o for o in outcomes if failures(o)]
    for o in bad[:60]:
        detail = o.get("escaped") or o.get("stderr", "").strip().splitlines()[-1:] or ""
        print(f"  FAIL {o['case']}: {', '.join(failures(o))}; code {o.get('code')}, "
              f"{o.get('seconds', 0):.1f} s: {detail}")
    for spelling, verdicts in controller_inconsistencies(outcomes).items():
        print(f"  FAIL --controller {spelling!r}: " + ", ".join(
            f"{c} {v}" for c, v in verdicts.items()))
    if args.json:
        Path(args.json).write_text(json.dumps(outcomes, indent=1, default=str))
    return 0 if not any(counts.values()) else 1


if __name__ == "__main__":
    sys.exit(main())

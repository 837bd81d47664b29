"""The compiled engine's first use (gyroctl.warmup): from the cache, now, or in the background."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from gyroctl import warmup
from gyroctl.kernels import HAVE_NUMBA

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize(("value", "expected"), [
    ("auto", "auto"), ("wait", "wait"), ("never", "never"), (" WAIT ", "wait"),
    ("bogus", "auto"), ("", "auto")])
def test_the_policy_is_read_from_the_environment(monkeypatch, value, expected):
    monkeypatch.setenv(warmup.MODE_VARIABLE, value)
    assert warmup.mode() == expected


def test_a_law_is_compiled_now_only_when_its_fused_runs_would_take_longer(monkeypatch):
    monkeypatch.setenv(warmup.MODE_VARIABLE, "auto")
    cost = warmup.COMPILE_SECONDS["sliding"]
    steps = cost / warmup.FUSED_SECONDS_PER_STEP["sliding"]  # fused work = the compile
    assert not warmup.compile_now("sliding", 0.99 * steps)
    assert warmup.compile_now("sliding", steps)
    # A law not measured is judged by the unmeasured cost.
    assert not warmup.compile_now("mine", 0.99 * warmup.UNKNOWN_COMPILE_SECONDS
                                  / warmup.UNKNOWN_FUSED_SECONDS_PER_STEP)
    monkeypatch.setenv(warmup.MODE_VARIABLE, "wait")
    assert warmup.compile_now("sliding", 0.0)
    monkeypatch.setenv(warmup.MODE_VARIABLE, "never")
    assert not warmup.compile_now("sliding", 1e12)


def test_a_study_plan_adds_up_and_is_undone():
    with warmup.planned({"sliding": 10.0}):
        with warmup.planned({"sliding": 5.0, "adaptive": 1.0}):
            assert warmup._PLANNED == {"sliding": 15.0, "adaptive": 1.0}
        assert warmup._PLANNED == {"sliding": 10.0}
    assert warmup._PLANNED == {}


def test_a_fresh_lock_marks_a_compile_under_way(monkeypatch, tmp_path):
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(warmup.tempfile, "tempdir", None)  # re-read TMPDIR
    assert not warmup.compiling("sliding")
    Path(warmup._lock_path("sliding")).write_text("")
    assert warmup.compiling("sliding")
    # A compile under way is not started twice (nothing is spawned).
    monkeypatch.setenv(warmup.MODE_VARIABLE, "auto")
    assert warmup.start_background(["sliding"]) == []
    old = time.time() - 2 * warmup._LOCK_AGE
    os.utime(warmup._lock_path("sliding"), (old, old))
    assert not warmup.compiling("sliding")
    monkeypatch.setenv(warmup.MODE_VARIABLE, "never")
    assert warmup.start_background(["sliding"]) == []


def test_a_command_starts_its_background_compile_when_it_ends(monkeypatch, tmp_path):
    # Within deferred_background (the command line's every command) the lock is taken
    # at once (compiling() says so) and the process is spawned at the exit.
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(warmup.tempfile, "tempdir", None)
    monkeypatch.setenv(warmup.MODE_VARIABLE, "auto")
    spawned = []
    monkeypatch.setattr(warmup, "_spawn", lambda laws, plugins: spawned.append(
        (list(laws), list(plugins))))
    with warmup.deferred_background():
        with warmup.deferred_background():  # nested: the outer one starts them
            assert warmup.start_background(["sliding"], ["p.py"]) == ["sliding"]
        assert warmup.compiling("sliding")
        assert spawned == []
    assert spawned == [(["sliding"], ["p.py"])]
    # Outside the context, at once.
    assert warmup.start_background(["adaptive"]) == ["adaptive"]
    assert spawned[-1] == (["adaptive"], [])
    # A process forked within the context (not its owner) starts its own at once.
    with warmup.deferred_background():
        warmup._DEFERRED[0] = (-1, warmup._DEFERRED[0][1])  # as seen by a forked child
        assert warmup.start_background(["composite"]) == ["composite"]
        assert spawned[-1] == (["composite"], [])
    assert warmup._DEFERRED == []


def _simulate(tmp_path: Path, mode: str, out: str) -> tuple[subprocess.CompletedProcess, dict]:
    # The console script, from a directory holding another package named gyroctl (a
    # user's checkout, say): the background compile must fill the cache of the
    # gyroctl that runs, not import the one in the working directory.
    decoy = tmp_path / "work"
    (decoy / "gyroctl").mkdir(parents=True, exist_ok=True)
    (decoy / "gyroctl" / "__init__.py").write_text("raise ImportError('the decoy')\n")
    script = Path(sys.executable).with_name("gyroctl")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), TMPDIR=str(tmp_path),
               **{warmup.MODE_VARIABLE: mode})
    env.pop("PYTHONPATH", None)
    argv = [str(script)] if script.exists() else [sys.executable, "-m", "gyroctl"]
    proc = subprocess.run(
        argv + ["simulate", "--controller", "adaptive", "--t-final", "1", "--no-plots",
                "--out", str(tmp_path / out)],
        capture_output=True, text=True, env=env, timeout=300, cwd=decoy)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / out / "adaptive_summary.json").read_text())
    return proc, summary


@pytest.mark.skipif(not HAVE_NUMBA, reason="without numba there is nothing to compile")
def test_a_first_short_run_goes_fused_while_the_kernels_compile_for_the_next(tmp_path):
    # An empty numba cache of its own: the short run (fused work far below the
    # compile time) goes on fused and says so, and a background process compiles.
    first, summary = _simulate(tmp_path, "auto", "one")
    assert summary["engine"] == "fused"
    assert ("gyroctl: note: law 'adaptive' is not compiled (first use: its kernels are "
            "being compiled in the background for the next runs)") in first.stderr
    lock = Path(tmp_path) / f"gyroctl-compile-{os.getuid()}-adaptive.lock"
    deadline = time.monotonic() + 240.0  # the compile: 2.8 s CPU measured, at low priority
    while lock.exists() and time.monotonic() < deadline:
        time.sleep(0.5)
    assert not lock.exists(), "the background compile did not finish in 240 s"
    # The next command loads the kernels from the cache and runs compiled, with the
    # same estimate to the engines' agreement (tests/test_compiled.py: 1e-6 relative).
    second, again = _simulate(tmp_path, "auto", "two")
    assert again["engine"] == "compiled"
    assert "not compiled" not in second.stderr
    a = summary["final_estimates"]["nondimensional"]["omega_z"]
    b = again["final_estimates"]["nondimensional"]["omega_z"]
    assert b == pytest.approx(a, rel=1e-6, abs=1e-12)


@pytest.mark.skipif(not HAVE_NUMBA, reason="without numba there is nothing to compile")
def test_never_runs_on_fused_and_starts_no_compile(tmp_path):
    proc, summary = _simulate(tmp_path, "never", "one")
    assert summary["engine"] == "fused"
    assert "its kernels are not in numba's cache and GYROCTL_COMPILE=never" in proc.stderr
    assert not list(tmp_path.glob("gyroctl-compile-*.lock"))
    assert not (tmp_path / "cache").exists() or not any((tmp_path / "cache").rglob("*.nbi"))


_OVERLAPPED = """
import json, os, sys
from gyroctl import load_scenario, warmup
from gyroctl.simulation import build_closed_loop, run_closed_loop
s = load_scenario("fei2012")
with warmup.overlapped():
    with warmup.planned({"sliding": 1e9}):  # work that pays for compiling now
        loop = build_closed_loop(s, "sliding", t_final=0.2)
    forked = "sliding" in warmup._FORKED and warmup._FORKED["sliding"][1] != os.getpid()
    r = run_closed_loop(loop)
    settled = "sliding" not in warmup._FORKED
print(json.dumps({"forked": forked, "settled": settled, "engine": r.engine,
                  "omega_z": float(r.estimates["omega_z"][-1])}))
"""


@pytest.mark.slow  # a compile on an empty cache of its own
@pytest.mark.skipif(not HAVE_NUMBA or not hasattr(os, "fork"),
                    reason="needs numba and fork")
def test_an_overlapped_compile_goes_to_a_forked_child_and_the_run_waits_for_it(tmp_path):
    # An empty cache: the compile goes to a forked child; the run waits for it, loads
    # its kernels from the cache and gives the in-process compile's numbers exactly.
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               **{warmup.MODE_VARIABLE: "auto"})
    proc = subprocess.run([sys.executable, "-c", _OVERLAPPED], capture_output=True,
                          text=True, env=env, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got["forked"] and got["settled"] and got["engine"] == "compiled"
    import gyroctl

    here = gyroctl.simulate(gyroctl.load_scenario("fei2012"), "sliding", t_final=0.2)
    assert here.engine == "compiled"
    assert got["omega_z"] == float(here.estimates["omega_z"][-1])


@pytest.mark.skipif(not HAVE_NUMBA or not hasattr(os, "fork"), reason="forks under auto")
def test_in_children_runs_each_job_in_a_child_of_its_own(monkeypatch, tmp_path):
    def job(i):
        def run():
            (tmp_path / f"{i}-{os.getpid()}").write_text("ran")
            if i == 1:
                raise RuntimeError("a child's failure is ignored")
        return run

    monkeypatch.setenv(warmup.MODE_VARIABLE, "auto")
    if threading.active_count() > 1:
        # Another test left a thread running (a pool's, Dask's): a fork could copy a
        # lock it holds, so nothing is forked and the caller runs the jobs itself.
        warmup.in_children([job(0), job(1), job(2)])
        assert not list(tmp_path.iterdir())
        return
    warmup.in_children([job(0), job(1), job(2)])
    names = sorted(p.name for p in tmp_path.iterdir())
    assert [n.split("-")[0] for n in names] == ["0", "1", "2"]
    assert str(os.getpid()) not in {n.split("-")[1] for n in names}  # not this process
    warmup.in_children([job(3)])  # one job: nothing forked (the caller runs it)
    monkeypatch.setenv(warmup.MODE_VARIABLE, "wait")
    warmup.in_children([job(4), job(5)])  # not under auto: nothing forked
    assert len(list(tmp_path.iterdir())) == 3


def test_leaving_overlapped_on_an_error_does_not_wait_for_a_child(monkeypatch):
    # A design error after a compile was forked: reported at once, the child left alone.
    # A stand-in entry (no child: settle is replaced, so nothing waits for its pid).
    monkeypatch.setattr(warmup, "_FORKED", {})
    waited = []
    monkeypatch.setattr(warmup, "settle", lambda law: waited.append(warmup._FORKED.pop(law)))
    with pytest.raises(ValueError, match="design"):
        with warmup.overlapped():
            warmup._FORKED["sliding"] = (os.getpid(), 0, [])
            raise ValueError("design")
    assert waited == [] and warmup._FORKED == {}
    with warmup.overlapped():
        warmup._FORKED["sliding"] = (os.getpid(), 0, [])
        assert warmup.pending("sliding") and not warmup.pending("adaptive")
    assert len(waited) == 1 and warmup._FORKED == {}

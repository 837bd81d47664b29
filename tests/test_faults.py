"""Faults (issue 14): signals, concurrent writers, a full disk, unusable output folders.

Each signal test starts ``python -m gyroctl`` in its own session, lets it work, sends
the signal and then checks that the command and every process it started are gone
(Monte Carlo workers included, also after SIGKILL of the parent) and that no
temporary file is left. Every test is bounded by timeouts and cleans up.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import gyroctl.report.files as output_module
from gyroctl.cli import main
from gyroctl.report.files import sweep_stale_temporaries

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(),
                                reason="process accounting via /proc (Linux)")


def _descendants(pid: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            children.setdefault(ppid, []).append(int(entry))
    found, todo = set(), [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            if c not in found:
                found.add(c)
                todo.append(c)
    return found


def _workers(pids: set[int]) -> set[int]:
    """The worker processes among ``pids``: not multiprocessing's resource tracker
    (which a ``spawn`` pool starts and a ``fork`` pool does not)."""
    found = set()
    for p in pids:
        try:
            with open(f"/proc/{p}/cmdline", "rb") as fh:
                if b"resource_tracker" not in fh.read():
                    found.add(p)
        except OSError:
            continue
    return found


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _catches(pid: int, sig: int) -> bool:
    """Whether process ``pid`` has a handler for signal ``sig`` (``SigCgt`` in /proc)."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("SigCgt:"):
                    return bool(int(line.split()[1], 16) >> (sig - 1) & 1)
    except OSError:
        pass
    return False


def _gyroctl(args, cwd, **kw):
    return subprocess.Popen([sys.executable, "-m", "gyroctl", *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True, **kw)


class _Terminal:
    """The command's stderr on a pseudo-terminal: its progress line shows when it runs.

    A signal is sent once the command is at work (inside ``main``), not while Python
    is still importing numpy and SciPy (an interrupt then is Python's own business).
    """

    def __init__(self):
        import pty

        self.master, self.slave = pty.openpty()
        self.text = b""

    def read(self, timeout: float) -> None:
        import select

        end = time.time() + timeout
        while time.time() < end:
            ready, _, _ = select.select([self.master], [], [], 0.1)
            if not ready:
                continue
            try:
                chunk = os.read(self.master, 4096)
            except OSError:  # EIO: the other side is closed
                return
            if not chunk:
                return
            self.text += chunk

    def wait_for(self, marker: bytes, timeout: float) -> bool:
        end = time.time() + timeout
        while time.time() < end and marker not in self.text:
            self.read(0.2)
        return marker in self.text

    def close(self):
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


COMMANDS = {
    "simulate": ["simulate", "--controller", "sliding", "--t-final", "100", "--no-plots"],
    "compare": ["compare", "--t-final", "50", "--no-plots"],
    "monte-carlo": ["monte-carlo", "--runs", "6", "--workers", "2", "--t-final", "50"],
}


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL],
                         ids=["SIGINT", "SIGTERM", "SIGKILL"])
@pytest.mark.parametrize("command", list(COMMANDS))
def test_a_signal_ends_the_command_and_everything_it_started(command, sig, tmp_path):
    out = tmp_path / "out"
    term = _Terminal()
    # Ctrl-C's default action in the child, whatever the suite inherited: a suite run
    # in the background of a shell without job control has SIGINT ignored, and an
    # ignored signal stays ignored across exec (Python then installs no handler).
    proc = subprocess.Popen([sys.executable, "-m", "gyroctl", *COMMANDS[command], "--out",
                             str(out)], cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=term.slave, start_new_session=True,
                            preexec_fn=_default_sigint)
    family: set[int] = set()
    try:
        # until the work has started: a progress line, and a study's workers are up
        assert term.wait_for(b"%" if command != "monte-carlo" else b"", 120.0)
        deadline = time.time() + 120.0
        while command == "monte-carlo" and time.time() < deadline and proc.poll() is None:
            family |= _descendants(proc.pid)
            if len(_workers(family)) >= 2:  # both workers are up
                time.sleep(1.0)
                break
            time.sleep(0.1)
        assert proc.poll() is None, term.text
        family |= _descendants(proc.pid)
        if sig == signal.SIGINT:
            os.killpg(proc.pid, sig)  # Ctrl-C reaches the whole foreground group
        else:
            proc.send_signal(sig)
        proc.wait(timeout=60)
        term.read(1.0)
        text = term.text.decode(errors="replace")
        assert "Traceback" not in text
        if sig == signal.SIGINT:
            assert proc.returncode == 130 and "interrupted" in text
        elif sig == signal.SIGTERM:
            assert proc.returncode == 143 and "terminated" in text
        deadline = time.time() + 15.0
        alive = set(family)
        while alive and time.time() < deadline:
            alive = {p for p in alive if _alive(p)}
            time.sleep(0.2)
        assert not alive, f"orphaned processes: {sorted(alive)}"
        assert not list(out.rglob("*.tmp")) if out.exists() else True
        assert not out.exists() or any(out.iterdir()) or sig == signal.SIGKILL
    finally:
        for p in family | {proc.pid}:
            try:
                os.kill(p, signal.SIGKILL)
            except OSError:
                pass
        proc.wait(timeout=10)
        term.close()


def test_two_concurrent_force_writers_both_succeed(tmp_path):
    out = tmp_path / "out"
    args = ["simulate", "--preset", "benchmark", "--controller", "adaptive", "--t-final", "0.5",
            "--force", "--out", str(out)]
    procs = [_gyroctl(args, tmp_path) for _ in range(2)]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err.decode()
    assert not list(out.glob(".*.tmp"))
    json.loads((out / "adaptive_summary.json").read_text())
    with np.load(out / "adaptive.npz", allow_pickle=False) as data:  # npz without pickle
        assert data["X"].shape[1] == 4


@pytest.fixture
def fast_args():
    return ["--preset", "benchmark", "--controller", "adaptive", "--t-final", "0.2"]


def test_a_full_disk_fails_cleanly_and_leaves_no_folder(tmp_path, monkeypatch, capsys,
                                                        fast_args):
    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(output_module.os, "fsync", full)
    out = tmp_path / "new" / "out"
    code = main(["simulate", *fast_args, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "No space left on device" in err and "Traceback" not in err
    assert not (tmp_path / "new").exists()  # no empty folder left behind


@pytest.mark.parametrize("where", ["proc", "sys", "dangling", "overlong", "long_name", "file"])
def test_an_unusable_output_folder_is_refused_before_any_run(where, tmp_path, capsys,
                                                             monkeypatch, fast_args):
    target = {
        "proc": "/proc/gyroctl-x", "sys": "/sys/gyroctl-x",
        "dangling": str(tmp_path / "dangling"), "overlong": "x/" * 3000,
        "long_name": str(tmp_path / ("y" * 300)), "file": str(tmp_path / "a_file" / "sub"),
    }[where]
    if where == "dangling":
        (tmp_path / "dangling").symlink_to(tmp_path / "nowhere" / "at-all")
    if where == "file":
        (tmp_path / "a_file").write_text("x")
    ran = []
    import gyroctl.simulation

    monkeypatch.setattr(gyroctl.simulation, "_fused_segment",
                        lambda *a, **k: ran.append(1) or (_ for _ in ()).throw(AssertionError))
    for command in (["simulate", *fast_args], ["compare", "--t-final", "0.2"],
                    ["monte-carlo", "--runs", "2", "--t-final", "0.2", "--workers", "1"]):
        code = main([*command, "--out", target])
        err = capsys.readouterr().err
        assert code == 2, err
        assert "--out" in err and "Traceback" not in err
    assert not ran  # refused before any run


def test_an_unwritable_folder_is_refused(tmp_path, capsys, fast_args):
    if os.geteuid() == 0:
        pytest.skip("root may write into a read-only folder")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert main(["simulate", *fast_args, "--out", str(ro / "out")]) == 2
    finally:
        ro.chmod(0o700)


def test_an_empty_out_is_refused(capsys, fast_args):
    assert main(["simulate", *fast_args, "--out", ""]) == 2
    assert "--out" in capsys.readouterr().err


def test_stale_temporaries_of_killed_writes_are_swept(tmp_path, fast_args):
    out = tmp_path / "out"
    out.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = out / f".adaptive.npz.{dead.pid}.abcd1234.tmp"
    old = out / ".adaptive_summary.json.abcd1234.tmp"  # the name of earlier versions
    live = out / f".adaptive.npz.{os.getpid()}.zzzz9999.tmp"  # a concurrent writer's
    for p in (stale, old, live):
        p.write_text("partial")
    os.utime(old, (time.time() - 3600, time.time() - 3600))
    assert main(["simulate", *fast_args, "--no-plots", "--force", "--out", str(out)]) == 0
    assert not stale.exists() and not old.exists() and live.exists()
    assert sweep_stale_temporaries(out, ["adaptive.npz"]) == []


def test_an_internal_error_is_exit_4_with_the_traceback_only_under_debug(
        monkeypatch, capsys, tmp_path, fast_args):
    import gyroctl.check

    def bug(scenario):
        raise KeyError("a bug")

    monkeypatch.setattr(gyroctl.check, "check_design", bug)
    assert main(["design-check"]) == 4
    err = capsys.readouterr().err
    assert "internal error, please report" in err and "Traceback" not in err
    assert main(["--debug", "design-check"]) == 4
    assert "Traceback" in capsys.readouterr().err


def test_workers_are_capped_and_runs_bounded(capsys, tmp_path):
    out = tmp_path / "mc"
    code = main(["monte-carlo", "--preset", "benchmark", "--controller", "adaptive",
                 "--runs", "2", "--t-final", "0.2", "--workers", "1000", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "--workers 1000 is more than" in err
    assert main(["monte-carlo", "--runs", str(10**30), "--out", str(tmp_path / "x")]) == 2
    assert "--runs" in capsys.readouterr().err


def test_a_written_scenario_reloads_to_the_same_result(tmp_path, write_config):
    from gyroctl import load_scenario, simulate

    cfg = write_config("[simulation]\nt_final = 0.3\n", name="odd\nname.toml")
    out = tmp_path / "out"
    assert main(["simulate", "--preset", "benchmark", "--config", str(cfg), "--controller",
                 "adaptive", "--no-plots", "--out", str(out)]) == 0
    again = simulate(load_scenario("benchmark", out / "adaptive_scenario.toml"), "adaptive")
    with np.load(out / "adaptive.npz", allow_pickle=False) as data:
        np.testing.assert_array_equal(data["X"], again.X)  # bit for bit

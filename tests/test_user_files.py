"""The files a user names (issue 19): a written scenario reloads from any directory, and
config files and rate tables are read as bounded regular files."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import gyroctl
from gyroctl import _files
from gyroctl.cli import EXIT_OK, EXIT_USAGE, main
from gyroctl.config import MAX_CONFIG_BYTES
from gyroctl.errors import ConfigError, ParameterError
from gyroctl.rate import MAX_TABLE_BYTES

TABLE = "time_s,rate_rad_s\n0,100\n0.001,120\n0.002,90\n"


def test_a_written_scenario_with_a_relative_rate_table_reloads_from_any_directory(
        tmp_path, monkeypatch, capsys):
    work = tmp_path / "work"
    (work / "cfg").mkdir(parents=True)
    (work / "cfg" / "motion.csv").write_text(TABLE, encoding="utf-8")
    (work / "cfg" / "mine.toml").write_text(
        '[rate]\nprofile = "table"\nfile = "motion.csv"\n[simulation]\nt_final = 0.5\n'
        "n_points = 51\n", encoding="utf-8")
    monkeypatch.chdir(work)
    # Everything relative: the config to the working directory, the table to the config.
    code = main(["simulate", "--preset", "benchmark", "--config", "cfg/mine.toml",
                 "--controller", "adaptive", "--no-plots", "--out", "out"])
    assert code == EXIT_OK, capsys.readouterr().err
    original = gyroctl.load_scenario("benchmark", "cfg/mine.toml")
    saved = work / "out" / "adaptive_scenario.toml"
    for cwd, path in ((work, "out/adaptive_scenario.toml"), (work / "out", saved.name),
                      (work / "cfg", saved), (tmp_path, saved)):
        monkeypatch.chdir(cwd)
        again = gyroctl.load_scenario("benchmark", path)
        assert again.rate == original.rate
        assert again.rate.table == ((0.0, 100.0), (0.001, 120.0), (0.002, 90.0))
    # And it reproduces the run.
    monkeypatch.chdir(tmp_path)
    result = gyroctl.simulate(gyroctl.load_scenario("benchmark", saved), "adaptive")
    with np.load(work / "out" / "adaptive.npz", allow_pickle=False) as data:
        np.testing.assert_array_equal(data["X"], result.X)


def test_a_relative_rate_table_from_python_is_kept_absolute(tmp_path, monkeypatch):
    (tmp_path / "motion.csv").write_text(TABLE, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    s = gyroctl.load_scenario("benchmark").with_overrides(
        {"rate": {"profile": "table", "file": "motion.csv"}})
    assert s.rate.file == str(tmp_path / "motion.csv")
    text = gyroctl.scenario_to_toml(s)
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "s.toml").write_text(text, encoding="utf-8")
    monkeypatch.chdir(tmp_path / "sub")
    assert gyroctl.load_scenario("benchmark", "s.toml").rate == s.rate


# ------------------------------------------------------------ bounded reads of user files


def _config_naming_table(tmp_path: Path, table: Path) -> Path:
    path = tmp_path / "table.toml"
    path.write_text(f'[rate]\nprofile = "table"\nfile = "{table.as_posix()}"\n',
                    encoding="utf-8")
    return path


def _main_within(argv: list[str], seconds: float = 60.0) -> int:
    """``main(argv)`` in a thread: a read that blocks fails the test instead of hanging."""
    outcome: list[int] = []
    thread = threading.Thread(target=lambda: outcome.append(main(argv)), daemon=True)
    thread.start()
    thread.join(seconds)
    assert outcome, f"gyroctl {' '.join(argv)} still runs after {seconds} s"
    return outcome[0]


@pytest.fixture
def fifo(tmp_path):
    if not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs here")
    path = tmp_path / "pipe"
    os.mkfifo(path)
    yield path
    try:  # a reader blocked in open() (the bug) gets its writer and then end of file
        os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
    except OSError:
        pass


@pytest.mark.parametrize("via", ["--config", "rate.file"])
def test_a_fifo_is_refused_without_blocking(capsys, tmp_path, fifo, via):
    config = fifo if via == "--config" else _config_naming_table(tmp_path, fifo)
    code = _main_within(["design-check", "--preset", "benchmark", "--config", str(config)])
    err = capsys.readouterr().err
    assert code == EXIT_USAGE, err
    assert err.startswith(f"gyroctl: error: {via}: ") and err.count("\n") == 1, err
    assert "FIFO" in err and "not a regular file" in err


@pytest.mark.parametrize("via", ["--config", "rate.file"])
def test_a_directory_is_refused(capsys, tmp_path, via):
    (tmp_path / "d").mkdir()
    config = tmp_path / "d" if via == "--config" else _config_naming_table(tmp_path,
                                                                          tmp_path / "d")
    assert main(["design-check", "--preset", "benchmark", "--config", str(config)]) == \
        EXIT_USAGE
    err = capsys.readouterr().err
    assert err.startswith(f"gyroctl: error: {via}: ") and "is a directory" in err, err


@pytest.mark.skipif(not os.path.exists("/dev/zero") or sys.platform == "win32",
                    reason="needs /dev/zero and resource limits")
@pytest.mark.parametrize("via", ["--config", "rate.file"])
def test_dev_zero_is_refused(tmp_path, via):
    import resource

    def limit_memory():  # an unbounded read (the bug) fails here, not on the machine
        resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))

    config = "/dev/zero" if via == "--config" else str(
        _config_naming_table(tmp_path, Path("/dev/zero")))
    run = subprocess.run([sys.executable, "-m", "gyroctl", "design-check", "--preset",
                          "benchmark", "--config", config], capture_output=True, text=True,
                         timeout=120, preexec_fn=limit_memory)
    assert run.returncode == EXIT_USAGE, run.stderr
    assert run.stderr == f"gyroctl: error: {via}: /dev/zero is a character device, not a " \
        "regular file\n"


def test_a_config_above_the_cap_is_refused_and_one_at_the_cap_read(capsys, tmp_path):
    at_cap = tmp_path / "at.toml"
    at_cap.write_bytes(b"#" * (MAX_CONFIG_BYTES - 1) + b"\n")
    assert gyroctl.load_scenario("benchmark", at_cap) == gyroctl.load_scenario("benchmark")
    over = tmp_path / "over.toml"
    over.write_bytes(b"#" * MAX_CONFIG_BYTES + b"\n")
    assert main(["design-check", "--preset", "benchmark", "--config", str(over)]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err == f"gyroctl: error: --config: {over} is 1,048,577 bytes; at most 1 MiB\n"
    with pytest.raises(ConfigError, match="^config: .* at most 1 MiB"):
        gyroctl.load_scenario("benchmark", over)


def test_a_rate_table_above_the_cap_is_refused(tmp_path, raises_field):
    big = tmp_path / "big.csv"
    with big.open("wb") as f:
        f.write(b"0,100\n0.001,110\n")
        f.truncate(MAX_TABLE_BYTES + 1)  # sparse: no 8 MiB written
    with raises_field(ParameterError, "rate.file") as info:
        gyroctl.rate.RateSettings("table", file=str(big))
    assert "at most 8 MiB" in str(info.value)


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs /proc")
def test_the_read_is_bounded_even_where_the_size_is_wrong():
    # /proc files are regular files whose size says 0: the read itself must stop.
    assert os.stat("/proc/self/status").st_size == 0
    with pytest.raises(ParameterError, match="^x: /proc/self/status is more than 100 bytes"):
        _files.read_user_text("x", "/proc/self/status", 100)
    assert "Name:" in _files.read_user_text("x", "/proc/self/status", 1 << 20)

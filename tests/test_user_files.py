"""The files a user names (issue 19): a written scenario reloads from any directory, and
config files and rate tables are read as bounded regular files."""

from __future__ import annotations

import numpy as np

import gyroctl
from gyroctl.cli import EXIT_OK, main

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

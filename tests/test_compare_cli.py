"""``gyroctl compare`` and ``gyroctl monte-carlo`` end to end: files, tables, exit codes.

Horizons of 0.2-0.3 time units on coarse output grids keep each command to a few
seconds; figures are drawn in one test only (they cost more than the runs).
"""

from __future__ import annotations

import csv
import io
import json

import pytest

from gyroctl import cli
from gyroctl.cli import EXIT_OK, EXIT_USAGE, main
from gyroctl.config import PRESETS
from gyroctl.report.studies import comparison_files, monte_carlo_files
from gyroctl.studies.compare import COLUMNS
from gyroctl.studies.conditions import CONDITIONS

FAST = "[simulation]\nt_final = 0.3\nn_points = 301\n"
DIVERGING = FAST + "divergence_bound = 100.0\n[sliding]\npoles = [50.0, 60.0, 70.0, 80.0]\n"


@pytest.fixture
def fast(write_config):
    return write_config(FAST, "fast.toml")


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(err: str, *needles: str) -> None:
    assert err.startswith("gyroctl: error: ") and err.count("\n") == 1, err
    for needle in needles:
        assert needle in err, (needle, err)


def snapshot(folder) -> dict:
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in folder.iterdir()}


def test_the_cli_spells_the_conditions_of_the_library():
    assert cli._CONDITIONS == CONDITIONS


# ------------------------------------------------------------------ compare


def test_compare_writes_every_file_and_prints_the_table(tmp_path, fast, capsys):
    out = tmp_path / "cmp"
    code, stdout, err = run(capsys, "compare", "--controller", "both", "--preset", "benchmark", "--config", fast,
                            "--out", out)
    assert code == EXIT_OK
    expected = comparison_files(out, CONDITIONS, plots=True)
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in expected)
    assert all(p.stat().st_size > 0 for p in expected)
    assert all(p.read_bytes().startswith(b"\x89PNG") for p in expected if p.suffix == ".png")
    data = json.loads((out / "comparison.json").read_text())
    rows = data["rows"]
    assert len(rows) == 4 * len(CONDITIONS)
    with open(out / "comparison.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        assert reader.fieldnames == list(COLUMNS)
        assert [(r["condition"], r["method"], r["data"]) for r in reader] == [
            (r["condition"], r["method"], r["data"]) for r in rows]
    assert (out / "comparison.md").read_text().startswith("# gyroctl compare: benchmark")
    # the printed table is the library's text table
    lines = stdout.splitlines()
    assert lines[0] == "gyroctl compare: benchmark + fast.toml, t_final = 0.3"
    assert lines[1].split()[:2] == ["condition", "method"]
    table = lines[3:3 + len(rows)]
    assert [line.split()[0] for line in table] == [r["condition"] for r in rows]
    assert lines[3 + len(rows)] == ""
    assert lines[-1] == f"wrote {len(expected)} files to {out}/"
    assert max(map(len, lines[:-1])) <= 100
    # the saved scenario reproduces the study's (horizon included)
    from gyroctl import load_scenario

    saved = load_scenario("fei2012", out / "comparison_scenario.toml")
    assert saved == load_scenario("benchmark", fast)
    # stderr: the short horizon's low-excitation warning, one line, nothing else
    assert err.startswith("gyroctl: warning: 8 of 8 runs excite") and err.count("\n") == 1


# fei2012 by default; the other presets (~3 s each) with -m slow.
@pytest.mark.parametrize("preset", [p if p == "fei2012" else pytest.param(p, marks=pytest.mark.slow)
                                    for p in sorted(PRESETS)])
def test_compare_runs_on_every_preset(tmp_path, capsys, preset):
    out = tmp_path / preset
    code, stdout, err = run(capsys, "compare", "--controller", "both", "--preset", preset, "--t-final", "0.2",
                            "--no-plots", "--out", out)
    assert code == EXIT_OK, err
    assert sorted(p.name for p in out.iterdir()) == sorted(
        p.name for p in comparison_files(out, CONDITIONS, plots=False))
    assert stdout.startswith(f"gyroctl compare: {preset}, t_final = 0.2\n")
    assert "diverged" not in stdout


def test_compare_json_prints_the_written_json(tmp_path, fast, capsys):
    out = tmp_path / "cmp"
    code, stdout, _ = run(capsys, "compare", "--controller", "both", "--preset", "benchmark", "--config", fast,
                          "--scenarios", "both", "--no-plots", "--json", "--out", out)
    assert code == EXIT_OK
    assert stdout == (out / "comparison.json").read_text()
    assert [r["condition"] for r in json.loads(stdout)["rows"]] == ["both"] * 4


@pytest.mark.parametrize("value", ["nominal,bogus", "", "both,both"])
def test_bad_scenarios_exit_2_naming_the_option(tmp_path, capsys, value):
    out = tmp_path / "cmp"
    code, stdout, err = run(capsys, "compare", "--controller", "both", "--scenarios", value, "--out", out)
    assert code == EXIT_USAGE and stdout == ""
    assert_one_line_error(err, "--scenarios")
    assert not out.exists()


@pytest.mark.parametrize("argv, needle", [
    (["--preset", "nope"], "nope"),
    (["--t-final", "-1"], "--t-final"),
    (["--t-final", "nan"], "--t-final"),
])
def test_bad_scenario_options_exit_2(tmp_path, capsys, argv, needle):
    out = tmp_path / "cmp"
    code, _, err = run(capsys, "compare", "--controller", "both", *argv, "--out", out)
    assert code == EXIT_USAGE
    assert_one_line_error(err, needle)
    assert not out.exists()


def test_existing_outputs_need_force_and_stay_untouched(tmp_path, fast, capsys):
    out = tmp_path / "cmp"
    base = ["compare", "--controller", "both", "--preset", "benchmark", "--config", fast, "--scenarios", "nominal",
            "--out", out]
    assert run(capsys, *base)[0] == EXIT_OK
    assert len(list(out.glob("*.png"))) == 3
    before = snapshot(out)
    inode = (out / "comparison.csv").stat().st_ino
    code, stdout, err = run(capsys, *base, "--no-plots")
    assert code == EXIT_USAGE and stdout == ""
    assert_one_line_error(err, "--out", "--force")
    assert snapshot(out) == before  # nothing rewritten, nothing added
    # with --force the set is replaced as a whole: the old figures go
    assert run(capsys, *base, "--no-plots", "--force")[0] == EXIT_OK
    assert not list(out.glob("*.png"))
    # rewritten: a new file renamed into place (a new inode), not the old one kept
    assert (out / "comparison.csv").stat().st_ino != inode
    assert not list(out.glob(".*.tmp"))


def test_a_diverging_controller_is_a_warning_and_a_row(tmp_path, write_config, capsys):
    config = write_config(DIVERGING, "diverging.toml")
    out = tmp_path / "cmp"
    code, stdout, err = run(capsys, "compare", "--controller", "both", "--preset", "benchmark", "--config", config,
                            "--scenarios", "nominal,disturbed", "--no-plots", "--out", out)
    assert code == EXIT_OK
    warnings = [line for line in err.splitlines() if "recorded as diverged" in line]
    assert len(warnings) == 2 and all(w.startswith("gyroctl: warning: ") for w in warnings)
    assert "nominal/sliding" in warnings[0] and "disturbed/sliding" in warnings[1]
    assert stdout.count("diverged") == 4  # the sliding rows and their least-squares rows
    rows = json.loads((out / "comparison.json").read_text())["rows"]
    assert [r["status"] for r in rows] == ["ok", "diverged", "ok", "diverged"] * 2


# ------------------------------------------------------------------ monte-carlo


def test_monte_carlo_is_the_same_with_one_and_two_workers(tmp_path, capsys):
    outs = {}
    for workers in (1, 2):
        out = tmp_path / f"mc{workers}"
        code, stdout, err = run(capsys, "monte-carlo", "--controller", "both", "--preset", "benchmark", "--runs", "4",
                                "--t-final", "0.2", "--workers", workers, "--out", out)
        assert code == EXIT_OK, err
        outs[workers] = (out, stdout)
    (one, text1), (two, text2) = outs[1], outs[2]
    names = sorted(p.name for p in monte_carlo_files(one))
    assert sorted(p.name for p in one.iterdir()) == names
    for name in names:  # exact: runs are stored by index, whatever completes first
        assert (one / name).read_bytes() == (two / name).read_bytes(), name
    assert text1.replace(str(one), "") == text2.replace(str(two), "")
    lines = text1.splitlines()
    assert lines[0].startswith("gyroctl monte-carlo: benchmark, 4 runs x 2 controller(s)")
    assert max(map(len, lines[:-1])) <= 100
    summary = json.loads((one / "montecarlo_summary.json").read_text())
    assert summary["n_runs"] == 4 and set(summary["summary"]) == {"adaptive", "sliding"}
    runs = list(csv.DictReader(io.StringIO((one / "montecarlo_runs.csv").read_text())))
    assert [(r["run"], r["controller"]) for r in runs] == [
        (str(i), c) for i in range(4) for c in ("adaptive", "sliding")]
    median = next(line for line in lines if line.startswith("rms_e_norm")).split()[1]
    assert float(median) == pytest.approx(
        summary["summary"]["adaptive"]["metrics"]["rms_e_norm"]["median"], rel=5e-3)


@pytest.mark.parametrize("argv, needle", [
    (["--runs", "0"], "--runs"),
    (["--seed", "-1"], "--seed"),
    (["--workers", "0"], "--workers"),
    (["--vary", "nothing"], "--vary"),
])
def test_monte_carlo_bad_options_exit_2(tmp_path, capsys, argv, needle):
    out = tmp_path / "mc"
    code, _, err = run(capsys, "monte-carlo", "--controller", "both", *argv, "--out", out)
    assert code == EXIT_USAGE
    assert_one_line_error(err, needle)
    assert not out.exists()


def test_monte_carlo_of_an_undisturbed_scenario_points_to_vary(tmp_path, write_config,
                                                               capsys):
    config = write_config("[disturbance]\nmatched_std = 0.0\n")
    code, _, err = run(capsys, "monte-carlo", "--controller", "both", "--config", config, "--runs", "1",
                       "--t-final", "0.1", "--out", tmp_path / "mc")
    assert code == EXIT_USAGE
    assert_one_line_error(err, "disturbance.matched_std", "--vary uncertainty")


def test_monte_carlo_existing_outputs_need_force(tmp_path, capsys):
    out = tmp_path / "mc"
    out.mkdir()
    (out / "montecarlo_runs.csv").write_text("keep me\n")
    code, _, err = run(capsys, "monte-carlo", "--controller", "both", "--preset", "benchmark", "--runs", "1",
                       "--out", out)
    assert code == EXIT_USAGE
    assert_one_line_error(err, "--force")
    assert (out / "montecarlo_runs.csv").read_text() == "keep me\n"


def test_progress_lines_on_a_terminal_only(tmp_path, fast, capsys, monkeypatch):
    import sys

    compare = ["compare", "--controller", "both", "--preset", "benchmark", "--config", fast, "--scenarios", "nominal",
               "--no-plots"]
    mc = ["monte-carlo", "--controller", "both", "--preset", "benchmark", "--runs", "1", "--t-final", "0.1",
          "--controller", "adaptive", "--workers", "1"]
    assert run(capsys, *compare, "--out", tmp_path / "a")[0] == EXIT_OK
    assert run(capsys, *mc, "--out", tmp_path / "b")[0] == EXIT_OK
    assert "\r" not in capsys.readouterr().err  # not a terminal: no progress line
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    code, stdout, err = run(capsys, *compare, "--out", tmp_path / "c")
    assert code == EXIT_OK and "\r" not in stdout
    assert "nominal/sliding 100.0 %  (run 2 of 2)" in err
    assert err.rstrip(" \r").count("\r") >= 2 and "\r" + " " * 20 in err  # cleared at the end
    code, _, err = run(capsys, *mc, "--out", tmp_path / "d")
    assert code == EXIT_OK and "1 / 1 runs" in err


def test_a_file_of_another_condition_is_refused_before_any_run(tmp_path, capsys, monkeypatch):
    out = tmp_path / "study"
    out.mkdir()
    (out / "compare_disturbed_tracking_error.png").write_bytes(b"keep me")
    ran = []
    import gyroctl.studies.compare

    monkeypatch.setattr(gyroctl.studies.compare, "compare", lambda *a, **k: ran.append(1))
    code, stdout, err = run(capsys, "compare", "--controller", "both", "--preset", "benchmark", "--scenarios",
                            "nominal", "--t-final", "0.2", "--no-plots", "--out", out)
    assert code == EXIT_USAGE and ran == []
    assert_one_line_error(err, "--out", "--force")
    assert (out / "compare_disturbed_tracking_error.png").read_bytes() == b"keep me"

"""``gyroctl simulate`` end to end: files, exit codes, no half-written output."""

from __future__ import annotations

import json

import numpy as np
import pytest

import gyroctl.simulation
from gyroctl.cli import EXIT_DIVERGED, EXIT_OK, EXIT_USAGE, main
from gyroctl.report import files as output_module

# Short horizon and coarse output grid keep each run to about a second.
FAST = "[simulation]\nt_final = 0.2\nn_points = 41\n"


@pytest.fixture
def fast_config(tmp_path):
    path = tmp_path / "fast.toml"
    path.write_text(FAST)
    return path


def test_simulate_both_writes_every_file(tmp_path, fast_config, capsys):
    out = tmp_path / "out"
    code = main(["simulate", "--preset", "benchmark", "--config", str(fast_config),
                 "--controller", "both", "--out", str(out)])
    assert code == EXIT_OK
    names = sorted(p.name for p in out.iterdir())
    for c in ("adaptive", "sliding"):
        assert f"{c}.npz" in names and f"{c}_summary.json" in names
        for fig in ("tracking_error", "omega_z", "parameters", "control_input"):
            assert f"{c}_{fig}.png" in names
    assert "sliding_sliding_surface.png" in names
    assert "adaptive_sliding_surface.png" not in names
    assert not [n for n in names if n.endswith(".tmp")]
    data = np.load(out / "sliding.npz")
    n = len(data["t"])
    assert n == 41
    assert data["X"].shape == (n, 4) and data["Xm"].shape == (n, 4)
    assert data["u"].shape == (n, 2) and data["K"].shape == (n, 2, 4)
    assert data["s"].shape == (n, 2) and data["omega_z_hat"].shape == (n,)
    assert "s" not in np.load(out / "adaptive.npz")
    summary = json.loads((out / "adaptive_summary.json").read_text())
    keys = {"dxx", "dyy", "dxy", "wx2", "wy2", "wxy", "omega_z"}
    assert summary["controller"] == "adaptive"
    assert summary["t_final"] == pytest.approx(0.2)
    for part in ("truth", "final_estimates"):
        assert set(summary[part]) == {"nondimensional", "si"}
        assert set(summary[part]["nondimensional"]) == keys
        assert set(summary[part]["si"]) == keys
    # The SI value is the non-dimensional one times m * w0**k: checked for omega_z (k = 1).
    w0 = 1000.0
    assert summary["truth"]["si"]["omega_z"] == pytest.approx(
        w0 * summary["truth"]["nondimensional"]["omega_z"], rel=1e-12)
    assert summary["rms_tracking_error"] >= 0.0
    assert summary["max_abs_tracking_error_final"] >= 0.0
    # Each controller's saved scenario is the one that ran: loading it as a config on
    # the other preset gives the same scenario, horizon included.
    from gyroctl import load_scenario

    saved = load_scenario("fei2012", out / "sliding_scenario.toml")
    assert saved == load_scenario("benchmark", fast_config)
    assert saved.simulation.t_final == pytest.approx(0.2)


def test_t_final_override_is_the_saved_horizon(tmp_path, fast_config, capsys):
    out = tmp_path / "out"
    assert main(["simulate", "--preset", "benchmark", "--config", str(fast_config),
                 "--controller", "adaptive", "--t-final", "0.1", "--no-plots",
                 "--out", str(out)]) == EXIT_OK
    from gyroctl import load_scenario

    saved = load_scenario("benchmark", out / "adaptive_scenario.toml")
    assert saved.simulation.t_final == 0.1
    summary = json.loads((out / "adaptive_summary.json").read_text())
    assert summary["t_final"] == pytest.approx(0.1)


def test_force_replaces_the_whole_set_of_a_controller(tmp_path, fast_config, capsys):
    out = tmp_path / "out"
    base = ["simulate", "--preset", "benchmark", "--config", str(fast_config), "--out", str(out)]
    assert main(base + ["--controller", "both"]) == EXIT_OK
    sliding_before = (out / "sliding.npz").read_bytes()
    assert main(base + ["--controller", "adaptive", "--no-plots", "--force"]) == EXIT_OK
    # the adaptive figures of the earlier run are gone; the sliding set is untouched
    assert not list(out.glob("adaptive_*.png"))
    assert (out / "sliding.npz").read_bytes() == sliding_before


def test_output_files_are_not_private(tmp_path, fast_config, capsys):
    import os
    import stat

    out = tmp_path / "out"
    old = os.umask(0o022)
    try:
        assert main(["simulate", "--preset", "benchmark", "--config", str(fast_config),
                     "--controller", "adaptive", "--no-plots", "--out", str(out)]) == EXIT_OK
    finally:
        os.umask(old)
    assert stat.S_IMODE((out / "adaptive.npz").stat().st_mode) == 0o644


@pytest.mark.parametrize("make_out", [
    lambda tmp: tmp / "afile" / "sub",   # below a regular file
    lambda tmp: tmp / "afile",           # a regular file itself
])
def test_unusable_out_exits_2_before_simulating(tmp_path, fast_config, capsys, make_out):
    (tmp_path / "afile").write_text("not a folder")
    code = main(["simulate", "--preset", "benchmark", "--config", str(fast_config),
                 "--out", str(make_out(tmp_path))])
    err = capsys.readouterr().err
    assert code == EXIT_USAGE
    assert "--out" in err and "Traceback" not in err and "simulated" not in err


def test_existing_output_needs_force(tmp_path, fast_config, capsys):
    out = tmp_path / "out"
    args = ["simulate", "--preset", "benchmark", "--config", str(fast_config),
            "--controller", "adaptive", "--out", str(out), "--no-plots"]
    assert main(args) == EXIT_OK
    before = (out / "adaptive.npz").read_bytes()
    capsys.readouterr()
    assert main(args) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "--force" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert (out / "adaptive.npz").read_bytes() == before
    assert main(args + ["--force"]) == EXIT_OK


def test_divergence_exits_3_and_writes_nothing(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    # Negative damping: Am + B Kf has eigenvalues 5 +- 4.5j (x) and 5 +- 2.2j (y) and blows up.
    cfg.write_text(
        "[simulation]\nt_final = 50.0\nn_points = 41\ndivergence_bound = 100.0\n"
        "[adaptive]\nKf = [[0.0, 10.0, 0.0, 0.0], [0.0, 0.0, 0.0, 10.0]]\nM = 0.0\n"
        "[disturbance]\nmatched_std = 0.0\n")
    out = tmp_path / "out"
    code = main(["simulate", "--preset", "benchmark", "--config", str(cfg),
                 "--controller", "adaptive", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == EXIT_DIVERGED
    assert "adaptive" in err and "diverged at t =" in err and "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


def test_failed_render_leaves_nothing(tmp_path, fast_config, monkeypatch, capsys):
    def boom(result, name):
        raise RuntimeError("render failed")

    monkeypatch.setattr(output_module, "_render_png", boom)
    out = tmp_path / "out"
    # An internal error: exit 4 with a one-line report (issue 14), never a traceback.
    code = main(["simulate", "--preset", "benchmark", "--config", str(fast_config),
                 "--controller", "adaptive", "--out", str(out)])
    assert code == 4
    assert "internal error, please report" in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("args, needle", [
    (["--t-final", "-1"], "--t-final"),
    (["--t-final", "nan"], "--t-final"),
    (["--controller", "pid"], "--controller"),
    (["--preset", "nope"], "preset"),
])
def test_bad_arguments_exit_2(tmp_path, capsys, args, needle):
    code = main(["simulate", "--out", str(tmp_path / "o")] + args)
    err = capsys.readouterr().err
    assert code == EXIT_USAGE
    assert needle in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_out_is_required(capsys):
    assert main(["simulate"]) == EXIT_USAGE
    assert "--out" in capsys.readouterr().err


def test_discontinuous_law_is_refused_before_any_run(tmp_path, capsys):
    # epsilon = 0: BDF returns spurious results and the other solvers stall (measured),
    # so simulate refuses it, naming the key, before simulating the adaptive loop.
    cfg = tmp_path / "eps0.toml"
    cfg.write_text(FAST + "[sliding]\nepsilon = 0.0\n")
    out = tmp_path / "out"
    code = main(["simulate", "--preset", "benchmark", "--config", str(cfg), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == EXIT_USAGE
    assert "sliding.epsilon" in err and "adaptive: simulated" not in err
    assert not out.exists()


def test_invalid_drawn_plant_is_named_in_design_check_and_simulate(tmp_path, capsys):
    # |dxy| near the PSD limit of the nominal damping matrix: the +-10 % draw crosses it.
    cfg = tmp_path / "dxy.toml"
    cfg.write_text(FAST + "[plant]\ndxy = 1.79e-6\n")
    assert main(["design-check", "--preset", "benchmark", "--config", str(cfg)]) == 1
    assert "FAIL  true_plant_valid" in capsys.readouterr().out
    code = main(["simulate", "--preset", "benchmark", "--config", str(cfg),
                 "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == EXIT_USAGE and "uncertainty" in err and "drawn true plant" in err


def test_version_and_help_return_0(capsys):
    assert main(["--version"]) == EXIT_OK
    assert main(["simulate", "--help"]) == EXIT_OK
    assert "--controller" in capsys.readouterr().out


def test_progress_is_shown_on_a_terminal_only(tmp_path, fast_config, capsys, monkeypatch):
    import sys

    args = ["simulate", "--preset", "benchmark", "--config", str(fast_config),
            "--controller", "adaptive", "--no-plots"]
    assert main(args + ["--out", str(tmp_path / "a")]) == EXIT_OK
    assert "%" not in capsys.readouterr().err  # not a terminal: no progress line
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert main(args + ["--out", str(tmp_path / "b")]) == EXIT_OK
    err = capsys.readouterr().err
    assert "100.0 %" in err and "adaptive: simulated in" in err


def test_simulate_builds_the_last_law_first_and_reports_the_first_law_s_error():
    from gyroctl.cli import _build_last_first

    built = []

    def build(scenario, law):
        built.append(law)
        if law in ("b", "c"):
            raise ValueError(f"{law} failed")
        return law.upper()

    assert _build_last_first(None, ["a", "d"], build) == ["A", "D"]
    assert built == ["d", "a"]  # the last first: its compile starts before the others
    built.clear()
    with pytest.raises(ValueError, match="b failed"):  # the first law's, not c's
        _build_last_first(None, ["a", "b", "c"], build)
    assert built == ["c", "b", "a"]  # every law built


def test_a_law_still_compiling_runs_last_and_the_outputs_keep_the_order(tmp_path,
                                                                        monkeypatch):
    import gyroctl.warmup as warmup

    ran = []
    real = gyroctl.simulation.run_closed_loop

    def run(loop, **kw):
        ran.append(loop.controller)
        return real(loop, **kw)
    monkeypatch.setattr(gyroctl.simulation, "run_closed_loop", run)
    monkeypatch.setattr(warmup, "pending", lambda law: law == "adaptive")
    code = main(["simulate", "--preset", "benchmark", "--controller", "adaptive,sliding",
                 "--t-final", "0.3", "--no-plots", "--out", str(tmp_path)])
    assert code == 0
    assert ran == ["sliding", "adaptive"]
    assert {p.name for p in tmp_path.glob("*.npz")} == {"adaptive.npz", "sliding.npz"}

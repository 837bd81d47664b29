"""The open architecture: the registry, plug-in laws, numerical Jacobians, one source of truth."""

from __future__ import annotations

import csv
import dataclasses
import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gyroctl
from gyroctl.blocks import NumericalJacobianWarning, fuse
from gyroctl.cli import main
from gyroctl.config import scenario_from_dict
from gyroctl.controllers import load_plugin
from gyroctl.metrics import LowExcitationWarning
from gyroctl.simulation import build_closed_loop, run_closed_loop

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "custom_controller.py"


@pytest.fixture(scope="module")
def plugin():
    load_plugin(EXAMPLE)  # registers "normalised"
    yield gyroctl.get_controller("normalised")
    # The registry is per process: leave the rest of the suite the built-in laws only.
    gyroctl.unregister_controller("normalised")


def test_three_built_in_laws_listed_name_first(capsys):
    assert main(["controllers"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines][:3] == ["adaptive", "sliding", "composite"]
    assert gyroctl.controller_names()[:3] == ("adaptive", "sliding", "composite")


def test_registry_refuses_bad_names_and_duplicates():
    class Bad(gyroctl.Controller):
        name = "all"
    with pytest.raises(gyroctl.ParameterError, match="controller.name"):
        gyroctl.register_controller(Bad)

    class Twin(gyroctl.Controller):
        name = "adaptive"
    with pytest.raises(gyroctl.ParameterError, match="already registered"):
        gyroctl.register_controller(Twin)
    with pytest.raises(gyroctl.ParameterError, match="controller"):
        gyroctl.simulate(gyroctl.load_scenario("benchmark"), "pid", t_final=0.1)


def test_resolve_all_and_lists():
    assert gyroctl.resolve_controllers("all") == gyroctl.controller_names()
    assert gyroctl.resolve_controllers("both") == ("adaptive", "sliding")
    assert gyroctl.resolve_controllers(["sliding", "composite"]) == ("sliding", "composite")
    with pytest.raises(gyroctl.ParameterError, match="twice"):
        gyroctl.resolve_controllers("adaptive,adaptive")


def test_plugin_law_runs_through_the_api_compare_and_cli(plugin, tmp_path, capsys):
    scenario = gyroctl.load_scenario("benchmark-identify")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumericalJacobianWarning)
        r = gyroctl.simulate(scenario, "normalised", t_final=1.0)
        assert r.controller == "normalised" and np.all(np.isfinite(r.X))
        assert set(r.estimates) == set(gyroctl.PARAMETER_NAMES)
        warnings.simplefilter("ignore", LowExcitationWarning)
        study = gyroctl.compare(scenario, ["nominal"], t_final=0.5,
                                controllers=["adaptive", "normalised"], baseline=False)
    assert [row["method"] for row in study.rows()] == ["adaptive", "normalised"]
    out = tmp_path / "run"
    code = main(["--plugin", str(EXAMPLE), "simulate", "--preset", "benchmark-identify",
                 "--controller", "normalised", "--t-final", "0.5", "--no-plots",
                 "--out", str(out)])
    assert code == 0
    summary = json.loads((out / "normalised_summary.json").read_text())
    assert summary["controller"] == "normalised"


def test_plugin_law_runs_in_worker_processes(plugin):
    scenario = gyroctl.load_scenario("benchmark")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mc = gyroctl.monte_carlo(scenario, "normalised", 2, t_final=0.3, max_workers=2,
                                 window=(0.0, 0.3))
    assert mc.summary["normalised"]["n_runs"] == 2


def test_numerical_jacobian_gives_the_same_trajectory():
    # The adaptive law with its Jacobians removed: the fused engine differentiates it
    # numerically. LSODA's Jacobian only steers Newton's iteration, so both runs meet
    # rtol 1e-6 and agree to a few times that of max|X| (measured 4e-7).
    scenario = gyroctl.load_scenario("benchmark")
    exact = build_closed_loop(scenario, "adaptive", 2.0)
    numeric = build_closed_loop(scenario, "adaptive", 2.0)
    ctrl = dataclasses.replace(numeric.blocks[-1], name="adaptive_fd", update_jacobian=None,
                               output_jacobian=None)
    with pytest.warns(NumericalJacobianWarning, match="adaptive_fd"):
        numeric.fused = fuse(numeric.blocks[:-1] + (ctrl,), numeric.output_names)
    J_exact = exact.fused.jacobian(0.3, exact.x0 + 0.1)
    J_fd = numeric.fused.jacobian(0.3, exact.x0 + 0.1)
    # central differences: truncation ~ h^2 f''' with h = eps^(1/3) ~ 6e-6, relative
    assert_allclose(J_fd, J_exact, rtol=1e-6, atol=1e-6 * np.abs(J_exact).max())
    a = run_closed_loop(exact)
    b = run_closed_loop(numeric)
    assert_allclose(b.X[-1], a.X[-1], rtol=0, atol=1e-4 * np.abs(a.X).max())


def test_replace_edits_survive_everywhere():
    s = gyroctl.load_scenario("fei2012")
    s2 = dataclasses.replace(s, adaptive=dataclasses.replace(s.adaptive, M=5.0))
    assert np.array_equal(s2.adaptive.M, 5.0 * np.eye(2))
    assert s2 != s
    assert np.array_equal(build_closed_loop(s2, "adaptive").design.M, 5.0 * np.eye(2))
    assert np.array_equal(build_closed_loop(s2, "adaptive", t_final=1.0).design.M,
                          5.0 * np.eye(2))
    again = gyroctl.config.tomllib.loads(gyroctl.scenario_to_toml(s2))
    assert scenario_from_dict(again) == s2
    assert s2.with_overrides({"simulation": {"t_final": 1.0}}).adaptive.M[0, 0] == 5.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LowExcitationWarning)
        study = gyroctl.compare(s2, ["nominal"], t_final=0.2, controllers=["adaptive"],
                                baseline=False)
    assert study.results[("nominal", "adaptive")].scenario.adaptive.M[0, 0] == 5.0


def test_summary_and_csv_rms_tracking_error_agree(tmp_path):
    out = tmp_path / "study"
    assert main(["compare", "--preset", "benchmark", "--controller", "adaptive",
                 "--scenarios", "nominal", "--t-final", "1", "--no-plots",
                 "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "comparison.csv").open()))
    row = next(r for r in rows if r["method"] == "adaptive")
    csv_rms = float(row["rms_tracking_error"])
    assert csv_rms == float(row["rms_e_norm"])
    run = tmp_path / "run"
    assert main(["simulate", "--preset", "benchmark", "--controller", "adaptive",
                 "--config", str(_nominal(tmp_path)), "--t-final", "1", "--no-plots",
                 "--out", str(run)]) == 0
    summary = json.loads((run / "adaptive_summary.json").read_text())
    # the same run, the same function: equal to the last bit the CSV writes (repr)
    assert summary["rms_tracking_error"] == csv_rms


def _nominal(tmp_path):
    path = tmp_path / "nominal.toml"
    path.write_text("[uncertainty]\nenabled = false\n"
                    "[disturbance]\nmatched_std = 0.0\nunmatched_std = 0.0\n")
    return path


def test_custom_controller_example_runs_as_a_script(tmp_path):
    done = subprocess.run([sys.executable, str(EXAMPLE), "--t-final", "0.5", "--out",
                           str(tmp_path)], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "normalised: omega_z estimate" in done.stdout


def test_every_study_reports_progress_as_done_and_total():
    # One signature, progress(done, total), for simulate, compare and Monte Carlo.
    scenario = gyroctl.load_scenario("benchmark")
    calls = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LowExcitationWarning)
        gyroctl.compare(scenario, ["nominal", "both"], t_final=0.2, baseline=False,
                        controllers=["adaptive", "sliding"],
                        progress=lambda done, total: calls.append((done, total)))
    assert calls and all(total == pytest.approx(4 * 0.2) for _, total in calls)
    done = [d for d, _ in calls]
    assert done == sorted(done) and 0.0 < done[-1] <= 4 * 0.2
    steps = []
    gyroctl.simulate(scenario, "adaptive", t_final=0.2,
                     progress=lambda done, total: steps.append((done, total)))
    assert steps[-1] == (0.2, 0.2)


# ----------------------------------------------------------- what a plug-in author hits

def _law(name, **attrs):
    """A minimal valid law (the adaptive law's block under another name), with changes."""
    adaptive = gyroctl.get_controller("adaptive")

    @dataclasses.dataclass(frozen=True)
    class Settings:
        """Settings.

        Parameters
        ----------
        M : float
            Adaptation gain.
        """

        M: float = 20.0

    def block(self, context, design, settings):
        s = gyroctl.AdaptiveSettings(poles=(-1.0, -2.0, -3.0, -4.0), M=settings.M)
        d = gyroctl.design_adaptive_gains(context.Am, context.B, s)
        b = adaptive.block(context, d, s)
        return dataclasses.replace(b, name=self.name)

    namespace = {"name": name, "description": "a test law", "Settings": Settings,
                 "block": block}
    namespace.update(attrs)
    return type(f"Law_{name}", (gyroctl.Controller,), namespace)


@pytest.fixture
def registered():
    names = []

    def register(law):
        names.append(law.name)
        return gyroctl.register_controller(law)

    yield register
    for n in names:
        gyroctl.unregister_controller(n)


def test_a_scenario_does_not_carry_the_defaults_of_other_laws(registered):
    registered(_law("extra_law"))
    s = gyroctl.load_scenario("benchmark")
    assert "extra_law" not in s.to_dict()  # written files reload without the plug-in
    assert s.settings("extra_law").M == 20.0  # it runs with its defaults
    gyroctl.unregister_controller("extra_law")
    assert s == gyroctl.load_scenario("benchmark")
    assert scenario_from_dict(s.to_dict()) == s


def test_a_scenario_is_frozen_and_pickles():
    import pickle

    s = gyroctl.load_scenario("fei2012-identify")
    with pytest.raises(TypeError):
        s.controllers["adaptive"] = s.sliding
    assert pickle.loads(pickle.dumps(s)) == s


def test_section_kinds_come_from_the_annotations():
    @dataclasses.dataclass(frozen=True)
    class S:
        gain: float = 1
        poles: tuple | None = None
        M: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(2))
        n: int = 3
        required: float = dataclasses.field(default=0.0)

    law = _law("kinds", Settings=S)()
    kinds = {k: v.kind for k, v in law.section_keys().items()}
    assert kinds == {"gain": "number", "poles": "array", "M": "gain", "n": "integer",
                     "required": "number"}


def test_incomplete_laws_are_refused_when_registered():
    with pytest.raises(gyroctl.ParameterError, match="no_settings.Settings"):
        gyroctl.register_controller(_law("no_settings", Settings=int))
    with pytest.raises(gyroctl.ParameterError, match="no_block.block"):
        gyroctl.register_controller(_law("no_block", block=gyroctl.Controller.block))
    for name in ("gyro", "x", "settings", "ux"):
        with pytest.raises(gyroctl.ParameterError, match="not a usable law name"):
            gyroctl.register_controller(_law(name))
    with pytest.raises(gyroctl.ParameterError, match="built-in"):
        gyroctl.register_controller(_law("adaptive"), replace=True)


def test_a_failing_law_is_one_line_error_naming_it(registered, capsys, tmp_path):
    def design(self, context, settings):
        raise ValueError("boom")
    registered(_law("broken", design=design))
    assert main(["design-check", "--preset", "benchmark", "--controller", "broken"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["gyroctl: error: broken.design: the law's design failed: ValueError: boom"]


def test_a_malformed_block_is_refused_before_the_run(registered):
    scenario = gyroctl.load_scenario("benchmark")

    def short_output(self, context, design, settings):
        b = _law("x").block(self, context, None, settings)  # a law without a design
        return dataclasses.replace(b, output=lambda t, x, u, p: np.zeros(3))
    registered(_law("short", block=short_output))
    with pytest.raises(gyroctl.ParameterError, match=r"short.block: its output function "
                       r"returns shape \(3,\)"):
        gyroctl.simulate(scenario, "short", t_final=0.1)


def test_a_law_without_gain_states_warns_and_draws_its_estimates(registered, tmp_path):
    def block(self, context, design, settings):
        b = _law("x").block(self, context, None, settings)  # a law without a design
        return dataclasses.replace(b, states=tuple(f"theta{i}" for i in range(8)))
    registered(_law("theta_law", block=block))
    with pytest.warns(UserWarning, match="every state starts at 0"):
        r = gyroctl.simulate(gyroctl.load_scenario("benchmark"), "theta_law", t_final=0.2)
    assert r.K is None
    from gyroctl.report.figures import draw_figure, figures_for

    for name in figures_for("theta_law"):
        assert draw_figure(r, name) is not None


def test_a_plugin_file_that_registers_nothing_is_refused(tmp_path):
    path = tmp_path / "empty_plugin.py"
    path.write_text("x = 1\n")
    with pytest.raises(gyroctl.ParameterError, match="registers no identification law"):
        load_plugin(path)
    bad = tmp_path / "exits.py"
    bad.write_text("import sys\nsys.exit(3)\n")
    with pytest.raises(gyroctl.ParameterError, match="failed on import: SystemExit"):
        load_plugin(bad)


def test_laws_of_installed_packages_load_through_entry_points(monkeypatch):
    from importlib.metadata import EntryPoint

    from gyroctl.controllers import registry

    ep = EntryPoint(name="ep_law", value="tests_entry_law:Law", group=registry.ENTRY_POINT_GROUP)
    module = type(sys)("tests_entry_law")
    module.Law = _law("ep_law")
    monkeypatch.setitem(sys.modules, "tests_entry_law", module)
    monkeypatch.setattr(registry, "entry_points", lambda group: [ep])
    monkeypatch.setattr(registry, "_ENTRY_POINTS_LOADED", [False])
    try:
        assert "ep_law" in gyroctl.controller_names()
    finally:
        gyroctl.unregister_controller("ep_law")

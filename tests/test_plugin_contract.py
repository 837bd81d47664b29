"""Plug-ins keep working: a law written against the documented API runs unchanged (issue 20, 7).

``tests/plugins/custom_controller_v1.py`` is ``examples/custom_controller.py`` as it
was before the layered-core redesign, kept as written: the names it uses
(``gyroctl.Controller``, ``place_gain``, ``solve_lyapunov``, ``Block``,
``estimate_vector``, ``register_controller`` and the signal-name tuples) are the
plug-in contract. It is loaded both ways an author uses it, by importing it (its
``register_controller`` call) and by ``gyroctl --plugin FILE``, and runs
``design-check``, ``simulate`` and ``compare``. Edit the example freely; never this
fixture.
"""

from __future__ import annotations

import importlib.util
import json
import warnings
from pathlib import Path

import pytest

import gyroctl
from gyroctl.cli import main
from gyroctl.controllers import registry
from gyroctl.report.check import design_text

PLUGIN = Path(__file__).with_name("plugins") / "custom_controller_v1.py"
LAW = "normalised"
T = 0.5  # a short horizon: the law runs, the numbers are not what is tested here

# A law without a Jacobian or compiled kernels on a short horizon: the notes are expected.
pytestmark = [pytest.mark.filterwarnings("ignore::gyroctl.metrics.LowExcitationWarning"),
              pytest.mark.filterwarnings("ignore::gyroctl.compiled.NotCompiledWarning"),
              pytest.mark.filterwarnings("ignore::gyroctl.blocks.NumericalJacobianWarning")]


def _forget_law():
    if LAW in gyroctl.controller_names():
        gyroctl.unregister_controller(LAW)
    path = str(PLUGIN.resolve())
    if path in registry._PLUGIN_FILES:
        registry._PLUGIN_FILES.remove(path)


@pytest.fixture
def imported():
    """The fixture imported as a module: its own ``register_controller`` call registers it."""
    _forget_law()
    spec = importlib.util.spec_from_file_location("custom_controller_v1", PLUGIN)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    yield module
    _forget_law()


@pytest.fixture
def forgotten():
    """No law of the fixture registered before or after: ``--plugin`` must bring it."""
    _forget_law()
    yield
    _forget_law()


def test_the_imported_plug_in_runs_design_check_simulate_and_compare(imported):
    assert LAW in gyroctl.controller_names()
    scenario = gyroctl.load_scenario("benchmark")
    report = gyroctl.check_design(scenario, [LAW])
    assert report.passed
    assert f"{LAW}: " in design_text(report)
    result = gyroctl.simulate(scenario, LAW, t_final=T)
    assert result.controller == LAW and result.t[-1] == pytest.approx(T)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        study = gyroctl.compare(scenario, ["nominal"], t_final=T,
                                controllers=["adaptive", LAW])
    assert [(r["method"], r["status"]) for r in study.rows()] == [
        ("adaptive", "ok"), (LAW, "ok"), ("least-squares", "ok"), ("least-squares", "ok")]


def test_the_plug_in_file_runs_from_the_command_line(forgotten, tmp_path, capsys):
    plugin = ["--plugin", str(PLUGIN)]
    common = ["--preset", "benchmark", "--controller", LAW]
    assert main([*plugin, "design-check", *common]) == 0
    assert "all checks passed" in capsys.readouterr().out
    assert main([*plugin, "design-check", *common, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["passed"] is True
    sim = tmp_path / "sim"
    assert main([*plugin, "simulate", *common, "--t-final", str(T), "--no-plots",
                 "--out", str(sim)]) == 0
    summary = json.loads((sim / f"{LAW}_summary.json").read_text())
    assert summary["controller"] == LAW
    cmp = tmp_path / "cmp"
    assert main([*plugin, "compare", *common, "--scenarios", "nominal", "--t-final", str(T),
                 "--no-plots", "--out", str(cmp)]) == 0
    rows = json.loads((cmp / "comparison.json").read_text())["rows"]
    assert {(r["method"], r["data"], r["status"]) for r in rows} == {
        (LAW, LAW, "ok"), ("least-squares", LAW, "ok")}

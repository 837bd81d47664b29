"""Plug-ins keep working: a law written against the documented API runs unchanged (issue 20, 7).

``tests/plugins/custom_controller_v1.py`` is ``examples/custom_controller.py`` as it
was before the layered-core redesign, kept as written: the names it uses
(``gyroctl.Controller``, ``place_gain``, ``solve_lyapunov``, ``Block``,
``estimate_vector``, ``register_controller`` and the signal-name tuples) are the
plug-in contract. It is loaded both ways an author uses it, by importing it (its
``register_controller`` call) and by ``gyroctl --plugin FILE``, and runs
``design-check``, ``simulate`` and ``compare``. Edit the example freely; never this
fixture.

The rest tests the contract as it stands (issue 20, 4): a law with only its name,
description, settings and block runs; an incomplete law is refused at registration;
the optional capabilities (:mod:`gyroctl.controllers.capabilities`) are found by
their mix-in or by their members; the built-in laws load from one table, on first use.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import gyroctl
from gyroctl.cli import main
from gyroctl.controllers import capabilities as caps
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


# ------------------------------------------------ the small contract and its mix-ins
# A law declares its name, description, Settings and block (and design if it has
# gains); every other capability is a mix-in of gyroctl.controllers.capabilities.


@dataclass(frozen=True)
class _HoldSettings:
    """Section of a law without keys."""


def _hold_block(self, context, design, settings):
    # K held at K(0), no control: the smallest law that runs (no design, no gains read).
    w1_sq, w2_sq = context.reference.x_frequency**2, context.reference.y_frequency**2
    return gyroctl.Block(
        self.name, inputs=gyroctl.STATE_NAMES, states=gyroctl.GAIN_STATE_NAMES,
        outputs=gyroctl.INPUT_NAMES + gyroctl.ESTIMATE_NAMES,
        update=lambda t, k, u, p: np.zeros(8),
        output=lambda t, k, u, p: np.concatenate(
            [np.zeros(2), gyroctl.estimate_vector(k.reshape(2, 4), w1_sq, w2_sq)]))


class _Minimal(gyroctl.Controller):
    name, description, Settings = "minimal_law", "only what the contract requires", \
        _HoldSettings
    block = _hold_block


@pytest.fixture
def registered():
    names = []

    def register(law):
        law = gyroctl.register_controller(law)
        names.append(law.name)
        return law

    yield register
    for n in names:
        gyroctl.unregister_controller(n)


def test_controller_requires_four_members_and_offers_no_capability():
    # The base class holds the required members and the settings' plumbing only.
    for name in ("checks", "describe", "lyapunov", "signals", "figures", "compiled",
                 "search_grid", "candidates", "check_simulation", "long_run_warning"):
        assert not hasattr(gyroctl.Controller, name), name
        assert caps.is_member(name)
    assert caps.capabilities(_Minimal()) == ()


def test_a_law_with_only_the_required_members_runs_everywhere(registered, tmp_path):
    registered(_Minimal)
    scenario = gyroctl.load_scenario("benchmark")
    report = gyroctl.check_design(scenario, ["minimal_law"])
    assert not [c for c in report.checks if c.name.startswith("minimal_law")]
    result = gyroctl.simulate(scenario, "minimal_law", t_final=T)
    assert result.law_signals == () and result.signal_arrays == {}
    assert np.all(np.isnan(result.V))  # no Lyapunov function: nan, as documented
    assert np.all(result.u == 0.0)
    assert main(["simulate", "--preset", "benchmark", "--controller", "minimal_law",
                 "--t-final", str(T), "--no-plots", "--out", str(tmp_path / "sim")]) == 0


@pytest.mark.parametrize("change, field", [
    ({"block": gyroctl.Controller.block}, "block"),
    ({"description": ""}, "description"),
    ({"Settings": dict}, "Settings"),
])
def test_an_incomplete_law_is_refused_at_registration(change, field):
    law = type("Incomplete", (_Minimal,), {"name": "incomplete_law", **change})
    with pytest.raises(gyroctl.ParameterError, match=f"incomplete_law.{field}"):
        gyroctl.register_controller(law)
    assert "incomplete_law" not in gyroctl.controller_names()


def test_a_law_without_block_says_what_to_implement():
    class NoBlock(gyroctl.Controller):
        name, description, Settings = "no_block_law", "a law without block", _HoldSettings
    with pytest.raises(gyroctl.ParameterError) as info:
        gyroctl.register_controller(NoBlock)
    assert str(info.value) == ("no_block_law.block: the law has no block: implement "
                               "Controller.block")


def test_a_mix_in_left_unimplemented_or_naming_unknown_signals_is_refused():
    class Promises(caps.DesignChecks, _Minimal):
        name = "promises_law"
    with pytest.raises(gyroctl.ParameterError, match="promises_law.checks: the law "
                       "inherits DesignChecks but does not define checks"):
        gyroctl.register_controller(Promises)

    class BadFigure(caps.ExtraSignals, _Minimal):
        name, signals = "bad_figure_law", ("q1",)
        figures = {"q": (("q1", "q2"), "q(t)")}
    with pytest.raises(gyroctl.ParameterError, match=r"bad_figure_law.figures: 'q' names "
                       r"\['q2'\]"):
        gyroctl.register_controller(BadFigure)


class _WithCapabilities(caps.DesignChecks, caps.ExtraSignals, caps.LyapunovFunction,
                        _Minimal):
    """The minimal law with checks, extra signals (an array and a figure) and a V."""

    name = "capable_law"
    signals = ("q1", "q2")
    signal_arrays = {"q": ("q1", "q2")}
    figures = {"q_signal": (("q1", "q2"), "q(t)")}

    def checks(self, context, design):
        return [gyroctl.Check("capable_law_always", True, "always holds")]

    def lyapunov(self, design, e, K_tilde, signals):
        return 0.5 * np.einsum("ni,ni->n", e, e)

    def block(self, context, design, settings):
        b = _hold_block(self, context, None, settings)  # no gains: no design
        output = b.output
        return dataclasses.replace(
            b, inputs=gyroctl.STATE_NAMES, outputs=b.outputs + self.signals,
            output=lambda t, k, u, p: np.concatenate([output(t, k, u, p), u[:2]]))


def test_a_mix_in_capability_is_discovered_and_used(registered, tmp_path):
    law = registered(_WithCapabilities)
    assert caps.capabilities(law) == (caps.DesignChecks, caps.LyapunovFunction,
                                      caps.ExtraSignals)
    scenario = gyroctl.load_scenario("benchmark")
    report = gyroctl.check_design(scenario, ["capable_law"])
    assert "capable_law_always" in [c.name for c in report.checks]
    r = gyroctl.simulate(scenario, "capable_law", t_final=T)
    assert r.law_signals == ("q1", "q2")
    np.testing.assert_array_equal(r.q, r.stack(("x", "x_dot")))  # the law's named array
    np.testing.assert_array_equal(r.arrays()["q"], r.q)
    np.testing.assert_allclose(r.V, 0.5 * np.sum(r.e**2, axis=1), rtol=1e-15)
    from gyroctl.report.figures import draw_figure, figures_for, plot_law_figure

    assert figures_for("capable_law")[-1] == "q_signal"
    assert draw_figure(r, "q_signal") is not None
    with pytest.raises(ValueError, match="no figure 'sliding_surface'"):
        plot_law_figure(r, "sliding_surface")


def test_a_law_written_before_the_mix_ins_provides_them_by_its_members(registered):
    # Today's documented API: the members defined on a plain Controller subclass.
    class OldStyle(_Minimal):
        name, signals = "old_style_law", ()

        def checks(self, context, design):
            return [gyroctl.Check("old_style_law_ok", True, "fine")]

    law = registered(OldStyle)
    assert caps.provides(law, caps.DesignChecks)
    assert not caps.provides(law, caps.SearchGrid)
    assert caps.member(law, "candidates")() == []  # the neutral default
    report = gyroctl.check_design(gyroctl.load_scenario("benchmark"), ["old_style_law"])
    assert "old_style_law_ok" in [c.name for c in report.checks]


def test_the_built_in_laws_come_from_one_table_and_load_on_first_use():
    import subprocess
    import sys

    assert registry.BUILT_IN == tuple(registry.BUILT_IN_LAWS) == \
        ("adaptive", "sliding", "composite")
    for name, spec in registry.BUILT_IN_LAWS.items():
        module, _, cls = spec.partition(":")
        assert type(gyroctl.get_controller(name)).__name__ == cls
        assert type(gyroctl.get_controller(name)).__module__ == module
    # Listing names, and the presets, imports none of the laws' modules.
    code = ("import sys; from gyroctl.cli import main; import gyroctl; "
            "names = gyroctl.controller_names(); main(['presets']); "
            "print(names, [m for m in sys.modules if m.startswith('gyroctl.controllers.')])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.splitlines()[-1]
    assert out.startswith("('adaptive', 'sliding', 'composite')")
    for law in ("adaptive", "sliding", "composite"):
        assert f"gyroctl.controllers.{law}'" not in out

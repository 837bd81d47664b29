"""A faulty law is the user's error, reported as such (issue 20, section 5).

The law of ``tests/plugins/faulty_law.py`` goes wrong on purpose from ``[faulty] at``
on (NaN or inf from its update or output, an exception, ``SystemExit``); each test
is one item of the issue's list, and failed before its fix.
"""

from __future__ import annotations

import re
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

import gyroctl
from gyroctl.cli import EXIT_DIVERGED, EXIT_USAGE, main
from gyroctl.controllers import load_plugin, registry
from gyroctl.errors import LawError, NonFiniteSignalError
from gyroctl.report.operation import allan_text

# Short runs of a law without a Jacobian or kernels: the notes are expected.
pytestmark = [pytest.mark.filterwarnings("ignore::gyroctl.metrics.LowExcitationWarning"),
              pytest.mark.filterwarnings("ignore::gyroctl.compiled.NotCompiledWarning"),
              pytest.mark.filterwarnings("ignore::gyroctl.blocks.NumericalJacobianWarning")]

PLUGIN = Path(__file__).with_name("plugins") / "faulty_law.py"
# The fault starts at t = 0.3 (the law's default), well inside these horizons.
DIVERGED = re.compile(r"diverged: law 'faulty' produced a non-finite (\S+) at t = 0\.3")


@pytest.fixture(scope="module")
def faulty():
    load_plugin(PLUGIN)
    yield "faulty"
    gyroctl.unregister_controller("faulty")
    registry._PLUGIN_FILES.remove(str(PLUGIN.resolve()))


def _scenario(fault: str, **faulty_keys) -> gyroctl.Scenario:
    return gyroctl.load_scenario("benchmark", overrides={"faulty": {"fault": fault,
                                                                    **faulty_keys}})


def _simulate_cli(tmp_path, capsys, fault: str, *options: str) -> tuple[int, str]:
    config = tmp_path / f"{fault}.toml"
    config.write_text(f'[faulty]\nfault = "{fault}"\n', encoding="utf-8")
    code = main([*options, "--plugin", str(PLUGIN), "simulate", "--preset", "benchmark",
                 "--config", str(config), "--controller", "faulty", "--t-final", "1",
                 "--no-plots", "--force", "--out", str(tmp_path / "out")])
    return code, capsys.readouterr().err


# ------------------------------------------------------------------ single runs

@pytest.mark.parametrize(("fault", "signal"), [("nan_update", "dK_ux_x/dt"),
                                               ("nan_output", "ux")])
def test_nan_mid_run_is_a_divergence_naming_the_law(faulty, tmp_path, capsys, fault, signal):
    # Was: exit 4, "internal error ... f(a) and f(b) must have different signs".
    code, err = _simulate_cli(tmp_path, capsys, fault)
    assert code == EXIT_DIVERGED, err
    assert DIVERGED.search(err).group(1) == signal, err
    assert "internal error" not in err


def test_an_exception_mid_run_is_exit_2_naming_the_law(faulty, tmp_path, capsys):
    # Was: exit 4, "internal error ... ZeroDivisionError", the law not named.
    code, err = _simulate_cli(tmp_path, capsys, "raise")
    assert code == EXIT_USAGE
    assert err.strip().splitlines()[-1] == (
        "gyroctl: error: faulty.update: the law's update failed at t = 0.3: "
        "ZeroDivisionError: division by zero")
    assert "Traceback" not in err
    code, err = _simulate_cli(tmp_path, capsys, "raise", "--debug")
    assert code == EXIT_USAGE
    assert "Traceback" in err and "faulty_law.py" in err  # down to the law's own line


def test_system_exit_mid_run_is_exit_2_not_a_silent_success(faulty, tmp_path, capsys):
    # Was: exit 0, nothing written, nothing said.
    code, err = _simulate_cli(tmp_path, capsys, "exit")
    assert code == EXIT_USAGE
    assert "faulty.update: the law's update failed at t = 0.3: SystemExit: 0" in err


def test_inf_from_the_update_ends_the_run_at_once(faulty):
    # Was: the run spun for minutes (the work budget is 5e6 evaluations).
    start = time.perf_counter()
    with pytest.raises(NonFiniteSignalError, match=DIVERGED) as info:
        gyroctl.simulate(_scenario("inf_update"), "faulty", t_final=1.0)
    assert time.perf_counter() - start < 5.0
    assert (info.value.controller, info.value.signal) == ("faulty", "dK_ux_x/dt")


def test_nan_estimates_name_the_law(faulty, tmp_path, capsys):
    # Was: "estimate: expected a finite number, got nan", after the run.
    code, err = _simulate_cli(tmp_path, capsys, "nan_estimate")
    assert code == EXIT_DIVERGED
    assert DIVERGED.search(err).group(1).endswith("_hat"), err


# ---------------------------------------------------------------------- studies

def test_compare_records_diverged_and_failed_runs_and_goes_on(faulty):
    for fault, status in (("nan_update", "diverged"), ("raise", "failed")):
        c = gyroctl.compare(_scenario(fault), ["nominal"], t_final=0.5,
                            controllers=["faulty", "adaptive"])
        rows = {r["method"]: r for r in c.rows()}
        assert rows["faulty"]["status"] == status
        assert "faulty" in rows["faulty"]["note"]
        assert rows["adaptive"]["status"] == "ok"
        assert list(c.divergences if status == "diverged" else c.failures) == [
            ("nominal", "faulty")]


@pytest.mark.parametrize("workers", [1, 2])
def test_monte_carlo_records_failed_runs_and_goes_on(faulty, workers):
    from gyroctl.studies.montecarlo import monte_carlo

    for fault in ("nan_update", "raise", "exit"):
        if workers == 1:
            with ThreadPoolExecutor(1) as pool:
                mc = monte_carlo(_scenario(fault), ["faulty", "adaptive"], 2, t_final=0.5,
                                 window=(0.0, 0.5), executor=pool)
        else:
            mc = monte_carlo(_scenario(fault), ["faulty", "adaptive"], 2, t_final=0.5,
                             window=(0.0, 0.5), max_workers=2)
        s = mc.summary["faulty"]
        if fault == "nan_update":
            assert (s["n_diverged"], s["n_failed"]) == (2, 0)
            assert all(DIVERGED.search(r["divergence"]) for r in mc.runs
                       if r["controller"] == "faulty")
        else:
            assert (s["n_diverged"], s["n_failed"]) == (0, 2)
            assert all(r["failure"].startswith("faulty.update: ") for r in mc.runs
                       if r["controller"] == "faulty")
        assert mc.summary["adaptive"]["metrics"]["rms_e_x"]["n"] == 2


def test_bandwidth_and_allan_record_failed_laws(faulty, tmp_path):
    from gyroctl.report.operation import write_allan, write_bandwidth
    from gyroctl.studies.operation import allan_study, rate_bandwidth

    bw = rate_bandwidth(_scenario("nan_update"), "faulty", frequencies_hz=[20.0], workers=1)
    assert DIVERGED.search(bw.failures["faulty"]) and not bw.responses
    assert bw.to_dict()["faulty"]["bandwidth_hz"] is None
    write_bandwidth(tmp_path / "bw", bw)
    allan = allan_study(_scenario("raise"), "faulty", t_final=100.0, workers=1)
    assert allan.failures["faulty"].startswith("faulty.update: the law's update failed")
    assert "faulty.update" in allan_text(allan)
    write_allan(tmp_path / "allan", allan)


def test_law_errors_pickle_for_worker_processes():
    import pickle

    for exc in (NonFiniteSignalError("x", 0.5, "ux"), LawError("x.update", "boom")):
        back = pickle.loads(pickle.dumps(exc))
        assert (type(back), str(back)) == (type(exc), str(exc))


# ------------------------------------------------------- the rest of the contract

def test_a_law_whose_block_needs_a_design_it_lacks_is_refused_at_registration(faulty):
    # Was: accepted, then "'FaultySettings' object is not subscriptable" in block.
    law = type(gyroctl.get_controller("faulty"))
    no_design = type("NoDesign", (law,), {"name": "no_design",
                                          "design": gyroctl.Controller.design})
    with pytest.raises(gyroctl.ParameterError, match=r"^no_design\.design: .*implement "
                                                     r"Controller\.design"):
        gyroctl.register_controller(no_design)
    assert "no_design" not in gyroctl.controller_names()

    def block(self, context, design, settings):  # reads no design: a law without gains
        return law.block(self, context, law.design(self, context, settings), settings)

    gyroctl.register_controller(type("Gainless", (law,), {
        "name": "gainless", "design": gyroctl.Controller.design, "block": block}))
    gyroctl.unregister_controller("gainless")


def test_the_not_compiled_note_shows_without_debug(faulty, tmp_path, capsys, monkeypatch):
    # Was: the note only under --debug.
    import gyroctl.compiled

    monkeypatch.setattr(gyroctl.compiled, "_NOTED", set())  # noted once per process
    config = tmp_path / "compiled.toml"
    config.write_text('[simulation]\nengine = "compiled"\n', encoding="utf-8")
    assert main(["--plugin", str(PLUGIN), "simulate", "--preset", "benchmark", "--config",
                 str(config), "--controller", "faulty", "--t-final", "0.1", "--no-plots",
                 "--out", str(tmp_path / "out")]) == 0
    notes = [line for line in capsys.readouterr().err.splitlines() if "not compiled" in line]
    assert notes == ["gyroctl: note: law 'faulty' is not compiled (its compiled() returns "
                     "None): it runs on the Python 'fused' engine"]


@pytest.mark.parametrize("value", ["inf", "-inf", "nan"])
def test_a_plugin_number_key_refuses_non_finite_values(faulty, value):
    # Was: accepted (built-in keys refuse them through their ranges).
    with pytest.raises(gyroctl.ParameterError, match=r"^faulty\.M: expected a finite number"):
        gyroctl.load_scenario("benchmark", overrides={"faulty": {"M": float(value)}})
    with pytest.raises(gyroctl.ParameterError, match=r"^faulty\.poles\[1\]: expected a finite"):
        gyroctl.load_scenario("benchmark", overrides={"faulty": {
            "poles": [-1.0, float(value), -3.0, -4.0]}})
    gyroctl.load_scenario("benchmark", overrides={"simulation": {"max_step": float("inf")}})


def test_plugin_after_the_command_says_where_it_goes(capsys):
    # Was: "unrecognized arguments: --plugin x.py", no hint.
    assert main(["controllers", "--plugin", "x.py"]) == EXIT_USAGE
    assert capsys.readouterr().err.strip() == (
        "gyroctl: error: unrecognized arguments: --plugin x.py (--plugin goes before the "
        "command: gyroctl --plugin FILE COMMAND ...)")


def test_simulate_table_shows_the_final_true_rate(tmp_path, capsys):
    # Was: the base rate (0.1) in "truth" under a step to 0.15.
    config = tmp_path / "step.toml"
    config.write_text('[rate]\nprofile = "step"\nstep_to = 150.0\nstep_time = 1e-4\n',
                      encoding="utf-8")
    assert main(["simulate", "--preset", "benchmark", "--config", str(config), "--controller",
                 "adaptive", "--t-final", "0.2", "--no-plots",
                 "--out", str(tmp_path / "out")]) == 0
    row = [line for line in capsys.readouterr().out.splitlines()
           if line.split()[:1] == ["adaptive"]]
    summary = (tmp_path / "out" / "adaptive_summary.json").read_text(encoding="utf-8")
    import json

    final = json.loads(summary)["omega_z_true_final"]
    assert final != 0.1 and float(row[0].split()[-1]) == pytest.approx(final, rel=1e-4)


def test_the_scenario_file_pins_the_section_of_the_law_that_ran(faulty, tmp_path):
    # Was: no [faulty] in faulty_scenario.toml when the configuration did not set it.
    import tomllib

    assert main(["--plugin", str(PLUGIN), "simulate", "--preset", "benchmark", "--controller",
                 "faulty", "--t-final", "0.1", "--no-plots",
                 "--out", str(tmp_path / "out")]) == 0
    written = tomllib.loads((tmp_path / "out" / "faulty_scenario.toml").read_text("utf-8"))
    assert written["faulty"] == {"poles": [-1.0, -2.0, -3.0, -4.0], "M": 1000.0,
                                 "fault": "none", "at": 0.3}


def test_law_names_are_documented_as_the_registry_accepts_them():
    # Was: Controller.name's docstring allowed "-", which the registry refuses.
    doc = gyroctl.Controller.__doc__
    assert "``-``" not in doc and "digits and ``_``" in doc
    law = type("Dashed", (gyroctl.Controller,), {
        "name": "my-law", "description": "d", "Settings": type(gyroctl.get_controller(
            "adaptive")).Settings, "block": lambda self, c, d, s: None})
    with pytest.raises(gyroctl.ParameterError, match="not a usable law name"):
        gyroctl.register_controller(law)


def test_the_docs_give_the_default_of_controller_as_help_does(capsys):
    # Was: docs said the default of --controller is 'both'; --help says 'all'.
    root = Path(__file__).parents[1] / "docs"
    main(["simulate", "--help"])
    assert "'all' (default)" in " ".join(capsys.readouterr().out.split())
    for path in [root / "cli.rst", *sorted((root / "tutorials").glob("*.rst"))]:
        text = " ".join(path.read_text(encoding="utf-8").split())
        assert "``--controller both`` (the default)" not in text, path
        assert "one or both controllers" not in text, path

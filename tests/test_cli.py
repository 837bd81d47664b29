"""The command line: ``design-check`` and ``presets`` through ``main(argv)``."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gyroctl import check_design, load_scenario
from gyroctl.cli import EXIT_CHECK_FAILED, EXIT_OK, EXIT_USAGE, main
from gyroctl.config import preset_text, scenario_from_dict, sections, shown_preset, tomllib
from gyroctl.controllers import controller_names
from gyroctl.design import LYAPUNOV_RTOL

CHECK_NAMES = {
    "persistent_excitation", "matching", "adaptive_hurwitz", "adaptive_lyapunov",
    "adaptive_M_positive", "sliding_hurwitz", "sliding_lambda_B_nonsingular",
    "sliding_rho_bound", "sliding_M_positive", "composite_hurwitz", "composite_lyapunov",
    "composite_M_positive", "composite_prediction_gain", "true_plant_valid",
}
NON_HURWITZ = "[adaptive]\nKf = [[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]\n"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def check_lines(out: str) -> dict[str, str]:
    """``name -> PASS/FAIL`` from the check lines of the text report."""
    lines = [line.split() for line in out.splitlines()]
    return {w[1]: w[0] for w in lines if len(w) >= 2 and w[0] in ("PASS", "FAIL")}


def assert_one_line_error(err: str, *needles: str) -> None:
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith("gyroctl: error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, (needle, err)


# ---------------------------------------------------------------------------- design-check


@pytest.mark.parametrize("name", ["fei2012", "benchmark"])
def test_design_check_passes_on_the_presets(capsys, name):
    code, out, err = run(capsys, "design-check", "--preset", name)
    assert code == EXIT_OK
    assert err == ""
    assert check_lines(out) == dict.fromkeys(CHECK_NAMES, "PASS")
    assert "FAIL" not in out
    assert out.rstrip().endswith("all checks passed")
    assert out.startswith(f"gyroctl design-check: {name}\n")


def test_design_check_defaults_to_fei2012(capsys):
    code, out, _ = run(capsys, "design-check")
    assert code == EXIT_OK
    assert out.startswith("gyroctl design-check: fei2012\n")


@pytest.mark.parametrize("name", ["fei2012", "benchmark"])
def test_design_check_json(capsys, name):
    code, out, err = run(capsys, "design-check", "--preset", name, "--json")
    assert code == EXIT_OK and err == ""
    d = json.loads(out)
    assert d["passed"] is True
    assert {c["name"] for c in d["checks"]} == CHECK_NAMES
    for c in d["checks"]:
        assert set(c) == {"name", "passed", "detail"}
        assert c["passed"] is True and isinstance(c["detail"], str) and c["detail"]

    K = np.array(d["K_star"])
    assert K.shape == (2, 4)
    report = check_design(load_scenario(name))
    # JSON carries floats by repr, which round-trips a double exactly.
    assert np.array_equal(K, report.matching.K_star)

    a = d["adaptive"]
    assert {"Kf", "eigenvalues", "Q", "P", "P_eigenvalues", "lyapunov_residual"} <= set(a)
    assert np.array(a["Kf"]).shape == (2, 4)
    eig = np.array(a["eigenvalues"])
    assert eig.shape == (4, 2)  # [re, im] pairs
    expected = np.sort_complex(report.adaptive.eigenvalues)
    assert np.array_equal(eig[:, 0] + 1j * eig[:, 1], expected)
    assert np.array(a["Q"]).shape == (4, 4)
    P = np.array(a["P"])
    assert P.shape == (4, 4) and np.array_equal(P, P.T)
    assert len(a["P_eigenvalues"]) == 4 and min(a["P_eigenvalues"]) > 0.0
    assert 0.0 <= a["lyapunov_residual"] <= LYAPUNOV_RTOL

    s = d["sliding"]
    assert {"Ke", "eigenvalues", "lambda_B", "lambda_B_condition", "rho_bound"} <= set(s)
    assert np.array(s["Ke"]).shape == (2, 4)
    assert np.array(s["eigenvalues"]).shape == (4, 2)
    assert np.array(s["lambda_B"]).tolist() == [[10.0, 0.0], [0.0, 10.0]]
    assert s["lambda_B_condition"] == 1.0
    # The bound is 10 alpha_m + eta (alpha_u = 0); the 2-norm via SVD is good to a few eps.
    assert_allclose(s["rho_bound"], 10.0 * s["alpha_m"] + s["eta"], rtol=1e-14)


def test_non_hurwitz_kf_exits_1_and_names_the_check(capsys, write_config):
    path = str(write_config(NON_HURWITZ))
    code, out, err = run(capsys, "design-check", "--config", path)
    assert code == EXIT_CHECK_FAILED
    assert err == ""
    lines = check_lines(out)
    assert lines["adaptive_hurwitz"] == "FAIL"
    assert lines["sliding_hurwitz"] == "PASS"
    assert "check(s) FAILED" in out

    code, out, _ = run(capsys, "design-check", "--config", path, "--json")
    assert code == EXIT_CHECK_FAILED
    d = json.loads(out)
    assert d["passed"] is False
    failed = {c["name"] for c in d["checks"] if not c["passed"]}
    assert "adaptive_hurwitz" in failed
    assert d["adaptive"]["P"] is None


def test_preset_benchmark_with_a_config(capsys, write_config):
    path = write_config("[adaptive]\npoles = [-1.0, -2.0, [-3.0, 1.0], [-3.0, -1.0]]\n"
                        "M = 2000.0\n")
    code, out, _ = run(capsys, "design-check", "--preset", "benchmark", "--config", str(path),
                       "--json")
    assert code == EXIT_OK
    d = json.loads(out)
    assert d["scenario"] == "benchmark + mine.toml"
    assert d["plant"]["si"]["m"] == 1.8e-7
    assert d["adaptive"]["M"] == [[2000.0, 0.0], [0.0, 2000.0]]
    eig = np.array(d["adaptive"]["eigenvalues"])
    # Placed poles, exact to round-off relative to the largest (|p| ~ 3.2), see test_design.
    assert_allclose(eig, [[-3.0, -1.0], [-3.0, 1.0], [-2.0, 0.0], [-1.0, 0.0]], rtol=0.0,
                    atol=1e-9 * 3.2)


MALFORMED = [
    ("[plant]\nm = 'heavy'\n", "plant.m"),
    ("[plant]\nmass = 1.0\n", "plant.mass"),
    ("[controller]\nx = 1\n", "controller"),
    ("[plant\n", "not valid TOML"),
    ("[adaptive]\nKf = [[0.0, 0.0], [0.0, 0.0]]\n", "adaptive.Kf"),
    ("[adaptive]\nKf = [[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]\n"
     "poles = [-1.0, -2.0, -3.0, -4.0]\n", "adaptive.Kf"),
    ("[sliding]\nlambda = [0.0, 10.0]\n", "sliding.lambda"),
    ("[sliding]\neta = 0.0\n", "sliding.eta"),
    ("[disturbance]\nseed = 1.5\n", "disturbance.seed"),
    ("[sliding]\npoles = [-1.0, -1.0, -1.0, -2.0]\n", "sliding.poles"),
]


@pytest.mark.parametrize("text, needle", MALFORMED, ids=[case[1] for case in MALFORMED])
def test_malformed_config_exits_2_with_one_line(capsys, write_config, text, needle):
    code, out, err = run(capsys, "design-check", "--config", str(write_config(text)))
    assert code == EXIT_USAGE
    assert out == ""
    assert_one_line_error(err, needle)


def test_missing_config_file_exits_2(capsys, tmp_path):
    path = tmp_path / "absent.toml"
    code, out, err = run(capsys, "design-check", "--config", str(path))
    assert code == EXIT_USAGE and out == ""
    assert_one_line_error(err, "--config", str(path))


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["design-check", "--bogus"], "--bogus"),
        (["--bogus"], "--bogus"),
        (["frobnicate"], "frobnicate"),
        (["design-check", "--preset", "nope"], "nope"),
        (["design-check", "--config"], "--config"),
        (["presets", "remove"], "remove"),
        (["presets", "show"], "needs a preset name"),
        (["presets", "list", "fei2012"], "takes no name"),
    ],
)
def test_usage_errors_exit_2(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code == EXIT_USAGE and out == ""
    assert_one_line_error(err, needle)


def test_no_command_prints_help_and_exits_2(capsys):
    code, out, _ = run(capsys)
    assert code == EXIT_USAGE
    assert "design-check" in out and "presets" in out


# --------------------------------------------------------------------------------- presets


@pytest.mark.parametrize("argv", [["presets"], ["presets", "list"]])
def test_presets_lists_both(capsys, argv):
    code, out, err = run(capsys, *argv)
    assert code == EXIT_OK and err == ""
    assert [line.split()[0] for line in out.splitlines()] == [
        "fei2012", "benchmark", "fei2012-identify", "benchmark-identify"]


@pytest.mark.parametrize("name", ["fei2012", "benchmark"])
def test_presets_show_prints_the_toml(capsys, name):
    code, out, err = run(capsys, "presets", "show", name)
    assert code == EXIT_OK and err == ""
    # The preset file, completed with every declared key it leaves out and the value
    # it runs with: loading what is shown gives the preset's scenario.
    assert out == shown_preset(name)
    assert out.startswith(preset_text(name).split("[simulation]")[0])
    assert "[plant]" in out and "# kg" in out
    shown_data = tomllib.loads(out)
    for section, keys in sections().items():
        unset = [line for line in out.splitlines() if line.startswith("# not set: ")]
        named = {k for line in unset for k in line.removeprefix("# not set: ").split(", ")}
        for key in keys:
            assert key in shown_data.get(section, {}) or key in named or key in {
                "poles", "Kf", "Ke"}, (section, key)
    shown = scenario_from_dict(tomllib.loads(out))
    assert shown == load_scenario(name)
    assert {law: shown.settings(law) for law in controller_names()}.keys() == set(
        controller_names())


def test_presets_show_unknown_exits_2(capsys):
    code, out, err = run(capsys, "presets", "show", "nope")
    assert code == EXIT_USAGE and out == ""
    assert_one_line_error(err, "nope", "fei2012", "benchmark")


@pytest.mark.parametrize("shown, base", [("fei2012", "benchmark"), ("benchmark", "fei2012")])
def test_shown_preset_passed_back_as_config(capsys, tmp_path, shown, base):
    code, out, _ = run(capsys, "presets", "show", shown)
    assert code == EXIT_OK
    path = tmp_path / f"{shown}.toml"
    path.write_text(out, encoding="utf-8")
    assert load_scenario(base, path) == load_scenario(shown)
    # And design-check reports the same numbers as on the preset itself.
    _, via_config, _ = run(capsys, "design-check", "--preset", base, "--config", str(path),
                           "--json")
    _, direct, _ = run(capsys, "design-check", "--preset", shown, "--json")
    a, b = json.loads(via_config), json.loads(direct)
    a.pop("scenario"), b.pop("scenario")
    assert a == b

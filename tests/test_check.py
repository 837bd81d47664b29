"""design-check: the paper's conditions on the presets and on designs that break them."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from gyroctl import (
    ParameterError,
    check_design,
    held_disturbance,
    ideal_gain,
    load_scenario,
    plant_matrices,
    rho_bound,
)
from gyroctl.design import LYAPUNOV_RTOL
from gyroctl.report.check import design_text

EPS = np.finfo(float).eps
CHECK_NAMES = [
    "persistent_excitation",
    "matching",
    "adaptive_hurwitz",
    "adaptive_lyapunov",
    "adaptive_M_positive",
    "sliding_hurwitz",
    "sliding_lambda_B_nonsingular",
    "sliding_rho_bound",
    "sliding_M_positive",
    "composite_hurwitz",
    "composite_lyapunov",
    "composite_M_positive",
    "composite_prediction_gain",
    "true_plant_valid",
]
ZERO_GAIN = "[[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]"

# A config and the exact set of checks it must fail (every other check must pass).
BROKEN_DESIGNS = {
    # Am is marginally stable (eigenvalues +-j w1, +-j w2), so Kf = 0 is not Hurwitz and
    # its Lyapunov equation has no unique solution.
    "kf_zero": (f"[adaptive]\nKf = {ZERO_GAIN}\n", {"adaptive_hurwitz", "adaptive_lyapunov"}),
    "kf_positive_poles": ("[adaptive]\npoles = [1.0, 2.0, [0.5, 3.0], [0.5, -3.0]]\n",
                          {"adaptive_hurwitz", "adaptive_lyapunov"}),
    "equal_frequencies": ("[reference]\ny_frequency = 6.71\n", {"persistent_excitation"}),
    "zero_amplitude": ("[reference]\nx_amplitude = 0.0\n", {"persistent_excitation"}),
    "singular_lambda": ("[sliding]\nlambda = [[0.0, 1.0, 0.0, 0.0], [0.0, 2.0, 0.0, 0.0]]\n",
                        {"sliding_lambda_B_nonsingular"}),
    # The presets' bound is 10 alpha_m + 1 with alpha_m ~ 3.6 (see test below): 10 < 36.8.
    "rho_below_bound": ("[sliding]\nrho = 10.0\n", {"sliding_rho_bound"}),
    "rho_one_direction_low": ("[sliding]\nrho = [10000.0, 10.0]\n", {"sliding_rho_bound"}),
    "adaptive_M_zero": ("[adaptive]\nM = 0.0\n", {"adaptive_M_positive"}),
    "adaptive_M_semidefinite": ("[adaptive]\nM = [20.0, 0.0]\n", {"adaptive_M_positive"}),
    "sliding_M_zero": ("[sliding]\nM = 0.0\n", {"sliding_M_positive"}),
    "ke_zero": (f"[sliding]\nKe = {ZERO_GAIN}\n", {"sliding_hurwitz"}),
}


def test_presets_pass_every_check(preset):
    report = check_design(preset)
    assert [c.name for c in report.checks] == CHECK_NAMES
    assert report.passed, report.failed()
    assert report.failed() == []
    assert all(c.detail for c in report.checks)


@pytest.mark.parametrize("base", ["fei2012", "benchmark"])
@pytest.mark.parametrize("case", BROKEN_DESIGNS)
def test_broken_designs_fail_exactly_their_checks(case, base, write_config):
    text, expected = BROKEN_DESIGNS[case]
    report = check_design(load_scenario(base, write_config(text)))
    assert not report.passed
    assert {c.name for c in report.failed()} == expected
    assert [c.name for c in report.checks] == CHECK_NAMES


def test_failure_details_explain(write_config):
    failed = {c.name: c.detail for c in check_design(load_scenario("fei2012", write_config(
        # this lambda has ||lambda B|| = sqrt(5), so the bound is ~ 9: rho = 5 is below it
        f"[adaptive]\nKf = {ZERO_GAIN}\nM = 0.0\n[sliding]\nrho = 5.0\n"
        "lambda = [[0.0, 1.0, 0.0, 0.0], [0.0, 2.0, 0.0, 0.0]]\n"))).failed()}
    assert "not Hurwitz" in failed["adaptive_hurwitz"]
    assert "no unique solution" in failed["adaptive_lyapunov"]
    assert "positive definite" in failed["adaptive_M_positive"]
    assert "must be invertible" in failed["sliding_lambda_B_nonsingular"]
    assert "<" in failed["sliding_rho_bound"]


def test_report_numbers(preset):
    report = check_design(preset)
    nominal = preset.plant.nondimensional()
    assert report.nominal == nominal
    A, B = plant_matrices(nominal)
    assert_array_equal(report.A, A)
    assert_array_equal(report.Am, preset.reference.Am)
    # lstsq against the closed form: differ by the rounding of entries up to max|A|.
    assert_allclose(report.matching.K_star, ideal_gain(nominal, preset.reference), rtol=0.0,
                    atol=8 * EPS * np.abs(A).max())
    assert report.adaptive.lyapunov_residual <= LYAPUNOV_RTOL
    dist = held_disturbance(preset.disturbance, preset.simulation.t_final)
    assert report.alpha_m == dist.alpha_m and report.alpha_u == dist.alpha_u == 0.0
    bound = report.to_dict()["sliding"]["rho_bound"]
    assert bound == rho_bound(report.sliding.lambda_B, report.sliding.lambda_,
                              dist.alpha_m, dist.alpha_u, 1.0)
    # ||lambda B|| = 10, alpha_u = 0, eta = 1; the 2-norm via SVD is good to a few eps.
    assert_allclose(bound, 10.0 * dist.alpha_m + 1.0, rtol=1e-14)


def test_report_is_json_ready_even_when_failing(write_config):
    for text in ("", f"[adaptive]\nKf = {ZERO_GAIN}\n",
                 "[sliding]\nlambda = [[0.0, 1.0, 0.0, 0.0], [0.0, 2.0, 0.0, 0.0]]\n"):
        d = check_design(load_scenario("fei2012", write_config(text))).to_dict()
        json.dumps(d, allow_nan=False)  # strict JSON: no NaN or Infinity


def test_report_dict_for_a_singular_design(write_config):
    d = check_design(load_scenario("fei2012", write_config(
        f"[adaptive]\nKf = {ZERO_GAIN}\n"
        "[sliding]\nlambda = [[0.0, 1.0, 0.0, 0.0], [0.0, 2.0, 0.0, 0.0]]\n"))).to_dict()
    assert d["passed"] is False
    assert d["adaptive"]["P"] is None and d["adaptive"]["lyapunov_residual"] is None
    assert d["sliding"]["lambda_B_condition"] is None


def test_text_report_has_a_line_per_check(preset):
    text = design_text(check_design(preset))
    for name in CHECK_NAMES:
        assert any(line.split()[:2] == ["PASS", name] for line in text.splitlines()), name
    assert text.rstrip().endswith("all checks passed")


def test_unplaceable_poles_are_a_configuration_error(write_config, raises_field):
    # A pole repeated more often than rank(B) = 2 cannot be placed.
    path = write_config("[sliding]\npoles = [-1.0, -1.0, -1.0, -2.0]\n")
    scenario = load_scenario("fei2012", path)  # well formed: the poles are checked lazily
    with raises_field(ParameterError, "sliding.poles"):
        check_design(scenario)

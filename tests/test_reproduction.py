"""The reproduction report: one verdict per claim, numbers that match the runs, valid outputs.

Most tests use the literal ``fei2012`` preset on a horizon of one time unit (the
verdicts there mean nothing; the bookkeeping is what is tested). One test rebuilds
the committed page ``docs/reproduction_report.rst`` at the preset's own horizon
(about 10 s) and requires it to be unchanged, its numbers up to their printed digits
and the arithmetic path's spread: a change that moves the numbers must come with the
regenerated page.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import docutils.core
import numpy as np
import pytest
import scipy.integrate
from numpy.testing import assert_allclose
from scripts_and_rst import load_script, rst_problems

import gyroctl
from gyroctl import ParameterError, load_scenario
from gyroctl.report.reproduction import reproduction_markdown, reproduction_rst
from gyroctl.studies.reproduction import (
    CONDITIONS,
    VERDICTS,
    Claim,
    nominal_scenario,
    overshoot,
    reproduction_report,
    rise_time,
)

ROOT = Path(__file__).resolve().parent.parent
KEYS = ("tracking", "transient", "parameters", "identification", "omega_z", "surface",
        "chattering", "robustness")


@pytest.fixture(scope="module")
def report():
    return reproduction_report(load_scenario("fei2012"), t_final=1.0)


def _load_script():
    return load_script("make_reproduction_report")


def test_one_claim_each_with_a_verdict(report):
    assert tuple(c.key for c in report.claims) == KEYS
    for c in report.claims:
        assert c.verdict in VERDICTS
        assert c.claim and c.criterion and c.reason and c.source
    assert set(report.results) == set(CONDITIONS)


def test_claim_rejects_an_unknown_verdict():
    with pytest.raises(ParameterError, match="verdict"):
        Claim("k", "s", "c", "crit", {}, "sum", "maybe", "r")


def test_tracking_rms_matches_the_arrays(report):
    # Independent: the trapezoid rule (numpy) on ||e||^2 over the last 10 % of the span,
    # the definition of gyroctl.metrics.rms_tracking_error.
    measured = {c.key: c.measured for c in report.claims}
    for cond in CONDITIONS:
        for ctrl in ("adaptive", "sliding"):
            r = report.results[cond][ctrl]
            e = r.X - r.Xm
            sel = r.t >= r.t[-1] - 0.1 * (r.t[-1] - r.t[0]) - 1e-12
            tw = r.t[sel]

            def rms(y, tw=tw, sel=sel):
                return np.sqrt(np.trapezoid(y[sel] ** 2, tw) / (tw[-1] - tw[0]))

            expected = rms(np.linalg.norm(e, axis=1))
            assert_allclose(measured["robustness"][f"{ctrl}, {cond}: RMS ||e||, last 10 %"],
                            expected, rtol=1e-12)  # same samples, same formula: round-off
            if cond == "paper":
                assert_allclose(measured["tracking"][f"{ctrl}: RMS ||e||, last 10 %"],
                                expected, rtol=1e-12)
                ref = rms(np.linalg.norm(r.Xm, axis=1))
                assert_allclose(measured["tracking"][f"{ctrl}: relative to RMS ||Xm||"],
                                expected / ref, rtol=1e-12)


def test_omega_z_final_error_matches_the_arrays(report):
    # Independent: omega_z read off K^T and K*^T directly, (K[1,1] - K[0,3]) / 4.
    measured = {c.key: c.measured for c in report.claims}
    for ctrl in ("adaptive", "sliding"):
        r = report.results["paper"][ctrl]
        w_hat = (r.K[-1, 1, 1] - r.K[-1, 0, 3]) / 4.0
        w_true = (r.K_star[1, 1] - r.K_star[0, 3]) / 4.0
        expected = abs(w_hat - w_true) / abs(w_true)
        # the matching identity holds to round-off of entries of order 1e4 and 1e-2
        assert_allclose(measured["parameters"][f"{ctrl}: final relative error of omega_z"],
                        expected, rtol=1e-9, atol=1e-12)
        assert_allclose(measured["identification"][f"{ctrl}: final relative error of omega_z"],
                        expected, rtol=1e-9, atol=1e-12)


def test_transient_numbers_match_the_arrays(report):
    measured = next(c for c in report.claims if c.key == "transient").measured
    for ctrl in ("adaptive", "sliding"):
        r = report.results["paper"][ctrl]
        enorm = np.linalg.norm(r.X - r.Xm, axis=1)
        assert_allclose(measured[f"{ctrl}: peak ||e||"], enorm.max(), rtol=1e-15)
        sel = r.t <= 0.1 * r.t[-1] + 1e-12
        iae = scipy.integrate.trapezoid(enorm[sel], r.t[sel])
        assert_allclose(measured[f"{ctrl}: integral of ||e|| over [0, 0.1]"], iae, rtol=1e-12)


def test_outputs_contain_every_claim(report):
    md, rst, js = reproduction_markdown(report), reproduction_rst(report), json.loads(report.to_json())
    rst_text = docutils.core.publish_doctree(
        rst, settings_overrides={"report_level": 5}).astext()
    assert [c["key"] for c in js["claims"]] == list(KEYS)
    for c, jc in zip(report.claims, js["claims"], strict=True):
        assert c.claim in md
        assert c.claim in rst_text and c.criterion in rst_text and c.verdict in rst_text
        assert jc["verdict"] == c.verdict and jc["claim"] == c.claim
    for text in (md, rst_text):
        assert "gyroctl " + gyroctl.__version__ in text
        assert "make_reproduction_report.py" in text
    assert js["version"] == gyroctl.__version__
    assert js["settings"]["t_final"] == 1.0
    assert js["settings"]["disturbance"]["seed"] == 2012


def test_rst_parses_without_warnings(report):
    assert rst_problems(reproduction_rst(report)) == []


def test_overshoot_and_rise_time():
    t = np.arange(5.0)
    assert_allclose(overshoot(np.array([0.0, 0.5, 1.2, 1.0, 1.0]), 1.0), 0.2, rtol=1e-12)
    assert overshoot(np.array([0.0, 0.5, 0.9]), 1.0) == 0.0
    # from above: the excursion below the truth counts
    assert_allclose(overshoot(np.array([2.0, 0.5, 1.0]), 1.0), 0.5, rtol=1e-12)
    assert overshoot(np.array([1.0, 2.0]), 1.0) is None
    assert rise_time(t, np.array([0.0, 0.5, 0.9, 1.0, 1.0]), 1.0) == 2.0
    assert rise_time(t, np.array([2.0, 1.5, 1.05, 1.0, 1.0]), 1.0) == 2.0
    assert rise_time(t, np.array([0.0, 0.5, 0.8, 0.8, 0.8]), 1.0) is None
    assert rise_time(t, np.ones(5), 1.0) is None


def test_no_perturbation_makes_robustness_not_measurable():
    rep = reproduction_report(nominal_scenario(load_scenario("fei2012")), t_final=0.5)
    verdicts = rep.verdicts()
    assert verdicts["robustness"] == "not measurable"
    assert rep.results["nominal"]["sliding"] is rep.results["paper"]["sliding"]


def test_a_diverged_run_makes_its_claims_not_measurable(monkeypatch):
    # every run diverges at once (a bound below the reference amplitude, as this test
    # once used, is now refused when the scenario is loaded: issue 14)
    import gyroctl.studies.reproduction as reproduction_module
    from gyroctl import DivergenceError

    def diverges(scenario, controller, **kwargs):
        raise DivergenceError(controller, 0.0, "NaN or inf in the state")

    monkeypatch.setattr(reproduction_module, "simulate", diverges)
    s = load_scenario("fei2012")
    rep = reproduction_report(s, t_final=0.5)
    assert set(rep.verdicts().values()) == {"not measurable"}
    assert all("failed" in c.reason for c in rep.claims)
    assert rst_problems(reproduction_rst(rep)) == []


def test_script_writes_the_page_and_figures(tmp_path):
    script = _load_script()
    out_json, out_md = tmp_path / "r.json", tmp_path / "r.md"
    assert script.main(["--t-final", "0.5", "--docs", str(tmp_path), "--quiet",
                        "--json", str(out_json), "--markdown", str(out_md)]) == 0
    page = (tmp_path / "reproduction_report.rst").read_text()
    assert page == reproduction_rst(reproduction_report(load_scenario("fei2012"), t_final=0.5))
    for name in ("tracking_error.png", "omega_z.png"):
        assert (tmp_path / "_static" / "reproduction" / name).read_bytes()[:8] \
            == b"\x89PNG\r\n\x1a\n"
    assert [c["key"] for c in json.loads(out_json.read_text())["claims"]] == list(KEYS)
    assert out_md.read_text().startswith("# Reproduction report: fei2012")
    assert not list(tmp_path.rglob("*.tmp"))  # atomic writes leave no temporary files


# The committed page's numbers are 3-digit roundings of integrated quantities, and
# another machine's arithmetic (SIMD paths, BLAS kernels, libm) moves those by more
# than round-off: LSODA's step control amplifies last-bit differences. Measured
# against this machine's default run: up to 1.15e-4 relative with
# OPENBLAS_CORETYPE=SandyBridge and 7.9e-5 with Prescott (both on the sliding law's
# final relative error of dxy; NPY_DISABLE_CPU_FEATURES="X86_V3 X86_V4" and
# OPENBLAS_NUM_THREADS=1 moved nothing). 1e-3 is about 9x that spread.
PAGE_PATH_SPREAD = 1e-3
_NUMBER = re.compile(r"\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def _unrounded(x):
    """``reproduction.short_number`` without the rounding: every digit of the fresh numbers."""
    if x is None:
        return "never"
    return "0" if x == 0.0 else repr(float(x))


def page_differences(committed: str, fresh: str, rel: float = PAGE_PATH_SPREAD) -> list[str]:
    """Where ``committed`` is not ``fresh`` rounded as the page rounds (3 digits).

    The text between the numbers (words, verdicts, signs, table layout) must be
    identical; each committed number must be the fresh, unrounded one to half a unit
    of its last printed digit, plus ``rel`` of it for the arithmetic path.
    """
    texts = [_NUMBER.split(committed), _NUMBER.split(fresh)]
    if texts[0] != texts[1]:
        lines = [p.splitlines() for p in (committed, fresh)]
        first = next((i for i, (a, b) in enumerate(zip(*lines, strict=False)) if
                      _NUMBER.split(a) != _NUMBER.split(b)), min(map(len, lines)))
        return [f"text differs at line {first + 1}"]
    problems = []
    for c, f in zip(_NUMBER.findall(committed), _NUMBER.findall(fresh), strict=True):
        shown, value = float(c), float(f)
        half_unit = 0.0 if shown == 0.0 else 0.5 * 10.0 ** (math.floor(math.log10(shown)) - 2)
        if abs(value - shown) > half_unit * (1 + 1e-9) + rel * abs(value):
            problems.append(f"committed {c}, fresh {f}")
    return problems


def test_page_differences_catch_a_moved_number_and_changed_text():
    page = "RMS = 6.66e-06, x0.883; **holds**; 11 of 14; never"
    assert page_differences(page, "RMS = 6.664187e-06, x0.8833702; **holds**; 11 of 14; never") == []
    assert page_differences(page, "RMS = 6.664187e-06, x0.885; **holds**; 11 of 14; never")
    assert page_differences(page, "RMS = 6.7e-06, x0.8833702; **holds**; 11 of 14; never")
    assert page_differences(page, "RMS = 6.664187e-06, x0.8833702; **holds**; 12 of 14; never")
    assert page_differences(page, "RMS = 6.664187e-06, x0.8833702; **does not hold**; 11 of 14; "
                                  "never")
    assert page_differences(page, "RMS = 6.664187e-06, x-0.8833702; **holds**; 11 of 14; never")


@pytest.mark.slow  # the reproduction's 20-unit runs again, ~13 s (CI runs it)
def test_committed_page_is_current(monkeypatch):
    import gyroctl.report.reproduction as report_module
    import gyroctl.studies.reproduction as reproduction_module

    committed = (ROOT / "docs" / "reproduction_report.rst").read_text()
    assert "python scripts/make_reproduction_report.py" in committed
    assert f"gyroctl {gyroctl.__version__}" in committed
    assert rst_problems(committed) == []
    # the fresh page with every digit: its numbers against the committed, rounded ones
    monkeypatch.setattr(reproduction_module, "_f", _unrounded)  # the claims' summaries
    monkeypatch.setattr(report_module, "short_number", _unrounded)  # their measured rows
    problems = page_differences(committed, reproduction_rst(reproduction_report()))
    assert not problems, (
        "docs/reproduction_report.rst is out of date: run "
        "`python scripts/make_reproduction_report.py` and commit the result; "
        + "; ".join(problems[:10]))

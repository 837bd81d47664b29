"""The shipped identifying design does identify omega_z (paper-notes section 7(b)).

A measured claim, checked at the full horizon: with ``examples/identifying_design.toml``
on the benchmark plant (nominal, no disturbance) both controllers estimate omega_z
to within 1 % at t = 100 and stay within 1 % over the last 20 % of the horizon.
The 1 % is the claim itself; measured errors are 5e-4 (adaptive) and 6e-5 (sliding)
over that window, so solver error (rtol 1e-6) is far inside it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import gyroctl

PAPER_CONTROLLERS = ("adaptive", "sliding")

DESIGN = Path(__file__).parent.parent / "examples" / "identifying_design.toml"


@pytest.fixture(scope="module")
def scenario():
    return gyroctl.load_scenario("benchmark", DESIGN)


def test_design_passes_every_check(scenario):
    assert gyroctl.check_design(scenario).passed


@pytest.mark.parametrize("controller", PAPER_CONTROLLERS)
def test_omega_z_is_identified_to_one_percent(scenario, controller):
    result = gyroctl.simulate(scenario, controller)
    assert result.t[-1] == 100.0
    rel = np.abs(result.estimates["omega_z"] - result.truth.omega_z) / result.truth.omega_z
    window = result.t >= 80.0
    assert rel[window].max() <= 0.01
    # ... and so is every other parameter at the end (measured worst: dxy, 5e-3).
    errors = result.summary()["relative_estimate_error"]
    assert max(errors.values()) <= 0.01

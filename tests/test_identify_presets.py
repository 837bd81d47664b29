"""The ``*-identify`` presets: designs from the toolkit's own search that identify the plant.

Each is its literal preset (same plant, reference, simulation settings, disturbance and
uncertainty) with pole-placed gains chosen by ``examples/design_identifying_gains.py``
(``gyroctl.studies.designsearch``) for every law that takes part in the search, and a
longer horizon. The claim checked at the full horizon: in the nominal condition (no
uncertainty, no disturbance) every law keeps omega_z within 1 % and every other
parameter within 5 % of the truth from 0.8 T on. The bands are the claim itself;
measured errors at T are 1e-5 or below (docs/identification.rst), so solver error
(rtol 1e-6) is far inside them.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gyroctl
from gyroctl.config import PRESETS, preset_dict
from gyroctl.controllers import get_controller
from gyroctl.studies.conditions import condition_overrides
from gyroctl.studies.designsearch import (
    SEARCH_GRID,
    SETTLED_FRACTION,
    TARGET,
    search_candidates,
)

#: The laws with a design in the identify presets: every law the search covers.
LAWS = tuple(SEARCH_GRID)
#: identify preset -> the literal preset it is built on.
IDENTIFY = {"fei2012-identify": "fei2012", "benchmark-identify": "benchmark"}
HORIZON = 100.0


@pytest.fixture(scope="module", params=sorted(IDENTIFY))
def name(request: pytest.FixtureRequest) -> str:
    return request.param


@pytest.fixture(scope="module")
def scenario(name: str) -> gyroctl.Scenario:
    return gyroctl.load_scenario(name)


def test_listed_and_loaded_by_name(name, scenario):
    assert name in PRESETS
    assert scenario.name == name
    assert scenario.simulation.t_final == HORIZON


def test_equal_to_the_literal_preset_but_gains_and_horizon(name):
    own, literal = preset_dict(name), preset_dict(IDENTIFY[name])
    assert set(LAWS) == {"adaptive", "sliding", "composite"}
    # The literal presets have no [composite] (it uses its defaults there).
    assert set(own) == set(literal) | set(LAWS)
    for section in set(literal) - set(LAWS) - {"simulation"}:
        assert own[section] == literal[section], section
    sim = dict(own["simulation"])
    assert sim.pop("t_final") == HORIZON
    assert sim == {k: v for k, v in literal["simulation"].items() if k != "t_final"}


@pytest.mark.parametrize("controller", LAWS)
def test_gains_are_a_candidate_of_the_documented_search(name, controller):
    # Placed from poles (no literal Kf/Ke), exactly one design of SEARCH_GRID, and
    # every key the search does not set (sigma) as in the literal preset (or, for a
    # section the literal preset lacks, the law's default).
    section = preset_dict(name)[controller]
    assert "poles" in section and {"Kf", "Ke"}.isdisjoint(section)
    grid = search_candidates(SEARCH_GRID)[controller]
    matches = [c for c in grid if all(section.get(k) == v for k, v in c.section().items())]
    assert len(matches) == 1
    literal = preset_dict(IDENTIFY[name]).get(controller)
    rest = set(section) - set(matches[0].section())
    if literal is None:
        law = get_controller(controller)
        default, keys = law.Settings(), law.section_keys()
        literal = {k: getattr(default, keys[k].attribute or k) for k in rest}
    assert {k: section[k] for k in rest} == {k: literal[k] for k in rest if k in literal}


def test_placed_poles_are_the_requested_ones(scenario):
    report = gyroctl.check_design(scenario)
    for law in LAWS:
        design, settings = report.designs[law], scenario.settings(law)
        # control.place is exact to round-off relative to the gain (|Kf| ~ 1e4).
        assert_allclose(np.sort(design.eigenvalues.real), np.sort(np.real(settings.poles)),
                        rtol=1e-8)
        assert_allclose(design.eigenvalues.imag, 0.0, atol=1e-8)


def test_design_check_passes_as_shipped(scenario):
    # With the preset's own disturbance, so rho meets Theorem 2's bound.
    report = gyroctl.check_design(scenario)
    assert report.passed, [c.detail for c in report.failed()]


@pytest.mark.slow  # the presets' full horizons, about 30 s
@pytest.mark.parametrize("controller", LAWS)
def test_nominal_identification_at_the_full_horizon(scenario, controller):
    nominal = scenario.with_overrides(condition_overrides(scenario, "nominal"))
    result = gyroctl.simulate(nominal, controller)
    assert result.t[-1] == HORIZON
    truth = result.truth.as_dict()
    window = result.t >= SETTLED_FRACTION * HORIZON
    for p, band in TARGET.items():
        rel = np.abs(result.estimates[p][window] - truth[p]) / abs(truth[p])
        assert rel.max() <= band, (p, rel.max())

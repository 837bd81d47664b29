"""The design search takes any registered law (:mod:`gyroctl.studies.designsearch`).

A law takes part by providing ``search_grid`` and ``candidates`` on its controller;
the built-in laws' candidates are those of the first releases (same labels, order and
tables), a law without them is not searched, and a plug-in law with them is searched
and evaluated like the built-ins.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import gyroctl
from gyroctl.controllers import AdaptiveController
from gyroctl.controllers import sliding as sliding_module
from gyroctl.design import bandwidth_poles
from gyroctl.errors import ParameterError
from gyroctl.studies import designsearch as ds
from gyroctl.studies.conditions import condition_overrides

ADAPTIVE_A = (1.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0)
ADAPTIVE_M = (100.0, 300.0, 1000.0, 3000.0, 10000.0)


def test_the_built_in_laws_are_searched_in_registration_order():
    assert ds.searchable_controllers() == ("adaptive", "sliding", "composite")
    assert tuple(ds.SEARCH_GRID) == tuple(ds.QUICK_GRID) == ds.searchable_controllers()
    counts = {k: len(v) for k, v in ds.search_candidates().items()}
    assert counts == {"adaptive": 35, "sliding": 36, "composite": 72}
    assert ds.search_candidates() == ds.search_candidates(ds.SEARCH_GRID)


def test_adaptive_and_sliding_candidates_are_those_of_the_first_releases():
    # Pinned from the first releases' designsearch (labels, order and tables).
    cands = ds.search_candidates()
    adaptive = cands["adaptive"]
    assert [c.label for c in adaptive] == [f"a={a:g} M={m:g}" for a in ADAPTIVE_A
                                           for m in ADAPTIVE_M]
    assert adaptive[13].table == (("poles", (-4.0, -5.0, -6.0, -7.0)), ("Q", 1.0),
                                  ("M", 3000.0))
    sliding = cands["sliding"]
    assert [c.label for c in sliding] == [f"M={m:g} rho={r:g} eps={e:g}"
                                          for m in (100, 300, 1000) for r in (10, 30, 100, 300)
                                          for e in (0.3, 1, 3)]
    assert sliding[0].table == (("poles", (-2.0, -2.5, -3.0, -3.5)),
                                ("lambda", ((1.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 1.0))),
                                ("rho", 10.0), ("epsilon", 0.3), ("M", 100.0), ("eta", 1.0))
    assert sliding_module.SEARCH_LAMBDA == ((1.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 1.0))
    quick = ds.search_candidates(ds.QUICK_GRID)
    assert [c.label for c in quick["adaptive"]] == ["a=2 M=300", "a=2 M=1000", "a=4 M=300",
                                                    "a=4 M=1000"]
    assert [c.label for c in quick["sliding"]] == ["M=300 rho=30 eps=1", "M=300 rho=100 eps=1"]
    # The first releases' adaptive_candidates and sliding_candidates are the laws' own.
    assert ds.law_candidates("adaptive", {"bandwidths": ADAPTIVE_A,
                                          "gains": ADAPTIVE_M}) == adaptive
    g = ds.SEARCH_GRID["sliding"]
    assert ds.law_candidates("sliding", {"gains": g["gains"], "rhos": g["rhos"],
                                         "epsilons": g["epsilons"],
                                         "bandwidth": g["bandwidth"]}) == sliding


def test_the_search_names_no_law_and_computes_nothing_at_import():
    # The candidate generators are the laws' (their SearchGrid capability); the grids
    # are asked of the laws on first use.
    import importlib
    import subprocess
    import sys

    for name in ("adaptive_candidates", "sliding_candidates", "SLIDING_LAMBDA"):
        assert not hasattr(ds, name)
    code = ("import sys; import gyroctl.studies.designsearch as ds; "
            "print('SEARCH_GRID' in vars(ds), 'gyroctl.controllers.sliding' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "False"]
    assert importlib.import_module("gyroctl.studies.designsearch").QUICK_GRID == \
        ds.search_grids(True, ("adaptive", "sliding", "composite"))


def test_composite_candidates_cover_the_documented_grid():
    grid = ds.SEARCH_GRID["composite"]
    cands = ds.search_candidates()["composite"]
    assert len(cands) == np.prod([len(grid[k]) for k in ("bandwidths", "gains", "gammas",
                                                         "filter_poles")])
    first = cands[0]
    assert first.label == "a=2 M=1000 gamma=0.0001 af=20"
    assert first.section() == {"poles": bandwidth_poles(2.0), "Q": 1.0, "M": 1000.0,
                               "gamma": 1e-4, "filter_pole": 20.0}
    # every candidate is a valid [composite] section
    for c in cands[:: len(cands) // 7]:
        s = gyroctl.load_scenario("benchmark").with_overrides(c.overrides())
        assert s.settings("composite").gamma == c.section()["gamma"]


def test_bandwidth_poles_is_the_design_modules():
    assert ds.bandwidth_poles is bandwidth_poles
    assert bandwidth_poles(2.0) == [-2.0, -2.5, -3.0, -3.5]
    with pytest.raises(ValueError):
        bandwidth_poles(0.0)


class _NoSearch(AdaptiveController):
    """A law that declares no candidates (as the base class: no search).

    The adaptive law under another name, with the two search methods taken away.
    """

    name = "test_nosearch"
    description = "a law without a design search"
    search_grid = None
    candidates = None


class _Searched(AdaptiveController):
    """A plug-in law (the adaptive law under another name) with its own grid."""

    name = "test_searched"
    description = "a plug-in law with a design search"

    def search_grid(self, quick: bool = False) -> dict:
        return {"gains": (300.0,)}

    def candidates(self, grid: dict | None = None):
        g = self.search_grid() if grid is None else grid
        return [(f"m={m:g}", {"poles": [-2.0, -2.5, -3.0, -3.5], "M": m}) for m in g["gains"]]


@pytest.fixture
def plugin_laws():
    gyroctl.register_controller(_NoSearch)
    gyroctl.register_controller(_Searched)
    yield
    gyroctl.unregister_controller(_NoSearch.name)
    gyroctl.unregister_controller(_Searched.name)


def test_a_law_without_candidates_is_not_searched(plugin_laws):
    assert ds.law_candidates("test_nosearch") == []
    assert ds.law_grid("test_nosearch") is None
    assert "test_nosearch" not in ds.searchable_controllers()
    assert "test_nosearch" not in ds.search_candidates()


def test_a_plug_in_law_is_searched_and_evaluated_like_the_built_ins(plugin_laws):
    assert ds.searchable_controllers()[-1] == "test_searched"
    assert ds.search_grids()["test_searched"] == {"gains": (300.0,)}
    (cand,) = ds.search_candidates(controllers="test_searched")["test_searched"]
    assert cand.controller == "test_searched" and cand.label == "m=300"
    assert cand.table == (("poles", (-2.0, -2.5, -3.0, -3.5)), ("M", 300.0))
    ev = ds.evaluate("benchmark", cand, t_final=0.5)
    assert ev.check_passed and ev.failure is None and not ev.meets_target
    assert ev.row()["controller"] == "test_searched"


def test_candidates_that_are_not_label_table_pairs_are_refused(plugin_laws, monkeypatch):
    law = gyroctl.get_controller("test_searched")
    monkeypatch.setattr(law, "candidates", lambda grid=None: ["not a pair"])
    with pytest.raises(ParameterError, match="test_searched.candidates"):
        ds.law_candidates("test_searched")


def test_identification_times_are_the_estimates_settling_times():
    s = gyroctl.load_scenario("benchmark-identify")
    result = gyroctl.simulate(s.with_overrides(condition_overrides(s, "nominal")),
                              "composite", t_final=5.0)
    times = ds.identification_times(result)
    est = result.estimate_history()
    for p, band in ds.TARGET.items():
        assert times[p] == est.settling_times(band)[p]


def test_pick_breaks_ties_on_M_and_accepts_a_law_without_M():
    base = ds.Evaluation("benchmark", "nominal", ds.search_candidates(ds.QUICK_GRID)[
        "adaptive"][1], 100.0, True, {}, {p: 10.0 for p in ds.TARGET}, 0.0, 0.0, 0.0)
    small_m = dataclasses.replace(base, candidate=ds.search_candidates(ds.QUICK_GRID)[
        "adaptive"][0], settling={p: 10.5 for p in ds.TARGET})
    assert ds.pick([base, small_m]) is small_m  # within 1 % of T: the smaller M
    no_m = dataclasses.replace(base, candidate=ds.Candidate("adaptive", (("poles", (-1.0,)),),
                                                            "no M"))
    assert ds.pick([no_m]) is no_m


class _EmptySearch(AdaptiveController):
    """A law whose ``candidates`` returns no design (as a base-class default would)."""

    name = "test_emptysearch"
    description = "a law with an empty design search"

    def candidates(self, grid=None):
        return []


def test_a_law_with_no_candidates_is_not_searched():
    gyroctl.register_controller(_EmptySearch)
    try:
        assert ds.law_candidates("test_emptysearch") == []
        assert "test_emptysearch" not in ds.searchable_controllers()
        assert "test_emptysearch" not in ds.search_grids()
    finally:
        gyroctl.unregister_controller(_EmptySearch.name)

"""scripts/hostile_tour.py stays runnable (the tour itself is run by hand: ~1 min --quick).

The tour is too slow for the default test run; these tests check that it covers every
key of the schema and that its machinery counts what it must, on a few cases.
"""

from __future__ import annotations

from scripts_and_rst import load_script

from gyroctl.config import schema

tour = load_script("hostile_tour")


def test_the_tour_covers_every_key():
    covered = {(c[0], c[1]) for c in tour.config_cases(quick=True, bound=30.0)}
    assert covered == {(s, k) for s, keys in schema().items() for k in keys}
    assert {c[2] for c in tour.config_cases(quick=False, bound=30.0)} >= set(tour.QUICK_VALUES)


def test_a_few_cases_end_cleanly():
    results = tour._config_case(("plant", "m", "int_4301_digits", tour.HUGER, 60.0))
    results += tour._config_case(("sliding", "rho", "nested_600", tour.NESTED, 60.0))
    for r in results:
        assert r["code"] == 2 and not r["escaped"] and not r["traceback_printed"], r
    r = tour._methods_case(("DOP853", "fused", "adaptive", 120.0))
    assert r["code"] == 0 and not r["false_divergence"], r

"""Pinned numbers: the final states and estimates of the paper's two controllers.

Recorded from the code before the open-architecture redesign (issue 10) and kept as
the guard of every later refactor: both presets, both controllers, nominal and
under the paper's conditions (``both``: +-10 % plant and the unit-variance held
disturbance), over a short horizon. The comparison is exact (floats stored as hex):
a refactor that keeps the evaluation order keeps every bit. Regenerate only for a
change that is meant to change the numbers, and say why in the commit:
``python tests/test_regression_pins.py --write``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

PINS = Path(__file__).with_name("data") / "regression_pins.json"
PRESETS = ("fei2012", "benchmark")
CONTROLLERS = ("adaptive", "sliding")
CONDITIONS = ("nominal", "both")
T_FINAL = 1.0


def _case_id(preset: str, controller: str, condition: str) -> str:
    return f"{preset}/{controller}/{condition}"


def measure(preset: str, controller: str, condition: str) -> dict[str, list[str]]:
    """Final values of one run, as hex floats."""
    import gyroctl
    from gyroctl.studies.conditions import condition_overrides

    base = gyroctl.load_scenario(preset)
    scenario = base.with_overrides(condition_overrides(base, condition))
    r = gyroctl.simulate(scenario, controller, t_final=T_FINAL)
    out = {
        "t": [float(r.t[-1])],
        "X": r.X[-1].tolist(),
        "Xm": r.Xm[-1].tolist(),
        "u": r.u[-1].tolist(),
        "K": r.K[-1].reshape(-1).tolist(),
        "estimates": [float(r.estimates[p][-1]) for p in gyroctl.PARAMETER_NAMES],
    }
    if controller == "sliding":
        out["s"] = r.s[-1].tolist()
    return {k: [float(v).hex() for v in vals] for k, vals in out.items()}


CASES = [(p, c, k) for p in PRESETS for c in CONTROLLERS for k in CONDITIONS]


@pytest.mark.parametrize("preset,controller,condition", CASES,
                         ids=[_case_id(*c) for c in CASES])
def test_pinned_final_values(preset, controller, condition):
    pinned = json.loads(PINS.read_text())[_case_id(preset, controller, condition)]
    got = measure(preset, controller, condition)
    assert got.keys() == pinned.keys()
    for key in pinned:
        assert got[key] == pinned[key], (
            f"{key}: {[float.fromhex(v) for v in got[key]]} != "
            f"{[float.fromhex(v) for v in pinned[key]]}")


def test_pins_cover_every_case():
    assert set(json.loads(PINS.read_text())) == {_case_id(*c) for c in CASES}


if __name__ == "__main__":  # pragma: no cover
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_regression_pins.py --write")
    pins = {_case_id(*c): measure(*c) for c in CASES}
    PINS.write_text(json.dumps(pins, indent=1, sort_keys=True) + "\n")
    print(f"wrote {len(pins)} cases to {PINS}")

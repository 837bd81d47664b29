"""Pinned numbers: the final states and estimates of the paper's two controllers.

Recorded from the code before the open-architecture redesign (issue 10) and kept as
the guard of every later refactor: both presets, both controllers, nominal and
under the paper's conditions (``both``: +-10 % plant and the unit-variance held
disturbance), over a short horizon, on the ``fused`` engine.

The engine is named (issue 21): the pins were recorded on ``fused``, the default
until ``compiled`` became it. The compiled engine drives the same LSODA through
``odeint`` rather than ``solve_ivp`` and so differs from ``fused`` by about each run's
own global error (up to 1e-4 relative, ``tests/test_compiled.py``), far beyond these
tolerances: its numbers are checked against ``fused`` there, not pinned here.

Tolerances (issue 19). Bit for bit the numbers hold only on the machine that recorded
them: another CPU's SIMD kernels, BLAS kernels and libm change the last bits, and
LSODA's step control, the sliding law's switching and the adaptation amplify them
(up to about 1e-6 relative on the sliding law over one time unit). So each value is
compared within a tolerance drawn from the spread measured between arithmetic paths
(``tests/pin_spread.py``: numpy's AVX2/AVX-512 dispatch off, OpenBLAS's Haswell,
SandyBridge and Prescott kernels, 1 and 2 BLAS threads, and the values an AVX-512
machine recorded before): component by component,

    |got - pinned| <= SAFETY * spread + REL_FLOOR * |pinned|

``SAFETY`` covers paths not produced here (other CPUs amplify the same last-bit
differences by the same dynamics, so by a similar amount); ``REL_FLOOR`` (a few
hundred ulps) covers a component that no measured path moved. A refactor that
changes the arithmetic (a gain, an equation, a step rule) moves the values by many
orders of magnitude more. On the machine that recorded the pins (the same
fingerprint: CPU, dispatch, library versions, no override in the environment) the
comparison is also bit for bit.

Regenerate only for a change that is meant to change the numbers, and say why in the
commit: ``python tests/pin_spread.py --write`` (it re-measures the spread too).
"""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path

import pytest

PINS = Path(__file__).with_name("data") / "regression_pins.json"
PRESETS = ("fei2012", "benchmark")
CONTROLLERS = ("adaptive", "sliding")
CONDITIONS = ("nominal", "both")
T_FINAL = 1.0
#: The engine the pins were recorded on (see the notes above).
ENGINE = "fused"
SAFETY = 10.0
REL_FLOOR = 1e-13
# Environment variables that select another arithmetic path (tests/pin_spread.py).
PATH_VARIABLES = ("NPY_DISABLE_CPU_FEATURES", "OPENBLAS_CORETYPE")


def _case_id(preset: str, controller: str, condition: str) -> str:
    return f"{preset}/{controller}/{condition}"


def measure(preset: str, controller: str, condition: str) -> dict[str, list[str]]:
    """Final values of one run, as hex floats."""
    import gyroctl
    from gyroctl.studies.conditions import condition_overrides

    base = gyroctl.load_scenario(preset)
    scenario = base.with_overrides(condition_overrides(base, condition)).with_overrides(
        {"simulation": {"engine": ENGINE}})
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


def deviations(got: list[str], ref: list[str]) -> list[float]:
    """Absolute deviations, component by component, of two lists of hex floats."""
    return [abs(float.fromhex(g) - float.fromhex(r)) for g, r in zip(got, ref, strict=True)]


def fingerprint() -> dict:
    """What selects the arithmetic path of this process: CPU, numpy's dispatch, versions."""
    import control
    import numpy as np
    import scipy
    from numpy._core._multiarray_umath import __cpu_features__

    cpu = ""
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next((line.split(":", 1)[1].strip() for line in fh
                        if line.startswith("model name")), "")
    except OSError:
        pass
    return {"machine": platform.machine(), "cpu": cpu or platform.processor(),
            "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "control": control.__version__,
            "numpy_dispatch": sorted(k for k, v in __cpu_features__.items() if v),
            "environment": {k: os.environ[k] for k in PATH_VARIABLES if k in os.environ}}


def tolerances(ref: list[str], spread: list[float]) -> list[float]:
    """The admissible absolute deviation of each component (see the module notes)."""
    return [SAFETY * s + REL_FLOOR * abs(float.fromhex(r))
            for r, s in zip(ref, spread, strict=True)]


CASES = [(p, c, k) for p in PRESETS for c in CONTROLLERS for k in CONDITIONS]


@pytest.fixture(scope="module")
def record() -> dict:
    return json.loads(PINS.read_text())


@pytest.fixture(scope="module")
def same_machine(record) -> bool:
    return fingerprint() == record["fingerprint"]


@pytest.mark.parametrize("preset,controller,condition", CASES,
                         ids=[_case_id(*c) for c in CASES])
def test_pinned_final_values(preset, controller, condition, record, same_machine):
    case = _case_id(preset, controller, condition)
    pinned, spread = record["cases"][case], record["spread"][case]
    got = measure(preset, controller, condition)
    assert got.keys() == pinned.keys()
    for key in pinned:
        devs = deviations(got[key], pinned[key])
        tols = tolerances(pinned[key], spread[key])
        bad = [(i, d, t) for i, (d, t) in enumerate(zip(devs, tols, strict=True)) if d > t]
        assert not bad, (
            f"{case} {key}: component, deviation, tolerance {bad}; got "
            f"{[float.fromhex(v) for v in got[key]]}, pinned "
            f"{[float.fromhex(v) for v in pinned[key]]}")
        if same_machine:  # the recording machine's own path: every bit
            assert got[key] == pinned[key], f"{case} {key}: not bit-identical on the " \
                "machine that recorded the pins"


def test_pins_cover_every_case(record):
    assert set(record["cases"]) == {_case_id(*c) for c in CASES}
    assert set(record["spread"]) == set(record["cases"])


def test_the_tolerance_catches_a_real_change(record):
    """A change of the numbers far smaller than a refactor bug's is still caught: the
    final Omega_z estimate moved by 1e-4 of itself (1e-6 on the adaptive law, whose
    paths agree more closely) leaves the tolerance in every case."""
    for case in record["cases"]:
        rel = 1e-4 if "/sliding/" in case else 1e-6
        ref = record["cases"][case]["estimates"]
        moved = [(float.fromhex(ref[0]) * (1.0 + rel)).hex(), *ref[1:]]
        tol = tolerances(ref, record["spread"][case]["estimates"])
        assert deviations(moved, ref)[0] > tol[0], case


if __name__ == "__main__":  # pragma: no cover
    import sys

    sys.exit("re-record with: python tests/pin_spread.py --write")

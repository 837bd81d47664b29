"""The sampled controller's compiled loop (gyroctl.sampled._sampled_walk) against its
Python loop: the same run to round-off, the same errors, the same progress reports."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from test_simulation import MODERATE_ADAPTIVE, NOMINAL, UNDISTURBED

import gyroctl
from gyroctl import sampled
from gyroctl.errors import DivergenceError, WorkBudgetError
from gyroctl.kernels import HAVE_NUMBA
from gyroctl.simulation import build_closed_loop, simulate

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="the compiled loop needs numba")

NOISE = {"position_noise": 0.05, "velocity_noise": 0.1, "sample_time": 0.0035}
HELD = {"matched_std": 1.0, "hold": 0.05, "seed": 3}
CASES = {"undisturbed": {"disturbance": UNDISTURBED},
         "held": {"disturbance": HELD},
         "held+noise": {"disturbance": HELD, "sensing": NOISE}}


def _scenario(law, case, Ts=1e-3, t_final=1.0, **simulation):
    return gyroctl.load_scenario("benchmark-identify").with_overrides({
        **CASES[case], "uncertainty": NOMINAL, "controller": {"sample_time": Ts},
        "simulation": {"t_final": t_final, "engine": "compiled", **simulation}})


def _python_loop(monkeypatch, scenario, law, **kw):
    """The same compiled run through run_sampled's Python loop."""
    with monkeypatch.context() as m:
        m.setattr(sampled, "HAVE_NUMBA", False)
        return sampled.run_sampled(build_closed_loop(scenario, law), **kw)


def _compare(a, b, rtol_of_max):
    assert_array_equal(a.t, b.t)
    assert a.names == b.names
    for name in a.names:
        scale = max(np.max(np.abs(b[name])), 1.0)
        assert_allclose(a[name], b[name], rtol=0, atol=rtol_of_max * scale, err_msg=name)


# Every law undisturbed and the adaptive law in every case by default; the sliding and
# composite laws' Python loops under a held disturbance take 5-15 s each (-m slow).
@pytest.mark.parametrize(("law", "case"), [
    pytest.param(law, case, marks=[pytest.mark.slow] if law != "adaptive"
                 and case != "undisturbed" else [])
    for law in ("adaptive", "sliding", "composite") for case in sorted(CASES)])
def test_compiled_loop_equals_the_python_loop(monkeypatch, law, case):
    s = _scenario(law, case)
    a = simulate(s, law)
    b = _python_loop(monkeypatch, s, law)
    # The same kernels and the same exponentials: only the 8 x 16 products differ in
    # summation order (an index-order loop against BLAS), 1 ulp a step, carried along
    # 1000 samples of the closed loop; measured <= 1.3e-13 of max|signal| (composite,
    # 2000 samples). 1e-10 leaves three orders; a wrong hold, sample or noise row
    # moves the signals by 1e-3 or more.
    _compare(a, b, 1e-10)
    loop = build_closed_loop(s, law)
    sampled.run_sampled(loop)
    assert loop._evaluations == 1000  # one per sample, as the Python loop counts


@pytest.mark.parametrize("law", ["adaptive", "sliding", "composite"])
def test_compiled_loop_equals_the_fused_engine(law):
    s = _scenario(law, "held+noise", t_final=0.5)
    a = simulate(s, law)
    b = simulate(s.with_overrides({"simulation": {"engine": "fused"}}), law)
    # The fused engine evaluates the law by NumPy (BLAS), the compiled loop by its
    # kernels: round-off of their summation orders amplified along 500 samples, the
    # tolerance of test_operation's test_compiled_law_kernels_in_the_sampled_loop.
    # The composite law's block steps by the Python forms of its compiled step's
    # kernels (Block.step; it took forward Euler before): measured 1.0e-14 of
    # max|signal| (omega_z_hat), as the adaptive law's 1.3e-14, well inside.
    _compare(a, b, 1e-9)


def test_compiled_loop_reports_progress_as_the_python_loop(monkeypatch):
    s = _scenario("adaptive", "held", Ts=0.003, t_final=1.0)
    seen_a, seen_b = [], []
    sampled.run_sampled(build_closed_loop(s, "adaptive"),
                        lambda t, T: seen_a.append((t, T)))
    _python_loop(monkeypatch, s, "adaptive", progress=lambda t, T: seen_b.append((t, T)))
    assert seen_a == seen_b
    assert len(seen_a) == 50


def _errors(monkeypatch, s, law, error):
    with pytest.raises(error) as compiled:
        simulate(s, law)
    with pytest.raises(error) as python:
        _python_loop(monkeypatch, s, law)
    return str(compiled.value), str(python.value)


def test_divergence_from_the_compiled_loop(monkeypatch):
    s = gyroctl.load_scenario("benchmark").with_overrides({
        "adaptive": MODERATE_ADAPTIVE, "disturbance": UNDISTURBED, "uncertainty": NOMINAL,
        "controller": {"sample_time": 0.2},
        "simulation": {"t_final": 50.0, "engine": "compiled"}})
    compiled, python = _errors(monkeypatch, s, "adaptive", DivergenceError)
    assert compiled == python  # the same time and |state| in the message
    assert "divergence_bound" in compiled


def test_work_budget_from_the_compiled_loop(monkeypatch):
    s = _scenario("sliding", "held+noise", max_evaluations=321)
    compiled, python = _errors(monkeypatch, s, "sliding", WorkBudgetError)
    assert compiled == python
    assert "321" in compiled.replace(",", "")


def test_each_law_has_its_own_walk_cached_on_disk():
    loops = {law: build_closed_loop(_scenario(law, "undisturbed"), law)
             for law in ("adaptive", "sliding")}
    walks = {}
    for law, loop in loops.items():
        c = loop.compiled
        step = sampled._law_step(c)
        walks[law] = sampled._law_walk(sampled._stream_walk, step, c.signals)
        assert walks[law] is sampled._law_walk(sampled._stream_walk, step, c.signals)
        assert type(walks[law]._cache).__name__ != "NullCache"  # numba caches it on disk
        assert walks[law].py_func.__name__.startswith(f"_stream_walk_{law}_loop_step_")
        assert walks[law].py_func.__code__.co_filename == sampled.__file__
        tables = sampled._law_walk(sampled._sampled_walk, step, c.signals)
        assert tables is not walks[law]
    assert walks["adaptive"].py_func.__name__ != walks["sliding"].py_func.__name__
    # A step numba does not cache (a closure, as the forward-Euler step of a law without
    # its own): the same walk, compiled in memory only.
    c = loops["adaptive"].compiled
    euler = sampled._law_step(type(c)(c.rhs, c.jacobian, c.signals, c.parameters,
                                      c.signal_names))
    walk = sampled._law_walk(sampled._stream_walk, euler, c.signals)
    assert type(walk._cache).__name__ == "NullCache"

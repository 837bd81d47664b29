"""The compiled engine: the same kernels, compiled, give the fused engine's numbers.

Three levels: the compiled closed-loop right-hand side and Jacobian equal the fused
loop's (the same equations, to round-off); the law parameter vectors unpack to the
arrays the Python blocks use; and whole runs agree with the fused engine on both
presets, every built-in law, nominal and under the paper's conditions. Runs pay
numba's compile time once per machine (``cache=True``).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gyroctl
from gyroctl.compiled import NotCompiledWarning
from gyroctl.controllers import adaptive, composite, sliding
from gyroctl.plant import PARAMETER_NAMES
from gyroctl.simulation import build_closed_loop, run_closed_loop
from gyroctl.studies.compare import condition_overrides

LAWS = ("adaptive", "sliding", "composite")
PRESETS = ("fei2012", "benchmark")
CONDITIONS = ("nominal", "both")
# Whole runs: long enough for the adaptation to move the estimates, short enough for
# the default suite (benchmarks/bench_compiled.py prints the 20-unit differences, dX).
T_FINAL = 2.0


def _scenario(preset, condition, engine, **simulation):
    base = gyroctl.load_scenario(preset)
    overrides = condition_overrides(base, condition)
    overrides.setdefault("simulation", {}).update(engine=engine, **simulation)
    return base.with_overrides(overrides)


def _estimates(result):
    return np.array([result.estimates[n][-1] for n in PARAMETER_NAMES])


def _assert_estimates_agree(b, a, rtol=1e-4):
    """Final estimates within ``rtol`` relative: to the estimate, or to the true value
    when the estimate is far smaller (an Omega_z estimate of -6e-6 against a true
    0.005 is a difference of two K entries ~1e2 apart by 1e-8)."""
    truth = np.array([getattr(a.truth, n) for n in PARAMETER_NAMES])
    ea, eb = _estimates(a), _estimates(b)
    scale = np.maximum(np.abs(ea), np.abs(truth))
    assert np.all(np.abs(eb - ea) <= rtol * scale), (eb - ea) / scale


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("condition", CONDITIONS)
def test_compiled_rhs_and_jacobian_are_the_fused_ones(law, preset, condition):
    loop = build_closed_loop(_scenario(preset, condition, "compiled"), law, 0.5)
    assert loop.engine == "compiled"
    c = loop.compiled
    k = None if loop.held is None else 3
    p = loop.compiled_parameters(k)
    rng = np.random.default_rng(7)
    for _ in range(5):  # states around the initial one, every state perturbed
        q = loop.x0 * (1.0 + 0.1 * rng.standard_normal(loop.x0.size)) \
            + 0.1 * rng.standard_normal(loop.x0.size)
        status = np.array([0.0, 0.0, 0.0, 1e9])  # [stopped, time, evaluations, budget]
        fused = {"hold_index": k}
        dq, J = c.rhs(q, 0.2, p, status), c.jacobian(q, 0.2, p, status)
        ref_dq, ref_J = loop.fused.rhs(0.2, q, fused), loop.fused.jacobian(0.2, q, fused)
        # The same equations; the compiled products sum in another order (round-off).
        assert_allclose(dq, ref_dq, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref_dq)))
        assert_allclose(J, ref_J, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref_J)))
        assert status[0] == 0.0
        y = c.signals(q[None, :], p)[0]
        signals = dict(zip(loop.fused.output_names, loop.fused.outputs(0.2, q, fused),
                           strict=True))
        for name, value in zip(c.signal_names, y, strict=True):
            assert_allclose(value, signals[name], rtol=1e-12, atol=1e-12)
        # the continuous engine's signals kernel (the composite law's own, without the
        # sampled reading of its rows): signals' numbers bit for bit
        qs = np.vstack([q, 2.0 * q])
        assert c.continuous_signals(qs, p).tobytes() == c.signals(qs, p).tobytes()


@pytest.mark.parametrize("module, arrays, vector, unpack", [
    (adaptive, "_adaptive_arrays", "_adaptive_vector", "adaptive_parameters"),
    (sliding, "_sliding_arrays", "_sliding_vector", "sliding_parameters"),
])
def test_parameter_vector_unpacks_to_the_block_arrays(module, arrays, vector, unpack):
    loop = build_closed_loop(gyroctl.load_scenario("benchmark").with_overrides(
        {module.__name__.rsplit(".", 1)[1]: {"sigma": 0.1}}), loop_law := module.__name__
        .rsplit(".", 1)[1], 0.1)
    a = getattr(module, arrays)(loop.design, loop.context.B, loop.context.reference, 0.1,
                                loop.context.K0)
    p = np.concatenate([np.zeros(gyroctl.compiled.PLANT_SIZE), getattr(module, vector)(a)])
    unpacked = getattr(module, unpack).python(p)
    names = {"adaptive": ("gain", "Kf", "E", "E_offset", "leak", "k_prior", "leaky"),
             "sliding": sliding._SLIDING_VECTOR}[loop_law]
    assert len(unpacked) == len(names)
    for name, value in zip(names, unpacked, strict=True):
        np.testing.assert_array_equal(value, a[name], err_msg=name)


def test_composite_parameter_vector_unpacks_to_the_block_arrays():
    s = gyroctl.load_scenario("benchmark").with_overrides({"composite": {"sigma": 0.1}})
    loop = build_closed_loop(s, "composite", 0.1)
    c = composite._composite_arrays(loop.design, loop.context, 0.1)
    p = np.concatenate([np.zeros(gyroctl.compiled.PLANT_SIZE), composite._composite_vector(c)])
    for name, value in zip(composite._COMPOSITE_VECTOR,
                           composite.composite_parameters.python(p), strict=True):
        np.testing.assert_array_equal(value, c[name], err_msg=name)


# Whole runs against the fused engine at the same tolerances (rtol 1e-6, atol 1e-9).
# Both are LSODA with the exact Jacobian of the same equations (odeint and solve_ivp
# drive it differently), so they differ by about each run's own global error.
# The bound, 1e-4 for the final X (of max|X|) and the final estimates, is
# checked; the composite law on fei2012 without disturbance is the sensitive case
# (at rtol 1e-6 the fused engine itself is 2e-2 off its rtol 1e-9 estimates after 20
# time units), which is why the trajectories are not compared point by point.
@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("condition", CONDITIONS)
def test_compiled_runs_agree_with_fused(law, preset, condition):
    runs = {}
    for engine in ("fused", "compiled"):
        loop = build_closed_loop(_scenario(preset, condition, engine), law, T_FINAL)
        assert loop.engine == engine
        runs[engine] = run_closed_loop(loop)
    a, b = runs["fused"], runs["compiled"]
    np.testing.assert_array_equal(a.t, b.t)
    assert_allclose(b.X[-1], a.X[-1], rtol=0, atol=1e-4 * np.max(np.abs(a.X)))
    _assert_estimates_agree(b, a)
    for name in a.signals:
        assert name in b.signals
    assert_allclose(b.V, a.V, rtol=1e-3, atol=1e-9)


def test_a_law_without_kernels_runs_on_the_python_path(benchmark):
    from gyroctl.controllers.adaptive import AdaptiveController
    from gyroctl.controllers.registry import register_controller, unregister_controller

    class PythonOnly(AdaptiveController):
        name = "python_only_law"
        description = "the adaptive law, without compiled kernels"

        def compiled(self, context, design, settings):
            return None

    register_controller(PythonOnly())
    try:
        poles = [-1.0, -2.0, -3.0, -4.0]
        s = benchmark.with_overrides({"simulation": {"engine": "compiled"},
                                      "python_only_law": {"poles": poles}})
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            loop = build_closed_loop(s, "python_only_law", 0.2)
        assert loop.engine == "fused" and loop.compiled is None
        assert [str(w.message) for w in caught if issubclass(w.category, NotCompiledWarning)] \
            == ["law 'python_only_law' is not compiled (its compiled() returns None): it runs "
                "on the Python 'fused' engine"]
        r = run_closed_loop(loop)
        ref = gyroctl.simulate(benchmark.with_overrides({"adaptive": {"poles": poles},
                                                         "simulation": {"engine": "fused"}}),
                               "adaptive", t_final=0.2)
        np.testing.assert_array_equal(r.X, ref.X)
    finally:
        unregister_controller("python_only_law")


def test_compiled_engine_round_trips_and_reports_progress(benchmark):
    from gyroctl.config import scenario_to_toml

    s = benchmark.with_overrides({"simulation": {"engine": "compiled"}})
    assert 'engine = "compiled"' in scenario_to_toml(s)
    seen = []
    r = gyroctl.simulate(s, "sliding", t_final=0.5, progress=lambda t, T: seen.append((t, T)))
    assert seen[-1] == (0.5, 0.5)
    assert r.scenario.simulation.engine == "compiled"

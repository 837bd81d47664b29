"""Robustness of a simulation: verdicts on accepted states, callbacks, the work budget.

Issue 14: divergence is judged on the states a solver accepts, never on the trial
stages it rejects; an exception of a progress callback is not relabelled; every run
ends within ``[simulation] max_evaluations`` right-hand-side evaluations.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from gyroctl import (
    DivergenceError,
    ParameterError,
    WorkBudgetError,
)
from gyroctl.settings import SOLVER_METHODS
from gyroctl.simulation import build_closed_loop, run_closed_loop, simulate


@pytest.mark.parametrize("method", SOLVER_METHODS)
def test_no_false_divergence_with_any_method(fei2012, method):
    # DOP853 used to report "diverged at t = 0.126: |state| = 1.86e+10" here: a rejected
    # trial stage had been judged. The loop does not diverge (max |X| about 7).
    s = fei2012.with_overrides({"simulation": {"method": method}})
    r = simulate(s, "adaptive", t_final=0.5)
    assert r.t[-1] == 0.5
    assert np.max(np.abs(r.X)) < 10.0


@pytest.mark.parametrize("engine", ["fused", "interconnect", "compiled"])
def test_a_real_divergence_is_still_detected_on_accepted_states(fei2012, engine):
    # negative damping of the feedback: the loop really diverges
    s = fei2012.with_overrides({
        "adaptive": {"Kf": [[0.0, 5.0, 0.0, 0.0], [0.0, 0.0, 0.0, 5.0]]},
        "simulation": {"divergence_bound": 1e3, "engine": engine}})
    with pytest.raises(DivergenceError, match="divergence_bound = 1000") as info:
        simulate(s, "adaptive", t_final=5.0)
    assert 0.0 < info.value.time < 5.0


@pytest.mark.parametrize("engine", ["fused", "interconnect", "compiled"])
def test_a_progress_callback_exception_propagates_as_itself(fei2012, engine):
    s = fei2012.with_overrides({"simulation": {"engine": engine}})

    def progress(t, t_final):
        raise RuntimeError("from the callback")

    with pytest.raises(RuntimeError, match="from the callback") as info:
        simulate(s, "adaptive", t_final=0.5, progress=progress)
    assert not isinstance(info.value, DivergenceError)


@pytest.mark.parametrize("engine", ["fused", "interconnect", "compiled"])
def test_the_work_budget_ends_a_run(fei2012, engine):
    s = fei2012.with_overrides({"simulation": {"max_evaluations": 200, "engine": engine}})
    with pytest.raises(WorkBudgetError, match="max_evaluations") as info:
        simulate(s, "sliding", t_final=2.0)
    assert info.value.evaluations == 200
    assert info.value.time < 2.0


def test_the_budget_counts_each_evaluation_once(fei2012):
    loop = build_closed_loop(fei2012.with_overrides({"simulation": {"engine": "fused"}}),
                             "adaptive", 0.2)
    before = loop.fused.n_rhs
    run_closed_loop(loop)
    assert loop._evaluations == loop.fused.n_rhs - before


@pytest.mark.parametrize("overrides", [
    {"sliding": {"epsilon": 1e-5}},  # the thinnest layer admitted at rho = 1e4
    pytest.param({"simulation": {"atol": 1e-20, "rtol": 2.3e-14}},
                 marks=pytest.mark.slow),  # ~3 s each on an idle machine (these two)
    {"sliding": {"rho": 1e8, "epsilon": 0.1}},
    {"reference": {"x_amplitude": 100.0, "y_frequency": 50.0}},
    {"plant": {"w0": 1e-3, "kxx": 1e-12, "kyy": 1e-12, "kxy": 0.0, "omega_z": 1e-5,
                "dxx": 1e-9, "dyy": 1e-9, "dxy": 0.0}},
    pytest.param({"disturbance": {"hold": 1e-4, "matched_std": 1e6}}, marks=pytest.mark.slow),
])
def test_extreme_but_valid_settings_end_in_bounded_time(fei2012, overrides):
    # Values at the edges of the admissible ranges (their extremes once ran for minutes
    # or without end); with a small budget each run ends quickly, with a result, a
    # verdict or a WorkBudgetError.
    merged = {"simulation": {"max_evaluations": 20_000}}
    for sec, table in overrides.items():
        merged.setdefault(sec, {}).update(table)
    s = fei2012.with_overrides(merged)
    start = time.perf_counter()
    for controller in ("adaptive", "sliding"):
        try:
            simulate(s, controller, t_final=1.0)
        except ParameterError:  # a design or derived-range refusal is also an end
            pass
        except (WorkBudgetError, DivergenceError):
            pass
    assert time.perf_counter() - start < 60.0


def test_a_very_long_run_is_announced(fei2012, capsys):
    from gyroctl.simulation import long_run_warning

    for c in ("adaptive", "sliding"):
        assert long_run_warning(build_closed_loop(fei2012, c)) is None  # the preset
    thin = fei2012.with_overrides({"sliding": {"epsilon": 1e-5}, "simulation": {"t_final": 200.0}})
    assert "boundary-layer" in long_run_warning(build_closed_loop(thin, "sliding"))
    fast = fei2012.with_overrides({"reference": {"x_frequency": 50.0}})
    assert "reference at frequency 50" in long_run_warning(build_closed_loop(fast, "adaptive"))


def test_studies_announce_a_very_long_run(tmp_path, write_config, capsys, monkeypatch):
    import gyroctl.studies.runner
    from gyroctl.cli import main

    def stop(*args, **kwargs):  # the study stops at its first run
        raise KeyboardInterrupt

    monkeypatch.setattr(gyroctl.studies.runner, "run_tasks", stop)
    cfg = write_config("[reference]\nx_frequency = 50.0\n[simulation]\nt_final = 20.0\n")
    assert main(["monte-carlo", "--config", str(cfg), "--controller", "adaptive",
                 "--workers", "1", "--out", str(tmp_path / "mc")]) == 130
    assert "reference at frequency 50" in capsys.readouterr().err  # before any run


def test_the_compiled_engine_hands_other_methods_than_lsoda_to_fused(fei2012, monkeypatch):
    # Its kernels judge a runaway state at every evaluation, trial stages included: with
    # an explicit method a rejected stage would stop the run (the false verdict of issue
    # 14), so it integrates with LSODA only, and another method runs on fused, noted.
    from gyroctl import compiled

    monkeypatch.setattr(compiled, "_NOTED", set())
    s = fei2012.with_overrides({"simulation": {"engine": "compiled", "method": "DOP853"}})
    with pytest.warns(compiled.NotCompiledWarning, match="LSODA only, and method = 'DOP853'"):
        loop = build_closed_loop(s, "adaptive", 0.1)
    assert loop.engine == "fused" and loop.compiled is None

"""Tests of :mod:`gyroctl.studies.montecarlo`: seeds, executor independence, divergence,
summary statistics and validation, on short horizons of the benchmark preset.
"""

from __future__ import annotations

import json
import multiprocessing
import signal
import subprocess
import sys
import threading
import warnings
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

import gyroctl
from gyroctl import DivergenceError, GyroctlError, ParameterError
from gyroctl.information import NO_BOUND, THETA_NAMES, cramer_rao_bound, efficiency
from gyroctl.metrics import LowExcitationWarning, run_metrics
from gyroctl.report.studies import monte_carlo_text
from gyroctl.studies import montecarlo as mc_module
from gyroctl.studies import runner
from gyroctl.studies.montecarlo import MonteCarloResult, monte_carlo, run_seeds

T_SHORT = 0.5  # horizons stay short: the suite checks bookkeeping, not control quality
NEGATIVE_DAMPING = [[0.0, 5.0, 0.0, 0.0], [0.0, 0.0, 0.0, 5.0]]  # Acl eigenvalues 2.5 +- ...


@pytest.fixture(autouse=True)
def _quiet_excitation():
    # Half a time unit is under a period of the reference, so the default window
    # always flags low excitation; the warning itself is tested on its own below.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LowExcitationWarning)
        yield


def threaded(scenario, controllers="adaptive", n_runs=4, **kwargs) -> MonteCarloResult:
    with ThreadPoolExecutor(max_workers=1) as pool:
        return monte_carlo(scenario, controllers, n_runs, t_final=kwargs.pop("t_final", T_SHORT),
                           executor=pool, **kwargs)


# --------------------------------------------------------------------- seeds


def test_seeds_are_the_spawned_children_and_independent_of_n_runs():
    children = np.random.SeedSequence(11).spawn(40)
    for i in (0, 1, 39):
        assert run_seeds(11, i) == tuple(int(w) for w in children[i].generate_state(2))
    seeds = [run_seeds(11, i) for i in range(40)]
    flat = [s for pair in seeds for s in pair]
    assert len(set(flat)) == len(flat)  # 80 distinct 32-bit words
    assert all(0 <= s < 2**32 for s in flat)
    assert run_seeds(12, 0) != run_seeds(11, 0)


# ----------------------------------------------------------- executor independence


def test_same_numbers_with_one_and_two_worker_processes(benchmark):
    # 32 runs, as the done-when asks, on a short horizon to stay cheap.
    one = monte_carlo(benchmark, "adaptive", 32, seed=3, t_final=0.1, max_workers=1)
    two = monte_carlo(benchmark, "adaptive", 32, seed=3, t_final=0.1, max_workers=2)
    assert len(one.runs) == 32
    # Exact equality of every float: each run is a deterministic function of its
    # plain-data task, and results are stored by run index.
    assert one.runs == two.runs
    assert one.summary == two.summary
    assert one.to_dict() == two.to_dict()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork is chosen on Linux")
def test_the_default_pool_forks_only_from_a_lone_main_thread():
    # A fresh interpreter runs no other thread (this one may: a cluster test's).
    code = "from gyroctl.studies.runner import start_method; print(start_method())"
    fresh = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True)
    assert fresh.stdout.strip() == "fork"
    seen = []
    worker = threading.Thread(target=lambda: seen.append(runner.start_method()))
    worker.start()
    worker.join()
    assert seen == ["spawn"]  # called from another thread
    release = threading.Event()
    other = threading.Thread(target=release.wait)
    other.start()
    try:
        assert runner.start_method() == "spawn"  # another thread is running
    finally:
        release.set()
        other.join()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork is chosen on Linux")
def test_a_forked_worker_does_not_keep_its_parents_signal_handlers(monkeypatch):
    # The command line's SIGTERM handler raises (for its cleanup); a forked worker
    # that kept it would survive the pool's terminate() and print a traceback.
    def raising(signum, frame):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "start_method", lambda: "fork")
    monkeypatch.setattr(runner._checks, "cpu_count", lambda: 2)  # a pool, not this process
    previous = signal.signal(signal.SIGTERM, raising)
    try:
        seen = runner.run_tasks(_handler, [{"signal": signal.SIGTERM},
                                           {"signal": signal.SIGINT}], workers=2)
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert [o.value for o in seen] == [signal.SIG_DFL, signal.SIG_IGN]


def _handler(task):
    return signal.getsignal(task["signal"])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork is chosen on Linux")
def test_same_numbers_from_forked_and_spawned_workers(benchmark):
    # Forked workers are copies of this process; spawned ones import gyroctl afresh.
    results = []
    for method in ("fork", "spawn"):
        with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context(method)) as pool:
            results.append(monte_carlo(benchmark, "adaptive", 4, seed=5, t_final=0.1,
                                       executor=pool))
    assert results[0].to_dict() == results[1].to_dict()  # every float


def test_a_passed_executor_is_not_shut_down(benchmark):
    with ThreadPoolExecutor(max_workers=1) as pool:
        monte_carlo(benchmark, "adaptive", 1, t_final=0.1, executor=pool)
        assert pool.submit(lambda: 42).result() == 42


# -------------------------------------------------------------------- the runs


def test_runs_differ_and_controllers_share_the_draws(benchmark):
    mc = threaded(benchmark, ("adaptive", "sliding"), n_runs=2, t_final=0.1)
    assert [(r["run"], r["controller"]) for r in mc.runs] == [
        (0, "adaptive"), (0, "sliding"), (1, "adaptive"), (1, "sliding")]
    by_run = {}
    for r in mc.runs:
        by_run.setdefault(r["run"], set()).add((r["uncertainty_seed"], r["disturbance_seed"]))
    assert all(len(s) == 1 for s in by_run.values())  # common random numbers
    assert by_run[0] != by_run[1]
    adaptive = [r["metrics"] for r in mc.runs if r["controller"] == "adaptive"]
    assert adaptive[0]["final_err_wx2"] != adaptive[1]["final_err_wx2"]  # another plant
    assert set(mc.summary) == {"adaptive", "sliding"}


def test_a_run_is_the_scenario_with_its_seeds(benchmark):
    mc = threaded(benchmark, n_runs=2, seed=5)
    u_seed, d_seed = run_seeds(5, 1)
    scenario = benchmark.with_overrides({"uncertainty": {"enabled": True, "seed": u_seed},
                                         "disturbance": {"seed": d_seed}})
    direct = run_metrics(gyroctl.simulate(scenario, "adaptive", t_final=T_SHORT)).flat()
    assert mc.runs[1]["metrics"] == direct
    assert (mc.runs[1]["uncertainty_seed"], mc.runs[1]["disturbance_seed"]) == (u_seed, d_seed)


def test_sources_not_redrawn_are_the_scenarios(benchmark):
    mc = threaded(benchmark, n_runs=2, uncertainty=False, disturbance=False)
    assert all(r["uncertainty_seed"] is None and r["disturbance_seed"] is None
               for r in mc.runs)
    assert mc.runs[0]["metrics"] == mc.runs[1]["metrics"]  # the same run twice
    stats = mc.summary["adaptive"]["metrics"]["rms_e_norm"]
    assert stats["p5"] == stats["median"] == stats["p95"] == mc.runs[0]["metrics"]["rms_e_norm"]


def test_summary_is_numpy_percentile_of_the_runs(benchmark):
    mc = threaded(benchmark, n_runs=4)
    values = [r["metrics"]["rms_u_norm"] for r in mc.runs]
    stats = mc.summary["adaptive"]["metrics"]["rms_u_norm"]
    p5, p50, p95 = np.percentile(values, [5, 50, 95])
    assert (stats["p5"], stats["median"], stats["p95"], stats["n"]) == (p5, p50, p95, 4)
    assert stats["median"] == np.median(values)
    metrics = mc.summary["adaptive"]["metrics"]
    assert "low_excitation" not in metrics and "controller" not in metrics  # not numeric
    assert mc.summary["adaptive"]["n_low_excitation"] == 4
    # A settling time that never happens is missing, not a number.
    never = metrics["settle_1pct_wy2"]
    assert never["n"] == sum(r["metrics"]["settle_1pct_wy2"] is not None for r in mc.runs)


def test_progress_counts_every_task(benchmark):
    calls = []
    threaded(benchmark, n_runs=3, progress=lambda done, total: calls.append((done, total)))
    assert calls == [(1, 3), (2, 3), (3, 3)]


def test_tables_and_json(benchmark):
    mc = threaded(benchmark, n_runs=2)
    json.dumps(mc.to_dict(), allow_nan=False)
    rows = mc.summary_rows()
    assert rows[0]["controller"] == "adaptive" and rows[0]["metric"] == "rms_e_x"
    assert {r["metric"] for r in rows} == set(mc.summary["adaptive"]["metrics"])
    runs = mc.run_rows()
    assert len(runs) == 2 and len({tuple(r) for r in runs}) == 1  # same columns


# ------------------------------------------------------------------ divergence


def test_diverging_runs_are_reported_and_left_out(benchmark):
    unstable = benchmark.with_overrides({"adaptive": {"Kf": NEGATIVE_DAMPING},
                                         "simulation": {"divergence_bound": 20.0}})
    mc = threaded(unstable, n_runs=3, t_final=1.0)
    assert all(r["diverged"] and r["metrics"] is None for r in mc.runs)
    assert all("adaptive controller diverged at t = " in r["divergence"] for r in mc.runs)
    assert all(0.0 < r["divergence_time"] < 1.0 for r in mc.runs)
    summary = mc.summary["adaptive"]
    assert (summary["n_runs"], summary["n_diverged"], summary["metrics"]) == (3, 3, {})
    json.dumps(mc.to_dict(), allow_nan=False)
    assert list(mc.run_rows()[0]) == ["run", "controller", "uncertainty_seed",
                                      "disturbance_seed", "diverged", "divergence",
                                      "failure"]


def test_one_diverged_run_among_others(benchmark, monkeypatch):
    bad_seed = run_seeds(0, 1)[0]
    simulate = gyroctl.simulate

    def sometimes_diverges(scenario, controller, **kwargs):
        if scenario.uncertainty.seed == bad_seed:
            raise DivergenceError(controller, 0.25, "made up by the test")
        return simulate(scenario, controller, **kwargs)

    monkeypatch.setattr(mc_module, "simulate", sometimes_diverges)  # same process: threads
    mc = threaded(benchmark, n_runs=4)
    assert [r["diverged"] for r in mc.runs] == [False, True, False, False]
    assert mc.runs[1]["divergence_time"] == 0.25
    summary = mc.summary["adaptive"]
    assert summary["n_diverged"] == 1 and summary["metrics"]["rms_e_x"]["n"] == 3
    kept = [r["metrics"]["rms_e_x"] for r in mc.runs if not r["diverged"]]
    assert summary["metrics"]["rms_e_x"]["median"] == np.median(kept)
    assert [r["rms_e_x"] is None for r in mc.run_rows()] == [False, True, False, False]


def test_other_run_failures_raise(benchmark, monkeypatch):
    def fails(scenario, controller, **kwargs):
        raise ParameterError("solver", "made up by the test")

    monkeypatch.setattr(mc_module, "simulate", fails)
    with pytest.raises(GyroctlError, match="run 0 of the adaptive controller failed: "
                                           "ParameterError: solver: made up"):
        threaded(benchmark, n_runs=2)


# --------------------------------------------------------------------- warning


def test_low_excitation_is_warned_once(benchmark):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mc = threaded(benchmark, n_runs=2)
    low = [w for w in caught if issubclass(w.category, LowExcitationWarning)]
    assert len(low) == 1 and "2 of 2 runs" in str(low[0].message)
    assert mc.summary["adaptive"]["n_low_excitation"] == 2


# ------------------------------------------------------------------ validation


@pytest.mark.parametrize("field, kwargs", [
    ("n_runs", {"n_runs": 0}),
    ("n_runs", {"n_runs": 2.0}),
    ("n_runs", {"n_runs": True}),
    ("controllers", {"controllers": ()}),
    ("controllers", {"controllers": ("adaptive", "pid")}),
    ("controllers", {"controllers": ("adaptive", "adaptive")}),
    ("seed", {"seed": -1}),
    ("t_final", {"t_final": 0.0}),
    ("t_final", {"t_final": float("nan")}),
    ("max_workers", {"max_workers": 0}),
    ("window", {"window": (0.0, 2.0)}),
    ("bands", {"bands": (2.0,)}),
    ("excitation_threshold", {"excitation_threshold": 3.0}),
    ("uncertainty", {"uncertainty": "yes"}),
    ("progress", {"progress": 3}),
])
def test_bad_arguments(benchmark, raises_field, field, kwargs):
    args = {"controllers": "adaptive", "n_runs": 2, "t_final": 1.0, **kwargs}
    with raises_field(ParameterError, field):
        monte_carlo(benchmark, args.pop("controllers"), args.pop("n_runs"), **args)


def test_max_workers_only_for_the_default_pool(benchmark, raises_field):
    with ThreadPoolExecutor(1) as pool, raises_field(ParameterError, "max_workers"):
        monte_carlo(benchmark, "adaptive", 2, executor=pool, max_workers=2)


def test_nothing_to_draw_is_refused(benchmark, raises_field):
    undisturbed = benchmark.with_overrides({"disturbance": {"matched_std": 0.0}})
    with raises_field(ParameterError, "disturbance.matched_std"):
        monte_carlo(undisturbed, "adaptive", 2)
    certain = benchmark.with_overrides({"uncertainty": {"fraction": 0.0}})
    with raises_field(ParameterError, "uncertainty.fraction"):
        monte_carlo(certain, "adaptive", 2)


def test_invalid_drawn_plant_is_refused_before_running(benchmark, raises_field):
    # wxy^2 / (wx2 wy2) = 0.027: a fraction of 0.99 can make some draw not positive
    # definite; find a study seed where one of few runs does, by the documented seeds.
    wide = benchmark.with_overrides({"uncertainty": {"fraction": 0.99}})
    nominal = wide.plant.nondimensional()
    for seed in range(200):
        try:
            for i in range(3):
                gyroctl.draw_true_plant(nominal, gyroctl.UncertaintySettings(
                    enabled=True, fraction=0.99, seed=run_seeds(seed, i)[0]))
        except ParameterError:
            break
    else:
        pytest.skip("no invalid draw found")
    with raises_field(ParameterError, "uncertainty"):
        monte_carlo(wide, "adaptive", 3, seed=seed)


def test_design_errors_surface_before_any_run(benchmark):
    # Acl with eigenvalues +-a has no unique P: the adaptive law is undefined.
    broken = benchmark.with_overrides(
        {"adaptive": {"Kf": [[100.0, 0.0, 0.0, 0.0], [0.0, 0.0, 100.0, 0.0]]}})
    submitted = []

    class Recording(ThreadPoolExecutor):
        def submit(self, *args, **kwargs):
            submitted.append(args)
            return super().submit(*args, **kwargs)

    with Recording(1) as pool, pytest.raises(gyroctl.DesignError, match="Lyapunov"):
        monte_carlo(broken, "adaptive", 2, t_final=T_SHORT, executor=pool)
    assert submitted == []


# ------------------------------------------------------------------ information bound

WHITE = {"disturbance": {"kind": "white", "matched_std": 0.0, "psd": 0.01, "hold": 0.01}}


def test_held_disturbance_has_no_bound(benchmark):
    mc = threaded(benchmark, n_runs=2, t_final=0.2)
    info = mc.summary["adaptive"]["information"]
    assert info == {"crb_note": NO_BOUND["held"], "parameters": {}}
    assert not any(r["metric"].startswith(("crb_", "efficiency_")) for r in mc.summary_rows())
    assert all(r["information"]["crb"] is None for r in mc.runs)
    assert "information bound: n/a: held disturbance, no finite bound" in monte_carlo_text(mc)


def test_efficiency_against_each_runs_own_bound(benchmark):
    white = benchmark.with_overrides(WHITE)
    mc = threaded(white, n_runs=3, t_final=2.0, uncertainty=False)
    # run 1's record, rebuilt from its seed: the bound the study stored is its bound
    again = gyroctl.simulate(white.with_overrides(
        {"disturbance": {"seed": run_seeds(0, 1)[1]}}), "adaptive", t_final=2.0)
    assert mc.runs[1]["information"]["crb"] == cramer_rao_bound(again.t, again.X, 0.01)
    stats = mc.summary["adaptive"]["information"]["parameters"]
    for p in THETA_NAMES:
        errors = [r["metrics"][f"final_err_{p}"] for r in mc.runs]
        crb = np.median([r["information"]["crb"][p] for r in mc.runs])
        s = stats[p]
        assert s["n"] == 3 and s["crb_median"] == crb
        assert s["error_std"] == np.std(errors, ddof=1)
        assert s["efficiency"] == efficiency(s["error_std"], crb)
        assert s["error_std_p5"] < s["error_std"] < s["error_std_p95"]
        assert s["efficiency_p5"] < s["efficiency"] < s["efficiency_p95"]
    rows = {r["metric"]: r for r in mc.summary_rows()}
    assert rows["efficiency_omega_z"]["median"] == stats["omega_z"]["efficiency"]
    assert rows["crb_omega_z"]["median"] == stats["omega_z"]["crb_median"]
    assert mc.run_rows()[0]["crb_omega_z"] == mc.runs[0]["information"]["crb"]["omega_z"]
    text = monte_carlo_text(mc)
    assert "exact-state bound" in text and f"{stats['omega_z']['crb_median']:>9.3g}" in text
    json.dumps(mc.to_dict(), allow_nan=False)


def _sleepy(task):
    import time

    time.sleep(0.02)
    return {"task": task}


def test_an_interrupted_study_cancels_its_own_pool_only_in_the_pools_thread(monkeypatch):
    """Issue 19: SIGTERM during ``monte-carlo`` printed "Exception in thread Thread-1".

    The study cancelled its pending futures from the main thread, then terminated
    the workers; the pool's manager thread, finding a worker gone, set an exception
    on every pending future, which raises InvalidStateError on a cancelled one. Only
    the pool's own shutdown may cancel them now; the race itself is timing-dependent,
    so the test checks the rule (which fails on the old code every time) and that no
    thread raised over two interrupted studies.
    """
    from concurrent.futures import Future

    main_cancels = []
    original = Future.cancel

    def cancel(self):
        if threading.current_thread() is threading.main_thread():
            main_cancels.append(self)
        return original(self)

    monkeypatch.setattr(Future, "cancel", cancel)
    monkeypatch.setattr(runner._checks, "cpu_count", lambda: 2)  # a pool, not this process
    raised = []
    monkeypatch.setattr(threading, "excepthook", lambda args: raised.append(args))

    def interrupt(done, total):
        raise KeyboardInterrupt

    for _ in range(2):
        with pytest.raises(KeyboardInterrupt):
            runner.run_tasks(_sleepy, ({"i": i} for i in range(40)), 40, workers=2,
                             progress=interrupt)
    assert main_cancels == []
    assert raised == []

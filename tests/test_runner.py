"""The study runner (gyroctl.studies.runner): the task protocol, where the tasks run, the
worker rule, outcomes recorded per run, progress, and the same numbers for any number of
workers."""

from __future__ import annotations

import os
import sys
import threading
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import gyroctl
from gyroctl import DivergenceError, ParameterError
from gyroctl.controllers import load_plugin, registry
from gyroctl.errors import LawError
from gyroctl.studies import runner

PLUGIN = Path(__file__).with_name("plugins") / "faulty_law.py"
fork_only = pytest.mark.skipif(not sys.platform.startswith("linux"),
                               reason="the test's task functions reach forked workers only")


@pytest.fixture
def pool(monkeypatch):
    """Two CPUs and forked workers, whatever the machine: a pool, not this process."""
    monkeypatch.setattr(runner._checks, "cpu_count", lambda: 2)
    monkeypatch.setattr(runner, "start_method", lambda: "fork")


@pytest.fixture(scope="module")
def short():
    return gyroctl.load_scenario("benchmark").with_overrides({"simulation": {"t_final": 0.2}})


# Task functions: module-level, plain data in and out.

def _where(task, report=None):
    return {"pid": os.getpid(), "thread": threading.get_ident(), "i": task["i"]}


def _outcome_of(task, report=None):
    kind = task["kind"]
    if kind == "diverge":
        raise DivergenceError("adaptive", 0.5, "made up by the test")
    if kind == "law":
        raise LawError("mylaw.update", "ZeroDivisionError: made up by the test")
    if kind == "other":
        raise ParameterError("solver", "made up by the test")
    return kind


def _reports(task, report=None):
    if report is not None:
        report(0.5, 1.0)
    return task["i"]


# ------------------------------------------------------------------ the task protocol

def test_a_task_is_plain_data_that_rebuilds_its_scenario(short):
    task = runner.make_task(short, "adaptive", seed=3)
    assert {"source", "name", "law", "plugins", "laws", "seed"} <= set(task)
    assert task["law"] == "adaptive" and task["seed"] == 3
    assert [law.name for law in task["laws"]] == ["adaptive"]  # only the task's own law
    assert runner.task_scenario(task).to_dict() == short.to_dict()
    bare = runner.make_task(None, "sliding", preset="benchmark")
    assert "source" not in bare and bare["preset"] == "benchmark"


def test_a_plug_in_files_law_travels_as_its_file_not_by_pickle():
    load_plugin(PLUGIN)
    try:
        task = runner.make_task(None, "faulty")
        assert task["laws"] == ()  # its module cannot be imported by name elsewhere
        assert str(PLUGIN.resolve()) in task["plugins"]
        assert [law.name for law in runner.portable_laws(["adaptive", "faulty"])] == [
            "adaptive"]
    finally:
        gyroctl.unregister_controller("faulty")
        registry._PLUGIN_FILES.remove(str(PLUGIN.resolve()))


# ------------------------------------------------------------------ where the tasks run

def test_one_worker_runs_the_tasks_in_this_process_in_order():
    outcomes = runner.run_tasks(_where, [{"i": i} for i in range(3)], workers=1)
    assert [o.value["i"] for o in outcomes] == [0, 1, 2]
    assert {o.value["pid"] for o in outcomes} == {os.getpid()}
    assert {o.value["thread"] for o in outcomes} == {threading.get_ident()}


@fork_only
def test_more_workers_make_a_pool_of_worker_processes(pool):
    outcomes = runner.run_tasks(_where, [{"i": i} for i in range(4)], workers=2)
    assert [o.value["i"] for o in outcomes] == [0, 1, 2, 3]  # by task index
    pids = {o.value["pid"] for o in outcomes}
    assert os.getpid() not in pids and 1 <= len(pids) <= 2


def test_a_users_executor_is_used_as_given_and_not_shut_down():
    class Counting(Executor):
        """A minimal user executor: runs each task at once, in this thread."""

        def __init__(self):
            self.submitted = 0

        def submit(self, fn, /, *args, **kwargs):
            self.submitted += 1
            future = Future()
            future.set_result(fn(*args, **kwargs))
            return future

    user = Counting()
    outcomes = runner.run_tasks(_where, ({"i": i} for i in range(5)), 5, executor=user)
    assert [o.value["i"] for o in outcomes] == list(range(5)) and user.submitted == 5
    with ThreadPoolExecutor(2) as threads:
        runner.run_tasks(_where, [{"i": 0}], executor=threads)
        assert threads.submit(int, "7").result() == 7  # still open


def test_anything_but_an_executor_is_refused(raises_field):
    with raises_field(ParameterError, "executor"):
        runner.run_tasks(_where, [{"i": 0}], executor="localhost")


# ------------------------------------------------------------------ the worker rule

def test_the_worker_rule():
    cpus = gyroctl._checks.cpu_count()
    assert runner.resolve_workers(None) == cpus
    assert runner.resolve_workers(10**30, n_tasks=3) == min(cpus, 3)
    assert runner.resolve_workers(None, n_tasks=1) == 1  # never more workers than tasks
    assert runner.check_workers(None) is None
    assert runner.check_workers(10**30) == cpus


@pytest.mark.parametrize("bad", [0, -1, 2.0, "4", True])
def test_bad_worker_counts_name_the_argument(raises_field, bad):
    with raises_field(ParameterError, "max_workers"):
        runner.run_tasks(_where, [{"i": 0}], workers=bad, field="max_workers")
    with raises_field(ParameterError, "workers"):
        runner.check_workers(bad)


# ------------------------------------------------------------------ outcomes

@pytest.mark.parametrize("workers", [1, pytest.param(2, marks=fork_only)])
def test_a_diverged_or_failed_run_is_recorded_and_the_study_goes_on(pool, workers):
    tasks = [{"kind": k} for k in ("ok", "diverge", "law", "ok")]
    outcomes = runner.run_tasks(_outcome_of, tasks, workers=workers)
    assert [o.value for o in outcomes] == ["ok", None, None, "ok"]
    assert [(o.diverged, o.failed) for o in outcomes] == [
        (False, False), (True, False), (False, True), (False, False)]
    assert outcomes[1].error.time == 0.5 and "made up" in str(outcomes[2].error)
    with pytest.raises(DivergenceError):
        outcomes[1].result()


def test_any_other_error_stops_the_study():
    with pytest.raises(ParameterError, match="solver: made up"):
        runner.run_tasks(_outcome_of, [{"kind": "ok"}, {"kind": "other"}], workers=1)


# ------------------------------------------------------------------ progress

def test_progress_counts_tasks_or_their_weight():
    calls = []
    runner.run_tasks(_reports, [{"i": i} for i in range(3)], workers=1,
                     progress=lambda d, t: calls.append((d, t)))
    assert calls == [(1, 3), (2, 3), (3, 3)]
    calls.clear()
    runner.run_tasks(_reports, [{"i": i} for i in range(2)], workers=1, weight=1.0,
                     progress=lambda d, t: calls.append((d, t)))
    # In this process a run reports as it advances (report(0.5, 1) adds 0.5).
    assert calls == [(0.5, 2.0), (1.0, 2.0), (1.5, 2.0), (2.0, 2.0)]


def test_an_interrupted_study_stops_at_once():
    seen = []

    def interrupt(done, total):
        seen.append(done)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        runner.run_tasks(_where, [{"i": i} for i in range(5)], workers=1, progress=interrupt)
    assert seen == [1]


# ------------------------------------------------------------------ the numbers

@fork_only
def test_same_results_with_one_and_two_workers(pool, short):
    tasks = [runner.make_task(short.with_overrides({"disturbance": {"seed": s}}), law)
             for s in (1, 2) for law in ("adaptive", "sliding")]
    one = runner.run_tasks(runner.simulate_task, tasks, workers=1)
    two = runner.run_tasks(runner.simulate_task, tasks, workers=2)
    for a, b in zip(one, two, strict=True):
        assert a.value.controller == b.value.controller
        np.testing.assert_array_equal(a.value.X, b.value.X)  # bit for bit: seeded
        np.testing.assert_array_equal(a.value.K, b.value.K)


def test_prepare_surfaces_a_design_error_before_any_run(short):
    # Acl with eigenvalues +-a has no unique P: the adaptive law is undefined.
    bad = short.with_overrides(
        {"adaptive": {"Kf": [[100.0, 0.0, 0.0, 0.0], [0.0, 0.0, 100.0, 0.0]]}})
    with pytest.raises(gyroctl.DesignError, match="Lyapunov"):
        runner.prepare([(short, "adaptive"), (bad, "adaptive")], {"adaptive": 1.0})
    loops = runner.prepare([(short, "adaptive")], {"adaptive": 1.0})
    assert loops[0].engine in gyroctl.settings.ENGINES


def test_a_sampled_walk_that_diverges_while_compiling_is_the_run_s_to_record():
    # fei2012's literal gains, sampled at the physical conditions' 1.5 us, leave the
    # divergence bound within the 8 samples prepare runs to compile the walk: the
    # study (gyroctl allan) must record that law's run as diverged, not abort in prepare.
    from gyroctl.allan import physical_overrides

    s = gyroctl.load_scenario("fei2012")
    s = s.with_overrides(physical_overrides(s))
    with pytest.raises(DivergenceError):
        gyroctl.simulate(s.with_overrides({"simulation": {"t_final": 0.05}}), "adaptive")
    loops = runner.prepare([(s, "adaptive")], {"adaptive": 0.0}, sampled_walk="stream")
    assert [loop.controller for loop in loops] == ["adaptive"]

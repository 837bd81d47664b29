"""Studies on a Dask cluster: the same numbers as the local process pool.

A ``distributed.LocalCluster`` on the loopback interface with two worker processes,
started and stopped here, stands in for a cluster. Skipped without the ``dask``
extra (``pip install -e ".[test,dask]"``, as CI installs it).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import gyroctl
from gyroctl.cli import main
from gyroctl.studies.cluster import scheduler_executor
from gyroctl.studies.compare import compare
from gyroctl.studies.montecarlo import monte_carlo

distributed = pytest.importorskip("distributed")

T_FINAL = 0.3


@pytest.fixture(scope="module")
def scheduler():
    """The address of a two-process LocalCluster on 127.0.0.1."""
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None)
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


def _mc(executor=None, max_workers=None):
    return monte_carlo(gyroctl.load_scenario("benchmark"), ["adaptive", "sliding"], 4,
                       seed=3, t_final=T_FINAL, executor=executor, max_workers=max_workers,
                       window=(0.0, T_FINAL))


def test_monte_carlo_on_the_cluster_equals_the_process_pool(scheduler):
    local = _mc(max_workers=2)
    with scheduler_executor(scheduler) as executor:
        remote = _mc(executor=executor)
    assert remote.runs == local.runs  # every metric of every run, to the last bit
    assert json.dumps(remote.summary, sort_keys=True, default=str) == \
        json.dumps(local.summary, sort_keys=True, default=str)


def test_compare_on_the_cluster_equals_the_serial_study(scheduler):
    s = gyroctl.load_scenario("benchmark")
    serial = compare(s, ("nominal", "both"), controllers=["adaptive"], t_final=T_FINAL)
    with scheduler_executor(scheduler) as executor:
        remote = compare(s, ("nominal", "both"), controllers=["adaptive"], t_final=T_FINAL,
                         executor=executor)
    for key, result in serial.results.items():
        np.testing.assert_array_equal(remote.results[key].X, result.X)
        np.testing.assert_array_equal(remote.results[key].K, result.K)
    for a, b in zip(remote.rows(), serial.rows(), strict=True):
        differ = {k for k in a if a[k] != b[k] and not (a[k] != a[k] and b[k] != b[k])}
        assert differ <= {"wall_time_s"}, differ  # everything but the timing


def test_cli_monte_carlo_with_scheduler(scheduler, tmp_path, capsys):
    args = ["monte-carlo", "--preset", "benchmark", "--controller", "adaptive", "--runs", "2",
            "--t-final", str(T_FINAL)]
    assert main(args + ["--scheduler", scheduler, "--out", str(tmp_path / "dask")]) == 0
    assert main(args + ["--workers", "2", "--out", str(tmp_path / "pool")]) == 0
    capsys.readouterr()
    for f in (tmp_path / "pool").iterdir():
        if f.suffix in (".json", ".csv"):
            assert (tmp_path / "dask" / f.name).read_text() == f.read_text(), f.name


def test_unreachable_scheduler_is_a_usage_error(capsys):
    code = main(["monte-carlo", "--preset", "benchmark", "--runs", "1", "--scheduler",
                 "tcp://127.0.0.1:1", "--t-final", "0.1", "--out", "unused"])
    assert code == 2
    assert "--scheduler" in capsys.readouterr().err

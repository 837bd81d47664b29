"""``--workers`` and ``workers=`` / ``max_workers=``: one rule for every command and study
(issue 19): an integer >= 1, parsed without overflow, capped to the CPUs available and
never more workers than tasks."""

from __future__ import annotations

import concurrent.futures

import pytest

import gyroctl
from gyroctl import _checks
from gyroctl.cli import EXIT_OK, EXIT_USAGE, main
from gyroctl.errors import ParameterError
from gyroctl.studies import runner
from gyroctl.studies.operation import allan_study, rate_bandwidth

HUGE = str(10**29 + 7)  # 30 digits

# The cheapest run of each command (one law, one task).
COMMANDS = {
    "monte-carlo": ["monte-carlo", "--preset", "benchmark", "--controller", "adaptive",
                    "--runs", "1", "--t-final", "0.2"],
    "bandwidth": ["bandwidth", "--preset", "benchmark-identify", "--controller", "adaptive",
                  "--frequencies", "2000"],
    "allan": ["allan", "--preset", "benchmark-identify", "--controller", "adaptive",
              "--t-final", "100"],
}


@pytest.fixture
def pool_sizes(monkeypatch):
    """The sizes of the process pools the studies start."""
    sizes = []

    class Recording(concurrent.futures.ProcessPoolExecutor):
        def __init__(self, max_workers=None, **kwargs):
            sizes.append(max_workers)
            super().__init__(max_workers=max_workers, **kwargs)

    monkeypatch.setattr(runner, "ProcessPoolExecutor", Recording)
    return sizes


@pytest.mark.parametrize("value", ["0", "-1", "-100000", "1.5", "2e3", "abc", "", " ", "0x10",
                                   "\u0663", "1" * 5000])
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_bad_workers_exit_2_naming_the_option(capsys, tmp_path, command, value):
    out = tmp_path / "out"
    code = main([*COMMANDS[command], "--workers", value, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == EXIT_USAGE, err
    assert err.startswith("gyroctl: error: --workers: ") and err.count("\n") == 1, err
    assert len(err) < 200 and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("value", ["100000", HUGE])
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_huge_workers_are_capped_with_a_warning(capsys, tmp_path, pool_sizes, command, value):
    code = main([*COMMANDS[command], "--workers", value, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == EXIT_OK, err
    cpus = _checks.cpu_count()
    assert f"--workers {value} is more than the {cpus} CPU(s) available; using {cpus}" in err
    assert "OverflowError" not in err
    # One task: one worker at most (or none: a single worker runs in this process).
    assert all(size == 1 for size in pool_sizes), pool_sizes


def test_the_rule():
    cpus = _checks.cpu_count()
    assert _checks.worker_count("w", 10**30) == cpus
    assert _checks.worker_count("w", 10**30, n_tasks=1) == 1
    assert _checks.worker_count("w", 1, n_tasks=10**6) == 1
    assert _checks.integer_text("w", " +7 ") == 7
    for bad in (0, -1, 1.0, True, "2", None):
        with pytest.raises(ParameterError, match="^w: expected an integer >= 1"):
            _checks.worker_count("w", bad)


@pytest.fixture(scope="module")
def identify():
    return gyroctl.load_scenario("benchmark-identify")


def test_library_bandwidth_never_starts_more_workers_than_runs(identify, pool_sizes):
    study = rate_bandwidth(identify, ["adaptive"], frequencies_hz=[1000.0, 2000.0],
                           workers=10**30)
    assert len(study.frequencies_hz) == 2
    # Two runs: a pool of two (one CPU: a single worker, which runs in this process).
    assert pool_sizes == ([] if _checks.cpu_count() == 1 else [2])


def test_library_allan_never_starts_more_workers_than_laws(identify, pool_sizes):
    allan_study(identify, ["adaptive"], t_final=100.0, workers=100000)
    assert pool_sizes == []  # one law: capped to one worker, which runs in this process


@pytest.mark.filterwarnings("ignore::gyroctl.metrics.LowExcitationWarning")
def test_library_monte_carlo_max_workers_is_capped(benchmark, pool_sizes):
    mc = gyroctl.monte_carlo(benchmark, "adaptive", 1, t_final=0.2, max_workers=10**30)
    assert mc.n_runs == 1 and pool_sizes == []  # one task: one worker, in this process


@pytest.mark.parametrize("bad", [0, -1, 2.0, "4", True])
def test_library_bad_worker_counts(identify, benchmark, raises_field, bad):
    with raises_field(ParameterError, "workers"):
        rate_bandwidth(identify, ["adaptive"], frequencies_hz=[2000.0], workers=bad)
    with raises_field(ParameterError, "workers"):
        allan_study(identify, ["adaptive"], t_final=100.0, workers=bad)
    with raises_field(ParameterError, "max_workers"):
        gyroctl.monte_carlo(benchmark, "adaptive", 1, t_final=0.2, max_workers=bad)

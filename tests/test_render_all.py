"""Figures of ``simulate`` drawn in forked workers (gyroctl.report.files.render_all)."""

from __future__ import annotations

import os
import threading

import pytest

import gyroctl
from gyroctl.report import files


def _pid() -> bytes:
    return str(os.getpid()).encode()


def test_the_figures_go_to_forked_workers_and_the_rest_stays_here():
    if not hasattr(os, "fork") or files._workers() < 2 or threading.active_count() > 1:
        pytest.skip("needs fork, two CPUs and a single-threaded process")
    makers = [_pid] * 6
    out = files.render_all(makers, [False, True, True, True, True, False])
    here = _pid()
    assert out[0] == out[5] == here
    assert all(b != here for b in out[1:5])


def test_too_few_figures_are_drawn_here():
    out = files.render_all([_pid] * 3, [True] * 3)
    assert set(out) == {_pid()}


def test_a_failing_figure_fails_the_write_as_it_would_here():
    def boom() -> bytes:
        raise ValueError("no figure")

    with pytest.raises(ValueError, match="no figure"):
        files.render_all([_pid, boom, _pid, _pid, _pid], [True] * 5)


def test_parallel_figures_are_byte_identical(tmp_path, monkeypatch):
    # The same run's outputs, figures drawn in workers and here (threshold raised).
    s = gyroctl.load_scenario("benchmark")
    results = [gyroctl.simulate(s, law, t_final=0.5) for law in ("adaptive", "sliding")]
    files.write_outputs(tmp_path / "par", results)
    monkeypatch.setattr(files, "_PARALLEL_FIGURES", 10**6)
    files.write_outputs(tmp_path / "seq", results)
    names = sorted(p.name for p in (tmp_path / "seq").glob("*.png"))
    assert len(names) == 9
    for name in names:
        assert (tmp_path / "par" / name).read_bytes() == (tmp_path / "seq" / name).read_bytes()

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


def test_figures_drawn_ahead_are_taken_and_byte_identical(tmp_path, monkeypatch):
    # gyroctl simulate draws a law's figures in a forked child while the next law runs
    # (files.FiguresAhead); write_outputs takes them instead of drawing them again.
    if not hasattr(os, "fork") or threading.active_count() > 1:
        pytest.skip("needs fork and a single-threaded process")
    s = gyroctl.load_scenario("benchmark")
    results = [gyroctl.simulate(s, law, t_final=0.5) for law in ("adaptive", "sliding")]
    monkeypatch.setattr(files, "_PARALLEL_FIGURES", 10**6)  # the rest drawn here
    drawn_here = []
    real = files._render_png
    monkeypatch.setattr(files, "_render_png", lambda r, name: (
        drawn_here.append((r.controller, name)), real(r, name))[1])
    with files.FiguresAhead(results[0]) as ahead:
        assert ahead.pid is not None
        files.write_outputs(tmp_path / "ahead", results, ahead=[ahead])
        assert ahead.pid is None and ahead.path is None  # reaped, file removed
    # Drawn by the child (whose calls this process does not see): none of adaptive's.
    assert {c for c, _ in drawn_here} == {"sliding"}
    files.write_outputs(tmp_path / "here", results)
    names = sorted(p.name for p in (tmp_path / "here").glob("*.png"))
    assert len(names) == 9
    for name in names:
        assert (tmp_path / "ahead" / name).read_bytes() == \
            (tmp_path / "here" / name).read_bytes()


def test_a_failed_child_leaves_its_figures_to_be_drawn_here(tmp_path, monkeypatch):
    if not hasattr(os, "fork") or threading.active_count() > 1:
        pytest.skip("needs fork and a single-threaded process")
    s = gyroctl.load_scenario("benchmark")
    result = gyroctl.simulate(s, "adaptive", t_final=0.5)
    real = files._render_png
    parent = os.getpid()

    def fails_in_the_child(r, name):
        if os.getpid() != parent:
            raise RuntimeError("the child fails")
        return real(r, name)
    monkeypatch.setattr(files, "_render_png", fails_in_the_child)
    monkeypatch.setattr(files, "_PARALLEL_FIGURES", 10**6)  # no worker: they fail too
    ahead = files.FiguresAhead(result)
    path = ahead.path
    assert ahead.take() == {}
    assert not os.path.exists(path)
    written = files.write_outputs(tmp_path, [result], ahead=[ahead])
    assert len([p for p in written if p.suffix == ".png"]) == len(
        files.figures_for("adaptive"))


def test_figures_ahead_left_untaken_are_discarded(monkeypatch):
    if not hasattr(os, "fork") or threading.active_count() > 1:
        pytest.skip("needs fork and a single-threaded process")
    result = gyroctl.simulate(gyroctl.load_scenario("benchmark"), "adaptive", t_final=0.5)
    with files.FiguresAhead(result) as ahead:
        pid, path = ahead.pid, ahead.path
    assert not os.path.exists(path)
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, 0)  # already reaped

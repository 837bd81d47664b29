"""Long noisy runs: the streamed compiled walk, its noise streams and the run-length caps."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gyroctl import load_scenario, sampled
from gyroctl.errors import HorizonError
from gyroctl.kernels import HAVE_NUMBA
from gyroctl.sensing import (
    MAX_SAMPLES,
    MAX_STREAM_SAMPLES,
    SensingNoise,
    SensingSettings,
    sensing_noise,
)
from gyroctl.simulation import build_closed_loop, simulate


def _physical(**sensing):
    base = load_scenario("benchmark-identify")
    return base.with_overrides({
        "uncertainty": {"enabled": False}, "disturbance": {"matched_std": 0.0,
                                                           "temperature": 300.0},
        "controller": {"sample_time": 0.002},
        "sensing": {"sample_time": 0.002, **sensing},
        "simulation": {"t_final": 20.0, "n_points": 201, "k0_scale": 1.0,
                       "x0": base.reference.state(0.0).tolist()}})


@pytest.mark.skipif(not HAVE_NUMBA, reason="the streamed walk is the compiled one")
def test_the_streamed_walk_is_the_tables_walk(monkeypatch):
    # Chunks of 1000 samples (ten chunk edges, each with a dummy step) against the whole
    # run's tables, with the thermal force and pick-off noise drawn chunk by chunk. The
    # tables' steps differ from Ts by round-off (k Ts - (k - 1) Ts), the streamed ones
    # are Ts exactly: the same numbers to ~1e-12 of the state after 1e4 samples.
    sc = _physical(position_density=1e-14, velocity_density=1e-11)
    whole = simulate(sc, "adaptive")
    monkeypatch.setattr(sampled, "_STREAM_CHUNK", 1000)
    parts = []
    sampled.stream_sampled(build_closed_loop(sc, "adaptive"), 50,
                           lambda t, X, z, y: parts.append((t.copy(), X.copy())))
    t = np.concatenate([p[0] for p in parts])
    X = np.concatenate([p[1] for p in parts])
    assert_allclose(t, whole.t, rtol=0, atol=1e-12)
    assert_allclose(X[:, :4], whole.X, rtol=0, atol=1e-10 * np.abs(whole.X).max())


def test_the_lazy_pickoff_rows_are_the_drawn_ones():
    # A long run's noise is drawn chunk by chunk from the same streams as the pre-drawn
    # sequence: numpy generators give the same numbers in chunks as in one draw.
    s = SensingSettings(position_noise=0.01, position_density=1e-14, velocity_density=1e-11,
                        sample_time=0.002, seed=5)
    drawn = sensing_noise(s, 10.0, w0=1000.0, q0=1e-6)
    lazy = SensingNoise(sample_time=0.002, values=np.zeros((0, 4)), lazy=(
        np.array([0.01, 0.0, 0.01, 0.0]), s.density_std(1000.0, 1e-6), 5))
    rows = lazy.rows()
    assert_allclose(np.vstack([rows(1234), rows(3766)]), drawn.values, rtol=0, atol=0)
    big = sensing_noise(s, 0.002 * (MAX_SAMPLES + 10), w0=1000.0, q0=1e-6)
    assert big.lazy is not None and big.values.shape == (0, 4)


def test_a_streamable_run_goes_beyond_the_tables_cap():
    # 2e6 samples: refused before (1e6 solver segments), valid now; beyond 1e9 refused,
    # naming the key and the new cap.
    long = _physical().with_overrides({"simulation": {"t_final": 4000.0}})
    assert long.simulation.t_final / long.controller.sample_time > MAX_SAMPLES
    with pytest.raises(HorizonError) as info:
        _physical().with_overrides({"simulation": {"t_final": 0.002 * MAX_STREAM_SAMPLES * 2}})
    assert info.value.field == "controller.sample_time"
    assert "1e+09" in str(info.value)


def test_a_run_that_cannot_stream_keeps_the_old_cap():
    # the paper's held disturbance: each hold would restart the tables, so 1e6 stays
    with pytest.raises(HorizonError) as info:
        _physical().with_overrides({"disturbance": {"matched_std": 1.0, "hold": 1.0},
                                    "simulation": {"t_final": 4000.0}})
    assert info.value.field == "controller.sample_time"
    assert "1e+06 solver segments" in str(info.value)
    # and a flicker part is generated whole: no streaming
    with pytest.raises(HorizonError) as info:
        _physical(position_density=1e-14, flicker_corner=10.0).with_overrides(
            {"simulation": {"t_final": 4000.0}})
    assert info.value.field in ("sensing.sample_time", "controller.sample_time")


@pytest.mark.skipif(not HAVE_NUMBA, reason="the streamed walk is the compiled one")
def test_a_streamed_run_is_the_same_whatever_the_chunking(monkeypatch):
    # Seeded and reproducible: the thermal draws and the pick-off rows come in order from
    # their streams and the state carries across chunks, so chunks of 350 samples and
    # one chunk give the same numbers bit for bit.
    sc = _physical(position_density=1e-14, velocity_density=1e-11)

    def run(chunk):
        monkeypatch.setattr(sampled, "_STREAM_CHUNK", chunk)
        parts = []
        sampled.stream_sampled(build_closed_loop(sc, "sliding"), 50, lambda t, X, z, y:
                               parts.append((t.copy(), X.copy(), z.copy(), y.copy())))
        return [np.concatenate([p[i] for p in parts]) for i in range(4)]

    for a, b in zip(run(350), run(2**17), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.skipif(not HAVE_NUMBA, reason="the streamed walk is the compiled one")
def test_the_allan_study_is_the_same_whatever_the_number_of_workers():
    # Each law's run draws from its own seeded streams, whichever process runs it.
    from gyroctl.studies.operation import allan_study

    sc = _physical()
    one, two = (allan_study(sc, ["adaptive", "sliding"], t_final=200.0, transient=20.0,
                            workers=w).to_dict() for w in (1, 2))
    for law in ("adaptive", "sliding"):
        one[law].pop("run_seconds")
        two[law].pop("run_seconds")
    assert one == two

"""The sampled-data controller: a law run by a digital controller at a finite rate.

With ``[controller] sample_time = Ts > 0`` every registered law runs as a DSP or FPGA
would run it, while the plant stays continuous:

1. at each sample time ``t_k = k Ts`` the controller reads the measured state
   (``X(t_k)``, plus the ``[sensing]`` noise of that instant) and the reference
   ``Xm(t_k)``;
2. it evaluates the law's output ``(u_k, estimates) = g(t_k, z_k, y_k)`` and steps the
   law's state by the law's discrete step: its own
   (:attr:`gyroctl.compiled.CompiledLaw.step`, or a block's
   :attr:`~gyroctl.blocks.Block.step` on the Python engines; the composite law's
   filters a cubic Hermite segment of the position exactly, holds the law's mean over
   the hold and steps its prediction-error term exactly), or forward Euler,
   ``z_{k+1} = z_k + Ts f(t_k, z_k, y_k)`` (the stated discretisation of the gradient
   laws: first order, so the sampled law converges to the continuous one as
   ``Ts -> 0`` with an error proportional to ``Ts``);
3. it holds ``u_k`` (zero-order hold) until ``t_{k+1}``, while the plant and the
   reference are integrated continuously by the scenario's solver.

With ``[disturbance] temperature > 0`` the plant also feels the thermomechanical force
(:mod:`gyroctl.thermal`): at a constant rate the exact propagation adds, over every
step ``h`` between two nodes (samples, holds, output times), the force's exact
Gaussian increment ``L_h xi`` (``L_h`` the Cholesky factor of the step's Van Loan
covariance, ``xi`` four seeded standard normals per step, in order), so a long noisy
run is still one compiled loop; a time-varying rate integrates the held realisation.
A run beyond :data:`~gyroctl.sensing.MAX_SAMPLES` samples streams
(:func:`stream_sampled`): one compiled loop per chunk of samples (``_stream_walk``:
the law's step, the plant's exact step, the noise and the record, nothing allocated
per sample; generated per law and cached on disk, ``_law_walk``; docs/performance.rst,
"Long noisy runs").

The result records, over ``[t_k, t_{k+1})``, the held output ``g(t_k, z_k, y_k)`` and
the law's state ``z_k`` that produced it. Forward Euler is what a discrete adaptive
law implements; the largest ``Ts`` that keeps a law stable is a property of this
discretisation (``examples/sample_time_study.py`` finds it per law and preset).
"""

from __future__ import annotations

import ast
import hashlib
import inspect
import textwrap
import time
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from .blocks import Block, fuse
from .disturbance import interval_indices
from .errors import DivergenceError, HorizonError, ParameterError, WorkBudgetError
from .kernels import _KERNELS, HAVE_NUMBA, compiled
from .plant import INPUT_NAMES, STATE_NAMES, plant_matrices
from .results import build_result
from .sensing import MAX_SAMPLES, MEASURED_NAMES
from .settings import IMPLICIT_METHODS
from .systems import REFERENCE_NAMES, divergence_reason
from .thermal import noise_factor, van_loan

__all__ = ["run_sampled", "stream_sampled"]



def _hold_block() -> Block:
    """A source of the held control ``ux, uy`` (the parameter ``u_held``)."""

    def output(t, x, u, params):
        return params["u_held"]

    return Block("zoh", inputs=(), states=(), outputs=INPUT_NAMES, output=output,
                 params={"u_held": np.zeros(2)})


def run_sampled(loop, progress: Callable[[float, float], None] | None = None, *,
                exact: bool = True):
    """Integrate ``loop`` with its law sampled every ``loop.sample_time`` (module notes).

    Between two samples the plant and the reference are linear with a constant input
    (the held ``u`` and disturbance). With a constant rate they are then integrated
    exactly, by the matrix exponential of the segment (``exact=True``, the default);
    a time-varying rate (or ``exact=False``) integrates them with the scenario's
    solver instead. Each sample counts as one evaluation of the work budget
    (``[simulation] max_evaluations``), besides the solver's evaluations.

    The law is evaluated by its compiled kernels on ``engine = "compiled"`` and by
    its Python block otherwise. With compiled kernels, a constant rate and
    ``exact=True`` the whole run is one compiled loop (``_sampled_walk``) over a
    table of the segments, the same numbers as this module's Python loop to round-off.

    Parameters
    ----------
    loop : ClosedLoop
        A loop built with ``[controller] sample_time > 0``.
    progress : callable, optional
        Called as ``progress(t_done, t_final)`` at 50 points of the horizon.
    exact : bool
        Use the matrix exponential where the plant is time-invariant.

    Returns
    -------
    SimulationResult

    Raises
    ------
    DivergenceError
        If the plant's state leaves ``divergence_bound`` (judged at every output time
        and sample) or the solver fails.
    WorkBudgetError
        If the run needs more than ``max_evaluations`` evaluations.
    """
    sim = loop.scenario.simulation
    T, Ts = loop.t_final, loop.sample_time
    grid = np.linspace(0.0, T, sim.n_points)
    if _exact_thermal(loop) and not exact:
        raise ParameterError("exact", "the thermomechanical force of a sampled loop at a "
                             "constant rate is integrated by the exact step only")
    if T / Ts > MAX_SAMPLES:  # beyond the tables' cap: the streamed compiled loop only
        if not exact:
            raise ParameterError("exact", f"a run of {T / Ts:.3g} samples streams, which "
                                 "needs the exact step")
        return _run_streamed(loop, grid, progress)
    if loop.compiled is not None and HAVE_NUMBA and exact and not loop.rate.varies:
        return _run_compiled_exact(loop, grid, progress)
    grid_set = set(grid.tolist())
    evaluate, out_names = _law_evaluator(loop)
    u_index = [out_names.index(n) for n in INPUT_NAMES]
    propagate = (_exact_propagator(loop) if exact and not loop.rate.varies
                 else _solver_propagator(loop))
    q = np.array(loop.x0[:8], dtype=float)
    z = np.array(loop.x0[8:], dtype=float)
    sample, held_out, held_z = None, None, None
    times, plant_states, law_states, law_outputs = [], [], [], []
    report = T / 50.0
    next_report = report
    loop._evaluations = 0
    budget = sim.max_evaluations
    start = time.perf_counter()
    for i, (a, b, params) in enumerate(loop.segments(grid)):
        k = params["sample_index"]
        if k != sample:  # a sample instant: read, output, step the law's state
            sample = k
            t_k = k * Ts
            meas = q[:4] if loop.noise is None else loop.noise.quantised(
                q[:4] + loop.noise.values[loop.noise.index(t_k)])
            held_z = z
            held_out, z = evaluate(t_k, z, meas, q[4:8], params)
            loop._evaluations += 1
            if loop._evaluations > budget:
                raise WorkBudgetError(loop.controller, float(t_k), budget)
            if not (np.isfinite(held_out.sum()) and np.isfinite(z.sum())):
                raise DivergenceError(loop.controller, float(t_k),
                                      "NaN or inf in the sampled controller")
        lo, hi = np.searchsorted(grid, a, "right"), np.searchsorted(grid, b, "left")
        T_seg = np.concatenate([[a], grid[lo:hi], [b]])
        ys = propagate(T_seg, q, held_out[u_index], params)
        size = np.max(np.abs(ys[:, :4]), axis=1)
        if not size.max() <= sim.divergence_bound:  # NaN is beyond too
            j = int(np.flatnonzero(~(size <= sim.divergence_bound))[0])
            raise DivergenceError(loop.controller, float(T_seg[j]),
                                  divergence_reason(float(size[j]), sim.divergence_bound))
        keep = np.ones(len(T_seg), dtype=bool)  # the output times of the segment
        keep[0] = i == 0
        keep[-1] = float(b) in grid_set
        if keep.any():
            n_keep = int(keep.sum())
            times.append(T_seg[keep])
            plant_states.append(ys[keep])
            law_states.append(np.repeat(held_z[None, :], n_keep, axis=0))
            law_outputs.append(np.repeat(held_out[None, :], n_keep, axis=0))
        q = ys[-1]
        if progress is not None and b >= next_report and b < T:
            progress(float(b), T)
            next_report = (np.floor(b / report) + 1) * report
    if progress is not None:
        progress(T, T)
    wall = time.perf_counter() - start
    return _sampled_result(loop, np.concatenate(times), np.concatenate(plant_states),
                           np.concatenate(law_states), np.concatenate(law_outputs),
                           out_names, wall)


def _sampled_result(loop, t, xs_plant, law_states, outs, out_names, wall):
    """The :class:`SimulationResult` of a sampled run from its recorded arrays."""
    xs = np.hstack([xs_plant, law_states])
    by_name = {n: xs_plant[:, i] for i, n in enumerate(STATE_NAMES + REFERENCE_NAMES)}
    by_name.update({n: outs[:, i] for i, n in enumerate(out_names)})
    if loop.noise is not None:
        measured = loop.noise.quantised(xs_plant[:, :4] + loop.noise.at(t))
        by_name.update({n: measured[:, i] for i, n in enumerate(MEASURED_NAMES)})
    ys = np.column_stack([by_name[n] for n in loop.output_names])
    return build_result(loop, t, xs, ys, wall)


def _run_compiled_exact(loop, grid, progress):
    """:func:`run_sampled` as one compiled loop (compiled law, constant rate, exact).

    Python lays out the run as tables: the nodes (every segment end of
    :meth:`~gyroctl.simulation.ClosedLoop.segment_table` and every output time), the
    8 x 16 exponential of each distinct step between nodes, and per step its hold
    interval and whether a sample starts there (with that sample's noise row).
    ``_sampled_walk`` walks them, in one chunk between two progress reports.
    """
    sim, c = loop.scenario.simulation, loop.compiled
    T, Ts = loop.t_final, loop.sample_time
    edges, columns = loop.segment_table(grid)
    nodes = np.union1d(edges, grid)  # segment ends and output times (grid[-1] = T)
    steps = np.diff(nodes)
    lengths, step_exponential = np.unique(steps, return_inverse=True)
    M = _held_generator(loop)
    exponentials = np.array([_step_exponential(M, float(h)) for h in lengths.tolist()])
    segment = np.searchsorted(edges, nodes[:-1], side="right") - 1  # of each step
    holds = columns["hold_index"]
    if holds is None:
        rows, step_hold = np.zeros(1, dtype=int), np.zeros(len(steps), dtype=int)
    else:
        rows, inverse = np.unique(holds, return_inverse=True)
        step_hold = inverse[segment]
    parameters = np.array([loop.compiled_parameters(None if holds is None else int(k))
                           for k in rows.tolist()])
    disturbances = (np.zeros((1, 6)) if holds is None else
                    np.hstack([loop.held.matched, loop.held.unmatched])[rows])
    # A sample at the start of each segment whose sample index is new (as run_sampled).
    k = columns["sample_index"]
    new = np.flatnonzero(np.diff(k, prepend=-1) != 0)
    step_sample = np.full(len(steps), -1, dtype=np.int64)
    step_sample[np.searchsorted(nodes, edges[new])] = k[new]
    if loop.noise is None:
        noise_values, step_noise = np.zeros((1, 4)), np.full(len(steps), -1, dtype=np.int64)
    else:
        noise_values = np.ascontiguousarray(loop.noise.values, dtype=float)
        step_noise = np.full(len(steps), -1, dtype=np.int64)
        step_noise[step_sample >= 0] = interval_indices(
            step_sample[step_sample >= 0] * Ts, loop.noise.sample_time, len(noise_values))
    adc = np.zeros(3) if loop.noise is None or loop.noise.adc is None else np.array(
        loop.noise.adc)
    thermal = _exact_thermal(loop)
    factors = (np.array([_thermal_factor(loop, float(h)) for h in lengths.tolist()])
               if thermal else np.zeros((1, 4, 4)))
    rng = loop.thermal.exact_draws() if thermal else None
    node_output = np.zeros(len(nodes), dtype=np.bool_)
    node_output[np.searchsorted(nodes, grid)] = True
    out_names = tuple(c.signal_names)
    u_index = np.array([out_names.index(n) for n in INPUT_NAMES], dtype=np.int64)
    nz = len(loop.x0) - 8
    q = np.array(loop.x0[:8], dtype=float)
    z = np.array(loop.x0[8:], dtype=float)
    held_z, held_out = np.zeros(nz), np.zeros(len(out_names))
    counters = np.zeros(3, dtype=np.int64)  # samples taken, outputs written, last sample
    counters[2] = -1
    status = np.zeros(3)  # [stopped (1 diverged, 2 out of budget, 3 NaN in the law), t, size]
    X_out = np.empty((len(grid), 8))
    z_out, y_out = np.empty((len(grid), nz)), np.empty((len(grid), len(out_names)))
    chunks = _progress_chunks(edges, nodes, T) if progress is not None else []
    if thermal:  # the draws in chunks of at most _DRAW_CHUNK steps (the same stream)
        cuts = sorted({j for j, _ in chunks} | set(range(_DRAW_CHUNK, len(steps),
                                                         _DRAW_CHUNK)))
        reported = dict(chunks)
        chunks = [(j, reported.get(j)) for j in cuts]
    law_step = _law_step(c)
    walk = _law_walk(_sampled_walk, law_step, c.signals)
    loop._evaluations = 0
    start = time.perf_counter()
    j0 = 0
    no_draws = np.zeros((0, 4))
    for j1, b in [*chunks, (len(steps), None)]:
        draws = rng.standard_normal((j1 - j0, 4)) if thermal else no_draws
        walk(j0, j1, nodes, exponentials, step_exponential, step_hold,
             step_sample, step_noise, noise_values, node_output, parameters, disturbances,
             u_index, Ts, float(sim.divergence_bound), float(sim.max_evaluations), q, z,
             held_z, held_out, counters, status, X_out, z_out, y_out,
             adc, factors, draws)
        _check_status(loop, counters, status)
        if b is not None:
            progress(b, T)
        j0 = j1
    if progress is not None:
        progress(T, T)
    wall = time.perf_counter() - start
    return _sampled_result(loop, grid.copy(), X_out, z_out, y_out, out_names, wall)


#: Controller samples per chunk of a streamed run (a multiple of the output decimation).
_STREAM_CHUNK = 2**17


def _check_status(loop, counters: np.ndarray, status: np.ndarray) -> None:
    """After a compiled walk: count its evaluations and raise the failure its ``status``
    records (1: diverged, with the size in ``status[2]``; 2: work budget spent; 3: NaN or
    inf in the controller; ``status[1]`` the time)."""
    sim = loop.scenario.simulation
    loop._evaluations = int(counters[0])
    if status[0] == 1.0:
        raise DivergenceError(loop.controller, float(status[1]),
                              divergence_reason(float(status[2]), sim.divergence_bound))
    if status[0] == 2.0:
        raise WorkBudgetError(loop.controller, float(status[1]), sim.max_evaluations)
    if status[0] == 3.0:
        raise DivergenceError(loop.controller, float(status[1]),
                              "NaN or inf in the sampled controller")


def _check_streamable(loop) -> None:
    """Refuse a run beyond MAX_SAMPLES samples that cannot stream, naming the key."""
    T, Ts = loop.t_final, loop.sample_time
    why = None
    if loop.compiled is None or not HAVE_NUMBA:
        why = (f"it runs on the {loop.engine!r} engine (the compiled kernels are "
               "not available to this run)")
    elif loop.rate.varies:
        why = "the rate varies"
    elif loop.held is not None:
        why = "a held disturbance is on (the paper's, or the force held)"
    elif loop.noise is not None and loop.noise.sample_time != Ts:
        why = "the sensing noise is sampled at another rate than the controller"
    if why is not None:
        raise HorizonError("controller.sample_time", f"t_final / sample_time = {T / Ts:.3g} "
                           f"samples: beyond {MAX_SAMPLES:g} a sampled run streams as one "
                           f"compiled loop, which this one cannot: {why}")


def stream_sampled(loop, every: int, consume: Callable, progress: Callable | None = None
                   ) -> float:
    """Run a sampled loop in chunks, handing each chunk's outputs to ``consume``.

    The exact compiled walk of :func:`run_sampled` (the same kernel, the same thermal
    and pick-off streams, drawn chunk by chunk), with the tables of one chunk of
    ``_STREAM_CHUNK`` samples at a time: memory is bounded whatever the horizon.
    Every step is one sample ``Ts`` (the output times are every ``every`` samples), so
    one exponential and one noise factor serve the whole run.

    Parameters
    ----------
    loop : ClosedLoop
        Built with ``[controller] sample_time = Ts > 0``, on compiled kernels, at a
        constant rate, without a held disturbance; ``t_final / Ts`` a whole number.
    every : int
        Samples between two output times (``>= 1``).
    consume : callable
        ``consume(t, X, z, y)`` per chunk: the output times, the plant and reference
        states (8 columns), the held law states and outputs (by
        ``loop.compiled.signal_names``) at them; ``t = 0`` first.
    progress : callable, optional
        ``progress(t_done, t_final)`` after each chunk.

    Returns
    -------
    float
        Wall time of the walk (s).

    Raises
    ------
    DivergenceError, WorkBudgetError
        As :func:`run_sampled`.
    HorizonError
        If the loop cannot stream (naming the key).
    """
    _check_streamable(loop)
    sim, c = loop.scenario.simulation, loop.compiled
    T, Ts = loop.t_final, loop.sample_time
    n_steps = round(T / Ts)
    if abs(n_steps * Ts - T) > 1e-9 * T:
        raise HorizonError("simulation.t_final", f"a streamed run covers whole samples: "
                           f"t_final = {T:g} is not a multiple of sample_time = {Ts:g}")
    every = int(every)
    E = _step_exponential(_held_generator(loop), Ts)
    # The step's blocks that act (the rest of the 8 x 16 exponential is zero here: the
    # reference is autonomous and no disturbance is held): X <- Phi X + Gamma u, Xm <-
    # Phi_m Xm; and the thermal force's increment L xi (L lower triangular).
    Phi, Gam = np.ascontiguousarray(E[0:4, 0:4]), np.ascontiguousarray(E[0:4, 8:10])
    Phim = np.ascontiguousarray(E[4:8, 4:8])
    thermal = _exact_thermal(loop)
    L = _thermal_factor(loop, Ts) if thermal else np.zeros((4, 4))
    rng = loop.thermal.exact_draws() if thermal else None
    noise_rows = None if loop.noise is None else loop.noise.rows()
    adc = np.zeros(3) if loop.noise is None or loop.noise.adc is None else np.array(
        loop.noise.adc)
    p = loop.compiled_parameters(None)
    nz = len(loop.x0) - 8
    q = np.array(loop.x0[:8], dtype=float)
    z = np.array(loop.x0[8:], dtype=float)
    held_z, held_out = np.zeros(nz), np.zeros(len(c.signal_names))
    counters = np.zeros(2, dtype=np.int64)  # samples taken, rows written in the chunk
    status = np.zeros(3)  # [stopped (1 diverged, 2 out of budget, 3 NaN in the law), t, size]
    chunk = every * max(1, _STREAM_CHUNK // every)
    rows = chunk // every + 2
    X_out, z_out = np.empty((rows, 8)), np.empty((rows, nz))
    y_out = np.empty((rows, len(c.signal_names)))
    draws = np.empty((chunk if thermal else 0, 4))
    no_rows = np.zeros((0, 4))
    step = _law_step(c)
    walk = _law_walk(_stream_walk, step, c.signals)
    loop._evaluations = 0
    start = time.perf_counter()
    for k0 in range(0, n_steps, chunk):
        n = min(n_steps, k0 + chunk) - k0
        if thermal:  # the same stream whatever the chunk: numpy draws in order
            rng.standard_normal(out=draws[:n])
        noise = no_rows if noise_rows is None else noise_rows(n)
        counters[1] = 0
        walk(k0, n, Ts, Phi, Gam, Phim, L, draws, noise, adc, p,
             float(sim.divergence_bound), float(sim.max_evaluations), every, q, z,
             held_z, held_out, counters, status, X_out, z_out, y_out)
        _check_status(loop, counters, status)
        r = int(counters[1])
        g = np.arange(k0 + 1, k0 + n + 1)
        t_out = g[g % every == 0] * Ts
        if k0 == 0:
            t_out = np.concatenate([[0.0], t_out])
        consume(t_out[:r], X_out[:r], z_out[:r], y_out[:r])
        if progress is not None:
            progress((k0 + n) * Ts, T)
    return time.perf_counter() - start


def _stream_walk(step, signals, k0, n, Ts, Phi, Gam, Phim, L, draws, noise, adc, p, bound,
                 budget, every, q, z, held_z, held_out, counters, status, X_out, z_out,
                 y_out):
    """Samples ``k0 .. k0 + n - 1`` of a streamed run, one compiled loop (:func:`stream_sampled`).

    Each sample ``k``: read ``X(t_k)`` (plus its pick-off row ``noise[k - k0]``, through
    the ADC ``adc = [step, lowest, highest code]``; step 0: none) and ``Xm(t_k)``; the
    law's discrete ``step`` gives the held control and the next law state; the plant
    moves by the exact step ``X <- Phi X + Gamma u + L xi_k`` (``xi_k = draws[k - k0]``,
    none when ``draws`` is empty) and the reference by ``Phi_m``. The law's outputs
    (``signals``) are evaluated only at the samples whose hold ends on an output time
    (every ``every`` samples, and ``t = 0``), which are recorded with ``X`` and the held
    ``z``. Nothing is allocated per sample; ``q, z, counters, status`` carry the run
    across calls, and ``status`` reports a stop as :func:`run_sampled` would raise it.
    """
    nz = z.size
    m = 8 + nz
    qs = np.empty((1, m))
    buf = qs[0]
    u, dq, x = np.empty(2), np.empty(m), np.empty(4)
    noisy, thermal = noise.shape[0] > 0, draws.shape[0] > 0
    for j in range(n):
        k = k0 + j
        t_k = k * Ts
        for i in range(4):
            buf[i] = q[i] + noise[j, i] if noisy else q[i]
        if adc[0] > 0.0:  # the ADC on the measured positions
            for i in range(0, 4, 2):
                buf[i] = min(max(np.rint(buf[i] / adc[0]), adc[1]), adc[2]) * adc[0]
        for i in range(4):
            buf[4 + i] = q[4 + i]
        for i in range(nz):
            buf[8 + i] = z[i]
        output = k == 0 or (k + 1) % every == 0
        if output:  # the held outputs of a recorded hold
            held_out[:] = signals(qs, p)[0]
            held_z[:] = z
        step(buf, t_k, p, Ts, u, dq)
        counters[0] += 1
        if counters[0] > budget:
            status[0], status[1] = 2.0, t_k
            return
        total = u[0] + u[1]
        for i in range(nz):
            total += buf[8 + i]
        if not np.isfinite(total):
            status[0], status[1] = 3.0, t_k
            return
        for i in range(nz):
            z[i] = buf[8 + i]
        if k == 0:  # the initial state: judged and recorded after the first sample
            size = _largest(q)
            if not size <= bound:
                status[0], status[1], status[2] = 1.0, 0.0, size
                return
            _record(counters, q, held_z, held_out, X_out, z_out, y_out)
        for i in range(4):  # the plant's exact step, with the thermal increment
            acc = Gam[i, 0] * u[0] + Gam[i, 1] * u[1]
            for c in range(4):
                acc += Phi[i, c] * q[c]
            if thermal:
                for c in range(i + 1):
                    acc += L[i, c] * draws[j, c]
            x[i] = acc
        for i in range(4):
            acc = 0.0
            for c in range(4):
                acc += Phim[i, c] * q[4 + c]
            dq[i] = acc
        for i in range(4):
            q[i] = x[i]
            q[4 + i] = dq[i]
        size = _largest(q)
        if not size <= bound:  # NaN is beyond too
            status[0], status[1], status[2] = 1.0, (k + 1) * Ts, size
            return
        if (k + 1) % every == 0:
            _record(counters, q, held_z, held_out, X_out, z_out, y_out)


def _run_streamed(loop, grid, progress):
    """:func:`run_sampled` beyond MAX_SAMPLES samples: :func:`stream_sampled` on the grid."""
    _check_streamable(loop)
    T, Ts = loop.t_final, loop.sample_time
    every = round((grid[1] - grid[0]) / Ts)
    if every < 1 or abs(every * Ts * (len(grid) - 1) - T) > 1e-9 * T:
        raise HorizonError("simulation.n_points", f"a streamed run records every few "
                           f"samples: t_final / (n_points - 1) = {grid[1] - grid[0]:g} must "
                           f"be a multiple of sample_time = {Ts:g}")
    if loop.noise is not None:  # the measured outputs need the realised noise: not kept
        raise HorizonError("simulation.t_final", "a streamed run with sensing noise is "
                           "recorded by its consumer (gyroctl.sampled.stream_sampled), not "
                           "as a SimulationResult")
    parts: list = []
    wall = stream_sampled(loop, every, lambda t, X, z, y: parts.append(
        (X.copy(), z.copy(), y.copy())), progress)
    X, z, y = (np.concatenate([p[i] for p in parts]) for i in range(3))
    return _sampled_result(loop, grid.copy(), X, z, y, tuple(loop.compiled.signal_names),
                           wall)


def _progress_chunks(edges: np.ndarray, nodes: np.ndarray, T: float) -> list:
    """``(node index, time)`` of the segment ends at which run_sampled reports progress."""
    report = T / 50.0
    next_report, out = report, []
    ends = edges[1:]
    i = 0
    while True:
        i += int(np.searchsorted(ends[i:], next_report, side="left"))
        if i >= len(ends) or not ends[i] < T:
            return out
        b = float(ends[i])
        out.append((int(np.searchsorted(nodes, b)), b))
        next_report = (np.floor(b / report) + 1) * report
        i += 1


def _sampled_walk(step, signals, j0, j1, nodes, exponentials, step_exponential, step_hold,
                  step_sample, step_noise, noise_values, node_output, parameters,
                  disturbances, u_index, Ts, bound, budget, q, z, held_z, held_out,
                  counters, status, X_out, z_out, y_out, adc, factors, draws):
    """Steps ``j0 .. j1 - 1`` of a sampled run over its tables (:func:`_run_compiled_exact`).

    At a step that starts a sample ``k``: read ``X(t_k)`` (plus its noise row) and
    ``Xm(t_k)``, evaluate the law's outputs, hold them and advance ``z`` by the law's
    discrete step (:func:`_law_step`). Every step: ``[X, Xm] <- E [X, Xm, u, fm, fu]`` by the step's
    exponential, judged against ``bound``; output times record ``X``, the held ``z``
    and the held output. ``q, z, held_z, held_out, counters`` carry the run from one
    call to the next; ``status`` reports a stop as run_sampled would raise it.
    ``adc = [step, lowest, highest code]`` quantises the measured positions (step 0:
    none); with ``draws`` (one row per step of the call) each step adds the thermal
    increment ``factors[length] @ draws[j - j0]`` to ``X``.
    """
    n = q.size + z.size
    qs = np.empty((1, n))
    v = np.empty(8)
    u, dq = np.empty(2), np.empty(n)
    for j in range(j0, j1):
        h = step_hold[j]
        k = step_sample[j]
        if k >= 0:  # a sample instant: read, output, step the law's state
            t_k = k * Ts
            for i in range(4):
                qs[0, i] = q[i] if step_noise[j] < 0 else q[i] + noise_values[step_noise[j], i]
            if adc[0] > 0.0:  # the ADC on the measured positions
                for i in range(0, 4, 2):
                    qs[0, i] = min(max(np.rint(qs[0, i] / adc[0]), adc[1]), adc[2]) * adc[0]
            qs[0, 4:8] = q[4:8]
            qs[0, 8:] = z
            p = parameters[h]
            out = signals(qs, p)[0]
            held_z[:] = z
            held_out[:] = out
            step(qs[0], t_k, p, Ts, u, dq)
            z[:] = qs[0, 8:]
            counters[0] += 1
            if counters[0] > budget:
                status[0], status[1] = 2.0, t_k
                return
            if not (np.isfinite(np.sum(held_out)) and np.isfinite(np.sum(z))):
                status[0], status[1] = 3.0, t_k
                return
        if j == 0:  # the initial state: judged and recorded after the first sample
            size = _largest(q)
            if not size <= bound:
                status[0], status[1], status[2] = 1.0, nodes[0], size
                return
            _record(counters, q, held_z, held_out, X_out, z_out, y_out)
        for i in range(2):
            v[i] = held_out[u_index[i]]
        v[2:8] = disturbances[h]
        E = exponentials[step_exponential[j]]
        for i in range(8):
            state, held = 0.0, 0.0
            for m in range(8):
                state += E[i, m] * q[m]
                held += E[i, 8 + m] * v[m]
            qs[0, i] = state + held
        if draws.shape[0] > 0:  # the thermal force's exact increment over the step
            L, r = factors[step_exponential[j]], j - j0
            for i in range(4):
                kick = 0.0
                for m in range(4):
                    kick += L[i, m] * draws[r, m]
                qs[0, i] += kick
        q[:] = qs[0, 0:8]
        size = _largest(q)
        if not size <= bound:  # NaN is beyond too
            status[0], status[1], status[2] = 1.0, nodes[j + 1], size
            return
        if node_output[j + 1]:
            _record(counters, q, held_z, held_out, X_out, z_out, y_out)


def _largest(q):
    """``max |X|`` of the plant part of ``q``, NaN if one is NaN (as ``np.max``)."""
    size = 0.0
    for i in range(4):
        a = abs(q[i])
        if a > size or a != a:
            size = a
            if a != a:
                return a
    return size


def _record(counters, q, held_z, held_out, X_out, z_out, y_out):
    """Write the output row ``counters[1]``: the state, the held law state and output."""
    r = counters[1]
    X_out[r] = q
    z_out[r] = held_z
    y_out[r] = held_out
    counters[1] = r + 1


#: The walks of each law (:func:`_law_walk`), by template and law kernels.
_LAW_WALKS: dict = {}


def _law_walk(template: Callable, step: Callable, signals: Callable) -> Callable:
    """``template`` (:func:`_sampled_walk` or :func:`_stream_walk`) compiled for one law.

    The template takes the law's kernels as its first two arguments (``step``,
    ``signals``) so that it reads as one loop for every law; numba cannot cache a
    function of dispatcher arguments on disk, so the walk that runs is generated per
    law from the template's source: the same statements with ``step`` and
    ``signals`` bound as its globals, named after the law's kernels and a digest of
    their sources (:func:`_law_tag`), and cached on disk by numba like every kernel.
    A later process loads it instead of compiling it (seconds per law and walk).
    A law whose kernels are not cacheable themselves (a plug-in's closure, the
    forward-Euler step of a law without its own) gets the same walk compiled in
    memory only, once per process.
    """
    step, signals = compiled(step), compiled(signals)  # numba dispatchers
    key = (template.__name__, step, signals)  # the key keeps the kernels alive
    walk = _LAW_WALKS.get(key)
    if walk is None:
        walk = _LAW_WALKS[key] = _generate_walk(template, step, signals)
    return walk


def _helpers() -> dict:
    """The walks' helpers compiled (cached on disk, not inlined)."""
    global _HELPERS
    if _HELPERS is None:
        import numba  # deferred: numba (0.6 s), at the first compiled walk

        _HELPERS = {f.__name__: numba.njit(cache=True)(f) for f in (_largest, _record)}
    return _HELPERS


_HELPERS = None


def _cacheable(dispatcher) -> bool:
    """Whether numba caches ``dispatcher`` on disk and its source alone defines it."""
    cache = getattr(dispatcher, "_cache", None)
    py_func = getattr(dispatcher, "py_func", None)
    return (cache is not None and type(cache).__name__ != "NullCache"
            and py_func is not None and py_func.__closure__ is None)


def _law_tag(step, signals) -> str:
    """``<step's name>_<digest>``: the digest of the law kernels' names and of the
    sources they are compiled from (their files and every kernel module's), so a
    walk cached on disk is never one compiled from other kernels (numba's cache
    judges a function by its own file only)."""
    files = {inspect.getfile(k.function) for k in _KERNELS}
    digest = hashlib.sha256()
    for d in (step, signals):
        files.add(inspect.getfile(d.py_func))
        digest.update(f"{d.py_func.__module__}.{d.py_func.__qualname__}\n".encode())
    for name in sorted(files):
        with open(name, "rb") as f:
            digest.update(f.read())
    return f"{step.py_func.__name__}_{digest.hexdigest()[:12]}"


def _callee(dispatcher):
    """The law kernel as the walk calls it: compiled on its own, not inlined into the
    walk (numba's ``inline="always"`` would copy its IR into the walk and re-type it;
    the kernels' cache entries serve both)."""
    options = getattr(dispatcher, "targetoptions", {})
    if options.get("inline", "never") == "never":
        return dispatcher
    import numba  # deferred: numba (0.6 s), at the first compiled walk

    options = {k: v for k, v in options.items() if k != "nopython"}  # njit's own
    return numba.njit(**{**options, "inline": "never"}, cache=_cacheable(dispatcher))(
        dispatcher.py_func)


def _generate_walk(template: Callable, step: Callable, signals: Callable) -> Callable:
    """:func:`_law_walk`'s walk: ``template`` without its two kernel arguments."""
    import numba  # deferred: numba (0.6 s), at the first compiled walk

    cacheable = _cacheable(step) and _cacheable(signals)
    lines, first = inspect.getsourcelines(template)
    tree = ast.parse(textwrap.dedent("".join(lines)))
    ast.increment_lineno(tree, first - 1)
    definition = tree.body[0]
    if [a.arg for a in definition.args.args[:2]] != ["step", "signals"]:
        raise AssertionError(f"{template.__name__}: its first arguments are step, signals")
    definition.args.args = definition.args.args[2:]
    tag = None
    if cacheable:
        try:
            tag = _law_tag(step, signals)
        except OSError:  # a kernel's source file unreadable: the walk in memory only
            cacheable = False
    if tag is None:
        tag = f"{id(step):x}"
    definition.name = f"{template.__name__}_{tag}"
    namespace = {**template.__globals__, **_helpers(),
                 "step": _callee(step), "signals": _callee(signals)}
    exec(compile(tree, template.__code__.co_filename, "exec"), namespace)
    return numba.njit(cache=cacheable)(namespace[definition.name])


def _euler_step(q, t, p, Ts, u, dq, rhs, signals, iu0, iu1):
    """A law's discrete step without its own (:attr:`~gyroctl.compiled.CompiledLaw.step`):
    its control from ``signals``, its states by forward Euler on ``rhs``."""
    ys = signals(q.reshape((1, q.size)), p)
    u[0], u[1] = ys[0, iu0], ys[0, iu1]
    status = np.zeros(4)
    status[3] = np.inf
    d = rhs(q, t, p, status)
    for i in range(8, q.size):
        q[i] = q[i] + Ts * d[i]


_EULER_STEPS: dict = {}


def _law_step(c):
    """``step(q, t, p, Ts, u, dq)``: the compiled law's own discrete step, or a compiled
    forward-Euler step on its ``rhs`` and ``signals`` (a plug-in without one)."""
    if c.step is not None:
        return compiled(c.step)
    key = (id(c.rhs), id(c.signals))
    if key not in _EULER_STEPS:
        import numba  # deferred: numba (0.6 s), at the first compiled walk

        rhs, signals = c.rhs, compiled(c.signals)
        iu0, iu1 = (c.signal_names.index(n) for n in INPUT_NAMES)
        euler = numba.njit(_euler_step)

        @numba.njit
        def step(q, t, p, Ts, u, dq):
            euler(q, t, p, Ts, u, dq, rhs, signals, iu0, iu1)

        _EULER_STEPS[key] = (step, c)  # c keeps the kernels (and so the id) alive
    return _EULER_STEPS[key][0]


def _python_step(c):
    """:func:`_law_step` without numba: the law's kernels run as Python."""
    iu0, iu1 = (c.signal_names.index(n) for n in INPUT_NAMES)
    if c.step is not None:
        return c.step
    return lambda q, t, p, Ts, u, dq: _euler_step(q, t, p, Ts, u, dq, c.rhs, c.signals,
                                                  iu0, iu1)


def _law_evaluator(loop):
    """``(evaluate(t, z, X_measured, Xm, params) -> (outputs, next z), output names)``.

    The next law state is the law's discrete step (:func:`_law_step`) on compiled
    kernels; otherwise its block's own step (:attr:`~gyroctl.blocks.Block.step`, the
    composite law's: the Python forms of the kernels of its compiled step), or forward
    Euler on the block.
    """
    Ts = loop.sample_time
    if loop.compiled is not None:  # the law's compiled kernels
        c = loop.compiled
        step = _law_step(c) if HAVE_NUMBA else _python_step(c)

        def evaluate(t, z, meas, Xm, params):
            p = loop.compiled_parameters(params)
            q = np.concatenate([meas, Xm, z])
            out = c.signals(q[None, :], p)[0]
            step(q, t, p, Ts, np.empty(2), np.empty(q.size))
            return out, q[8:]

        return evaluate, tuple(c.signal_names)
    law = loop.blocks[-1]
    law_params = dict(law.params)
    read = _input_reader(law.inputs)
    if law.step is not None:
        def evaluate(t, z, meas, Xm, params):
            return law.step(t, z, read(meas, Xm), law_params, Ts)

        return evaluate, tuple(law.outputs)

    def evaluate(t, z, meas, Xm, params):
        y = read(meas, Xm)
        out = (np.asarray(law.output(t, z, y, law_params), dtype=float)
               if law.output is not None else z.copy())
        if not law.states:
            return out, z
        return out, z + Ts * np.asarray(law.update(t, z, y, law_params), dtype=float)

    return evaluate, tuple(law.outputs)


def _held_generator(loop) -> np.ndarray:
    """``M`` with ``d/dt [X, Xm, v] = M [X, Xm, v]``, ``v = [u, fm, fu]`` held (constant rate)."""
    A, B = plant_matrices(loop.truth)
    M = np.zeros((16, 16))
    M[0:4, 0:4] = A
    M[0:4, 8:16] = np.hstack([B, B, np.eye(4)])
    M[4:8, 4:8] = loop.scenario.reference.Am
    return M


def _step_exponential(M: np.ndarray, h: float) -> np.ndarray:
    """``[X, Xm](t + h) = E [X, Xm, v](t)``: the rows 0:8 of ``expm(M h)``, 8 x 16."""
    return expm(M * h)[0:8]


#: Most steps whose thermal draws are held in memory at once (4 MiB).
_DRAW_CHUNK = 2**17


def _exact_thermal(loop) -> bool:
    """Whether the exact step carries the thermomechanical force (not held in ``held``)."""
    return getattr(loop, "thermal", None) is not None and not loop.rate.varies


def _thermal_factor(loop, h: float) -> np.ndarray:
    """The 4 x 4 factor ``L_h`` of the force's increment over a step ``h`` (Van Loan)."""
    A, _ = plant_matrices(loop.truth)
    return noise_factor(van_loan(A, loop.thermal.plant_covariance(), h)[1])


def _exact_propagator(loop):
    """Plant and reference over a segment by the matrix exponential (constant rate), with
    the thermal force's exact increment on every step (:func:`_exact_thermal`)."""
    M = _held_generator(loop)
    cache: dict[float, np.ndarray] = {}
    thermal = _exact_thermal(loop)
    factors: dict[float, np.ndarray] = {}
    rng = loop.thermal.exact_draws() if thermal else None
    table = None if loop.held is None else np.hstack([loop.held.matched, loop.held.unmatched])

    def propagate(T_seg, q, u, params):
        k = params.get("hold_index")
        v = np.concatenate([u, np.zeros(6) if table is None or k is None else table[k]])
        out = np.empty((len(T_seg), 8))
        out[0] = q
        for j in range(1, len(T_seg)):
            h = float(T_seg[j] - T_seg[j - 1])
            E = cache.get(h)
            if E is None:
                E = cache[h] = _step_exponential(M, h)
            out[j] = E[:, 0:8] @ out[j - 1] + E[:, 8:16] @ v
            if thermal:
                L = factors.get(h)
                if L is None:
                    L = factors[h] = _thermal_factor(loop, h)
                out[j, 0:4] += L @ rng.standard_normal(4)
        return out

    return propagate


def _solver_propagator(loop):
    """Plant and reference over a segment by the scenario's solver (any rate)."""
    sim = loop.scenario.simulation
    plant, reference, disturbance = loop.blocks[:3]
    continuous = fuse((plant, reference, disturbance, _hold_block()),
                      STATE_NAMES + REFERENCE_NAMES, name=f"{loop.controller}_plant")
    jac_kw = sim.method in IMPLICIT_METHODS

    def propagate(T_seg, q, u, params):
        rhs, jac, _ = continuous.bind({**params, "u_held": u})
        sol = solve_ivp(rhs, (T_seg[0], T_seg[-1]), q, method=sim.method, t_eval=T_seg,
                        rtol=sim.rtol, atol=sim.atol, max_step=sim.max_step,
                        **({"jac": jac} if jac_kw else {}))
        if sol.status != 0 or sol.y.shape[1] != len(T_seg):
            raise DivergenceError(loop.controller,
                                  float(sol.t[-1]) if len(sol.t) else float(T_seg[0]),
                                  f"solve_ivp ({sim.method}) failed: {sol.message} (in the "
                                  f"segment [{T_seg[0]:.6g}, {T_seg[-1]:.6g}])")
        return sol.y.T

    return propagate


def _input_reader(inputs: tuple[str, ...]) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """``read(measured X, Xm) -> u`` in the order of the law block's ``inputs``."""
    source = {n: ("x", i) for i, n in enumerate(STATE_NAMES)}
    source.update({n: ("x", i) for i, n in enumerate(MEASURED_NAMES)})
    source.update({n: ("m", i) for i, n in enumerate(REFERENCE_NAMES)})
    order = [source[n] for n in inputs]

    def read(X: np.ndarray, Xm: np.ndarray) -> np.ndarray:
        return np.array([X[i] if which == "x" else Xm[i] for which, i in order])

    return read

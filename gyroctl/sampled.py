"""The sampled-data controller: a law run by a digital controller at a finite rate.

With ``[controller] sample_time = Ts > 0`` every registered law runs as a DSP or FPGA
would run it, while the plant stays continuous:

1. at each sample time ``t_k = k Ts`` the controller reads the measured state
   (``X(t_k)``, plus the ``[sensing]`` noise of that instant) and the reference
   ``Xm(t_k)``;
2. it evaluates the law's output ``(u_k, estimates) = g(t_k, z_k, y_k)`` and steps the
   law's state by forward Euler, ``z_{k+1} = z_k + Ts f(t_k, z_k, y_k)`` (the stated
   discretisation: first order, so the sampled law converges to the continuous one as
   ``Ts -> 0`` with an error proportional to ``Ts``);
3. it holds ``u_k`` (zero-order hold) until ``t_{k+1}``, while the plant and the
   reference are integrated continuously by the scenario's solver.

The result records, over ``[t_k, t_{k+1})``, the held output ``g(t_k, z_k, y_k)`` and
the law's state ``z_k`` that produced it. Forward Euler is what a discrete adaptive
law implements; the largest ``Ts`` that keeps a law stable is a property of this
discretisation (``examples/sample_time_study.py`` finds it per law and preset).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from .blocks import Block, fuse
from .errors import DivergenceError
from .plant import INPUT_NAMES, STATE_NAMES, plant_matrices
from .sensing import MEASURED_NAMES
from .systems import REFERENCE_NAMES, divergence_reason

__all__ = ["run_sampled"]

_IMPLICIT = ("BDF", "Radau", "LSODA")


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
    its Python block otherwise.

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
    from .errors import WorkBudgetError
    from .simulation import _result

    sim = loop.scenario.simulation
    T, Ts = loop.t_final, loop.sample_time
    grid = np.linspace(0.0, T, sim.n_points)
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
            meas = q[:4] if loop.noise is None else q[:4] + loop.noise.values[
                loop.noise.index(t_k)]
            held_z = z
            held_out, dz = evaluate(t_k, z, meas, q[4:8], params)
            z = z + Ts * dz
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
    t = np.concatenate(times)
    xs_plant = np.concatenate(plant_states)
    xs = np.hstack([xs_plant, np.concatenate(law_states)])
    outs = np.concatenate(law_outputs)
    by_name = {n: xs_plant[:, i] for i, n in enumerate(STATE_NAMES + REFERENCE_NAMES)}
    by_name.update({n: outs[:, i] for i, n in enumerate(out_names)})
    if loop.noise is not None:
        measured = xs_plant[:, :4] + loop.noise.at(t)
        by_name.update({n: measured[:, i] for i, n in enumerate(MEASURED_NAMES)})
    ys = np.column_stack([by_name[n] for n in loop.output_names])
    return _result(loop, t, xs, ys, wall)


def _law_evaluator(loop):
    """``(evaluate(t, z, X_measured, Xm, params) -> (outputs, dz/dt), output names)``."""
    if loop.compiled is not None:  # the law's compiled kernels
        c, status = loop.compiled, np.array([0.0, 0.0, 0.0, np.inf])

        def evaluate(t, z, meas, Xm, params):
            p = loop.compiled_parameters(params)
            q = np.concatenate([meas, Xm, z])
            return c.signals(q[None, :], p)[0], c.rhs(q, t, p, status)[8:]

        return evaluate, tuple(c.signal_names)
    law = loop.blocks[-1]
    law_params = dict(law.params)
    read = _input_reader(law.inputs)

    def evaluate(t, z, meas, Xm, params):
        y = read(meas, Xm)
        out = (np.asarray(law.output(t, z, y, law_params), dtype=float)
               if law.output is not None else z.copy())
        dz = (np.asarray(law.update(t, z, y, law_params), dtype=float) if law.states
              else z)
        return out, dz

    return evaluate, tuple(law.outputs)


def _exact_propagator(loop):
    """Plant and reference over a segment by the matrix exponential (constant rate)."""
    A, B = plant_matrices(loop.truth)
    Am = loop.scenario.reference.Am
    M = np.zeros((16, 16))  # d/dt [X, Xm, v] with v = [u, fm, fu] held
    M[0:4, 0:4] = A
    M[0:4, 8:16] = np.hstack([B, B, np.eye(4)])
    M[4:8, 4:8] = Am
    cache: dict[float, np.ndarray] = {}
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
                E = cache[h] = expm(M * h)[0:8]
            out[j] = E[:, 0:8] @ out[j - 1] + E[:, 8:16] @ v
        return out

    return propagate


def _solver_propagator(loop):
    """Plant and reference over a segment by the scenario's solver (any rate)."""
    sim = loop.scenario.simulation
    plant, reference, disturbance = loop.blocks[:3]
    continuous = fuse((plant, reference, disturbance, _hold_block()),
                      STATE_NAMES + REFERENCE_NAMES, name=f"{loop.controller}_plant")
    jac_kw = sim.method in _IMPLICIT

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

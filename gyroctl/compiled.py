"""The ``compiled`` engine: the fused closed loop as numba kernels, integrated by LSODA.

The closed loop is the same four blocks as the other engines (plant, reference,
held disturbance, law), assembled by the same rules as :func:`gyroctl.blocks.fuse`:
the law's output is evaluated once, the plant and reference derivatives follow, and
the Jacobian is chained exactly from the blocks' Jacobians. What differs is where it
runs: the block kernels (:mod:`gyroctl.kernels`, and each law's own kernels in its
module) are compiled by numba, and the closed loop is handed to
:func:`scipy.integrate.odeint`, whose LSODA step loop is Fortran, so a step costs a
call of a compiled function from Fortran instead of a Python evaluation of every
block (measured in ``benchmarks/bench_compiled.py``).

A law takes part when it has the
:class:`~gyroctl.controllers.capabilities.CompiledKernels` capability and its
:meth:`~gyroctl.controllers.capabilities.CompiledKernels.compiled` returns a
:class:`CompiledLaw`: three kernels over one flat parameter vector (built by
:func:`loop_parameters`) and the names of its output signals. ``loop_derivative``
and ``loop_jacobian`` chain a law's block kernels into the closed loop; the
built-in laws' kernels are *flat* instead: the same products in the same order,
so the same numbers bit for bit, without views or array temporaries, which numba
compiles about six times faster on an empty cache (``benchmarks/PROFILE.md``,
issue 21). What they share is written once here, as macro kernels
(:func:`gyroctl.kernels.kernel`, pasted into each kernel that calls them): the run
status and the plant and reference part (``flat_start``, ``loop_started``,
``plant_rhs``, ``jacobian_start``, ``plant_jacobian``) and the parts common to the
laws' gains ``K^T`` (``gain_feedback``, ``gain_control``, ``gain_gradient``, ``gain_leak``,
``gain_estimates``, ``feedback_jacobian``, ``leak_jacobian``, ``euler_advance``);
the law's own loops are in its module. A law that returns
``None`` (a plug-in written for the Python path) runs on the ``fused`` engine, with a
one-line :class:`NotCompiledWarning`.

Every kernel takes ``(q, t, p, status)``: the closed-loop state, the time, the
parameter vector and a status array ``[stopped, time, evaluations, budget]``.
Compiled code cannot raise gyroctl's errors, so the kernel counts its evaluations
against the work budget (``[simulation] max_evaluations``) and, when the budget runs
out or a state overflows, records it and makes the loop stand still (zero
derivative) so that the solver returns at once; the engine then raises the
:class:`~gyroctl.errors.WorkBudgetError` of the other engines. Divergence is judged
as the other engines judge it, on the states the solver returns, never on a trial
stage.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .kernels import (
    HAVE_NUMBA,
    compiled,
    dot,
    kernel,
    plant_derivative,
    rate_coupling,
    rate_offset,
    reference_derivative,
    state_out_of_bound,
    zeros,
)

__all__ = ["CompiledLaw", "NotCompiledWarning", "PLANT_SIZE", "DISTURBANCE_SLICE",
           "RATE_SLICE", "RUNAWAY", "OUT_OF_BUDGET", "RUNAWAY_BOUND", "loop_parameters",
           "loop_derivative", "loop_jacobian", "loop_started", "flat_start",
           "jacobian_start", "plant_rhs", "plant_jacobian", "gain_feedback", "gain_control",
           "gain_gradient",
           "gain_leak", "gain_estimates", "feedback_jacobian", "leak_jacobian",
           "euler_advance", "unpack_plant", "direct_call", "pack_rows"]

#: Length of the plant-reference-disturbance part of the parameter vector.
PLANT_SIZE = 16 + 32 + 16 + 1 + 6 + 4
#: Where a segment's held disturbance ``[fm1, fm2, fu1 .. fu4]`` and the rate's
#: ``[a, b, amplitude, omega]`` sit in the parameter vector (as ``unpack_plant``
#: reads them).
DISTURBANCE_SLICE, RATE_SLICE = slice(65, 71), slice(71, 75)


class NotCompiledWarning(UserWarning):
    """A law has no compiled kernels: the ``compiled`` engine runs it on the Python path."""


@dataclass(frozen=True)
class CompiledLaw:
    """A law's closed loop in compiled form (see the module notes).

    Parameters
    ----------
    rhs : callable
        ``rhs(q, t, p, status) -> dq/dt`` of the whole closed loop (numba kernel;
        ``status`` as for ``loop_derivative``).
    jacobian : callable
        ``jacobian(q, t, p, status) -> d(dq/dt)/dq``.
    signals : callable
        ``signals(qs, p) -> ys``: the law block's outputs, one row per row (state)
        of ``qs``.
    parameters : ndarray
        The law's part of the parameter vector (after the plant's
        :data:`PLANT_SIZE` entries).
    signal_names : tuple of str
        Names of the entries of ``signals``' result, as the law's block names them.
    step : callable, optional
        The law's own discrete step for a sampled controller (an opt-in capability):
        ``step(q, t, p, Ts, u, dq)`` with ``q = [X measured, Xm, law states]`` at a
        sample writes the sample's control ``[ux, uy]`` into ``u`` and advances the
        law part of ``q`` in place to the next sample (``dq``: scratch of ``q``'s
        size), without allocating. Without one, :mod:`gyroctl.sampled` steps the law
        by forward Euler on ``rhs`` (the same numbers, at the cost of the two kernels'
        allocations per sample).
    continuous_signals : callable, optional
        ``signals`` for a continuous run (the law's sample time 0), for a law that
        reads a sampled run's rows otherwise (the composite law): a kernel without
        that part, which the continuous engine compiles instead (issue 21). Default
        ``signals``.
    """

    rhs: Callable
    jacobian: Callable
    signals: Callable
    parameters: np.ndarray
    signal_names: tuple[str, ...]
    step: Callable | None = None
    continuous_signals: Callable | None = None

    def __post_init__(self):
        if self.continuous_signals is None:
            object.__setattr__(self, "continuous_signals", self.signals)
        same = self.continuous_signals is self.signals
        # The continuous engine's kernels as numba dispatchers (it calls them). A
        # sampled run's walk takes ``signals`` and ``step`` as arguments of compiled
        # code and makes them dispatchers itself (gyroctl.sampled): a continuous run
        # does not expand their macros (issue 21).
        for name in ("rhs", "jacobian", "continuous_signals"):
            object.__setattr__(self, name, compiled(getattr(self, name)))
        if same:
            object.__setattr__(self, "signals", self.continuous_signals)


def loop_parameters(A: np.ndarray, input_matrix: np.ndarray, Am: np.ndarray,
                    divergence_bound: float, disturbance: np.ndarray,
                    law: np.ndarray, rate: np.ndarray | None = None) -> np.ndarray:
    """The flat parameter vector the closed-loop kernels read (``unpack_plant``).

    Parameters
    ----------
    A : ndarray, shape (4, 4)
        True plant matrix.
    input_matrix : ndarray, shape (4, 8)
        ``[B, B, I4]`` of the true plant.
    Am : ndarray, shape (4, 4)
        Reference-model matrix.
    divergence_bound : float
        Bound of the plant's divergence check.
    disturbance : ndarray, shape (6,)
        The held ``[fm1, fm2, fu1 .. fu4]`` of the segment.
    law : ndarray
        The law's parameters (:attr:`CompiledLaw.parameters`).
    rate : ndarray, shape (4,), optional
        ``[a, b, amplitude, omega]`` of the segment's piece of a time-varying rate
        (:meth:`gyroctl.rate.RateProfile.coefficients`); default zeros (the rate of ``A``).

    Returns
    -------
    ndarray, shape (PLANT_SIZE + len(law),)

    Examples
    --------
    >>> p = loop_parameters(np.eye(4), np.ones((4, 8)), -np.eye(4), 1e6, np.zeros(6),
    ...                     np.array([7.0]))
    >>> p.size == PLANT_SIZE + 1, float(unpack_plant.python(p)[3])
    (True, 1000000.0)
    """
    return np.concatenate([np.ravel(A), np.ravel(input_matrix), np.ravel(Am),
                           [float(divergence_bound)], np.ravel(disturbance),
                           np.zeros(4) if rate is None else np.ravel(rate),
                           np.ravel(law)]).astype(float)


@kernel
def unpack_plant(p: np.ndarray):
    """``(A, input_matrix, Am, divergence_bound, disturbance, rate)`` from a parameter vector.

    Parameters
    ----------
    p : ndarray
        Built by :func:`loop_parameters`.

    Returns
    -------
    tuple
        Views into ``p``.
    """
    return (p[0:16].reshape(4, 4), p[16:48].reshape(4, 8), p[48:64].reshape(4, 4), p[64],
            p[65:71], p[71:75])


#: ``status[0]`` after a run: 0 ran, 1 a state overflowed, 2 the work budget ran out.
RUNAWAY, OUT_OF_BUDGET = 1.0, 2.0
#: A state this large (or NaN) is no longer integrated: no accepted state comes back.
RUNAWAY_BOUND = 1e150


@kernel
def loop_derivative(q: np.ndarray, t: float, p: np.ndarray, status: np.ndarray,
                    control: np.ndarray, law_derivative: np.ndarray) -> np.ndarray:
    """``dq/dt`` of the closed loop ``[X, Xm, law states]`` given the law's part.

    It counts evaluations against the work budget and stops the loop (zero
    derivative, so the solver finishes at once) when the budget runs out or a state
    overflows; the divergence verdict itself is the engine's, on accepted states.

    Parameters
    ----------
    q : ndarray
        Closed-loop state: plant ``X`` (4), reference ``Xm`` (4), the law's states.
    t : float
        Time.
    p : ndarray
        Parameter vector (:func:`loop_parameters`).
    status : ndarray, shape (4,)
        ``[stopped, time, evaluations, budget]``: ``stopped`` is 0, :data:`RUNAWAY`
        or :data:`OUT_OF_BUDGET`, ``time`` when it stopped.
    control : ndarray, shape (2,)
        The law's ``ux, uy``.
    law_derivative : ndarray
        The law's state derivative.

    Returns
    -------
    ndarray, shape (q.size,)
    """
    dq = np.zeros(q.size)
    if status[0] != 0.0:
        return dq
    status[2] += 1.0
    if status[2] > status[3]:
        status[0], status[1] = OUT_OF_BUDGET, t
        return dq
    A, input_matrix, Am, bound, d, rate = unpack_plant(p)
    X = q[0:4]
    if state_out_of_bound(X, RUNAWAY_BOUND):
        status[0], status[1] = RUNAWAY, t
        return dq
    u = np.empty(8)
    u[0:2] = control
    u[2:8] = d
    dq[0:4] = plant_derivative(A, input_matrix, X, u)
    if rate[0] != 0.0 or rate[1] != 0.0 or rate[2] != 0.0:  # a time-varying rate
        dq[0:4] = rate_coupling(dq[0:4], X, rate_offset(t, rate[0], rate[1], rate[2],
                                                        rate[3]))
    dq[4:8] = reference_derivative(Am, q[4:8])
    dq[8:] = law_derivative
    return dq


@kernel
def loop_jacobian(q: np.ndarray, t: float, p: np.ndarray, status: np.ndarray,
                  fx: np.ndarray, fu: np.ndarray, gx: np.ndarray, gu: np.ndarray
                  ) -> np.ndarray:
    """``d(dq/dt)/dq``, chained as :meth:`gyroctl.blocks.FusedSystem.jacobian` chains it.

    The law's inputs are ``[X, Xm]``, the first 8 states, so ``d u / d q = [I8, 0]``;
    the control rows ``ux, uy`` of its output reach the plant through ``B``.

    Parameters
    ----------
    q : ndarray
        Closed-loop state.
    t : float
        Time (a time-varying rate's Coriolis terms depend on it).
    p : ndarray
        Parameter vector.
    status : ndarray, shape (4,)
        As for ``loop_derivative``; once stopped the Jacobian is zero.
    fx, fu : ndarray
        The law's update Jacobians with respect to its states and ``[X, Xm]``.
    gx, gu : ndarray, shape (2, ...)
        The Jacobians of its control outputs ``ux, uy``.

    Returns
    -------
    ndarray, shape (q.size, q.size)
    """
    n = q.size
    J = np.zeros((n, n))
    if status[0] != 0.0:
        return J
    A, input_matrix, Am, _, _, rate = unpack_plant(p)
    B = np.ascontiguousarray(input_matrix[:, 0:2])
    d_control = np.zeros((2, n))  # d [ux, uy] / d q
    d_control[:, 0:8] = gu
    d_control[:, 8:] = gx
    J[0:4, :] = dot(B, d_control)
    J[0:4, 0:4] += A
    if rate[0] != 0.0 or rate[1] != 0.0 or rate[2] != 0.0:  # d A / d Omega_z, see rate_coupling
        delta = rate_offset(t, rate[0], rate[1], rate[2], rate[3])
        J[1, 3] += 2.0 * delta
        J[3, 1] -= 2.0 * delta
    J[4:8, 4:8] = Am
    J[8:, 0:8] = fu
    J[8:, 8:] += fx
    return J


@kernel(macro=True)
def loop_started(q: np.ndarray, t: float, status: np.ndarray) -> bool:
    """The run-status checks of ``loop_derivative``, for the flat right-hand sides.

    Counts the evaluation against the budget and stops the loop (``status``) when
    the budget runs out or the plant state overflows, as ``loop_derivative`` does.
    A macro kernel (:func:`gyroctl.kernels.kernel`): it returns at its end only.

    Parameters
    ----------
    q : ndarray
        Closed-loop state (the plant ``X`` first).
    t : float
        Time.
    status : ndarray, shape (4,)
        ``[stopped, time, evaluations, budget]`` (changed in place).

    Returns
    -------
    bool
        Whether the loop runs (``False``: its derivative is zero).
    """
    running = status[0] == 0.0
    if running:
        status[2] += 1.0
        if status[2] > status[3]:
            status[0], status[1] = OUT_OF_BUDGET, t
            running = False
    if running:
        for i in range(4):  # state_out_of_bound(X, RUNAWAY_BOUND); NaN too
            if not abs(q[i]) <= RUNAWAY_BOUND:
                status[0], status[1] = RUNAWAY, t
                running = False
    return running


@kernel(macro=True)
def flat_start(q: np.ndarray, t: float, status: np.ndarray):
    """A flat right-hand side's start: its result, zero, and :func:`loop_started` (a macro).

    Parameters
    ----------
    q : ndarray
        Closed-loop state.
    t : float
        Time.
    status : ndarray, shape (4,)
        Run status (changed in place, see :func:`loop_started`).

    Returns
    -------
    dq : ndarray
        Zeros of ``q``'s size.
    running : bool
        Whether the loop runs.
    """
    dq = zeros(1, q.shape[0])[0]
    running = loop_started(q, t, status)
    return dq, running


@kernel(macro=True)
def jacobian_start(q: np.ndarray, status: np.ndarray):
    """A flat Jacobian's start: its result and the control's rows (zero), whether the run stopped.

    A macro kernel (:func:`gyroctl.kernels.kernel`).

    Parameters
    ----------
    q : ndarray
        Closed-loop state.
    status : ndarray, shape (4,)
        Run status.

    Returns
    -------
    J : ndarray, shape (n, n)
        Zeros (``n``, ``q``'s size).
    d_control : ndarray, shape (2, n)
        Zeros: ``d [ux, uy] / d q``, for the law to fill and :func:`plant_jacobian` to read.
    stopped : bool
        Whether the run has stopped (its Jacobian is then zero).
    """
    n = q.shape[0]
    J = zeros(n, n)
    d_control = zeros(2, n)
    stopped = status[0] != 0.0
    return J, d_control, stopped


@kernel(macro=True)
def plant_rhs(q: np.ndarray, t: float, p: np.ndarray, dq: np.ndarray, ux: float,
              uy: float) -> None:
    """``dq[0:8]``, the plant and reference part of ``loop_derivative``, as loops.

    The same products in the same order as ``loop_derivative``'s compiled form
    (each :func:`~gyroctl.kernels.dot` a sum from 0 in index order), so the same
    numbers, without a view or a temporary array: a flat kernel's plant part (a
    macro kernel, :func:`gyroctl.kernels.kernel`).

    Parameters
    ----------
    q : ndarray
        Closed-loop state.
    t : float
        Time.
    p : ndarray
        Parameter vector (:func:`loop_parameters`).
    dq : ndarray
        The derivative (entries 0-7 written).
    ux, uy : float
        The law's control.
    """
    for i in range(4):  # A X + [B, B, I4] [u, d], and Am Xm
        ax, am = 0.0, 0.0  # one loop for both sums (a loop costs numba more than its body)
        for j in range(4):
            ax += p[4 * i + j] * q[j]
            am += p[48 + 4 * i + j] * q[4 + j]
        bu = 0.0
        bu += p[16 + 8 * i] * ux
        bu += p[17 + 8 * i] * uy
        for j in range(6):
            bu += p[18 + 8 * i + j] * p[65 + j]
        dq[i] = ax + bu
        dq[4 + i] = am
    if p[71] != 0.0 or p[72] != 0.0 or p[73] != 0.0:  # a time-varying rate
        # rate_coupling(dq, q, rate_offset(t, *p[71:75])), written out (a kernel call
        # is an inlining of its IR by numba, which costs more than these lines)
        delta = p[71] + p[72] * t + p[73] * np.sin(p[74] * t)
        dq[1] += 2.0 * delta * q[3]
        dq[3] -= 2.0 * delta * q[1]


@kernel(macro=True)
def plant_jacobian(t: float, p: np.ndarray, J: np.ndarray, d_control: np.ndarray) -> None:
    """Rows 0-7 of ``loop_jacobian``'s result, as loops (the same numbers; a macro).

    Parameters
    ----------
    t : float
        Time.
    p : ndarray
        Parameter vector.
    J : ndarray, shape (n, n)
        The Jacobian, zero on entry (rows 0-7 written).
    d_control : ndarray, shape (2, n)
        ``d [ux, uy] / d q``.
    """
    n = J.shape[0]
    for i in range(4):  # B d_control + A, and Am
        b0, b1 = p[16 + 8 * i], p[17 + 8 * i]
        for c in range(n):
            J[i, c] = (0.0 + b0 * d_control[0, c]) + b1 * d_control[1, c]
        for j in range(4):
            J[i, j] += p[4 * i + j]
            J[4 + i, 4 + j] = p[48 + 4 * i + j]
    if p[71] != 0.0 or p[72] != 0.0 or p[73] != 0.0:  # d A / d Omega_z, see rate_coupling
        delta = p[71] + p[72] * t + p[73] * np.sin(p[74] * t)  # rate_offset, written out
        J[1, 3] += 2.0 * delta
        J[3, 1] -= 2.0 * delta


# The laws' shared flat parts (macro kernels, :func:`gyroctl.kernels.kernel`): every
# built-in law's state is ``[X, Xm, vec(K^T), ...]``, its gain ``K^T`` at ``q[8:16]``.
# A law passes the offsets of its own arrays in the parameter vector (``kf``, ``gain``,
# ``leak``, ...) and the stride of their rows (8 for a law packed by :func:`pack_rows`,
# 4 for one packed flat); the products are those of the laws' block kernels, in the
# same order.


@kernel(macro=True)
def gain_feedback(q: np.ndarray, p: np.ndarray, i: int, kf: int, stride: int):
    """Row ``i`` of ``K^T X`` and of ``Kf e`` (``e = X - Xm``), as loops (a macro).

    Parameters
    ----------
    q, p : ndarray
        Closed-loop state ``[X, Xm, vec(K^T), ...]`` and parameter vector.
    i : int
        The row (0 or 1).
    kf, stride : int
        Offset of the feedback ``Kf`` (2 x 4) in ``p``, and from one of its rows to the next.

    Returns
    -------
    kx, ke : float
    """
    kx, ke = 0.0, 0.0
    for j in range(4):
        kx += q[8 + 4 * i + j] * q[j]
        ke += p[kf + stride * i + j] * (q[j] - q[4 + j])
    return kx, ke


@kernel(macro=True)
def gain_control(q: np.ndarray, p: np.ndarray, kf: int, stride: int):
    """``u = K^T X + Kf e``, both rows (:func:`gain_feedback`'s sums; a macro).

    Parameters
    ----------
    q, p : ndarray
        As for :func:`gain_feedback`.
    kf, stride : int
        As for :func:`gain_feedback`.

    Returns
    -------
    ux, uy : float
    """
    ux, uy = 0.0, 0.0
    for i in range(2):
        kx, ke = gain_feedback(q, p, i, kf, stride)
        if i == 0:
            ux = kx + ke
        else:
            uy = kx + ke
    return ux, uy


@kernel(macro=True)
def gain_gradient(q: np.ndarray, p: np.ndarray, dq: np.ndarray, gain: int,
                  stride: int) -> None:
    """``dq[8:16] = -vec(outer(gain e, X))``: the gradient gain law, as loops (a macro).

    Parameters
    ----------
    q, p : ndarray
        Closed-loop state ``[X, Xm, vec(K^T), ...]`` and parameter vector.
    dq : ndarray
        The derivative (entries 8-15 written).
    gain, stride : int
        Offset of the law's gain (2 x 4) in ``p``, and from one of its rows to the next.
    """
    for i in range(2):
        v = 0.0
        for j in range(4):
            v += p[gain + stride * i + j] * (q[j] - q[4 + j])
        for j in range(4):
            dq[8 + 4 * i + j] = -(v * q[j])


@kernel(macro=True)
def gain_leak(q: np.ndarray, p: np.ndarray, dq: np.ndarray, leak: int, k_prior: int,
              leaky: int) -> None:
    """``dq[8:16] -= leak (k - k_prior)``: the sigma-modification, when on (a macro).

    Parameters
    ----------
    q, p : ndarray
        Closed-loop state ``[X, Xm, vec(K^T), ...]`` and parameter vector.
    dq : ndarray
        The derivative (entries 8-15 updated).
    leak, k_prior, leaky : int
        Offsets in ``p`` of the leak matrix (8 x 8), of ``k_prior`` (8) and of the
        flag saying whether the leak is on.
    """
    if p[leaky] != 0.0:
        for r in range(8):
            lk = 0.0
            for c in range(8):
                lk += p[leak + 8 * r + c] * (q[8 + c] - p[k_prior + c])
            dq[8 + r] = dq[8 + r] - lk


@kernel(macro=True)
def gain_estimates(q: np.ndarray, p: np.ndarray, ys: np.ndarray, row: int, first: int,
                   e: int, e_offset: int) -> None:
    """The estimates ``E k + E_offset`` into ``ys[row, first:first + 7]`` (a macro).

    Parameters
    ----------
    q, p : ndarray
        Closed-loop state ``[X, Xm, vec(K^T), ...]`` and parameter vector.
    ys : ndarray
        The recorded signals (seven entries of row ``row`` written).
    row, first : int
        The row and the first column written.
    e, e_offset : int
        Offsets in ``p`` of ``E`` (7 x 8) and ``E_offset`` (7).
    """
    for r in range(7):
        est = 0.0
        for c in range(8):
            est += p[e + 8 * r + c] * q[8 + c]
        ys[row, first + r] = est + p[e_offset + r]


@kernel(macro=True)
def feedback_jacobian(q: np.ndarray, p: np.ndarray, d_control: np.ndarray, kf: int,
                      stride: int) -> None:
    """``d (K^T X + Kf e) / d q`` into ``d_control`` (zero on entry), as loops (a macro).

    Parameters
    ----------
    q, p : ndarray
        Closed-loop state ``[X, Xm, vec(K^T), ...]`` and parameter vector.
    d_control : ndarray, shape (2, n)
        ``d [ux, uy] / d q`` (columns 0-15 written).
    kf, stride : int
        Offset of the feedback ``Kf`` (2 x 4) in ``p``, and from one of its rows to the next.
    """
    for i in range(2):
        for j in range(4):
            d_control[i, j] = q[8 + 4 * i + j] + p[kf + stride * i + j]  # K^T + Kf
            d_control[i, 4 + j] = -p[kf + stride * i + j]
            d_control[i, 8 + 4 * i + j] = q[j]


@kernel(macro=True)
def leak_jacobian(p: np.ndarray, J: np.ndarray, r: int, leak: int) -> None:
    """``J[8 + r, 8:16] += -leak[r]``: the leak's part of gain row ``r`` (a macro).

    Parameters
    ----------
    p : ndarray
        Parameter vector.
    J : ndarray, shape (n, n)
        The Jacobian (row ``8 + r`` updated).
    r : int
        The gain's row (0-7).
    leak : int
        Offset of the leak matrix (8 x 8) in ``p``.
    """
    for c in range(8):
        J[8 + r, 8 + c] += -p[leak + 8 * r + c]


@kernel(macro=True)
def euler_advance(q: np.ndarray, dq: np.ndarray, Ts: float) -> None:
    """``q[8:] += Ts dq[8:]``: a law's states by one forward-Euler step (a macro).

    Parameters
    ----------
    q : ndarray
        Closed-loop state (the law's part, from 8 on, advanced in place).
    dq : ndarray
        Its derivative.
    Ts : float
        The step.
    """
    for i in range(8, q.shape[0]):
        q[i] = q[i] + Ts * dq[i]


def pack_rows(arrays: list, width: int = 8) -> np.ndarray:
    """A law's arrays as whole rows of ``width``, flattened: its part of the vector.

    Each array starts a row and is zero-padded to ``width`` columns (a scalar or a
    vector takes one row), so that the law's kernels unpack the lot with one
    ``reshape`` and slice the arrays out of it: a compiled ``reshape`` costs about
    20 ns, and the right-hand side unpacks at every call.

    Parameters
    ----------
    arrays : list of array_like
        Scalars, vectors or matrices of at most ``width`` columns.
    width : int
        Row length.

    Returns
    -------
    ndarray, shape (rows * width,)

    Examples
    --------
    >>> pack_rows([np.eye(2), 3.0], width=3).reshape(-1, 3)
    array([[1., 0., 0.],
           [0., 1., 0.],
           [3., 0., 0.]])
    """
    rows = [np.atleast_2d(np.asarray(a, float)) for a in arrays]
    return np.vstack([np.pad(r, ((0, 0), (0, width - r.shape[1]))) for r in rows]).ravel()


def direct_call(function: Callable, *args) -> Callable:
    """``function``'s compiled form for the types of ``args``, called without dispatch.

    A numba dispatcher called from Python finds the compiled version for its
    arguments' types at every call; ``odeint`` calls the right-hand side some 10^4
    times per run with arguments of unchanging types, so the engine hands it the
    compiled version itself (about 0.2 us a call less, measured in
    ``benchmarks/PROFILE.md``). Without numba, ``function`` itself.

    Parameters
    ----------
    function : callable
        A kernel (numba dispatcher).
    *args
        Arguments of the types of every later call (``t`` as a float).

    Returns
    -------
    callable
        Takes the same arguments as ``function``.
    """
    if not HAVE_NUMBA or not hasattr(function, "overloads"):
        return function
    # deferred: numba (0.6 s), an optional dependency loaded at the first compile
    from numba import typeof

    signature = tuple(typeof(a) for a in args)
    function.compile(signature)  # loaded from numba's cache when it is there
    return function.overloads[signature].entry_point


_NOTED: set[tuple[str, str]] = set()


def note_not_compiled(name: str, why: str) -> None:
    """Warn once per law that the ``compiled`` engine runs it on the Python path.

    Parameters
    ----------
    name : str
        The law.
    why : str
        The reason, one clause.
    """
    if (name, why) not in _NOTED:
        _NOTED.add((name, why))
        where = "" if "numba" in why else ": it runs on the Python 'fused' engine"
        warnings.warn(f"law {name!r} is not compiled ({why}){where}", NotCompiledWarning,
                      stacklevel=3)


def numba_available() -> bool:
    """Whether the compiled engine runs compiled code (numba installed).

    Returns
    -------
    bool
    """
    return HAVE_NUMBA

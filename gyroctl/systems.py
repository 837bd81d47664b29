"""The open-loop subsystems as blocks (:class:`gyroctl.blocks.Block`).

Signals are named so that :func:`gyroctl.blocks.fuse` and, through
:meth:`~gyroctl.blocks.Block.nlsys`, :func:`control.interconnect` wire them by name:

- plant ``gyro``: inputs ``ux, uy`` (control), ``fm1, fm2`` (matched disturbance),
  ``fu1 .. fu4`` (unmatched disturbance); states and outputs ``x, x_dot, y, y_dot``;
- reference ``reference``: no inputs, outputs ``xm, xm_dot, ym, ym_dot``; integrated
  along with the plant (states ``xm ..``) or the closed form of eq (6);
- disturbance ``disturbance``: outputs ``fm1, fm2, fu1 .. fu4``, the held sequence.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .blocks import Block
from .disturbance import HeldDisturbance
from .errors import DivergenceError
from .kernels import (
    plant_derivative,
    rate_coupling,
    rate_offset,
    reference_derivative,
    state_out_of_bound,
)
from .plant import INPUT_NAMES, STATE_NAMES, NondimensionalParameters, plant_matrices
from .rate import RateProfile
from .reference import ReferenceModel
from .sensing import MEASURED_NAMES, SensingNoise

__all__ = [
    "MATCHED_NAMES",
    "UNMATCHED_NAMES",
    "REFERENCE_NAMES",
    "plant_block",
    "reference_block",
    "disturbance_block",
    "sensor_block",
    "divergence_reason",
]

#: Signals of the matched disturbance.
MATCHED_NAMES = ("fm1", "fm2")
#: Signals of the unmatched disturbance.
UNMATCHED_NAMES = ("fu1", "fu2", "fu3", "fu4")
#: Signals of the reference state ``Xm``.
REFERENCE_NAMES = ("xm", "xm_dot", "ym", "ym_dot")


def plant_block(params: NondimensionalParameters, *, divergence_bound: float | None = np.inf,
                label: str = "closed loop", name: str = "gyro",
                on_evaluation: Callable[[float], None] | None = None,
                rate: RateProfile | None = None) -> Block:
    """The gyroscope ``X' = A X + B (u + fm) + fu`` as a :class:`~gyroctl.blocks.Block`.

    Parameters
    ----------
    params : NondimensionalParameters
        The *true* plant.
    divergence_bound : float or None
        The right-hand side raises :class:`~gyroctl.errors.DivergenceError` when a
        state is not finite or exceeds this in magnitude. ``None``: no check here (a
        closed loop of :mod:`gyroctl.simulation` checks the states the solver
        accepts instead, because a solver also evaluates trial stages that it then
        rejects).
    label : str
        Name of the controller, for the divergence message.
    name : str
        Name of the subsystem.
    on_evaluation : callable, optional
        Called as ``on_evaluation(t)`` at every evaluation of the right-hand side
        (the simulation's work budget counts them).
    rate : RateProfile, optional
        A time-varying angular rate: ``A`` then carries ``Omega_z(t)`` (the base rate
        of ``params`` plus the profile's offset, ``gyroctl.kernels.rate_coupling``).
        The parameter ``rate_index`` selects the profile's piece (a simulation passes
        the piece of each solver segment, so no step straddles a jump); ``None``
        finds it from ``t``.

    Returns
    -------
    Block
        Inputs ``ux, uy, fm1, fm2, fu1 .. fu4``; states and outputs ``x, x_dot, y, y_dot``.
    """
    A, B = plant_matrices(params)
    input_matrix = np.hstack([B, B, np.eye(4)])  # d f / d [u, fm, fu]
    check = _evaluation_check(on_evaluation, divergence_bound, label)
    if rate is not None and rate.varies:
        return _varying_rate_plant(A, input_matrix, rate, check, name)

    def update(t, x, u, _params):
        check(t, x)
        return plant_derivative.python(A, input_matrix, x, u)  # A X + B (u + fm) + fu

    def update_jacobian(t, x, u, _params):
        return A, input_matrix

    return Block(name, inputs=INPUT_NAMES + MATCHED_NAMES + UNMATCHED_NAMES,
                 states=STATE_NAMES, outputs=STATE_NAMES, update=update,
                 update_jacobian=update_jacobian)


# d A / d Omega_z (plant_matrices): +2 in x'' by y', -2 in y'' by x'.
_CORIOLIS = np.zeros((4, 4))
_CORIOLIS[1, 3], _CORIOLIS[3, 1] = 2.0, -2.0


def _evaluation_check(on_evaluation, divergence_bound, label):
    """``check(t, x)``: count the evaluation, raise when ``x`` left the bound."""

    def check(t, x):
        if on_evaluation is not None:
            on_evaluation(t)
        if divergence_bound is not None and state_out_of_bound.python(x, divergence_bound):
            largest = float(np.max(np.abs(x))) if np.all(np.isfinite(x)) else np.inf
            raise DivergenceError(label, float(t), divergence_reason(largest, divergence_bound))

    return check


def _varying_rate_plant(A, input_matrix, rate, check, name) -> Block:
    """:func:`plant_block` whose rate follows ``rate`` (``A`` at the base rate)."""

    def delta(t, params):
        k = params.get("rate_index")
        k = rate.index(t) if k is None else k
        return rate_offset.python(t, rate.a[k], rate.b[k], rate.amplitude, rate.omega)

    def update(t, x, u, params):
        check(t, x)
        return rate_coupling.python(plant_derivative.python(A, input_matrix, x, u), x,
                                    delta(t, params))

    def update_jacobian(t, x, u, params):
        return A + delta(t, params) * _CORIOLIS, input_matrix

    return Block(name, inputs=INPUT_NAMES + MATCHED_NAMES + UNMATCHED_NAMES,
                 states=STATE_NAMES, outputs=STATE_NAMES, update=update,
                 update_jacobian=update_jacobian, params={"rate_index": None})


def sensor_block(noise: SensingNoise, name: str = "sensor") -> Block:
    """The pick-offs: the measured state ``X + n`` the controller sees.

    Parameters
    ----------
    noise : SensingNoise
        The held noise sequence; the parameter ``noise_index`` selects its sample (a
        simulation passes the sample of each solver segment), ``None`` finds it from
        ``t``.
    name : str
        Name of the subsystem.

    Returns
    -------
    Block
        Inputs ``x, x_dot, y, y_dot``; outputs ``x_meas, x_dot_meas, y_meas,
        y_dot_meas``.
    """
    values = noise.values
    identity, no_states = np.eye(4), np.zeros((4, 0))

    def output(t, x, u, params):
        k = params.get("noise_index")
        return u + values[noise.index(t) if k is None else k]

    def output_jacobian(t, x, u, params):
        return no_states, identity

    return Block(name, inputs=STATE_NAMES, states=(), outputs=MEASURED_NAMES, output=output,
                 output_jacobian=output_jacobian, feedthrough=True,
                 params={"noise_index": None})


def divergence_reason(largest: float, divergence_bound: float) -> str:
    """Why a run stopped, in one wording for every engine.

    ``"NaN or inf"``, or ``|state|``, its value and the bound it exceeded.

    Parameters
    ----------
    largest : float
        ``max |X|`` (``inf`` when a state is NaN or infinite).
    divergence_bound : float
        The bound it exceeded.

    Returns
    -------
    str

    Examples
    --------
    >>> divergence_reason(2e6, 1e6)
    '|state| = 2e+06 > divergence_bound = 1e+06'
    """
    if not np.isfinite(largest):
        return "NaN or inf"
    return f"|state| = {largest:.3g} > divergence_bound = {divergence_bound:g}"


def reference_block(reference: ReferenceModel, name: str = "reference", *,
                    integrated: bool = True) -> Block:
    """The reference model (eq 6) as a block with outputs ``xm, xm_dot, ym, ym_dot``.

    Parameters
    ----------
    reference : ReferenceModel
        The reference trajectory's amplitudes and frequencies.
    name : str
        Name of the subsystem.
    integrated : bool
        ``True`` (default): a linear block with states ``Xm``, ``Xm' = Am Xm``, to be
        started at ``Xm(0)`` and integrated along with the plant. ``False``: a
        static block giving the closed form ``Xm(t)``. Both are eq (6); the
        integrated one is what the simulations use, because the solver then makes
        the same discretisation error in ``X`` and ``Xm``, which cancels in
        ``e = X - Xm``. Against the exact closed form, the solver's error in ``X``
        (about ``rtol |X|``) is as large as the tiny tracking error of the sliding
        controller, whose boundary-layer gain ``rho / epsilon`` then forces very
        small steps (measured on ``fei2012`` over 2 time units: 16x more
        right-hand-side evaluations for the sliding loop without disturbance, 2.2x
        with the paper's conditions; ``benchmarks/bench_reference_form.py``).

    Returns
    -------
    Block
        No inputs; outputs ``xm, xm_dot, ym, ym_dot``.
    """
    if integrated:
        Am = reference.Am
        no_inputs = np.zeros((4, 0))

        def update(t, x, u, _params):
            return reference_derivative.python(Am, x)

        def update_jacobian(t, x, u, _params):
            return Am, no_inputs

        return Block(name, inputs=(), states=REFERENCE_NAMES, outputs=REFERENCE_NAMES,
                     update=update, update_jacobian=update_jacobian)
    a1, w1 = reference.x_amplitude, reference.x_frequency
    a2, w2 = reference.y_amplitude, reference.y_frequency

    def output(t, x, u, _params):
        s1, c1 = np.sin(w1 * t), np.cos(w1 * t)
        s2, c2 = np.sin(w2 * t), np.cos(w2 * t)
        return np.array([a1 * s1, a1 * w1 * c1, a2 * s2, a2 * w2 * c2])

    return Block(name, inputs=(), states=(), outputs=REFERENCE_NAMES, output=output)


def disturbance_block(held: HeldDisturbance | None, name: str = "disturbance") -> Block:
    """A static block whose outputs are ``fm (2), fu (4)`` of the held sequence.

    The value at time ``t`` is that of the hold interval containing ``t``. A
    simulation that restarts the solver at every hold boundary passes the interval's
    index as the parameter ``hold_index`` so that the value at the right end of an
    interval is still that interval's (no step sees the jump).

    Parameters
    ----------
    held : HeldDisturbance or None
        ``None`` gives a zero disturbance.
    name : str
        Name of the subsystem.

    Returns
    -------
    Block
        No inputs or states; outputs ``fm1, fm2, fu1 .. fu4``; parameter ``hold_index``.
    """
    if held is None:
        zeros = np.zeros(6)

        def output(t, x, u, params):
            return zeros
    else:
        table = np.hstack([held.matched, held.unmatched])

        def output(t, x, u, params):
            k = params.get("hold_index")
            return table[held.index(t) if k is None else k]

    return Block(name, inputs=(), states=(), outputs=MATCHED_NAMES + UNMATCHED_NAMES,
                 output=output, params={"hold_index": None})

"""The open-loop subsystems as python-control ``NonlinearIOSystem`` objects.

Signals are named so that :func:`control.interconnect` wires them by name:

- plant ``gyro``: inputs ``ux, uy`` (control), ``fm1, fm2`` (matched disturbance),
  ``fu1 .. fu4`` (unmatched disturbance); states and outputs ``x, x_dot, y, y_dot``;
- reference ``reference``: no inputs or states, outputs ``xm, xm_dot, ym, ym_dot``
  from the closed form of eq (6) (exact, so it adds no integration error);
- disturbance ``disturbance``: outputs ``fm1, fm2, fu1 .. fu4``, the held sequence.
"""

from __future__ import annotations

import control
import numpy as np

from .disturbance import HeldDisturbance
from .errors import DivergenceError
from .plant import INPUT_NAMES, STATE_NAMES, NondimensionalParameters, plant_matrices
from .reference import ReferenceModel

__all__ = [
    "MATCHED_NAMES",
    "UNMATCHED_NAMES",
    "REFERENCE_NAMES",
    "plant_system",
    "reference_system",
    "disturbance_system",
]

MATCHED_NAMES = ("fm1", "fm2")
UNMATCHED_NAMES = ("fu1", "fu2", "fu3", "fu4")
REFERENCE_NAMES = ("xm", "xm_dot", "ym", "ym_dot")


def plant_system(params: NondimensionalParameters, *, divergence_bound: float = np.inf,
                 label: str = "closed loop", name: str = "gyro") -> control.NonlinearIOSystem:
    """The gyroscope ``X' = A X + B (u + fm) + fu`` as a ``NonlinearIOSystem``.

    Parameters
    ----------
    params : NondimensionalParameters
        The *true* plant.
    divergence_bound : float
        The right-hand side raises :class:`~gyroctl.errors.DivergenceError` when a
        state is not finite or exceeds this in magnitude.
    label : str
        Name of the controller, for the divergence message.

    Examples
    --------
    >>> from gyroctl import NondimensionalParameters
    >>> p = NondimensionalParameters(0.01, 0.01, 0.002, 355.3, 532.9, 70.99, 0.1)
    >>> sys = plant_system(p)
    >>> sys.ninputs, sys.nstates, sys.noutputs
    (8, 4, 4)
    """
    A, B = plant_matrices(params)

    def update(t, x, u, _params):
        if not np.all(np.abs(x) <= divergence_bound):  # also catches NaN
            bad = "NaN or inf" if not np.all(np.isfinite(x)) else (
                f"|state| = {np.max(np.abs(x)):.3g} > divergence_bound = {divergence_bound:g}")
            raise DivergenceError(label, float(t), bad)
        return A @ x + B @ (u[0:2] + u[2:4]) + u[4:8]

    return control.nlsys(
        update, None, name=name,
        inputs=list(INPUT_NAMES + MATCHED_NAMES + UNMATCHED_NAMES),
        states=list(STATE_NAMES), outputs=list(STATE_NAMES),
    )


def reference_system(reference: ReferenceModel,
                     name: str = "reference") -> control.NonlinearIOSystem:
    """A static system whose outputs are ``Xm(t)`` (closed form of eq 6)."""
    a1, w1 = reference.x_amplitude, reference.x_frequency
    a2, w2 = reference.y_amplitude, reference.y_frequency

    def output(t, x, u, _params):
        s1, c1 = np.sin(w1 * t), np.cos(w1 * t)
        s2, c2 = np.sin(w2 * t), np.cos(w2 * t)
        return np.array([a1 * s1, a1 * w1 * c1, a2 * s2, a2 * w2 * c2])

    return control.nlsys(None, output, name=name, inputs=[], outputs=list(REFERENCE_NAMES))


def disturbance_system(held: HeldDisturbance | None,
                       name: str = "disturbance") -> control.NonlinearIOSystem:
    """A static system whose outputs are ``fm (2), fu (4)`` of the held sequence.

    The value at time ``t`` is that of the hold interval containing ``t``. A
    simulation that restarts the solver at every hold boundary passes the interval's
    index as the parameter ``hold_index`` so that the value at the right end of an
    interval is still that interval's (no step sees the jump). ``held=None`` gives a
    zero disturbance.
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

    return control.nlsys(None, output, name=name, inputs=[],
                         outputs=list(MATCHED_NAMES + UNMATCHED_NAMES),
                         params={"hold_index": None})

"""A plug-in law that goes wrong on purpose, mid-run (tests/test_faulty_laws.py).

The normalised-gradient law of ``examples/custom_controller.py`` with a fault chosen in
its section ``[faulty]``: from time ``at`` on, its ``fault`` happens --

- ``"nan_update"`` / ``"inf_update"``: the update returns NaN / inf;
- ``"nan_output"``: the control output is NaN;
- ``"nan_estimate"``: the estimates are NaN (the control stays finite);
- ``"raise"``: the update raises ZeroDivisionError;
- ``"exit"``: the update raises SystemExit(0);
- ``"none"``: no fault.
"""

from dataclasses import dataclass

import numpy as np

import gyroctl
from gyroctl import ESTIMATE_NAMES, GAIN_STATE_NAMES, INPUT_NAMES, REFERENCE_NAMES, STATE_NAMES


@dataclass(frozen=True)
class FaultySettings:
    """Section ``[faulty]``.

    Parameters
    ----------
    poles : sequence of float
        Eigenvalues of ``Am + B Kf``.
    M : float
        Adaptation gain.
    fault : str
        What goes wrong (see the module notes).
    at : float
        From when on (non-dimensional time).
    """

    poles: tuple = (-1.0, -2.0, -3.0, -4.0)
    M: float = 1000.0
    fault: str = "none"
    at: float = 0.3


class FaultyLaw(gyroctl.Controller):
    name, title = "faulty", "faulty MRAC"
    description = "normalised-gradient MRAC that fails on purpose (tests/plugins)"
    Settings = FaultySettings

    def design(self, context, settings):
        Kf = gyroctl.place_gain(context.Am, context.B, settings.poles, fieldname="faulty.poles")
        P, _ = gyroctl.solve_lyapunov(context.Am + context.B @ Kf, np.eye(4))
        return {"Kf": Kf, "gain": settings.M * context.B.T @ P}

    def block(self, context, design, settings):
        w1, w2, Kf, gain = context.reference.x_frequency, context.reference.y_frequency, \
            design["Kf"], design["gain"]
        fault, at = settings.fault, settings.at

        def update(t, k, u, params):
            X, e = u[:4], u[:4] - u[4:]
            dk = -np.outer(gain @ e, X).reshape(8) / (1.0 + X @ X)
            if t >= at:
                if fault == "nan_update":
                    return np.full(8, np.nan)
                if fault == "inf_update":
                    return np.full(8, np.inf)
                if fault == "raise":
                    return dk / 0.0 if False else 1 / 0  # ZeroDivisionError
                if fault == "exit":
                    raise SystemExit(0)
            return dk

        def output(t, k, u, params):
            X, e, KT = u[:4], u[:4] - u[4:], k.reshape(2, 4)
            control = KT @ X + Kf @ e
            estimates = gyroctl.estimate_vector(KT, w1**2, w2**2)
            if t >= at and fault == "nan_output":
                control = np.full(2, np.nan)
            if t >= at and fault == "nan_estimate":
                estimates = np.full(len(estimates), np.nan)
            return np.concatenate([control, estimates])

        return gyroctl.Block(self.name, inputs=STATE_NAMES + REFERENCE_NAMES,
                             states=GAIN_STATE_NAMES, outputs=INPUT_NAMES + ESTIMATE_NAMES,
                             update=update, output=output, feedthrough=True)


gyroctl.register_controller(FaultyLaw, replace=True)

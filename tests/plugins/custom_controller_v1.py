"""A user's own identification law in one file: normalised-gradient MRAC, no Jacobian.

The paper's adaptive law (16) with its gradient normalised by ``1 + X^T X`` (Ioannou &
Sun 1996, Sec. 4.3). Run it as a script, through the API after ``gyroctl.load_plugin``,
or with ``gyroctl --plugin examples/custom_controller.py simulate --controller normalised``.
"""

import argparse
from dataclasses import dataclass

import numpy as np

import gyroctl
from gyroctl import ESTIMATE_NAMES, GAIN_STATE_NAMES, INPUT_NAMES, REFERENCE_NAMES, STATE_NAMES


@dataclass(frozen=True)
class NormalisedSettings:
    """Section ``[normalised]``.

    Parameters
    ----------
    poles : sequence of float
        Eigenvalues of ``Am + B Kf`` (``Kf`` placed).
    M : float
        Adaptation gain.
    """

    poles: tuple = (-1.0, -2.0, -3.0, -4.0)
    M: float = 1000.0


class NormalisedGradient(gyroctl.Controller):
    name, title = "normalised", "normalised-gradient MRAC"
    description = "normalised-gradient MRAC (a user's law, examples/custom_controller.py)"
    Settings = NormalisedSettings

    def design(self, context, settings):
        Kf = gyroctl.place_gain(context.Am, context.B, settings.poles, fieldname="normalised.poles")
        P, _ = gyroctl.solve_lyapunov(context.Am + context.B @ Kf, np.eye(4))
        return {"Kf": Kf, "gain": settings.M * context.B.T @ P}

    def block(self, context, design, settings):
        w1, w2, Kf, gain = context.reference.x_frequency, context.reference.y_frequency, \
            design["Kf"], design["gain"]

        def update(t, k, u, params):  # K^T' = -M B^T P e X^T / (1 + X^T X)
            X, e = u[:4], u[:4] - u[4:]
            return -np.outer(gain @ e, X).reshape(8) / (1.0 + X @ X)

        def output(t, k, u, params):  # u = K^T X + Kf e, then the seven estimates
            X, e, KT = u[:4], u[:4] - u[4:], k.reshape(2, 4)
            return np.concatenate([KT @ X + Kf @ e, gyroctl.estimate_vector(KT, w1**2, w2**2)])

        return gyroctl.Block(self.name, inputs=STATE_NAMES + REFERENCE_NAMES,
                             states=GAIN_STATE_NAMES, outputs=INPUT_NAMES + ESTIMATE_NAMES,
                             update=update, output=output, feedthrough=True)


gyroctl.register_controller(NormalisedGradient, replace=True)

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--preset", default="benchmark-identify")
    parser.add_argument("--t-final", type=float, default=20.0)
    parser.add_argument("--out", default=".", help="folder for the figure")
    args = parser.parse_args()
    r = gyroctl.simulate(gyroctl.load_scenario(args.preset), "normalised", t_final=args.t_final)
    print(f"normalised: omega_z estimate {r.estimates['omega_z'][-1]:.5g} (truth "
          f"{r.truth.omega_z:.5g}), rms tracking error {r.summary()['rms_tracking_error']:.3g}")
    from gyroctl.report.figures import plot_omega_estimate

    plot_omega_estimate(r).savefig(f"{args.out}/custom_controller_omega_z.png", dpi=150)

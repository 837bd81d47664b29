"""The result of a closed-loop simulation and its summary metrics."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import Scenario
from .plant import PARAMETER_NAMES, NondimensionalParameters

__all__ = ["SimulationResult", "si_scale", "rms_tracking_error"]


def si_scale(m: float, w0: float) -> dict[str, float]:
    """Factors that turn each non-dimensional parameter into SI.

    Damping ``* m w0`` [N s/m], stiffness ``* m w0**2`` [N/m] (``wx2 -> kxx`` etc.),
    rate ``* w0`` [rad/s].

    Parameters
    ----------
    m : float
        Proof mass [kg].
    w0 : float
        Reference frequency of the scaling [rad/s].

    Returns
    -------
    dict
        Factor per name of :data:`~gyroctl.plant.PARAMETER_NAMES`.

    Examples
    --------
    >>> si_scale(m=1.8e-7, w0=1000.0)["omega_z"]
    1000.0
    """
    return {"dxx": m * w0, "dyy": m * w0, "dxy": m * w0, "wx2": m * w0**2,
            "wy2": m * w0**2, "wxy": m * w0**2, "omega_z": w0}


#: SI unit of each key of the ``"si"`` estimate dicts.
SI_UNITS = {"dxx": "N s/m", "dyy": "N s/m", "dxy": "N s/m", "wx2": "N/m (kxx)",
            "wy2": "N/m (kyy)", "wxy": "N/m (kxy)", "omega_z": "rad/s"}


def rms_tracking_error(t: np.ndarray, e: np.ndarray, fraction: float = 0.1) -> float:
    """RMS of ``||e||`` over the last ``fraction`` of the horizon (uniform samples).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Increasing sample times.
    e : ndarray, shape (n, 4)
        Tracking error ``X - Xm`` at those times.
    fraction : float, optional
        Share of the horizon, at its end, over which the RMS is taken (default 0.1).

    Returns
    -------
    float
        ``sqrt(mean ||e(t)||**2)`` over the window.

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> e = np.zeros((11, 4)); e[:, 0] = 3.0; e[:, 2] = 4.0
    >>> rms_tracking_error(t, e)
    5.0
    """
    start = t[-1] - fraction * (t[-1] - t[0])
    window = e[t >= start - 1e-12 * max(1.0, abs(t[-1]))]
    return float(np.sqrt(np.mean(np.sum(window**2, axis=1))))


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Everything one simulation produced (all arrays indexed by time first).

    Attributes
    ----------
    controller : str
        ``"adaptive"`` or ``"sliding"``.
    scenario : Scenario
        The scenario that produced it.
    t : ndarray, shape (n,)
        Non-dimensional time.
    X, Xm, e : ndarray, shape (n, 4)
        Plant state, reference state and tracking error ``e = X - Xm``.
    u : ndarray, shape (n, 2)
        Control input.
    K : ndarray, shape (n, 2, 4)
        The estimate ``K^T(t)``.
    s : ndarray, shape (n, 2) or None
        Sliding surface (sliding controller only).
    estimates : dict of str to ndarray
        Non-dimensional estimates over time, keyed by
        :data:`~gyroctl.plant.PARAMETER_NAMES`.
    V : ndarray, shape (n,)
        The Lyapunov function of the controller's theorem (nan if ``M`` is singular).
    truth : NondimensionalParameters
        The true (possibly drawn) plant.
    nominal : NondimensionalParameters
        The plant the controller knows.
    K_star : ndarray, shape (2, 4)
        ``K*^T`` of the true plant.
    alpha_m, alpha_u : float
        Realised disturbance bounds.
    wall_time : float
        Seconds spent integrating.
    """

    controller: str
    scenario: Scenario
    t: np.ndarray
    X: np.ndarray
    Xm: np.ndarray
    u: np.ndarray
    K: np.ndarray
    s: np.ndarray | None
    estimates: dict[str, np.ndarray]
    V: np.ndarray
    truth: NondimensionalParameters
    nominal: NondimensionalParameters
    K_star: np.ndarray
    alpha_m: float
    alpha_u: float
    wall_time: float

    @property
    def e(self) -> np.ndarray:
        """Tracking error ``X - Xm``."""
        return self.X - self.Xm

    @property
    def estimates_si(self) -> dict[str, np.ndarray]:
        """The estimates in SI (see :func:`si_scale`)."""
        scale = si_scale(self.scenario.plant.m, self.scenario.plant.w0)
        return {k: v * scale[k] for k, v in self.estimates.items()}

    def final_estimates(self) -> dict[str, dict[str, float]]:
        """``{"nondimensional": {...}, "si": {...}}`` at the final time."""
        nd = {k: float(self.estimates[k][-1]) for k in PARAMETER_NAMES}
        return {"nondimensional": nd, "si": _to_si(nd, self.scenario)}

    def truth_dict(self) -> dict[str, dict[str, float]]:
        """The true plant as ``{"nondimensional": {...}, "si": {...}}``."""
        nd = self.truth.as_dict()
        return {"nondimensional": nd, "si": _to_si(nd, self.scenario)}

    def summary(self) -> dict:
        """The JSON summary written by ``gyroctl simulate``."""
        final = self.final_estimates()
        truth = self.truth_dict()
        rel = {k: _relative_error(final["nondimensional"][k], truth["nondimensional"][k])
               for k in PARAMETER_NAMES}
        return {
            "controller": self.controller,
            "scenario": self.scenario.name,
            "t_final": float(self.t[-1]),
            "truth": truth,
            "final_estimates": final,
            "relative_estimate_error": rel,
            "si_units": SI_UNITS,
            "rms_tracking_error": rms_tracking_error(self.t, self.e),
            "max_abs_tracking_error_final": float(np.max(np.abs(self.e[-1]))),
            "alpha_m": self.alpha_m,
            "alpha_u": self.alpha_u,
            "wall_time_s": self.wall_time,
        }

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays written to ``<controller>.npz``."""
        out = {"t": self.t, "X": self.X, "Xm": self.Xm, "e": self.e, "u": self.u,
               "K": self.K, "V": self.V, "K_star": self.K_star,
               "omega_z_hat": self.estimates["omega_z"]}
        for k in PARAMETER_NAMES:
            out[f"{k}_hat"] = self.estimates[k]
        if self.s is not None:
            out["s"] = self.s
        return out


def _to_si(nd: dict[str, float], scenario: Scenario) -> dict[str, float]:
    scale = si_scale(scenario.plant.m, scenario.plant.w0)
    return {k: v * scale[k] for k, v in nd.items()}


def _relative_error(estimate: float, truth: float) -> float | None:
    return None if truth == 0.0 else abs(estimate - truth) / abs(truth)

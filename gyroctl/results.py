"""The result of a closed-loop simulation and its summary metrics."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .check import json_ready
from .config import Scenario
from .controllers.capabilities import member
from .controllers.gainlaw import GAIN_STATE_NAMES
from .matching import ideal_gain
from .metrics import Estimates, rate_tracking_error, relative_error, rms_tracking_error
from .plant import INPUT_NAMES, PARAMETER_NAMES, STATE_NAMES, NondimensionalParameters
from .systems import REFERENCE_NAMES

__all__ = ["SimulationResult", "SI_UNITS", "si_scale", "build_result"]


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


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Everything one simulation produced, every signal by name (time first).

    Attributes
    ----------
    controller : str
        The registered law that closed the loop.
    scenario : Scenario
        The scenario that produced it.
    t : ndarray, shape (n,)
        Non-dimensional time.
    signals : dict of str to ndarray
        Every recorded signal of the loop, shape ``(n,)`` each: the plant state
        ``x, x_dot, y, y_dot``, the reference ``xm ..``, the control ``ux, uy``, the
        law's own signals (:attr:`law_signals`) and the estimates
        ``<parameter>_hat``.
    states : dict of str to ndarray
        Every state of the closed loop, named ``<block>_<state>`` as
        :func:`control.interconnect` names them (``adaptive_K_ux_x``, ``sliding_z1``).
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
    design : object
        The law's design (``None`` for a result loaded from a file).
    V : ndarray, shape (n,)
        The Lyapunov function of the law's stability proof (nan when it has none).
    engine : str
        The engine that integrated the run (``[simulation] engine``, or ``"fused"``
        where the compiled engine handed the run on: a law without compiled kernels,
        or one whose kernels were compiling, :mod:`gyroctl.warmup`).
    law_signals : tuple of str
        The names of the law's own signals
        (:attr:`ExtraSignals.signals <gyroctl.controllers.capabilities.ExtraSignals.signals>`).
    signal_arrays : dict of str to tuple of str
        The law's named arrays of signals
        (:attr:`ExtraSignals.signal_arrays
        <gyroctl.controllers.capabilities.ExtraSignals.signal_arrays>`), each also an
        attribute of the result: ``result.s``, shape ``(n, 2)``, for a sliding run
        (:meth:`signal_array`).
    """

    controller: str
    scenario: Scenario
    t: np.ndarray
    signals: dict[str, np.ndarray]
    states: dict[str, np.ndarray]
    truth: NondimensionalParameters
    nominal: NondimensionalParameters
    K_star: np.ndarray
    alpha_m: float
    alpha_u: float
    wall_time: float
    design: object = None
    V: np.ndarray | None = None
    engine: str = "fused"
    law_signals: tuple[str, ...] = ()
    signal_arrays: dict[str, tuple[str, ...]] = dataclasses.field(default_factory=dict)

    def __getattr__(self, name: str) -> np.ndarray:
        # A law's named array of signals (``result.s`` of a sliding run); only called
        # for names that are not attributes (unpickling included: no fields yet).
        arrays = self.__dict__.get("signal_arrays") or {}
        if name in arrays:
            return self.stack(arrays[name])
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}"
                             + (f" (the law's arrays: {', '.join(arrays)})" if arrays else ""))

    def __getitem__(self, name: str) -> np.ndarray:
        """A signal or a state by name (``result["omega_z_hat"]``, ``result["sliding_z1"]``)."""
        if name in self.signals:
            return self.signals[name]
        if name in self.states:
            return self.states[name]
        raise KeyError(f"{name!r} is neither a signal nor a state of this run; signals: "
                       f"{', '.join(self.signals)}")

    def with_signals(self, **signals: np.ndarray) -> SimulationResult:
        """A copy with the named signals replaced (e.g. to test a metric on other data).

        Parameters
        ----------
        **signals : ndarray
            New values of existing signals, shape ``(n,)`` each.

        Returns
        -------
        SimulationResult

        Raises
        ------
        KeyError
            For a name that is not a signal of this run.
        """
        unknown = [n for n in signals if n not in self.signals]
        if unknown:
            raise KeyError(f"not signals of this run: {unknown}")
        merged = {**self.signals, **{k: np.asarray(v, float) for k, v in signals.items()}}
        return dataclasses.replace(self, signals=merged)

    @property
    def names(self) -> tuple[str, ...]:
        """Every signal and state name of the run."""
        return tuple(self.signals) + tuple(self.states)

    def stack(self, names) -> np.ndarray:
        """The named signals side by side, shape ``(n, len(names))``.

        Parameters
        ----------
        names : sequence of str
            Signal or state names.

        Returns
        -------
        ndarray
        """
        return np.column_stack([self[n] for n in names])

    @property
    def X(self) -> np.ndarray:
        """Plant state ``[x, x_dot, y, y_dot]``, shape ``(n, 4)``."""
        return self.stack(STATE_NAMES)

    @property
    def Xm(self) -> np.ndarray:
        """Reference state, shape ``(n, 4)``."""
        return self.stack(REFERENCE_NAMES)

    @property
    def u(self) -> np.ndarray:
        """Control input ``[ux, uy]``, shape ``(n, 2)``."""
        return self.stack(INPUT_NAMES)

    @property
    def e(self) -> np.ndarray:
        """Tracking error ``X - Xm``."""
        return self.X - self.Xm

    @property
    def K(self) -> np.ndarray | None:
        """The estimate ``K^T(t)``, shape ``(n, 2, 4)``; None for a law without ``K`` states."""
        names = [f"{self.controller}_{k}" for k in GAIN_STATE_NAMES]
        if not all(n in self.states for n in names):
            return None
        return self.stack(names).reshape(-1, 2, 4)

    def signal_array(self, name: str) -> np.ndarray | None:
        """The law's array of signals ``name``, side by side; None if the law has none.

        Parameters
        ----------
        name : str
            A key of :attr:`signal_arrays` (``"s"``, the sliding surface ``[s1, s2]``).

        Returns
        -------
        ndarray, shape (n, k) or None
        """
        names = self.signal_arrays.get(name)
        return None if names is None else self.stack(names)

    @property
    def estimates(self) -> dict[str, np.ndarray]:
        """Non-dimensional estimates over time, keyed by :data:`~gyroctl.plant.PARAMETER_NAMES`."""
        return {p: self.signals[f"{p}_hat"] for p in PARAMETER_NAMES}

    @property
    def estimates_si(self) -> dict[str, np.ndarray]:
        """The estimates in SI (see :func:`si_scale`)."""
        scale = si_scale(self.scenario.plant.m, self.scenario.plant.w0)
        return {k: v * scale[k] for k, v in self.estimates.items()}

    @property
    def omega_z_true(self) -> np.ndarray:
        """The true angular rate at each time (non-dimensional), shape ``(n,)``.

        It follows ``[rate]``'s profile; the laws estimate a constant.
        """
        if "omega_z_true" in self.signals:
            return self.signals["omega_z_true"]
        return np.full(self.t.shape, self.truth.omega_z)  # a result of an older file

    @property
    def true_values(self) -> dict[str, np.ndarray]:
        """The true value of each parameter at each time, shape ``(n,)`` each.

        Constant but for ``omega_z``, which follows the rate profile: the truth that the
        identification metrics compare the estimates with.
        """
        out = {p: np.full(self.t.shape, v) for p, v in self.truth.as_dict().items()}
        out["omega_z"] = np.asarray(self.omega_z_true, dtype=float)
        return out

    @property
    def K_star_history(self) -> np.ndarray:
        """``K*^T`` of the true plant at each time, shape ``(n, 2, 4)``.

        ``K*`` is affine in ``Omega_z`` (the Coriolis entries of ``A``), so it follows
        the rate: ``K*(t) = K* + (Omega_z(t) - Omega_z) dK*/dOmega_z``.
        """
        shifted = dataclasses.replace(self.truth, omega_z=self.truth.omega_z + 1.0)
        slope = ideal_gain(shifted, self.scenario.reference) - self.K_star
        offset = np.asarray(self.omega_z_true, dtype=float) - self.truth.omega_z
        return self.K_star[None, :, :] + offset[:, None, None] * slope[None, :, :]

    def estimate_history(self):
        """The estimates as an :class:`~gyroctl.metrics.Estimates` (times, values, truth).

        The truth is :attr:`true_values`, at each time.

        Returns
        -------
        Estimates
        """
        return Estimates(t=self.t, values=self.estimates, truth=self.true_values,
                         method=self.controller)

    def final_estimates(self) -> dict[str, dict[str, float]]:
        """``{"nondimensional": {...}, "si": {...}}`` at the final time."""
        nd = {k: float(self.estimates[k][-1]) for k in PARAMETER_NAMES}
        return {"nondimensional": nd, "si": _to_si(nd, self.scenario)}

    def truth_dict(self) -> dict[str, dict[str, float]]:
        """The true plant as ``{"nondimensional": {...}, "si": {...}}``."""
        nd = self.truth.as_dict()
        return {"nondimensional": nd, "si": _to_si(nd, self.scenario)}

    def summary(self) -> dict:
        """The JSON summary written by ``gyroctl simulate`` (non-finite numbers are null).

        ``rms_tracking_error`` is :func:`gyroctl.metrics.rms_tracking_error` on the
        default window, the same number as the ``rms_e_norm`` of
        :func:`gyroctl.metrics.run_metrics` and ``gyroctl compare``. With a
        time-varying ``[rate]``, ``rate_tracking`` is
        :func:`gyroctl.metrics.rate_tracking_error` of the ``omega_z`` estimate over
        the second half of the run (RMS, peak, delay; non-dimensional), else ``None``.
        """
        final = self.final_estimates()
        truth = self.truth_dict()
        truth_final = {k: float(v[-1]) for k, v in self.true_values.items()}
        rel = {k: relative_error(final["nondimensional"][k], truth_final[k])
               for k in PARAMETER_NAMES}
        return json_ready({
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
            "engine": self.engine,
            "omega_z_true_final": truth_final["omega_z"],
            # How the estimate follows a time-varying rate, after the first half.
            "rate_tracking": None if not self.scenario.rate.varies else rate_tracking_error(
                self.t, self.estimates["omega_z"], self.omega_z_true,
                (0.5 * float(self.t[-1]), float(self.t[-1]))).to_dict(),
        })

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays written to ``<controller>.npz``: every signal and state by name,
        and the composite arrays ``t, X, Xm, e, u, K, V, K_star`` and the law's own
        :attr:`signal_arrays` (``s`` of a sliding run); ``omega_z_true`` is the true
        rate at each time."""
        out = {"t": self.t, "X": self.X, "Xm": self.Xm, "e": self.e, "u": self.u,
               "V": self.V, "K_star": self.K_star}
        if self.K is not None:
            out["K"] = self.K
        for k in PARAMETER_NAMES:
            out[f"{k}_hat"] = self.estimates[k]
        for name in self.signal_arrays:
            out[name] = self.signal_array(name)
        for name, v in {**self.signals, **self.states}.items():
            out.setdefault(name, v)
        return out


def _to_si(nd: dict[str, float], scenario: Scenario) -> dict[str, float]:
    scale = si_scale(scenario.plant.m, scenario.plant.w0)
    return {k: v * scale[k] for k, v in nd.items()}


def build_result(loop, t, xs, ys, wall) -> SimulationResult:
    """The :class:`SimulationResult` of a run of ``loop`` (every engine's, continuous or
    sampled, is built here).

    Parameters
    ----------
    loop : ClosedLoop
        The loop that ran (:func:`gyroctl.simulation.build_closed_loop`).
    t : ndarray, shape (n,)
        Output times.
    xs : ndarray, shape (n, n_states)
        The loop's states, in ``loop.state_names`` order.
    ys : ndarray, shape (n, n_outputs)
        Its outputs, in ``loop.output_names`` order.
    wall : float
        Seconds spent integrating.

    Returns
    -------
    SimulationResult
    """
    signals = {n: ys[:, i] for i, n in enumerate(loop.output_names)}
    signals["omega_z_true"] = loop.rate.values(t)
    states = {n: xs[:, i] for i, n in enumerate(loop.state_names)}
    K_star = ideal_gain(loop.truth, loop.scenario.reference)
    held = loop.held
    result = SimulationResult(
        controller=loop.controller, scenario=loop.scenario, t=t, signals=signals,
        states=states, truth=loop.truth, nominal=loop.nominal, K_star=K_star,
        alpha_m=0.0 if held is None else held.alpha_m,
        alpha_u=0.0 if held is None else held.alpha_u, wall_time=wall, design=loop.design,
        engine=loop.engine, law_signals=tuple(member(loop.law, "signals")),
        signal_arrays={k: tuple(v) for k, v in member(loop.law, "signal_arrays").items()})
    K = result.K
    K_true = K_star if not loop.rate.varies else result.K_star_history
    V = member(loop.law, "lyapunov")(loop.design, result.e, None if K is None else K - K_true,
                                     signals)
    object.__setattr__(result, "V", np.full(len(t), np.nan) if V is None else np.asarray(V))
    return result

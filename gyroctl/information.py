"""Fisher information and the Cramer-Rao bound of the gyroscope's parameters.

With white process noise of power spectral density ``S`` entering each acceleration
channel (matched: it adds to the inputs) and the state measured exactly, the plant
``x'' = -j_x . theta + u_x + w_x``, ``y'' = -j_y . theta + u_y + w_y`` is a linear
regression of the accelerations on

* ``theta = (wx2, dxx, wxy, dxy, omega_z, wy2, dyy)`` (:data:`THETA_NAMES`),
* ``j_x = (x, x', y, y', -2 y', 0, 0)``, ``j_y = (0, 0, x, x', 2 x', y, y')``,

and the Fisher information of ``theta`` over a record is

.. math:: F = \\frac{1}{S} \\int_0^T (j_x j_x^T + j_y j_y^T)\\, dt .

Any unbiased estimator has ``cov(theta_hat) >= F^{-1}``, so the standard deviation
of ``theta_k`` is at least ``sqrt([F^{-1}]_{kk})``; :func:`efficiency` compares an
estimator's spread with it. Integrals use the trapezoid rule over the samples (the
convention of :mod:`gyroctl.metrics`, windows included).

:func:`run_bound` is the bound of one simulation, from its own state record: the one
definition the comparison and Monte Carlo studies report. It exists only for the
model above: white matched noise (``[disturbance] kind = "white"``, ``psd > 0``), no
unmatched disturbance and a constant rate. A held disturbance has no finite bound
(it is constant within each hold interval, so the motion inside one interval gives
the parameters exactly), nor has an undisturbed run (no noise). With ``[sensing]``
noise the controllers saw a noisy state, but the bound is still computed from the
true state: the exact-state bound, a valid but looser lower bound (measurement noise
only adds uncertainty), and :attr:`RunBound.note` says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import _checks
from .errors import ParameterError
from .metrics import _trapezoid, _windowed
from .plant import PARAMETER_NAMES, STATE_NAMES
from .thermal import thermal_force

if TYPE_CHECKING:  # pragma: no cover
    from .config import Scenario
    from .results import SimulationResult

__all__ = [
    "BOUND_NOTE",
    "NO_BOUND",
    "NO_FLOOR",
    "ThermalFloor",
    "floor_from_information",
    "floor_reason",
    "information_sum",
    "run_floor",
    "thermal_floor",
    "RANK_RTOL",
    "THETA_NAMES",
    "RunBound",
    "bound_reason",
    "cramer_rao_bound",
    "efficiency",
    "fisher_information",
    "regressors",
    "run_bound",
]

#: Order of ``theta`` in the Fisher information (the rows and columns of ``F``).
THETA_NAMES = ("wx2", "dxx", "wxy", "dxy", "omega_z", "wy2", "dyy")
assert sorted(THETA_NAMES) == sorted(PARAMETER_NAMES)  # the same parameters

#: Eigenvalues of ``F`` below ``RANK_RTOL`` times its largest are taken as zero (their
#: directions are not excited): well above round-off (``~1e-16``) and far below the
#: ``~1e-2`` spread of a well-excited gyroscope's directions.
RANK_RTOL = 1e-10


def regressors(X: object) -> tuple[np.ndarray, np.ndarray]:
    """The regressors ``j_x`` and ``j_y`` of the two acceleration channels, per sample.

    Parameters
    ----------
    X : array_like, shape (n, 4)
        The state, columns ``x, x', y, y'`` (:data:`~gyroctl.plant.STATE_NAMES`).

    Returns
    -------
    j_x, j_y : ndarray, shape (n, 7)
        Columns in :data:`THETA_NAMES` order.

    Raises
    ------
    ParameterError
        If ``X`` is not a finite ``(n, 4)`` array.

    Examples
    --------
    >>> jx, jy = regressors([[1.0, 2.0, 3.0, 4.0]])
    >>> jx.tolist(), jy.tolist()
    ([[1.0, 2.0, 3.0, 4.0, -8.0, 0.0, 0.0]], [[0.0, 0.0, 1.0, 2.0, 4.0, 3.0, 4.0]])
    """
    X = _checks.array("X", X, ndim=2, finite_entries=True)
    if X.shape[1] != len(STATE_NAMES):
        raise ParameterError("X", f"expected {len(STATE_NAMES)} columns {STATE_NAMES}, got "
                             f"shape {X.shape}")
    x, xd, y, yd = X.T
    zero = np.zeros_like(x)
    j_x = np.column_stack([x, xd, y, yd, -2.0 * yd, zero, zero])
    j_y = np.column_stack([zero, zero, x, xd, 2.0 * xd, y, yd])
    return j_x, j_y


def fisher_information(t: object, X: object, psd: float,
                       window: tuple[float, float] | None = None) -> np.ndarray:
    """Fisher information ``F = (1/S) int (j_x j_x^T + j_y j_y^T) dt`` of ``theta``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times.
    X : array_like, shape (n, 4)
        The exactly measured state, columns ``x, x', y, y'``.
    psd : float or array_like, shape (2, 2)
        Power spectral density ``S > 0`` of the white noise on each acceleration
        channel (two-sided, so that ``int w dt`` over ``dt`` has variance ``S dt``);
        or the symmetric positive-definite PSD matrix ``S`` of the force pair
        (:func:`gyroctl.thermal.thermal_psd`), when ``F = int J^T S^-1 J dt`` with
        ``J = [j_x; j_y]``.
    window : (t_start, t_end), optional
        The part of the record observed; default the whole record.

    Returns
    -------
    ndarray, shape (7, 7)
        Symmetric, positive semidefinite; rows and columns in :data:`THETA_NAMES` order.

    Raises
    ------
    ParameterError
        For bad times, state, window or a non-positive ``psd`` (naming the argument).

    Examples
    --------
    >>> t = np.linspace(0.0, 2 * np.pi, 2001)
    >>> X = np.column_stack([np.sin(t), np.cos(t), 0 * t, 0 * t])
    >>> F = fisher_information(t, X, psd=0.5)
    >>> round(float(F[0, 0]), 4), round(float(F[1, 1]), 4)  # 2 int sin^2, 2 int cos^2
    (6.2832, 6.2832)
    """
    if np.ndim(psd) == 2:  # the force pair's PSD matrix (gyroctl.thermal)
        W = _psd_weight(psd)
        X = _checks.array("X", X, ndim=2)
        tw, Xw = _windowed(t, X, window, "X")
        regressors(Xw[:1])  # the shape and finiteness checks, naming X
        return information_sum(_trapezoid_weights(tw), Xw, W)
    s = _checks.positive("psd", psd)
    X = _checks.array("X", X, ndim=2)
    tw, Xw = _windowed(t, X, window, "X")
    j_x, j_y = regressors(Xw)
    outer = j_x[:, :, None] * j_x[:, None, :] + j_y[:, :, None] * j_y[:, None, :]
    return _trapezoid(tw, outer) / s


def _psd_weight(psd: object) -> np.ndarray:
    """``S^{-1}`` of a symmetric positive-definite 2 x 2 PSD matrix (naming ``psd``)."""
    S = _checks.array("psd", psd, ndim=2, finite_entries=True)
    if S.shape != (2, 2) or not np.allclose(S, S.T, rtol=1e-12, atol=0.0):
        raise ParameterError("psd", f"expected a scalar or a symmetric 2 x 2 matrix, got "
                             f"shape {S.shape}")
    if not (S[0, 0] > 0.0 and np.linalg.det(S) > 0.0):
        raise ParameterError("psd", "the PSD matrix must be positive definite (the damping "
                             "matrix D with dxy^2 < dxx dyy)")
    return np.linalg.inv(S)


def _trapezoid_weights(t: np.ndarray) -> np.ndarray:
    """Weights ``w`` with ``sum(w f) = `` the trapezoid rule of ``f`` on ``t``."""
    h = np.diff(t)
    w = np.zeros(t.size)
    w[:-1] += 0.5 * h
    w[1:] += 0.5 * h
    return w


#: Rows per block of :func:`information_sum` (bounded memory on long records).
_BLOCK = 65536


def information_sum(weights: np.ndarray, X: np.ndarray, W: np.ndarray) -> np.ndarray:
    """``sum_i w_i J_i^T W J_i`` with ``J_i = [j_x; j_y]`` (2 x 7) of the state ``X_i``.

    The Fisher information of a record under white force noise of PSD matrix
    ``S = W^{-1}`` when ``w`` are quadrature weights (:func:`fisher_information`);
    summed in blocks, so a record of millions of samples needs little memory.

    Parameters
    ----------
    weights : ndarray, shape (n,)
        Quadrature weights (time units).
    X : ndarray, shape (n, 4)
        The state, columns ``x, x', y, y'``.
    W : ndarray, shape (2, 2)
        ``S^{-1}``.

    Returns
    -------
    ndarray, shape (7, 7)
    """
    F = np.zeros((7, 7))
    for a in range(0, len(weights), _BLOCK):
        w = weights[a:a + _BLOCK, None]
        j_x, j_y = regressors(X[a:a + _BLOCK])
        F += W[0, 0] * (j_x * w).T @ j_x + W[1, 1] * (j_y * w).T @ j_y
        cross = (j_x * w).T @ j_y
        F += W[0, 1] * (cross + cross.T)
    return 0.5 * (F + F.T)


def cramer_rao_bound(t: object, X: object, psd: float,
                     window: tuple[float, float] | None = None) -> dict[str, float]:
    """Smallest standard deviation of an unbiased estimate of each parameter.

    ``sqrt([F^{-1}]_{kk})`` of :func:`fisher_information`. When ``F`` is singular
    (a direction of ``theta`` is not excited, ``RANK_RTOL``), a parameter whose unit
    vector has a component in ``F``'s null space cannot be identified and its bound
    is ``inf``; the others get ``sqrt(e_k^T F^+ e_k)`` (pseudo-inverse), the bound of
    an estimator told nothing about the unexcited directions. A record without any
    excitation (``F = 0``) gives ``inf`` for every parameter.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times.
    X : array_like, shape (n, 4)
        The exactly measured state, columns ``x, x', y, y'``.
    psd : float or array_like, shape (2, 2)
        Power spectral density ``S > 0`` of the noise on each acceleration channel, or
        the force pair's PSD matrix (:func:`fisher_information`).
    window : (t_start, t_end), optional
        The part of the record observed; default the whole record.

    Returns
    -------
    dict of str to float
        Parameter name (of :data:`~gyroctl.plant.PARAMETER_NAMES`) -> its bound, in
        :data:`THETA_NAMES` order; ``inf`` for an unidentifiable parameter.

    Raises
    ------
    ParameterError
        For bad times, state, window or ``psd`` (naming the argument).

    Examples
    --------
    >>> t = np.linspace(0.0, 2 * np.pi, 2001)
    >>> X = np.column_stack([np.sin(t), np.cos(t), 0 * t, 0 * t])  # y never moves
    >>> bound = cramer_rao_bound(t, X, psd=0.5)
    >>> round(bound["wx2"], 4), round(bound["wxy"], 4), bound["wy2"]
    (0.3989, 0.3989, inf)
    >>> bound["omega_z"]  # y' = 0: its regressor 2 x' is that of dxy, times 2
    inf
    """
    return _bound_of(fisher_information(t, X, psd, window))


def _bound_of(F: np.ndarray) -> dict[str, float]:
    """``sqrt(diag F^-1)`` by name, ``inf`` for an unexcited parameter
    (:func:`cramer_rao_bound`)."""
    lam, V = np.linalg.eigh(F)
    top = lam[-1]
    kept = lam > RANK_RTOL * top if top > 0.0 else np.zeros(lam.size, bool)
    Vk, Vn = V[:, kept], V[:, ~kept]
    var = np.sum(Vk**2 / lam[kept], axis=1)  # diag of the pseudo-inverse
    unexcited = np.linalg.norm(Vn, axis=1) > math.sqrt(RANK_RTOL)
    std = np.where(unexcited, np.inf, np.sqrt(var))
    return {name: float(v) for name, v in zip(THETA_NAMES, std, strict=True)}


def efficiency(error_std: float, bound_std: float) -> float:
    """``(bound / std)^2``: an estimator's variance against the Cramer-Rao bound.

    1 means efficient (the estimator reaches the bound); below 1 it is above the
    bound (``0.25``: its standard deviation is twice the bound). Above 1 cannot
    happen for an unbiased estimator, so a value above 1 means a biased estimate,
    too few samples to estimate its spread, or a bound computed for other noise.

    Parameters
    ----------
    error_std : float
        The estimator's standard deviation (of its error), ``> 0``.
    bound_std : float
        The bound's standard deviation (:func:`cramer_rao_bound`), finite and ``>= 0``.

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        For a non-positive or non-finite ``error_std``, or a negative or infinite
        ``bound_std`` (an unidentifiable parameter has no efficiency).

    Examples
    --------
    >>> efficiency(0.02, 0.01)
    0.25
    """
    std = _checks.positive("error_std", error_std)
    bound = _checks.to_float("bound_std", bound_std)
    if math.isinf(bound):
        raise ParameterError("bound_std", "is infinite: the parameter is not identifiable "
                             "from this record, so no efficiency is defined")
    bound = _checks.nonnegative("bound_std", bound)
    return (bound / std) ** 2


#: Why a run has no finite information bound, by cause (the text the tables show).
NO_BOUND = {
    "undisturbed": "n/a: no noise (undisturbed), no finite bound",
    "held": "n/a: held disturbance, no finite bound",
    "unmatched": "n/a: unmatched disturbance, no finite bound",
    "rate": "n/a: time-varying rate, the bound is for constant parameters",
}

#: How a bound reads in the tables: computed from the true (exactly known) state.
BOUND_NOTE = "exact-state bound"


def _disturbance_of(scenario: Scenario):
    """``scenario.disturbance``, refusing what is not a scenario."""
    d = getattr(scenario, "disturbance", None)
    if d is None:
        raise ParameterError("scenario", f"expected a Scenario, got {type(scenario).__name__}")
    return d


def bound_reason(scenario: Scenario) -> str | None:
    """Why a scenario's runs have no finite information bound; ``None`` if they have one.

    The bound of :func:`cramer_rao_bound` is that of white matched noise on a plant of
    constant parameters, so a run has one only with ``[disturbance] kind = "white"``,
    ``psd > 0``, ``unmatched_std = 0`` and a constant ``[rate]``. Sensing noise does
    not take the bound away (see :func:`run_bound`).

    Parameters
    ----------
    scenario : Scenario
        The scenario of the runs.

    Returns
    -------
    str or None
        A value of :data:`NO_BOUND`, or ``None``.

    Examples
    --------
    >>> from gyroctl import load_scenario
    >>> bound_reason(load_scenario("benchmark"))  # the paper's held disturbance
    'n/a: held disturbance, no finite bound'
    >>> bound_reason(load_scenario("benchmark").with_overrides({"disturbance": {
    ...     "kind": "white", "matched_std": 0.0, "psd": 0.01, "hold": 0.01}})) is None
    True
    """
    d = _disturbance_of(scenario)
    if not d.active:
        return NO_BOUND["undisturbed"]
    if d.unmatched_std > 0.0:
        return NO_BOUND["unmatched"]
    if d.kind != "white":
        return NO_BOUND["held"]
    if scenario.rate.varies:
        return NO_BOUND["rate"]
    return None


@dataclass(frozen=True)
class RunBound:
    """The information bound of one run (:func:`run_bound`), or why it has none.

    Attributes
    ----------
    std : dict of str to float or None
        Parameter name -> bound standard deviation (non-dimensional, as
        :func:`cramer_rao_bound`: ``inf`` for an unexcited parameter), in
        :data:`THETA_NAMES` order; ``None`` without a bound.
    reason : str or None
        Why there is no bound (a value of :data:`NO_BOUND`); ``None`` with one.
    psd : float
        The matched noise's power spectral density (0 without white noise).
    exact_state : bool
        Whether the controllers measured the state exactly (no ``[sensing]`` noise);
        if not, ``std`` is the exact-state bound, valid but looser.
    """

    std: dict[str, float] | None
    reason: str | None
    psd: float
    exact_state: bool

    @property
    def note(self) -> str:
        """What the tables print: the reason, or :data:`BOUND_NOTE` (and that the
        measurement was noisy, when it was)."""
        if self.reason is not None:
            return self.reason
        if self.exact_state:
            return BOUND_NOTE
        return BOUND_NOTE + " (the state was measured with noise: a looser lower bound)"

    def ratio(self, errors: dict[str, float]) -> dict[str, float | None]:
        """``|error| / bound`` per parameter (``None`` without a finite bound).

        Parameters
        ----------
        errors : dict of str to float
            Parameter name -> estimate minus truth.

        Returns
        -------
        dict of str to float or None
            For every parameter of ``std`` (empty without a bound); ``None`` where
            the bound or the error is not finite, or the bound is 0.
        """
        if self.std is None:
            return {}
        out: dict[str, float | None] = {}
        for name, b in self.std.items():
            err = float(errors[name])
            ok = math.isfinite(b) and b > 0.0 and math.isfinite(err)
            out[name] = abs(err) / b if ok else None
        return out


def run_bound(result: SimulationResult) -> RunBound:
    """The Cramer-Rao bound of a run, from its own state record (or why it has none).

    :func:`cramer_rao_bound` of ``result.t``, ``result.X`` (the true state, over the
    whole record) and the scenario's ``[disturbance] psd``, when
    :func:`bound_reason` finds one; the one definition of the bound that
    ``gyroctl compare`` and ``gyroctl monte-carlo`` report.

    The white noise is realised as a held sequence of step ``hold`` (Euler-Maruyama,
    :mod:`gyroctl.disturbance`); the bound is that of the white noise it converges to
    as ``hold -> 0``, so it holds for estimators that do not resolve the hold (a
    sample spacing of at least ``hold``).

    Parameters
    ----------
    result : SimulationResult
        A completed run.

    Returns
    -------
    RunBound

    Raises
    ------
    ParameterError
        If ``result`` is not a simulation result (or its record is not finite).

    Examples
    --------
    >>> from gyroctl import load_scenario, simulate
    >>> sc = load_scenario("benchmark").with_overrides({"disturbance": {
    ...     "kind": "white", "matched_std": 0.0, "psd": 0.01, "hold": 0.01}})
    >>> b = run_bound(simulate(sc, "adaptive", t_final=1.0))
    >>> b.note, 0.0 < b.std["omega_z"] < 0.1
    ('exact-state bound', True)
    >>> run_bound(simulate(load_scenario("benchmark"), "adaptive", t_final=0.1)).note
    'n/a: held disturbance, no finite bound'
    """
    scenario = getattr(result, "scenario", None)
    if scenario is None or not hasattr(result, "X"):
        raise ParameterError("result", f"expected a SimulationResult, got "
                             f"{type(result).__name__}")
    reason = bound_reason(scenario)
    d = scenario.disturbance
    psd = float(d.psd) if d.kind == "white" else 0.0
    exact = not scenario.sensing.active
    if reason is not None:
        return RunBound(std=None, reason=reason, psd=psd, exact_state=exact)
    return RunBound(std=cramer_rao_bound(result.t, result.X, psd), reason=None, psd=psd,
                    exact_state=exact)


# ------------------------------------------------------------ the physical limit

#: Why a run has no thermomechanical floor, by cause (the text the tables show).
NO_FLOOR = {
    "cold": "n/a: temperature = 0 K, no thermomechanical noise and no floor",
    "rate": NO_BOUND["rate"],
}

_DEG = 180.0 / math.pi


def floor_reason(scenario: Scenario) -> str | None:
    """Why a scenario's runs have no thermomechanical floor; ``None`` if they have one.

    The floor (:func:`thermal_floor`) is the information bound of the plant under the
    thermomechanical force (``[disturbance] temperature > 0``) at a constant rate.
    Other noise (the paper's disturbance, sensing noise) does not take it away: it
    only adds uncertainty, so the floor stays a lower bound (:attr:`ThermalFloor.note`).

    Parameters
    ----------
    scenario : Scenario
        The scenario of the runs.

    Returns
    -------
    str or None
        A value of :data:`NO_FLOOR`, or ``None``.
    """
    d = _disturbance_of(scenario)
    if d.temperature <= 0.0:
        return NO_FLOOR["cold"]
    if scenario.rate.varies:
        return NO_FLOOR["rate"]
    return None


def floor_note(scenario: Scenario) -> str:
    """What the floor of ``scenario``'s runs counts (:attr:`ThermalFloor.note`)."""
    extra = []
    if scenario.disturbance.active:
        extra.append("the paper's disturbance")
    if scenario.sensing.active:
        extra.append("the pick-off noise")
    note = "thermomechanical floor (exact-state bound, full 2 x 2 force PSD)"
    if extra:
        note += f"; {' and '.join(extra)} also acted, which the floor leaves out: a lower bound"
    return note


@dataclass(frozen=True)
class ThermalFloor:
    """The lowest spread any unbiased estimator reaches under the thermomechanical force.

    From the Fisher information ``F = int J^T S^-1 J dt`` of a record of ``duration``
    time units (``S`` the force pair's PSD matrix, :func:`gyroctl.thermal.thermal_psd`):
    ``std[k] = sqrt([F^-1]_kk)`` over that record. Under stationary operation ``F``
    grows in proportion to the averaging time, so ``sigma_min(tau) sqrt(tau)`` is a
    constant; for ``Omega_z`` it is the ARW floor, in SI (see ``docs/theory.rst``)

        N_floor = w0 std[omega_z] sqrt(duration / w0) = std[omega_z] sqrt(w0 duration)

    in rad/sqrt(s) (``Omega = w0 Omega'`` rad/s, ``tau = duration / w0`` s).

    Attributes
    ----------
    std : dict of str to float
        ``sigma_min`` of each parameter over the record (non-dimensional), in
        :data:`THETA_NAMES` order; ``inf`` for an unexcited one.
    duration : float
        The record's length (time units).
    w0 : float
        The scaling frequency (rad/s): a time unit is ``1 / w0`` s.
    truth : dict of str to float
        The true (non-dimensional) parameters, for the relative floors.
    temperature : float
        [K].
    note : str
        What the floor counts (``floor_note``).
    """

    std: dict[str, float]
    duration: float
    w0: float
    truth: dict[str, float]
    temperature: float
    note: str = "thermomechanical floor"

    def per_sqrt_s(self) -> dict[str, float]:
        """``sigma_min(tau) sqrt(tau)`` of each parameter (non-dimensional times sqrt(s)):
        ``std sqrt(duration / w0)``, the same for every ``tau`` (white noise)."""
        root = math.sqrt(self.duration / self.w0)
        return {k: v * root for k, v in self.std.items()}

    def relative_at(self, tau_s: float = 1.0) -> dict[str, float | None]:
        """``sigma_min(tau) / |truth|`` of each parameter (``None`` for a zero truth).

        Parameters
        ----------
        tau_s : float
            The averaging time [s], ``> 0``.

        Returns
        -------
        dict of str to float or None
        """
        tau = _checks.positive("tau_s", tau_s)
        return {k: (v / math.sqrt(tau) / abs(self.truth[k]) if self.truth[k] != 0.0
                    else None) for k, v in self.per_sqrt_s().items()}

    @property
    def arw_floor_rad_per_sqrt_s(self) -> float:
        """``N_floor`` of ``Omega_z`` in rad/sqrt(s)."""
        return self.std["omega_z"] * math.sqrt(self.w0 * self.duration)

    @property
    def arw_floor_deg_per_sqrt_h(self) -> float:
        """``N_floor`` in deg/sqrt(h): times ``(180 / pi) 60``."""
        return self.arw_floor_rad_per_sqrt_s * _DEG * 60.0

    def omega_sigma_rad_s(self, tau_s: object) -> np.ndarray:
        """``sigma_min(tau) = N_floor / sqrt(tau)`` of ``Omega_z`` in rad/s (the Allan
        plot's floor line).

        Parameters
        ----------
        tau_s : array_like
            Averaging times [s].

        Returns
        -------
        ndarray
        """
        return self.arw_floor_rad_per_sqrt_s / np.sqrt(np.asarray(tau_s, dtype=float))

    def to_dict(self) -> dict:
        """JSON-ready form (``inf`` as ``None``).

        Returns
        -------
        dict
        """
        def num(v):
            return float(v) if v is not None and math.isfinite(v) else None

        return {"arw_floor_deg_per_sqrt_h": num(self.arw_floor_deg_per_sqrt_h),
                "arw_floor_rad_per_sqrt_s": num(self.arw_floor_rad_per_sqrt_s),
                "parameter_floor_per_sqrt_s": {k: num(v) for k, v in
                                               self.per_sqrt_s().items()},
                "parameter_floor_relative_at_1s": {k: num(v) for k, v in
                                                   self.relative_at(1.0).items()},
                "floor_record_s": self.duration / self.w0,
                "temperature_k": self.temperature, "floor_note": self.note}


def thermal_floor(t: object, X: object, psd: object, *, w0: float,
                  truth: dict[str, float], temperature: float,
                  window: tuple[float, float] | None = None,
                  note: str = "thermomechanical floor") -> ThermalFloor:
    """The floor of each parameter from a state record under a force of PSD matrix ``psd``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times (time units).
    X : array_like, shape (n, 4)
        The true state, columns ``x, x', y, y'``.
    psd : array_like, shape (2, 2)
        The force pair's non-dimensional PSD matrix (:func:`gyroctl.thermal.thermal_psd`).
    w0 : float
        The scaling frequency [rad/s].
    truth : dict of str to float
        The true non-dimensional parameters.
    temperature : float
        [K] (reported).
    window : (t_start, t_end), optional
        The part of the record observed (default all of it).
    note : str
        What the floor counts.

    Returns
    -------
    ThermalFloor

    Examples
    --------
    >>> from gyroctl.thermal import thermal_psd
    >>> t = np.linspace(0.0, 100.0, 10001)
    >>> X = np.column_stack([np.sin(6 * t), 6 * np.cos(6 * t), np.sin(5 * t),
    ...                      5 * np.cos(5 * t)])
    >>> S = thermal_psd(300.0, 1.8e-7, 1000.0, 1e-6, 0.01, 0.01, 0.002)
    >>> truth = dict.fromkeys(THETA_NAMES, 1.0)
    >>> f = thermal_floor(t, X, S, w0=1000.0, truth=truth, temperature=300.0)
    >>> 0.05 < f.arw_floor_deg_per_sqrt_h < 0.5
    True
    """
    F = fisher_information(t, X, psd, window)
    tw = _windowed(t, np.zeros((np.size(t), 1)), window)[0]
    return floor_from_information(F, float(tw[-1] - tw[0]), w0=w0, truth=truth,
                                  temperature=temperature, note=note)


def floor_from_information(F: np.ndarray, duration: float, *, w0: float,
                           truth: dict[str, float], temperature: float,
                           note: str = "thermomechanical floor") -> ThermalFloor:
    """:class:`ThermalFloor` from an accumulated information ``F`` over ``duration``.

    Parameters
    ----------
    F : ndarray, shape (7, 7)
        :func:`fisher_information` (or :func:`information_sum`) of the record.
    duration : float
        Its length (time units), ``> 0``.
    w0 : float
        [rad/s].
    truth : dict of str to float
        The true non-dimensional parameters.
    temperature : float
        [K].
    note : str
        What the floor counts.

    Returns
    -------
    ThermalFloor
    """
    return ThermalFloor(std=_bound_of(np.asarray(F, dtype=float)),
                        duration=_checks.positive("duration", duration),
                        w0=_checks.positive("w0", w0),
                        truth={k: float(truth[k]) for k in THETA_NAMES},
                        temperature=float(temperature), note=note)


def run_floor(result: SimulationResult, window: tuple[float, float] | None = None
              ) -> ThermalFloor | str:
    """The thermomechanical floor of a run from its own state record, or why it has none.

    The force's PSD matrix is that of the run's true plant (its damping, drawn when
    ``[uncertainty]`` is on) at ``[disturbance] temperature``.

    Parameters
    ----------
    result : SimulationResult
        A completed run.
    window : (t_start, t_end), optional
        The part of the record observed.

    Returns
    -------
    ThermalFloor or str
        The floor, or a value of :data:`NO_FLOOR`.
    """
    scenario = getattr(result, "scenario", None)
    if scenario is None or not hasattr(result, "X"):
        raise ParameterError("result", f"expected a SimulationResult, got "
                             f"{type(result).__name__}")
    reason = floor_reason(scenario)
    if reason is not None:
        return reason
    force = thermal_force(scenario, result.truth)
    truth = {k: float(getattr(result.truth, k)) for k in THETA_NAMES}
    return thermal_floor(result.t, result.X, force.psd, w0=scenario.plant.w0, truth=truth,
                         temperature=scenario.disturbance.temperature, window=window,
                         note=floor_note(scenario))

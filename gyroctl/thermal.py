"""The thermomechanical (Brownian) force and the exact step of a linear plant under white noise.

**The force.** By the fluctuation-dissipation theorem a mode of damping coefficient
``c`` [N s/m] at temperature ``T`` [K] feels a white force of two-sided power spectral
density ``2 k_B T c`` [N^2/Hz]: ``E[F(t) F(s)] = 2 k_B T c delta(t - s)``. For the two
axes of the gyroscope the damping is the matrix ``D = [[dxx, dxy], [dxy, dyy]]``, so the
force pair ``(F_x, F_y)`` has the PSD matrix ``2 k_B T D``: each axis ``2 k_B T dxx``
and ``2 k_B T dyy``, as stated for a single mode, and the cross-spectral density
``2 k_B T dxy`` (zero when ``dxy = 0``), the one that makes the stationary state the
Boltzmann distribution, ``<q q^T> = k_B T K^-1`` and ``<q' q'^T> = (k_B T / m) I``
(equipartition; the Coriolis terms do no work and do not change it).

**Non-dimensional form** (the scaling of :mod:`gyroctl.plant`: ``tau = w0 t``, forces
divided by ``m w0^2 q0``). With ``delta(t - s) = w0 delta(tau - tau')``,

    E[F/(m w0^2 q0) (tau) . F/(m w0^2 q0) (tau')] = 2 k_B T c w0 / (m w0^2 q0)^2 delta(tau - tau')

and with the scaled damping ``c' = c / (m w0)`` the non-dimensional PSD matrix is

    S = 2 k_B T D' / (m w0^2 q0^2),    D' = [[dxx, dxy], [dxy, dyy]] (scaled).

Check: the scaled oscillator ``x'' + d x' + w^2 x = f`` under white ``f`` of PSD ``S``
has ``<x^2> = S / (2 d w^2) = k_B T / (m w0^2 q0^2 w^2) = k_B T / (k q0^2)``, the
equipartition ``<x^2> = k_B T / k`` in units of ``q0``.

**The exact step.** Between two controller samples the plant is linear, ``X' = A X +
B u + G w``, with a held ``u`` and white ``w`` of PSD ``S``. Over a step ``h`` the
noise adds a Gaussian increment of covariance ``Q_h = int_0^h e^{A s} G S G^T e^{A^T s}
ds``, computed exactly by Van Loan's block exponential (Van Loan 1978, "Computing
integrals involving the matrix exponential"): with ``C = [[-A, G S G^T], [0, A^T]] h``
and ``F = expm(C)``, ``e^{A h} = F22^T`` and ``Q_h = F22^T F12``
(:func:`van_loan`). The sampled engine draws the increment as ``L xi`` with ``L`` the
Cholesky factor of ``Q_h`` and ``xi`` seeded standard normals (:func:`noise_factor`).

**The held realisation.** The continuous-time engines have no exact step: there the
force is realised as a held sequence of covariance ``S / hold`` (one draw per
``[disturbance] hold``), whose impulse over each hold has exactly the white noise's
covariance ``S hold``; its spectrum is ``S sinc^2(f hold)``, within 1 % of ``S`` at
the plant's natural frequency ``w`` only when ``w hold <= 0.35``
(:data:`MAX_HELD_PHASE`), which :func:`check_thermal` enforces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .disturbance import HeldDisturbance, interval_count
from .errors import ParameterError

__all__ = ["BOLTZMANN", "MAX_HELD_PHASE", "ThermalForce", "thermal_force", "thermal_psd",
           "van_loan", "noise_factor", "stationary_covariance", "exact_response",
           "check_thermal"]

#: The Boltzmann constant [J/K] (exact in the SI since 2019).
BOLTZMANN = 1.380649e-23
#: Largest ``w hold`` (natural frequency times hold period, non-dimensional) at which
#: the held realisation's spectrum ``S sinc^2`` is within 1 % of ``S`` at the resonance
#: (``1 - (w hold / 2)^2 / 3 >= 0.99``).
MAX_HELD_PHASE = 0.35
# The seed streams (numpy SeedSequence spawn keys) of the two realisations, apart from
# the [disturbance] sequence itself, which stays the plain default_rng(seed).
_HELD_STREAM, _EXACT_STREAM = 1, 2


def thermal_psd(temperature: float, m: float, w0: float, q0: float, dxx: float,
                dyy: float, dxy: float = 0.0) -> np.ndarray:
    """The non-dimensional two-sided PSD matrix ``S`` of the force pair (module notes).

    Parameters
    ----------
    temperature : float
        Temperature [K], ``>= 0``.
    m, w0, q0 : float
        Proof mass [kg], scaling frequency [rad/s] and length [m].
    dxx, dyy, dxy : float
        The **scaled** damping ``c / (m w0)`` of the plant (non-dimensional).

    Returns
    -------
    ndarray, shape (2, 2)
        ``2 k_B T [[dxx, dxy], [dxy, dyy]] / (m w0^2 q0^2)``.

    Examples
    --------
    >>> S = thermal_psd(300.0, 1.8e-7, 1000.0, 1e-6, 0.01, 0.01)
    >>> float(S[0, 0])  # doctest: +ELLIPSIS
    4.60...e-10
    """
    scale = 2.0 * BOLTZMANN * temperature / (m * w0**2 * q0**2)
    return scale * np.array([[dxx, dxy], [dxy, dyy]], dtype=float)


@dataclass(frozen=True)
class ThermalForce:
    """A realisable thermomechanical force on the matched channels ``(fm_x, fm_y)``.

    Attributes
    ----------
    psd : ndarray, shape (2, 2)
        The non-dimensional two-sided PSD matrix ``S`` (:func:`thermal_psd`).
    seed : int
        The ``[disturbance] seed``; each realisation draws from its own stream of it.
    temperature : float
        [K], for messages.
    """

    psd: np.ndarray
    seed: int
    temperature: float = 0.0

    def _rng(self, stream: int) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(stream,)))

    def held(self, hold: float, n: int) -> np.ndarray:
        """The held realisation: ``n`` draws of covariance ``S / hold``, shape ``(n, 2)``.

        Parameters
        ----------
        hold : float
            Hold period (non-dimensional).
        n : int
            Number of hold intervals.

        Returns
        -------
        ndarray
        """
        L = noise_factor(self.psd / hold)
        return self._rng(_HELD_STREAM).standard_normal((n, 2)) @ L.T

    def add_to(self, held: HeldDisturbance | None, hold: float,
               t_final: float) -> HeldDisturbance:
        """``held`` with the held realisation of the force added to its matched channels.

        Parameters
        ----------
        held : HeldDisturbance or None
            The ``[disturbance]`` sequence (``None``: the force alone).
        hold : float
            Its hold period (``[disturbance] hold``).
        t_final : float
            The horizon, when ``held`` is ``None``.

        Returns
        -------
        HeldDisturbance
        """
        n = held.n_holds if held is not None else interval_count(t_final, hold)
        matched = self.held(hold, n) + (0.0 if held is None else held.matched)
        unmatched = np.zeros((n, 4)) if held is None else held.unmatched
        matched.setflags(write=False)
        return HeldDisturbance(hold=hold, matched=matched, unmatched=unmatched)

    def exact_draws(self) -> np.random.Generator:
        """The generator of the exact step's standard normals (4 per step, in order)."""
        return self._rng(_EXACT_STREAM)

    def plant_covariance(self) -> np.ndarray:
        """``G S G^T`` of the plant's state ``[x, x', y, y']``: the force enters x', y'."""
        Qc = np.zeros((4, 4))
        Qc[np.ix_([1, 3], [1, 3])] = self.psd
        return Qc


def thermal_force(scenario, truth) -> ThermalForce | None:
    """The force of ``scenario``'s ``[disturbance] temperature`` on the true plant ``truth``.

    Parameters
    ----------
    scenario : Scenario
        Gives the temperature, the seed and the scaling (``m, w0, q0``).
    truth : NondimensionalParameters
        The true (drawn) plant, whose damping sets the force.

    Returns
    -------
    ThermalForce or None
        ``None`` at 0 K (the default).
    """
    T = scenario.disturbance.temperature
    if T <= 0.0:
        return None
    p = scenario.plant
    S = thermal_psd(T, p.m, p.w0, p.q0, truth.dxx, truth.dyy, truth.dxy)
    return ThermalForce(psd=S, seed=scenario.disturbance.seed, temperature=T)


def held_realisation(scenario) -> bool:
    """Whether the force of ``scenario`` runs as the held sequence (module notes), not by
    the exact step: every continuous-time controller, and a sampled one whose rate varies."""
    return scenario.disturbance.temperature > 0.0 and not (
        scenario.controller.sampled and not scenario.rate.varies)


def check_thermal(scenario) -> None:
    """Refuse a held realisation too coarse for the plant (:data:`MAX_HELD_PHASE`).

    Parameters
    ----------
    scenario : Scenario
        The validated scenario (its temperature, hold, controller and rate).

    Raises
    ------
    ParameterError
        Naming ``disturbance.hold``.
    """
    if not held_realisation(scenario):
        return
    nd = scenario.plant.nondimensional()
    w = math.sqrt(max(nd.wx2, nd.wy2))
    hold = scenario.disturbance.hold
    if w * hold > MAX_HELD_PHASE:
        raise ParameterError(
            "disturbance.hold", f"the thermomechanical force (temperature = "
            f"{scenario.disturbance.temperature:g} K) runs here as a held sequence, whose "
            f"spectrum S sinc^2(f hold) is within 1 % of S at the plant's natural frequency "
            f"{w:.4g} only for hold <= {MAX_HELD_PHASE / w:.3g} (got {hold:g}); use a "
            "shorter hold, or a sampled controller ([controller] sample_time > 0, constant "
            "rate), which integrates the force exactly")


def van_loan(A: np.ndarray, Qc: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``e^{A h}`` and the noise covariance ``int_0^h e^{As} Qc e^{A^T s} ds`` (Van Loan).

    Parameters
    ----------
    A : ndarray, shape (n, n)
        The state matrix.
    Qc : ndarray, shape (n, n)
        ``G S G^T``: the white noise's PSD matrix as it enters the state.
    h : float
        The step (non-dimensional), ``> 0``.

    Returns
    -------
    Phi : ndarray, shape (n, n)
    Qd : ndarray, shape (n, n)
        Symmetric.

    Examples
    --------
    >>> Phi, Qd = van_loan(np.zeros((1, 1)), np.eye(1), 2.0)  # a Wiener process
    >>> float(Qd[0, 0])
    2.0
    """
    # deferred: scipy.linalg (0.35 s); the scenario layer imports this module
    from scipy.linalg import expm

    n = A.shape[0]
    C = np.zeros((2 * n, 2 * n))
    C[:n, :n] = -A
    C[:n, n:] = Qc
    C[n:, n:] = A.T
    F = expm(C * h)
    Phi = F[n:, n:].T
    Qd = Phi @ F[:n, n:]
    return Phi, 0.5 * (Qd + Qd.T)


def noise_factor(Q: np.ndarray) -> np.ndarray:
    """``L`` with ``L L^T = Q``: the Cholesky factor, or for a singular ``Q`` (a noise that
    misses some states, or a step so short that ``Q`` is singular to round-off) the
    symmetric square root of its nonnegative part.

    Parameters
    ----------
    Q : ndarray, shape (n, n)
        A covariance.

    Returns
    -------
    ndarray, shape (n, n)
    """
    try:
        return np.linalg.cholesky(Q)
    except np.linalg.LinAlgError:
        w, V = np.linalg.eigh(Q)
        return V * np.sqrt(np.clip(w, 0.0, None))


def stationary_covariance(A: np.ndarray, Qc: np.ndarray) -> np.ndarray:
    """The stationary covariance ``P`` of ``X' = A X + G w``: ``A P + P A^T + Qc = 0``.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        A Hurwitz state matrix.
    Qc : ndarray, shape (n, n)
        ``G S G^T``.

    Returns
    -------
    ndarray, shape (n, n)
    """
    # deferred: scipy.linalg (0.35 s); the scenario layer imports this module
    from scipy.linalg import solve_continuous_lyapunov

    P = solve_continuous_lyapunov(A, -Qc)
    return 0.5 * (P + P.T)


def exact_response(Phi: np.ndarray, L: np.ndarray, xi: np.ndarray,
                   x0: np.ndarray | None = None) -> np.ndarray:
    """The states ``x_{k+1} = Phi x_k + L xi_k`` of a free linear plant under white noise.

    Vectorised over the steps by the eigen-decomposition of ``Phi`` (one first-order
    recursive filter per mode, :func:`scipy.signal.lfilter`), so a run of millions of
    steps takes a second; the same numbers as the step loop to round-off.

    Parameters
    ----------
    Phi : ndarray, shape (n, n)
        The step's exponential (diagonalisable, as a damped oscillator's).
    L : ndarray, shape (n, n)
        The step's noise factor.
    xi : ndarray, shape (N, n)
        Standard normals, one row per step.
    x0 : ndarray, optional
        The initial state (default 0).

    Returns
    -------
    ndarray, shape (N, n)
        ``x_1 .. x_N``.
    """
    # deferred: scipy.signal (1.2 s); the scenario layer imports this module
    from scipy.signal import lfilter

    lam, V = np.linalg.eig(Phi)
    if np.linalg.cond(V) > 1e8:
        raise ParameterError("Phi", "the step's exponential is not safely diagonalisable")
    Vinv = np.linalg.inv(V)
    u = (xi @ L.T) @ Vinv.T  # the modal inputs, one column per mode
    z0 = np.zeros(len(lam), dtype=complex) if x0 is None else Vinv @ x0
    z = np.empty_like(u)
    for i, mode in enumerate(lam):
        z[:, i] = lfilter([1.0], [1.0, -mode], u[:, i], zi=[mode * z0[i]])[0]
    return (z @ V.T).real

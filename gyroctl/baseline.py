"""A classical identification baseline: least squares on filtered regressors.

The adaptive laws identify the plant only through ``K(t)``; this module estimates
the same seven parameters from the same sampled closed-loop data (``X`` and ``u``
only, no measured acceleration) by equation-error least squares, for comparison.

The plant's acceleration equations (eqs 3-4) are linear in
``theta = [dxx, dyy, dxy, wx2, wy2, wxy, omega_z]``
(:data:`~gyroctl.plant.PARAMETER_NAMES`):

.. math::

    u_x - \\ddot x = d_{xx}\\dot x + d_{xy}\\dot y + w_x^2 x + w_{xy} y
                     - 2\\Omega_z \\dot y \\\\
    u_y - \\ddot y = d_{xy}\\dot x + d_{yy}\\dot y + w_{xy} x + w_y^2 y
                     + 2\\Omega_z \\dot x

(plus the unknown disturbance, which is left in the equation error). Both axes share
``dxy``, ``wxy`` and ``omega_z``, so the two equations are stacked in one regression.

**Filtering.** Every signal is passed through ``H(s) = a**2 / (s + a)**2`` (``a`` is
``filter_pole``), realised as two first-order lags ``z1' = a (w - z1)``,
``z2' = a (z1 - z2)``: ``z2 = H[w]`` and ``a (z1 - z2) = s H[w]``. Applied to a
velocity ``v`` this gives the filtered acceleration without differentiating:
``H[v'] = s H[v] - h(t - t0) v(t0)``, with ``h(t) = a**2 t exp(-a t)`` the impulse
response of ``H``. The filters start at rest at the first sample ``t0`` of the window and
the initial-condition term ``h v(t0)`` is subtracted exactly.

**Discretisation.** The data are samples on a uniform grid (step ``dt``). The filters
are advanced exactly (``scipy.linalg.expm`` of the augmented matrix) under a
first-order hold, i.e. for each signal taken as linear between samples, so the only
discretisation error is that of the linear interpolation. For a signal ``exp(s t)``
the interpolant is ``G(s dt) exp(s t)`` plus images at ``s + 2 pi j k / dt``. The
factor ``G = 1 + O((s dt)**2)`` is the same for every signal with that exponent and
commutes with ``d/dt``, so it multiplies every term of the linear time-invariant
equation alike and cancels. The images (amplitude ``O((s dt)**2)``) are attenuated
by the filter, and at the sample instants, which are the rows of the regression, the
images of orders ``+k`` and ``-k`` cancel to leading order. What remains is an
equation error of relative size about ``(w dt / 2 pi)**4`` (``w`` the fastest
frequency in the data): the estimates converge as ``dt**4``
(``tests/test_baseline.py`` measures orders 3.96-4.03).

**Start-up transient.** The images switch on at ``t0``, and that kicks the filters'
free response: an error ``O((w dt)**2)`` of the shape ``exp(-a tau)``,
``a tau exp(-a tau)`` (``tau = t - t0``). Left in, it makes the convergence only
``dt**2``; skipped, it must be waited out for many ``1 / a`` (it decays only as
``a tau exp(-a tau)``). Instead it is fitted: with ``fit_transient=True`` (default)
the regression gets four nuisance columns, ``exp(-a tau)`` and ``a tau exp(-a tau)``
for each axis, which absorb any free response of the filters (this one, and any
error in the initial-condition term), and no sample is discarded. The nuisance
coefficients are not reported.

Samples inside a transient faster than the grid are *not* linear between samples (the
first instants of the closed loop, whose fastest mode is about -6000 with the presets'
gains, against a grid step of 0.001-0.01): start the window after it;
:func:`identify_from_result` does by default.

**Default pole.** ``a = 10`` (non-dimensional rad per time unit), just above the
reference frequencies of the presets (5.11 and 6.71): the band that carries the
information passes with a gain of about 0.7 and a settled filter within 0.5 time
units, while what is much faster (sampling images near ``2 pi / dt``, the fast
closed-loop modes, the upper part of a held disturbance's spectrum) is attenuated as
``(a / w)**2``. The image error grows as ``a**2``, so ``a`` must stay well below the
Nyquist frequency ``pi / dt``. Because the filter acts on both sides of the equation,
the estimates depend little on ``a`` between 2 and 40 on closed-loop data (measured:
the same to 3 digits on the benchmark preset).

**What limits it.** On noise-free closed-loop data the estimates are limited by the
simulation's own error, not by this method: on the benchmark preset (2 time units,
adaptive controller) the relative error of ``omega_z`` is 1.7e-3 with the presets'
solver tolerance ``rtol = 1e-6`` and 4e-8 with ``rtol = 1e-10``. The unknown
disturbance stays in the equation error and limits the estimates in proportion to
it; :attr:`LeastSquaresEstimate.residual_rms` shows its size. Measured on 20 time
units of closed-loop data (window 0.5 to 20, relative error of ``omega_z``):

====================  ===============  ===============  ========================
preset, data          adaptive         sliding          the adaptive law's own
====================  ===============  ===============  ========================
benchmark, nominal    2.7e-5           3.6e-4           5.1e-2 (adaptive)
benchmark, default    6.5e-2           6.4e-2           5.2e-2 (adaptive)
fei2012, nominal      5.7e-4           3.4e-3           1.3 (adaptive)
fei2012, default      1.2 (-0.0011)    1.2 (-0.0012)    5.8 (adaptive, -0.024)
====================  ===============  ===============  ========================

"default" keeps the presets' unit-variance held disturbance and the drawn +-10 %
plant. On fei2012 the Coriolis term ``2 omega_z y'`` is about 0.06 against a
disturbance of RMS 1, and 20 time units do not average it out.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.linalg import expm

from . import _checks
from .errors import ParameterError
from .metrics import Estimates, relative_settling_time
from .plant import PARAMETER_NAMES, NondimensionalParameters

if TYPE_CHECKING:  # pragma: no cover
    from .results import SimulationResult

__all__ = [
    "DEFAULT_FILTER_POLE",
    "MIN_SAMPLES",
    "LeastSquaresEstimate",
    "RecursiveEstimate",
    "filtered_regression",
    "least_squares_identify",
    "recursive_least_squares",
    "identify_from_result",
]

#: Default pole ``a`` of the filter ``a**2 / (s + a)**2`` (non-dimensional rad/time).
DEFAULT_FILTER_POLE = 10.0

#: Fewest samples in a window: one more than the number of parameters, so that the
#: regression (two rows per sample, the first sample's rows being zero) has at least
#: twice as many informative rows as unknowns.
MIN_SAMPLES = len(PARAMETER_NAMES) + 1

# Relative tolerance on the spacing of a "uniform" time grid (linspace round-off).
_GRID_RTOL = 1e-6

_N = len(PARAMETER_NAMES)


@dataclass(frozen=True, eq=False)
class LeastSquaresEstimate:
    """The batch least-squares estimate of :func:`least_squares_identify`.

    Attributes
    ----------
    theta : ndarray, shape (7,)
        Non-dimensional estimates in the order of :data:`~gyroctl.plant.PARAMETER_NAMES`.
    estimates : dict of str to float
        The same, keyed by parameter name.
    residuals : ndarray, shape (n, 2)
        Equation residual of the x and y rows at each sample of the window (the
        filtered target minus the fitted regressors); with exact data it is minus the
        filtered disturbance.
    residual_rms : float
        RMS of ``residuals`` over both axes.
    target_rms : float
        RMS of the filtered target, the scale against which ``residual_rms`` is read.
    condition_number : float
        2-norm condition number of the regressor of the seven parameters, columns
        scaled to unit norm (so it does not depend on the parameters' units) and, with
        ``fit_transient``, the nuisance columns projected out. A large value means
        some combination of parameters is poorly excited.
    rank : int
        Numerical rank of that regressor (7: a rank-deficient regression raises).
    filter_pole : float
        The pole ``a`` used.
    window : tuple of float
        The first and last sample times used.
    n_samples : int
        Number of samples in the window.
    """

    theta: np.ndarray
    estimates: dict[str, float]
    residuals: np.ndarray
    residual_rms: float
    target_rms: float
    condition_number: float
    rank: int
    filter_pole: float
    window: tuple[float, float]
    n_samples: int

    def relative_errors(
        self, truth: NondimensionalParameters | Mapping[str, float]
    ) -> dict[str, float | None]:
        """``|estimate - truth| / |truth|`` per parameter (None where the truth is 0).

        Parameters
        ----------
        truth : NondimensionalParameters or mapping of str to float
            The true plant (e.g. ``result.truth``).

        Returns
        -------
        dict of str to float or None
            Keyed by :data:`~gyroctl.plant.PARAMETER_NAMES`, like the
            ``relative_estimate_error`` of :meth:`SimulationResult.summary`.

        Examples
        --------
        >>> from gyroctl import load_scenario, simulate
        >>> sc = load_scenario("benchmark").with_overrides(
        ...     {"disturbance": {"matched_std": 0.0}, "uncertainty": {"enabled": False}})
        >>> result = simulate(sc, "adaptive", t_final=1.0)
        >>> err = identify_from_result(result).relative_errors(result.truth)
        >>> err["omega_z"] < 1e-3
        True
        """
        return _relative_errors(self.estimates, truth)

    def to_estimates(self, truth: NondimensionalParameters | Mapping[str, float]):
        """This estimate as a :class:`gyroctl.Estimates` at the window's end.

        Parameters
        ----------
        truth : NondimensionalParameters or mapping of str to float
            The true plant.

        Returns
        -------
        Estimates
            One time (the end of the fitted window), method ``"least-squares"``.
        """
        return Estimates(t=np.array([self.window[1]]),
                         values={k: np.array([v]) for k, v in self.estimates.items()},
                         truth=_truth_dict(truth), method="least-squares")


@dataclass(frozen=True, eq=False)
class RecursiveEstimate:
    """Recursive least-squares estimates over time (:func:`recursive_least_squares`).

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times of the window.
    theta : ndarray, shape (n, 7)
        The estimate after each sample, in the order of
        :data:`~gyroctl.plant.PARAMETER_NAMES`.
    estimates : dict of str to ndarray
        The same, keyed by parameter name (each of shape (n,)).
    forgetting : float
        The forgetting factor used (per sample).
    filter_pole : float
        The pole ``a`` used.
    """

    t: np.ndarray
    theta: np.ndarray
    estimates: dict[str, np.ndarray]
    forgetting: float
    filter_pole: float

    def final(self) -> dict[str, float]:
        """The estimates after the last sample, keyed by parameter name.

        Returns
        -------
        dict of str to float
            Non-dimensional final estimates.

        Examples
        --------
        >>> from gyroctl import load_scenario, simulate
        >>> sc = load_scenario("benchmark").with_overrides(
        ...     {"disturbance": {"matched_std": 0.0}, "uncertainty": {"enabled": False}})
        >>> r = simulate(sc, "adaptive", t_final=1.0)
        >>> rls = recursive_least_squares(r.t, r.X, r.u, window=(0.05, 1.0))
        >>> round(rls.final()["omega_z"], 3)
        0.1
        """
        return {k: float(v[-1]) for k, v in self.estimates.items()}

    def settling_time(
        self, truth: NondimensionalParameters | Mapping[str, float], rtol: float = 0.01
    ) -> dict[str, float | None]:
        """First time after which each estimate stays within ``rtol`` of the truth.

        Parameters
        ----------
        truth : NondimensionalParameters or mapping of str to float
            The true plant.
        rtol : float, default 0.01
            Relative band ``|estimate - truth| <= rtol |truth|``, ``> 0``.

        Returns
        -------
        dict of str to float or None
            Keyed by parameter name; None if the estimate is outside the band at the
            last sample (or the truth is 0).

        Raises
        ------
        ParameterError
            If ``rtol`` is not a finite number > 0.

        Examples
        --------
        >>> from gyroctl import load_scenario, simulate
        >>> sc = load_scenario("benchmark").with_overrides(
        ...     {"disturbance": {"matched_std": 0.0}, "uncertainty": {"enabled": False}})
        >>> r = simulate(sc, "adaptive", t_final=1.0)
        >>> rls = recursive_least_squares(r.t, r.X, r.u, window=(0.05, 1.0))
        >>> rls.settling_time(r.truth)["omega_z"] < 1.0
        True
        """
        rtol = _checks.positive("rtol", rtol)
        truth_d = _truth_dict(truth)
        return {name: relative_settling_time(self.t, self.estimates[name], truth_d[name], rtol)
                for name in PARAMETER_NAMES}

    def to_estimates(self, truth: NondimensionalParameters | Mapping[str, float]):
        """These estimates as a :class:`gyroctl.Estimates` (the type every estimator gives).

        Parameters
        ----------
        truth : NondimensionalParameters or mapping of str to float
            The true plant.

        Returns
        -------
        Estimates
        """
        return Estimates(t=self.t, values=dict(self.estimates), truth=_truth_dict(truth),
                         method="recursive-least-squares")


# --------------------------------------------------------------------------- filtering


def _foh_filter_matrices(a: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``Phi, G0, G1`` with ``z[k+1] = Phi z[k] + G0 w[k] + G1 w[k+1]`` (exact under FOH)."""
    F = np.array([[-a, 0.0], [a, -a]])
    g = np.array([a, 0.0])
    # Augmented state [z, w, w'] with w' constant over the step (first-order hold).
    M = np.zeros((4, 4))
    M[:2, :2] = F * dt
    M[:2, 2] = g * dt
    M[2, 3] = 1.0
    E = expm(M)
    Phi, Gam1, Gam2 = E[:2, :2], E[:2, 2], E[:2, 3]
    # w(t_k + tau dt) = w_k + tau (w_{k+1} - w_k): the slope term Gam2 multiplies the step.
    return Phi, Gam1 - Gam2, Gam2


def _filter(signals: np.ndarray, a: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``H[w]`` and ``s H[w]`` of each column of ``signals`` (n, m), filters at rest."""
    from scipy.signal import lfilter  # deferred: scipy.signal takes 0.3 s to import

    Phi, G0, G1 = _foh_filter_matrices(a, dt)
    n, m = signals.shape
    drive = G0[None, :, None] * signals[:-1, None, :] + G1[None, :, None] * signals[1:, None, :]
    # z[k + 1] = Phi z[k] + drive[k] from rest, Phi lower triangular: two first-order
    # recursions (z0 first, then z1 driven by it) run by lfilter, not a Python loop.
    z0, z1 = np.zeros((n, m)), np.zeros((n, m))
    z0[1:] = lfilter([1.0], [1.0, -Phi[0, 0]], drive[:, 0, :], axis=0)
    z1[1:] = lfilter([1.0], [1.0, -Phi[1, 1]], drive[:, 1, :] + Phi[1, 0] * z0[:-1], axis=0)
    return z1, a * (z0 - z1)


def filtered_regression(
    t: np.ndarray, X: np.ndarray, u: np.ndarray, filter_pole: float = DEFAULT_FILTER_POLE
) -> tuple[np.ndarray, np.ndarray]:
    """The filtered regressor and target of the two acceleration equations.

    The filters start at rest at ``t[0]``; the initial-condition term of the filtered
    acceleration is removed exactly (see the module notes). Data are not validated
    here (use :func:`least_squares_identify`).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Uniformly spaced sample times (non-dimensional).
    X : ndarray, shape (n, 4)
        Plant state ``[x, x', y, y']`` at ``t``.
    u : ndarray, shape (n, 2)
        Control input ``[ux, uy]`` at ``t``.
    filter_pole : float, default DEFAULT_FILTER_POLE
        Pole ``a`` of ``H(s) = a**2 / (s + a)**2``.

    Returns
    -------
    Phi : ndarray, shape (n, 2, 7)
        Regressor rows of the x and y equations at each sample, columns in the order
        of :data:`~gyroctl.plant.PARAMETER_NAMES`.
    y : ndarray, shape (n, 2)
        Targets ``H[ux] - H[x'']`` and ``H[uy] - H[y'']``; ``y = Phi theta`` (minus
        the filtered disturbance) for the true ``theta``.

    Examples
    --------
    >>> from gyroctl import load_scenario, simulate
    >>> sc = load_scenario("benchmark").with_overrides(
    ...     {"disturbance": {"matched_std": 0.0}, "uncertainty": {"enabled": False}})
    >>> r = simulate(sc, "adaptive", t_final=1.0)
    >>> Phi, y = filtered_regression(r.t[100:], r.X[100:], r.u[100:])
    >>> Phi.shape, y.shape
    ((1901, 2, 7), (1901, 2))
    >>> theta = np.array(list(r.truth.as_dict().values()))
    >>> bool(np.max(np.abs(Phi @ theta - y)) < 1e-4 * np.max(np.abs(y)))
    True
    """
    t = np.asarray(t, dtype=float)
    dt = (t[-1] - t[0]) / (len(t) - 1)
    a = float(filter_pole)
    signals = np.column_stack([X, u])
    Hw, sHw = _filter(signals, a, dt)
    fx, fxd, fy, fyd, fux, fuy = Hw.T
    # H[v'] = s H[v] - h(t - t0) v(t0): the velocity's initial condition, removed exactly.
    tau = t - t[0]
    h = a * a * tau * np.exp(-a * tau)
    fxdd = sHw[:, 1] - h * X[0, 1]
    fydd = sHw[:, 3] - h * X[0, 3]
    zero = np.zeros_like(fx)
    # Columns: dxx, dyy, dxy, wx2, wy2, wxy, omega_z.
    row_x = np.stack([fxd, zero, fyd, fx, zero, fy, -2.0 * fyd], axis=-1)
    row_y = np.stack([zero, fyd, fxd, zero, fy, fx, 2.0 * fxd], axis=-1)
    Phi = np.stack([row_x, row_y], axis=1)
    y = np.stack([fux - fxdd, fuy - fydd], axis=1)
    return Phi, y


def _stacked(t: np.ndarray, X: np.ndarray, u: np.ndarray, a: float, fit_transient: bool
             ) -> tuple[np.ndarray, np.ndarray]:
    """Regressor (n, 2, 7 or 11) and target (n, 2); with ``fit_transient``, four more
    columns: the free response ``exp(-a tau)``, ``a tau exp(-a tau)`` of each axis."""
    Phi, y = filtered_regression(t, X, u, a)
    if fit_transient:
        tau = t - t[0]
        e1 = np.exp(-a * tau)
        e2 = a * tau * e1
        zero = np.zeros_like(tau)
        extra = np.stack([np.stack([e1, e2, zero, zero], axis=-1),
                          np.stack([zero, zero, e1, e2], axis=-1)], axis=1)
        Phi = np.concatenate([Phi, extra], axis=2)
    return Phi, y


# --------------------------------------------------------------------------- validation


def _validate(t, X, u, filter_pole, window) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Checked arrays restricted to the window, and the pole."""
    a = _checks.positive("filter_pole", filter_pole)
    t = _array("t", t, 1)
    n = len(t)
    X = _array("X", X, 2)
    u = _array("u", u, 2)
    if X.shape != (n, 4):
        raise ParameterError("X", f"expected shape ({n}, 4) to match t, got {X.shape}")
    if u.shape != (n, 2):
        raise ParameterError("u", f"expected shape ({n}, 2) to match t, got {u.shape}")
    if n < MIN_SAMPLES:
        raise ParameterError("t", f"need at least {MIN_SAMPLES} samples, got {n}")
    steps = np.diff(t)
    dt = (t[-1] - t[0]) / (n - 1)
    if dt <= 0.0 or np.max(np.abs(steps - dt)) > _GRID_RTOL * dt:
        raise ParameterError(
            "t", "sample times must be uniformly spaced and increasing (the filters are "
            f"discretised for one step); steps range over [{steps.min():.6g}, {steps.max():.6g}]")
    if window is not None:
        try:
            start, end = (float(w) for w in window)
        except (TypeError, ValueError):
            raise ParameterError(
                "window", f"expected (start, end) times, got {window!r}") from None
        if not (np.isfinite(start) and np.isfinite(end)) or start >= end:
            raise ParameterError(
                "window", f"expected finite times with start < end, got {window!r}")
        tol = 1e-9 * max(1.0, abs(t[-1]))
        keep = (t >= start - tol) & (t <= end + tol)
        count = int(keep.sum())
        if count < MIN_SAMPLES:
            raise ParameterError(
                "window", f"({start:g}, {end:g}) holds {count} samples of the data "
                f"(t from {t[0]:g} to {t[-1]:g}); need at least {MIN_SAMPLES}")
        t, X, u = t[keep], X[keep], u[keep]
    return t, X, u, a


def _array(field: str, value: object, ndim: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(field, f"expected a numeric array, got {type(value).__name__}"
                             ) from None
    if arr.ndim != ndim:
        raise ParameterError(field, f"expected a {ndim}-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.argmax(~np.isfinite(arr).reshape(len(arr), -1).all(axis=1)))
        raise ParameterError(field, f"entries must be finite (first non-finite at sample {bad})")
    return arr


def _truth_dict(truth: NondimensionalParameters | Mapping[str, float]) -> dict[str, float]:
    if isinstance(truth, NondimensionalParameters):
        return truth.as_dict()
    try:
        return {k: float(truth[k]) for k in PARAMETER_NAMES}
    except (KeyError, TypeError, ValueError):
        raise ParameterError(
            "truth", f"expected NondimensionalParameters or a mapping with keys "
            f"{', '.join(PARAMETER_NAMES)}") from None


def _relative_errors(estimates: Mapping[str, float],
                     truth: NondimensionalParameters | Mapping[str, float]
                     ) -> dict[str, float | None]:
    ref = _truth_dict(truth)
    values = {k: np.array([float(estimates[k])]) for k in PARAMETER_NAMES}
    return Estimates(t=np.zeros(1), values=values, truth=ref).relative_errors()


# --------------------------------------------------------------------------- estimators


# Rows per block of _r_factor: each block's QR stays below OpenBLAS's threading threshold.
_QR_ROWS = 512


def _r_factor(A: np.ndarray) -> np.ndarray:
    """The triangular factor ``R`` of ``A = Q R`` (``A`` tall), by QR of row blocks.

    The R factors of blocks of rows, stacked, have the same ``R^T R = A^T A`` (TSQR), so
    the QR of the stack gives ``A``'s ``R`` (up to the signs of its rows) with the
    stability of QR, in small single-threaded LAPACK calls.
    """
    while A.shape[0] > _QR_ROWS:
        A = np.vstack([np.linalg.qr(A[i:i + _QR_ROWS], mode="r")
                       for i in range(0, A.shape[0], _QR_ROWS)])
    return np.linalg.qr(A, mode="r")


def least_squares_identify(
    t: np.ndarray,
    X: np.ndarray,
    u: np.ndarray,
    *,
    filter_pole: float = DEFAULT_FILTER_POLE,
    window: tuple[float, float] | None = None,
    fit_transient: bool = True,
) -> LeastSquaresEstimate:
    """Batch least-squares estimate of the plant parameters from sampled ``X`` and ``u``.

    Solves the stacked filtered regression of both axes with
    :func:`numpy.linalg.lstsq` after scaling its columns to unit norm.

    Parameters
    ----------
    t : array_like, shape (n,)
        Uniformly spaced, increasing sample times (non-dimensional).
    X : array_like, shape (n, 4)
        Plant state ``[x, x', y, y']`` at ``t``.
    u : array_like, shape (n, 2)
        Control input ``[ux, uy]`` at ``t`` (the disturbance is not needed).
    filter_pole : float, default DEFAULT_FILTER_POLE
        Pole ``a > 0`` of the filter ``a**2 / (s + a)**2`` (rad per time unit).
    window : (float, float), optional
        Use only the samples with ``start <= t <= end``; the filters start at rest at
        the first of them. Default: every sample.
    fit_transient : bool, default True
        Fit the filters' start-up transient (four nuisance coefficients, see the module
        notes) instead of leaving it in the equation error. With False, leave the first
        ``10 / filter_pole`` time units out of ``window`` yourself.

    Returns
    -------
    LeastSquaresEstimate
        Estimates keyed by :data:`~gyroctl.plant.PARAMETER_NAMES`, with the residual
        and the condition number of the regressor.

    Raises
    ------
    ParameterError
        Naming the argument: wrong shapes, non-finite data, a non-uniform grid,
        ``filter_pole <= 0``, a window with fewer than ``MIN_SAMPLES`` samples, or data
        that do not excite every parameter (rank-deficient regressor; ``"X"``).

    Examples
    --------
    >>> from gyroctl import load_scenario, simulate
    >>> sc = load_scenario("benchmark").with_overrides(
    ...     {"disturbance": {"matched_std": 0.0}, "uncertainty": {"enabled": False}})
    >>> r = simulate(sc, "adaptive", t_final=1.0)
    >>> est = least_squares_identify(r.t, r.X, r.u, window=(0.05, 1.0))
    >>> round(est.estimates["omega_z"], 3), round(est.estimates["wx2"], 2)
    (0.1, 355.31)
    >>> est.rank, est.condition_number < 100
    (7, True)
    """
    t, X, u, a = _validate(t, X, u, filter_pole, window)
    Phi3, y2 = _stacked(t, X, u, a, bool(fit_transient))
    width = Phi3.shape[2]
    Phi = Phi3.reshape(-1, width)
    scale = np.linalg.norm(Phi, axis=0)
    silent = scale == 0.0
    scale[silent] = 1.0
    # By the R factor of [Phi / scale, y] (R's last column holds Q^T y), not lstsq: the
    # same solution of a full-rank problem, without LAPACK's many threaded level-2 calls
    # on the tall matrix (20x slower under a loaded machine's BLAS threads).
    Ry = _r_factor(np.column_stack([Phi / scale, y2.reshape(-1)]))
    R = Ry[:width, :width]
    sv = np.linalg.svd(R, compute_uv=False)  # those of Phi / scale
    rank = int(np.sum(sv > sv[0] * max(Phi.shape) * np.finfo(float).eps))  # lstsq's rcond
    if rank < width:
        weak = [PARAMETER_NAMES[i] for i in np.flatnonzero(silent[:_N])]
        hint = f" (no signal at all for {', '.join(weak)})" if weak else ""
        raise ParameterError(
            "X", f"the filtered regressor has rank {rank} < {width}: the data in the window "
            f"do not excite every parameter{hint}; use a richer input or a longer window")
    coef = np.linalg.solve(R, Ry[:width, width]) / scale
    theta = coef[:_N]
    resid = y2 - Phi3 @ coef
    # Conditioning of the parameters alone: their scaled columns with the nuisance
    # columns projected out (the matrix whose inverse maps equation error to theta).
    # With Q R = [nuisance, parameters], the parameters' columns less their projection
    # on the nuisance ones are Q2 R22: their normalised singular values are R22's.
    Pp = Phi[:, :_N] / scale[:_N]
    R22 = _r_factor(np.column_stack([Phi[:, _N:], Pp]))[width - _N:, width - _N:]
    sv = np.linalg.svd(R22 / np.linalg.norm(R22, axis=0), compute_uv=False)
    return LeastSquaresEstimate(
        theta=theta,
        estimates=dict(zip(PARAMETER_NAMES, theta.tolist(), strict=True)),
        residuals=resid,
        residual_rms=float(np.sqrt(np.mean(resid**2))),
        target_rms=float(np.sqrt(np.mean(y2**2))),
        condition_number=float(sv[0] / sv[-1]),
        rank=int(np.sum(sv > sv[0] * len(sv) * np.finfo(float).eps)),
        filter_pole=a,
        window=(float(t[0]), float(t[-1])),
        n_samples=len(t),
    )


def recursive_least_squares(
    t: np.ndarray,
    X: np.ndarray,
    u: np.ndarray,
    *,
    filter_pole: float = DEFAULT_FILTER_POLE,
    window: tuple[float, float] | None = None,
    fit_transient: bool = True,
    forgetting: float = 1.0,
    theta0: np.ndarray | Mapping[str, float] | None = None,
    prior_weight: float = 1e-12,
) -> RecursiveEstimate:
    """Recursive least squares on the regression of :func:`least_squares_identify`.

    At each sample the two rows (x and y equations) update the estimate and its
    covariance ``P`` (block update, optional exponential forgetting). The columns are
    scaled by their RMS over the window first, so that the prior is equally weak on
    every parameter whatever its magnitude (``wx2`` may be 10**4, ``omega_z``
    10**-3). This scaling is the only thing taken from the whole window: the
    estimate at ``t_k`` uses the samples up to ``t_k`` only.

    With ``forgetting = 1`` the estimate after sample ``k`` is exactly the minimiser of
    ``sum_i |y_i - Phi_i theta|**2 + prior_weight * N * |D (theta - theta0)|**2`` over
    the rows up to ``k`` (``D`` the column RMS, ``N`` the number of rows in the
    window): the batch estimate of the data so far, pulled towards ``theta0`` by a
    prior worth ``prior_weight`` of the whole window's excitation. At the last sample
    it therefore equals :func:`least_squares_identify` up to that prior.

    Parameters
    ----------
    t : array_like, shape (n,)
        Uniformly spaced, increasing sample times.
    X : array_like, shape (n, 4)
        Plant state at ``t``.
    u : array_like, shape (n, 2)
        Control input at ``t``.
    filter_pole : float, default DEFAULT_FILTER_POLE
        Pole ``a > 0`` of the regressor filter.
    window : (float, float), optional
        Samples to use, as in :func:`least_squares_identify`.
    fit_transient : bool, default True
        As in :func:`least_squares_identify` (the nuisance coefficients start at 0).
    forgetting : float, default 1.0
        Per-sample forgetting factor ``lambda`` in ``(0, 1]``; the memory is about
        ``dt / (1 - lambda)`` time units.
    theta0 : array_like of shape (7,) or mapping of str to float, optional
        Initial estimate (e.g. the controller's nominal plant); default zeros.
    prior_weight : float, default 1e-12
        Weight ``> 0`` of the prior, relative to the whole window's excitation.

    Returns
    -------
    RecursiveEstimate
        The estimate after every sample.

    Raises
    ------
    ParameterError
        As :func:`least_squares_identify` (except that a rank-deficient regressor
        is not detected: the estimate then stays near ``theta0`` in the unexcited
        directions), and for ``forgetting`` outside ``(0, 1]``, a bad ``theta0`` or
        ``prior_weight <= 0``.

    Examples
    --------
    >>> from gyroctl import load_scenario, simulate
    >>> sc = load_scenario("benchmark").with_overrides(
    ...     {"disturbance": {"matched_std": 0.0}, "uncertainty": {"enabled": False}})
    >>> r = simulate(sc, "adaptive", t_final=1.0)
    >>> rls = recursive_least_squares(r.t, r.X, r.u, window=(0.05, 1.0), forgetting=0.9999)
    >>> rls.theta.shape
    (1901, 7)
    >>> round(rls.final()["wy2"], 2)
    532.89
    """
    t, X, u, a = _validate(t, X, u, filter_pole, window)
    lam = _checks.positive("forgetting", forgetting)
    if lam > 1.0:
        raise ParameterError("forgetting", f"must be in (0, 1], got {lam!r}")
    delta = _checks.positive("prior_weight", prior_weight)
    th0 = _theta0(theta0)
    Phi3, y2 = _stacked(t, X, u, a, bool(fit_transient))
    width = Phi3.shape[2]
    rows = 2 * len(t)
    scale = np.sqrt(np.sum(Phi3**2, axis=(0, 1)) / rows)
    scale[scale == 0.0] = 1.0
    Phi_s = Phi3 / scale
    theta = np.concatenate([th0, np.zeros(width - _N)]) * scale
    P = np.eye(width) / (delta * rows)
    out = np.empty((len(t), _N))
    eye2 = np.eye(2)
    for k in range(len(t)):
        H = Phi_s[k]
        PH = P @ H.T
        gain = np.linalg.solve(lam * eye2 + H @ PH, PH.T).T
        theta = theta + gain @ (y2[k] - H @ theta)
        P = (P - gain @ PH.T) / lam
        P = 0.5 * (P + P.T)  # keeps P symmetric against round-off
        out[k] = theta[:_N] / scale[:_N]
    return RecursiveEstimate(
        t=t, theta=out, estimates={k: out[:, i] for i, k in enumerate(PARAMETER_NAMES)},
        forgetting=lam, filter_pole=a)


def _theta0(theta0: np.ndarray | Mapping[str, float] | None) -> np.ndarray:
    if theta0 is None:
        return np.zeros(_N)
    if isinstance(theta0, NondimensionalParameters):
        theta0 = theta0.as_dict()
    if isinstance(theta0, Mapping):
        missing = [k for k in PARAMETER_NAMES if k not in theta0]
        if missing:
            raise ParameterError("theta0", f"missing {', '.join(missing)}")
        return np.array([_checks.finite(f"theta0.{k}", theta0[k]) for k in PARAMETER_NAMES])
    return np.array(_checks.matrix("theta0", theta0, (_N,)))


def identify_from_result(
    result: SimulationResult,
    *,
    skip: float | None = None,
    filter_pole: float = DEFAULT_FILTER_POLE,
    window: tuple[float, float] | None = None,
    fit_transient: bool = True,
) -> LeastSquaresEstimate:
    """:func:`least_squares_identify` on the closed-loop data of a simulation.

    Parameters
    ----------
    result : SimulationResult
        A simulation; only its ``t``, ``X`` and ``u`` are used.
    skip : float, optional
        Time left out at the start, where the closed loop's fastest modes (~ -6000
        with the presets' gains) are not resolved by the output grid, so the samples
        are not linear between grid points. Default ``min(0.05 * t[-1], 0.5)``.
        Ignored if ``window`` is given.
    filter_pole : float, default DEFAULT_FILTER_POLE
        Passed on to :func:`least_squares_identify`.
    window : (float, float), optional
        Passed on; overrides ``skip``.
    fit_transient : bool, default True
        Passed on.

    Returns
    -------
    LeastSquaresEstimate
        Compare with ``result.truth`` and ``result.final_estimates()``.

    Raises
    ------
    ParameterError
        If ``result`` has no ``t``, ``X`` and ``u``, ``skip < 0``, or as
        :func:`least_squares_identify`.

    Examples
    --------
    >>> from gyroctl import load_scenario, simulate
    >>> sc = load_scenario("benchmark").with_overrides(
    ...     {"disturbance": {"matched_std": 0.0}, "uncertainty": {"enabled": False}})
    >>> est = identify_from_result(simulate(sc, "adaptive", t_final=1.0))
    >>> round(est.estimates["omega_z"], 4)
    0.1
    """
    try:
        t, X, u = result.t, result.X, result.u
    except AttributeError:
        raise ParameterError(
            "result", f"expected a SimulationResult, got {type(result).__name__}") from None
    if window is None:
        t_arr = _array("t", t, 1)
        if t_arr.size:
            span = float(t_arr[-1] - t_arr[0])
            skip = min(0.05 * span, 0.5) if skip is None else _checks.nonnegative("skip", skip)
            window = (float(t_arr[0]) + skip, float(t_arr[-1]))
    return least_squares_identify(t, X, u, filter_pole=filter_pole, window=window,
                                  fit_transient=fit_transient)

"""Gain design and the paper's design conditions.

The adaptive controller (Section 3) needs ``Am + B Kf`` Hurwitz, ``Q = Q^T > 0`` and
``P = P^T > 0`` from the Lyapunov equation ``P Acl + Acl^T P = -Q``, and ``M > 0``.
The sliding-mode controller (Section 4) needs ``Am + B Ke`` Hurwitz, ``lambda B``
nonsingular, ``M > 0`` and, for Theorem 2, the switching gain bound
``rho >= ||lambda B|| alpha_m + ||lambda|| alpha_u + eta``.

What the user specifies (:class:`AdaptiveSettings`, :class:`SlidingSettings`) is kept
apart from what is computed from it (:class:`AdaptiveDesign`, :class:`SlidingDesign`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np

from . import _checks
from .errors import DesignError, ParameterError

__all__ = [
    "AdaptiveSettings",
    "SlidingSettings",
    "AdaptiveDesign",
    "SlidingDesign",
    "place_gain",
    "solve_lyapunov",
    "is_hurwitz",
    "rho_bound",
    "design_adaptive_gains",
    "design_sliding_gains",
]

# A backward-stable Lyapunov solver leaves a residual of a few n * eps relative to
# ||P|| ||Acl|| + ||Q||; 1e-10 leaves five orders of magnitude of margin above that.
LYAPUNOV_RTOL = 1e-10


def _poles(fieldname: str, poles) -> tuple[complex, ...]:
    """Validate requested closed-loop poles: 4 values, complex ones in conjugate pairs."""
    if isinstance(poles, (str, bytes, dict)) or not hasattr(poles, "__iter__"):
        raise ParameterError(fieldname, f"expected 4 poles, got {_checks.show(poles)}")
    out = []
    for i, p in enumerate(poles):
        if isinstance(p, complex):
            out.append(p)
            continue
        if isinstance(p, (list, tuple, np.ndarray)):
            if len(p) != 2:
                raise ParameterError(
                    f"{fieldname}[{i}]", f"a complex pole is [real, imag], got {list(p)!r}"
                )
            re = _checks.finite(f"{fieldname}[{i}]", p[0])
            im = _checks.finite(f"{fieldname}[{i}]", p[1])
            out.append(complex(re, im))
        else:
            out.append(complex(_checks.finite(f"{fieldname}[{i}]", p), 0.0))
    if len(out) != 4:
        raise ParameterError(fieldname, f"expected 4 poles, got {len(out)}")
    remaining = list(out)
    while remaining:
        p = remaining.pop(0)
        if p.imag != 0.0:
            match = [q for q in remaining if abs(q - p.conjugate()) <= 1e-12 * max(abs(p), 1)]
            if not match:
                raise ParameterError(
                    fieldname, f"complex pole {p} has no conjugate; poles must come in pairs"
                )
            remaining.remove(match[0])
    return tuple(out)


@dataclass(frozen=True)
class AdaptiveSettings:
    """What the user specifies for the adaptive controller (eqs 12, 16).

    Parameters
    ----------
    Kf : array_like, shape (2, 4), optional
        Feedback gain of ``u = K^T X + Kf e``. Exactly one of ``Kf`` and ``poles``.
    poles : sequence, optional
        Four requested eigenvalues of ``Am + B Kf`` (numbers, complex numbers or
        ``[real, imag]`` pairs, complex ones in conjugate pairs); ``Kf`` is then placed.
    Q : float or array_like
        ``Q = Q^T > 0`` of the Lyapunov equation: a scalar (times I), 4 diagonal
        entries or a 4x4 matrix. Default 1.
    M : float or array_like
        Adaptation gain ``M = M^T >= 0`` (scalar, 2 diagonal entries or 2x2).
        ``M = 0`` switches adaptation off (and fails the design check ``M > 0``).
    sigma : float
        Leakage ``sigma >= 0`` of the sigma-modification (a robust variant beyond
        the paper): ``K^T' = -M (B^T P e X^T + sigma (K^T - K^T(0)))``, pulling the
        estimate towards its initial value ``K(0)`` (the nominal plant's ``K*``
        scaled by ``k0_scale``) so that a disturbance cannot make it drift without
        bound, at the price of a bias of order ``sigma``. Default 0: the paper's law.

    Raises
    ------
    ParameterError
        Naming the offending field.
    """

    Kf: np.ndarray | None = None
    poles: tuple[complex, ...] | None = None
    Q: np.ndarray = field(default_factory=lambda: np.eye(4))
    M: np.ndarray = field(default_factory=lambda: 20.0 * np.eye(2))
    sigma: float = 0.0
    section = "adaptive"
    gain_name = "Kf"

    def __post_init__(self) -> None:
        _gain_or_poles(self)
        Q = _checks.square_gain(f"{self.section}.Q", self.Q, 4)
        _checks.symmetric_psd(f"{self.section}.Q", Q, strict=True)
        object.__setattr__(self, "Q", Q)
        M = _checks.square_gain(f"{self.section}.M", self.M, 2)
        _checks.symmetric_psd(f"{self.section}.M", M, strict=False)
        object.__setattr__(self, "M", M)
        object.__setattr__(self, "sigma", _checks.nonnegative(f"{self.section}.sigma",
                                                              self.sigma))


def _gain_or_poles(settings) -> None:
    sec, gname = settings.section, settings.gain_name
    gain, poles = getattr(settings, gname), settings.poles
    if gain is not None and poles is not None:
        raise ParameterError(f"{sec}.{gname}", f"give either {gname} or poles, not both")
    if gain is None and poles is None:
        raise ParameterError(f"{sec}.{gname}", f"give either {gname} (2x4) or poles (4 values)")
    if gain is not None:
        object.__setattr__(settings, gname, _checks.matrix(f"{sec}.{gname}", gain, (2, 4)))
    else:
        object.__setattr__(settings, "poles", _poles(f"{sec}.poles", poles))


@dataclass(frozen=True)
class SlidingSettings:
    """What the user specifies for the adaptive sliding-mode controller (eqs 21-33).

    Parameters
    ----------
    Ke : array_like, shape (2, 4), optional
        Gain of ``u = K^T X + Ke e - (lambda B)^-1 rho s / (||s|| + epsilon)``.
        Exactly one of ``Ke`` and ``poles``.
    poles : sequence, optional
        Four requested eigenvalues of ``Am + B Ke``.
    lambda_ : array_like, shape (2, 4)
        Sliding-surface gain ``lambda`` of eq (21) (``lambda`` in a config file).
    rho : float or array_like
        Switching gain: scalar, 2 diagonal entries or 2x2, symmetric ``>= 0``.
    epsilon : float
        Boundary layer of eq (33), ``>= 0``; ``0`` gives the discontinuous law (24).
    M : float or array_like
        Adaptation gain ``M = M^T >= 0``.
    eta : float
        Margin ``eta > 0`` of Theorem 2's bound on ``rho``.
    sigma : float
        Leakage ``sigma >= 0`` of the sigma-modification of eq (29), beyond the
        paper: ``K^T' = -M (B^T lambda^T s X^T + sigma (K^T - K^T(0)))``. Default 0.

    Raises
    ------
    ParameterError
        Naming the offending field.
    """

    Ke: np.ndarray | None = None
    poles: tuple[complex, ...] | None = None
    lambda_: np.ndarray = field(
        default_factory=lambda: np.array([[0.0, 10.0, 0.0, 0.0], [0.0, 0.0, 0.0, 10.0]])
    )
    rho: np.ndarray = field(default_factory=lambda: 1e4 * np.eye(2))
    epsilon: float = 0.01
    M: np.ndarray = field(default_factory=lambda: 20.0 * np.eye(2))
    eta: float = 1.0
    sigma: float = 0.0
    section = "sliding"
    gain_name = "Ke"

    def __post_init__(self) -> None:
        sec = self.section
        _gain_or_poles(self)
        object.__setattr__(self, "lambda_", _checks.matrix(f"{sec}.lambda", self.lambda_, (2, 4)))
        rho = _checks.square_gain(f"{sec}.rho", self.rho, 2)
        _checks.symmetric_psd(f"{sec}.rho", rho, strict=False)
        object.__setattr__(self, "rho", rho)
        object.__setattr__(self, "epsilon", _checks.nonnegative(f"{sec}.epsilon", self.epsilon))
        M = _checks.square_gain(f"{sec}.M", self.M, 2)
        _checks.symmetric_psd(f"{sec}.M", M, strict=False)
        object.__setattr__(self, "M", M)
        object.__setattr__(self, "eta", _checks.positive(f"{sec}.eta", self.eta))
        object.__setattr__(self, "sigma", _checks.nonnegative(f"{sec}.sigma", self.sigma))


def place_gain(Am: np.ndarray, B: np.ndarray, poles, *, fieldname: str = "poles") -> np.ndarray:
    """The gain ``G`` (2x4) with ``eig(Am + B G) = poles``, by ``control.place``.

    ``control.place`` returns ``K`` with ``eig(A - B K) = poles``; ``G = -K``.

    Parameters
    ----------
    Am : array_like, shape (4, 4)
        Reference-model matrix of eq (6).
    B : array_like, shape (4, 2)
        Input matrix of eq (5).
    poles : sequence
        Four requested eigenvalues of ``Am + B G``: numbers, complex numbers or
        ``[real, imag]`` pairs, complex ones in conjugate pairs.
    fieldname : str, optional
        Name of the setting the poles came from, used in error messages (for
        example ``"adaptive.poles"``).

    Returns
    -------
    ndarray, shape (2, 4)
        The gain ``G``.

    Raises
    ------
    ParameterError
        If the poles are malformed or cannot be placed (e.g. a pole repeated more
        often than ``rank(B) = 2``).

    Examples
    --------
    >>> from gyroctl import ReferenceModel
    >>> Am = ReferenceModel(1.0, 6.71, 1.2, 5.11).Am
    >>> B = np.array([[0, 0], [1, 0], [0, 0], [0, 1.0]])
    >>> G = place_gain(Am, B, [-1, -2, [-3, 1], [-3, -1]])
    >>> np.sort_complex(np.linalg.eigvals(Am + B @ G)).round(8)
    array([-3.-1.j, -3.+1.j, -2.+0.j, -1.+0.j])
    """
    p = _poles(fieldname, poles)
    Am = _checks.array("Am", Am, shape=(4, 4), finite_entries=True)
    B = _checks.array("B", B, shape=(4, 2), finite_entries=True)
    try:
        K = control.place(Am, B, np.array(p))
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ParameterError(fieldname, f"cannot place poles {list(p)}: {exc}") from None
    G = -np.asarray(K, dtype=float)
    # control.place can return a gain that does not place the poles (ill-conditioned
    # requests); a silent misplacement would only show later as a failed check.
    placed = np.all(np.isfinite(G))
    if placed:
        achieved = list(np.linalg.eigvals(np.asarray(Am, float) + np.asarray(B, float) @ G))
        scale = max(1.0, max(abs(q) for q in p))
        for q in p:  # each requested pole matched to the nearest achieved one
            j = int(np.argmin([abs(a - q) for a in achieved]))
            placed = placed and abs(achieved.pop(j) - q) <= 1e-6 * scale
    if not placed:
        raise ParameterError(fieldname, f"cannot place poles {list(p)}: the placement is "
                             "numerically inaccurate (choose poles of moderate size, not "
                             "repeated more often than rank(B) = 2)")
    return G


def is_hurwitz(eigenvalues: np.ndarray) -> bool:
    """True when every eigenvalue has a strictly negative real part.

    Parameters
    ----------
    eigenvalues : array_like
        Eigenvalues, real or complex.

    Returns
    -------
    bool
        Whether all real parts are ``< 0``.

    Examples
    --------
    >>> is_hurwitz([-1.0, -2 + 3j, -2 - 3j]), is_hurwitz([-1.0, 0.0])
    (True, False)
    """
    eigenvalues = _checks.array("eigenvalues", eigenvalues, dtype=complex)
    return bool(np.all(np.real(eigenvalues) < 0.0))


def solve_lyapunov(Acl: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, float]:
    """``P`` with ``P Acl + Acl^T P + Q = 0`` (``control.lyap``) and its relative residual.

    Parameters
    ----------
    Acl : array_like, shape (n, n)
        Closed-loop matrix, ``Am + B Kf`` for the adaptive controller.
    Q : array_like, shape (n, n)
        Right-hand side ``Q = Q^T > 0``.

    Returns
    -------
    P : ndarray, shape (4, 4)
        Symmetrised solution.
    residual : float
        ``||P Acl + Acl^T P + Q|| / (2 ||P|| ||Acl|| + ||Q||)`` (Frobenius norms).

    Raises
    ------
    DesignError
        If the equation has no unique solution (``Acl`` and ``-Acl`` share an
        eigenvalue).

    Examples
    --------
    >>> P, res = solve_lyapunov(np.array([[-1.0, 0.0], [0.0, -2.0]]), np.eye(2))
    >>> P.round(6), res < 1e-12
    (array([[0.5 , 0.  ],
           [0.  , 0.25]]), True)
    """
    Acl = _checks.array("Acl", Acl, ndim=2, finite_entries=True)
    Q = _checks.array("Q", Q, shape=Acl.shape, finite_entries=True)
    if Acl.shape[0] != Acl.shape[1]:
        raise ParameterError("Acl", f"expected a square matrix, got shape {Acl.shape}")
    # The equation is singular when two eigenvalues of Acl sum to zero; scipy would only
    # warn and return a meaningless P, so refuse at a round-off-relative margin.
    eig = np.linalg.eigvals(Acl)
    gap = float(np.min(np.abs(eig[:, None] + eig[None, :])))
    if gap <= LYAPUNOV_RTOL * max(float(np.linalg.norm(Acl)), 1.0):
        raise DesignError(
            "Lyapunov equation P Acl + Acl^T P = -Q has no unique solution: two eigenvalues "
            f"of Acl sum to {gap:.3g} (about zero)"
        )
    try:
        # control.lyap(A, Q) solves A X + X A^T + Q = 0; here A = Acl^T.
        P = np.asarray(control.lyap(Acl.T, Q), dtype=float)
    except (ValueError, np.linalg.LinAlgError, control.ControlArgument) as exc:
        raise DesignError(
            f"Lyapunov equation P Acl + Acl^T P = -Q has no solution: {exc}"
        ) from None
    P = 0.5 * (P + P.T)
    r = P @ Acl + Acl.T @ P + Q
    denom = 2.0 * np.linalg.norm(P) * np.linalg.norm(Acl) + np.linalg.norm(Q)
    return P, float(np.linalg.norm(r) / denom)


def rho_bound(lambda_B: np.ndarray, lam: np.ndarray, alpha_m: float, alpha_u: float,
              eta: float) -> float:
    """Theorem 2's lower bound ``||lambda B|| alpha_m + ||lambda|| alpha_u + eta`` (2-norms).

    Parameters
    ----------
    lambda_B : array_like, shape (2, 2)
        ``lambda B``.
    lam : array_like, shape (2, 4)
        The sliding-surface gain ``lambda`` of eq (21).
    alpha_m : float
        Bound on the matched disturbance, ``||fm(t)|| <= alpha_m``.
    alpha_u : float
        Bound on the unmatched disturbance, ``||fu(t)|| <= alpha_u``.
    eta : float
        Margin ``eta > 0``.

    Returns
    -------
    float
        The smallest ``rho`` for which the proof of Theorem 2 holds.

    Examples
    --------
    >>> lam = np.array([[0, 10.0, 0, 0], [0, 0, 0, 10.0]])
    >>> rho_bound(10.0 * np.eye(2), lam, alpha_m=2.0, alpha_u=0.0, eta=1.0)
    21.0
    """
    lambda_B = _checks.array("lambda_B", lambda_B, shape=(2, 2), finite_entries=True)
    lam = _checks.array("lambda", lam, shape=(2, 4), finite_entries=True)
    alpha_m = _checks.nonnegative("alpha_m", alpha_m)
    alpha_u = _checks.nonnegative("alpha_u", alpha_u)
    eta = _checks.finite("eta", eta)
    return float(
        np.linalg.norm(lambda_B, 2) * alpha_m + np.linalg.norm(lam, 2) * alpha_u + eta
    )


@dataclass(frozen=True)
class AdaptiveDesign:
    """The computed adaptive design: the settings plus everything derived from them.

    Attributes
    ----------
    Kf, Q, M : ndarray
        Gains actually used (``Kf`` placed if poles were requested).
    Acl : ndarray
        ``Am + B Kf``.
    eigenvalues : ndarray
        Eigenvalues of ``Acl``.
    P : ndarray or None
        Solution of the Lyapunov equation (None if it has none).
    P_eigenvalues : ndarray or None
    lyapunov_residual : float
        Relative residual (see :func:`solve_lyapunov`); nan without P.
    lyapunov_error : str or None
        Why the Lyapunov equation has no solution (None when it has one).
    """

    Kf: np.ndarray
    Q: np.ndarray
    M: np.ndarray
    Acl: np.ndarray
    eigenvalues: np.ndarray
    P: np.ndarray | None
    P_eigenvalues: np.ndarray | None
    lyapunov_residual: float
    lyapunov_error: str | None = None

    @property
    def hurwitz(self) -> bool:
        return is_hurwitz(self.eigenvalues)

    @property
    def P_positive_definite(self) -> bool:
        return self.P is not None and bool(self.P_eigenvalues.min() > 0.0)


@dataclass(frozen=True)
class SlidingDesign:
    """The computed sliding-mode design.

    Attributes
    ----------
    Ke, lambda_, rho, M : ndarray
    epsilon, eta : float
    Acl : ndarray
        ``Am + B Ke``.
    eigenvalues : ndarray
    lambda_B : ndarray
        ``lambda B`` (2x2).
    lambda_B_condition : float
        2-norm condition number of ``lambda B`` (inf if singular).
    lambda_B_inv : ndarray or None
        Its inverse, None if singular.
    """

    Ke: np.ndarray
    lambda_: np.ndarray
    rho: np.ndarray
    epsilon: float
    M: np.ndarray
    eta: float
    Acl: np.ndarray
    eigenvalues: np.ndarray
    lambda_B: np.ndarray
    lambda_B_condition: float
    lambda_B_inv: np.ndarray | None

    @property
    def hurwitz(self) -> bool:
        return is_hurwitz(self.eigenvalues)

    @property
    def rho_min(self) -> float:
        """Smallest eigenvalue of ``rho``: the gain guaranteed in every direction of s."""
        return float(np.linalg.eigvalsh(self.rho).min())

    def switching_matrix(self) -> np.ndarray:
        """``(lambda B)^-1 rho``, the matrix of the switching term.

        Raises
        ------
        DesignError
            If ``lambda B`` is singular.
        """
        if self.lambda_B_inv is None:
            raise DesignError(
                f"sliding.lambda: lambda B is singular (condition number "
                f"{self.lambda_B_condition:.3g}); the sliding controller needs it invertible"
            )
        return self.lambda_B_inv @ self.rho


# lambda B counts as singular when its condition number exceeds 1 / (100 eps).
_SINGULAR_CONDITION = 1.0 / (100.0 * np.finfo(float).eps)


def design_adaptive_gains(Am: np.ndarray, B: np.ndarray,
                          settings: AdaptiveSettings) -> AdaptiveDesign:
    """Compute ``Kf`` (given or placed), ``Acl``, its eigenvalues and ``P``.

    Parameters
    ----------
    Am : array_like, shape (4, 4)
        Reference-model matrix of eq (6).
    B : array_like, shape (4, 2)
        Input matrix of eq (5).
    settings : AdaptiveSettings
        What the user specified.

    Returns
    -------
    AdaptiveDesign
        The gains and everything computed from them. A Lyapunov equation without a
        solution is recorded (``P = None``, ``lyapunov_error``), not raised.

    Raises
    ------
    ParameterError
        If requested poles cannot be placed.

    Examples
    --------
    >>> from gyroctl import ReferenceModel
    >>> Am = ReferenceModel(1.0, 6.71, 1.2, 5.11).Am
    >>> B = np.array([[0, 0], [1, 0], [0, 0], [0, 1.0]])
    >>> d = design_adaptive_gains(Am, B, AdaptiveSettings(poles=[-1, -2, -3, -4]))
    >>> d.hurwitz, d.P_positive_definite, d.lyapunov_residual < 1e-12
    (True, True, True)
    """
    s = settings
    Kf = s.Kf if s.Kf is not None else place_gain(Am, B, s.poles, fieldname="adaptive.poles")
    Acl = Am + B @ Kf
    eig = np.linalg.eigvals(Acl)
    try:
        P, res = solve_lyapunov(Acl, s.Q)
        Peig = np.linalg.eigvalsh(P)
        err = None
    except DesignError as exc:
        P, res, Peig, err = None, float("nan"), None, str(exc)
    return AdaptiveDesign(Kf=Kf, Q=s.Q, M=s.M, Acl=Acl, eigenvalues=eig, P=P,
                          P_eigenvalues=Peig, lyapunov_residual=res, lyapunov_error=err)


def design_sliding_gains(Am: np.ndarray, B: np.ndarray,
                         settings: SlidingSettings) -> SlidingDesign:
    """Compute ``Ke`` (given or placed), ``Acl``, its eigenvalues and ``lambda B``.

    Parameters
    ----------
    Am : array_like, shape (4, 4)
        Reference-model matrix of eq (6).
    B : array_like, shape (4, 2)
        Input matrix of eq (5).
    settings : SlidingSettings
        What the user specified.

    Returns
    -------
    SlidingDesign
        The gains and everything computed from them. A singular ``lambda B`` is
        recorded (``lambda_B_inv = None``), not raised.

    Raises
    ------
    ParameterError
        If requested poles cannot be placed.

    Examples
    --------
    >>> from gyroctl import ReferenceModel
    >>> Am = ReferenceModel(1.0, 6.71, 1.2, 5.11).Am
    >>> B = np.array([[0, 0], [1, 0], [0, 0], [0, 1.0]])
    >>> d = design_sliding_gains(Am, B, SlidingSettings(poles=[-1, -2, -3, -4]))
    >>> d.lambda_B, d.lambda_B_condition
    (array([[10.,  0.],
           [ 0., 10.]]), 1.0)
    """
    s = settings
    Ke = s.Ke if s.Ke is not None else place_gain(Am, B, s.poles, fieldname="sliding.poles")
    Acl = Am + B @ Ke
    lam_B = s.lambda_ @ B
    cond = float(np.linalg.cond(lam_B, 2))
    inv = np.linalg.inv(lam_B) if np.isfinite(cond) and cond < _SINGULAR_CONDITION else None
    if inv is None:
        cond = float("inf") if not np.isfinite(cond) else cond
    return SlidingDesign(Ke=Ke, lambda_=s.lambda_, rho=s.rho, epsilon=s.epsilon, M=s.M,
                         eta=s.eta, Acl=Acl, eigenvalues=np.linalg.eigvals(Acl),
                         lambda_B=lam_B, lambda_B_condition=cond, lambda_B_inv=inv)

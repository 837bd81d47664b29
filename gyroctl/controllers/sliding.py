"""The adaptive sliding-mode controller of Section 4 (eqs 21, 24, 29 and 33).

.. math::

    s &= \\lambda e - z, \\qquad \\dot z = \\lambda (A_m + B K_e) e, \\quad z(0) = 0 \\\\
    u &= K^T X + K_e e - (\\lambda B)^{-1} \\rho \\frac{s}{\\lVert s\\rVert + \\varepsilon},
    \\qquad \\dot K^T = -M B^T \\lambda^T s X^T

With ``epsilon = 0`` the discontinuous law (24) is used, with ``s / ||s|| = 0`` at
``s = 0``. It needs ``Am + B Ke`` Hurwitz, ``lambda B`` nonsingular, ``M > 0`` and,
for Theorem 2, the switching gain bound
``rho >= ||lambda B|| alpha_m + ||lambda|| alpha_u + eta``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import _checks
from ..blocks import Block
from ..check import Check
from ..design import SINGULAR_CONDITION, gain_or_poles, is_hurwitz, place_gain, rho_bound
from ..errors import DesignError, ParameterError
from ..plant import INPUT_NAMES, STATE_NAMES
from ..reference import ReferenceModel
from ..systems import REFERENCE_NAMES
from .base import Controller, DesignContext, SectionKey, gain_lyapunov_term
from .checks import describe_matrix, eigenvalue_text, hurwitz_check, m_check
from .gainlaw import (
    ESTIMATE_NAMES,
    GAIN_STATE_NAMES,
    control_gain_jacobian,
    estimate_matrix,
    estimate_vector,
    gain_law_jacobian,
    leakage,
)

__all__ = ["INTEGRAL_STATE_NAMES", "SURFACE_NAMES", "SlidingSettings", "SlidingDesign",
           "SlidingController", "design_sliding_gains", "sliding_block",
           "switching_direction", "switching_direction_jacobian"]

#: Names of the integral term ``z`` of the surface.
INTEGRAL_STATE_NAMES = ("z1", "z2")
#: Names of the sliding-surface outputs.
SURFACE_NAMES = ("s1", "s2")
#: Horizons beyond this many boundary-layer time constants ``epsilon / rho`` get a
#: warning before the run. Measured (issue 14): fei2012's sliding loop, ``t_final rho /
#: epsilon = 2e7``, runs in 2.6 s; ``epsilon = 1e-6`` (5e9 over t = 0.5) took 52 s.
LONG_BOUNDARY_LAYER = 1e9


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
        gain_or_poles(self)
        object.__setattr__(self, "lambda_", _checks.matrix(f"{sec}.lambda", self.lambda_, (2, 4)))
        rho = _checks.square_gain(f"{sec}.rho", self.rho, 2)
        _checks.symmetric_psd(f"{sec}.rho", rho, strict=False)
        object.__setattr__(self, "rho", rho)
        object.__setattr__(self, "epsilon", _checks.nonnegative(f"{sec}.epsilon", self.epsilon))
        M = _checks.square_gain(f"{sec}.M", self.M, 2)
        _checks.symmetric_psd(f"{sec}.M", M, strict=False)
        object.__setattr__(self, "M", M)
        object.__setattr__(self, "eta", _checks.positive(f"{sec}.eta", self.eta))
        rho_max = float(np.max(np.abs(rho)))
        if 0.0 < self.epsilon < 1e-9 * rho_max:
            raise ParameterError(f"{sec}.epsilon", f"{self.epsilon:g} is below 1e-9 rho = "
                                 f"{1e-9 * rho_max:g}: a boundary layer that thin cannot be "
                                 "resolved by the solver (the law is then discontinuous in "
                                 "effect); widen it")
        object.__setattr__(self, "sigma", _checks.nonnegative(f"{sec}.sigma", self.sigma))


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
    inv = np.linalg.inv(lam_B) if np.isfinite(cond) and cond < SINGULAR_CONDITION else None
    if inv is None:
        cond = float("inf") if not np.isfinite(cond) else cond
    return SlidingDesign(Ke=Ke, lambda_=s.lambda_, rho=s.rho, epsilon=s.epsilon, M=s.M,
                         eta=s.eta, Acl=Acl, eigenvalues=np.linalg.eigvals(Acl),
                         lambda_B=lam_B, lambda_B_condition=cond, lambda_B_inv=inv)


def switching_direction(s: np.ndarray, epsilon: float) -> np.ndarray:
    """``s / (||s|| + epsilon)``; for ``epsilon = 0``, ``s / ||s||`` and 0 at ``s = 0``.

    Parameters
    ----------
    s : ndarray, shape (2,)
        The sliding surface ``s = lambda e - z``.
    epsilon : float
        Width of the boundary layer, ``>= 0`` (0: the discontinuous law, eq 24).

    Returns
    -------
    ndarray, shape (2,)
        The switching direction, of norm ``< 1`` (``1`` for ``epsilon = 0``, ``s != 0``).

    Examples
    --------
    >>> switching_direction(np.array([3.0, 4.0]), 0.0)
    array([0.6, 0.8])
    >>> switching_direction(np.zeros(2), 0.0)
    array([0., 0.])
    """
    norm = math.hypot(*s)  # no underflow of s @ s for tiny s
    denom = norm + epsilon
    return s / denom if denom > 0.0 else np.zeros_like(s)


def switching_direction_jacobian(s: np.ndarray, epsilon: float) -> np.ndarray:
    """``d/ds`` of :func:`switching_direction`: ``I / (n + eps) - s s^T / (n (n + eps)^2)``.

    At ``s = 0`` it is ``I / epsilon`` (and 0 for ``epsilon = 0``, where the law is
    discontinuous).

    Parameters
    ----------
    s : ndarray, shape (2,)
        The sliding surface ``s = lambda e - z``.
    epsilon : float
        Width of the boundary layer, ``>= 0``.

    Returns
    -------
    ndarray, shape (2, 2)
        Symmetric.

    Examples
    --------
    >>> switching_direction_jacobian(np.zeros(2), 0.5)
    array([[2., 0.],
           [0., 2.]])
    """
    norm = math.hypot(*s)
    denom = norm + epsilon
    if norm == 0.0:
        return np.eye(2) / epsilon if epsilon > 0.0 else np.zeros((2, 2))
    return np.eye(2) / denom - np.outer(s, s) / (norm * denom * denom)


def sliding_block(design: SlidingDesign, B: np.ndarray, reference: ReferenceModel,
                  name: str = "sliding", *, sigma: float = 0.0,
                  K_prior: np.ndarray | None = None) -> Block:
    """The adaptive sliding-mode controller as a :class:`~gyroctl.blocks.Block`.

    Inputs ``x, x_dot, y, y_dot, xm, xm_dot, ym, ym_dot``; states the 8 entries of
    ``K^T`` then ``z1, z2``; outputs ``ux, uy``, ``s1, s2`` and the estimates.

    Parameters
    ----------
    design : SlidingDesign
        ``lambda B`` must be nonsingular.
    B : ndarray, shape (4, 2)
        Input matrix of the nominal plant.
    reference : ReferenceModel
        Its frequencies turn ``K^T`` into stiffness estimates.
    name : str
        Name of the subsystem.
    sigma : float
        Leakage of the sigma-modification, ``K^T' = ... - sigma M (K^T - K_prior)``
        (0, the default, is the paper's law (29)).
    K_prior : ndarray, shape (2, 4), optional
        What the leakage pulls ``K^T`` towards; default zero.

    Returns
    -------
    Block

    Raises
    ------
    DesignError
        If ``lambda B`` is singular.
    """
    switching = design.switching_matrix()  # (lambda B)^-1 rho, raises if singular
    lam, Ke, eps = design.lambda_, design.Ke, design.epsilon
    gain = design.M @ B.T @ lam.T  # M B^T lambda^T, 2x2
    lam_acl = lam @ design.Acl     # lambda (Am + B Ke), 2x4
    w1_sq, w2_sq = reference.x_frequency**2, reference.y_frequency**2
    E = estimate_matrix(w1_sq, w2_sq)
    E_offset = estimate_vector(np.zeros((2, 4)), w1_sq, w2_sq)  # estimates = E k + offset
    # s = lam e - z: d s / d [X, Xm] and d s / d z
    ds_du = np.hstack([lam, -lam])
    ds_dz = -np.eye(2)
    dz_du = np.hstack([lam_acl, -lam_acl])
    leak, leak_jacobian, k_prior = leakage(design.M, sigma, K_prior)

    def update(t, q, u, _params):
        X, e = u[0:4], u[0:4] - u[4:8]
        s = lam @ e - q[8:10]
        dk = -np.outer(gain @ s, X).reshape(8)
        if leak is not None:
            dk = dk - leak @ (q[0:8] - k_prior)
        return np.concatenate([dk, lam_acl @ e])

    def update_jacobian(t, q, u, _params):
        X, e = u[0:4], u[0:4] - u[4:8]
        s = lam @ e - q[8:10]
        dv, dX = gain_law_jacobian(gain @ s, X)
        fx = np.zeros((10, 10))
        fx[0:8, 0:8] = leak_jacobian
        fx[0:8, 8:10] = dv @ gain @ ds_dz
        fu = np.vstack([dv @ gain @ ds_du, dz_du])
        fu[0:8, 0:4] += dX
        return fx, fu

    def output(t, q, u, _params):
        X, e = u[0:4], u[0:4] - u[4:8]
        KT = q[0:8].reshape(2, 4)
        s = lam @ e - q[8:10]
        control_u = KT @ X + Ke @ e - switching @ switching_direction(s, eps)
        return np.concatenate([control_u, s, E @ q[0:8] + E_offset])

    def output_jacobian(t, q, u, _params):
        X, e = u[0:4], u[0:4] - u[4:8]
        s = lam @ e - q[8:10]
        dk, dX = control_gain_jacobian(q[0:8].reshape(2, 4), X)
        W = switching @ switching_direction_jacobian(s, eps)  # d(switching term)/ds
        gx = np.zeros((11, 10))
        gx[0:2, 0:8] = dk
        gx[0:2, 8:10] = -W @ ds_dz
        gx[2:4, 8:10] = ds_dz
        gx[4:11, 0:8] = E
        gu = np.zeros((11, 8))
        gu[0:2] = np.hstack([Ke, -Ke]) - W @ ds_du
        gu[0:2, 0:4] += dX
        gu[2:4] = ds_du
        return gx, gu

    return Block(name, inputs=STATE_NAMES + REFERENCE_NAMES,
                 states=GAIN_STATE_NAMES + INTEGRAL_STATE_NAMES,
                 outputs=INPUT_NAMES + SURFACE_NAMES + ESTIMATE_NAMES, update=update,
                 output=output, update_jacobian=update_jacobian,
                 output_jacobian=output_jacobian, feedthrough=True)


class SlidingController(Controller):
    """The paper's adaptive sliding-mode law with a PI surface (Section 4), registered."""

    name = "sliding"
    description = ("adaptive sliding mode control, PI sliding surface (Fei & Yang 2012, "
                   "Sec. 4)")
    title = "adaptive sliding mode control"
    Settings = SlidingSettings
    section = {
        "Ke": SectionKey("array", range=_checks.FEEDBACK_RANGE),
        "poles": SectionKey("array", range=_checks.POLES_RANGE),
        "lambda": SectionKey("array", "lambda_", _checks.Range(
            None, 1e6, "the sliding surface's weights; " + _checks.STIFF, entries=True)),
        "rho": SectionKey("gain", range=_checks.Range(
            1e-12, 1e8, "the switching gain; larger gains make the boundary layer too thin "
            "to integrate", entries=True)),
        "epsilon": SectionKey("number", range=_checks.Range(
            0.0, 1e6, "the boundary layer's width (0: the discontinuous law); it must "
            "also be at least 1e-9 rho")),
        "M": SectionKey("gain", range=_checks.ADAPTATION_RANGE),
        "eta": SectionKey("number", range=_checks.Range(
            0.0, 1e8, "the margin of Theorem 2's bound on rho", low_open=True)),
        "sigma": SectionKey("number", range=_checks.LEAKAGE_RANGE)}
    alternatives = ("Ke", "poles")
    signals = SURFACE_NAMES
    figures = {"sliding_surface": (SURFACE_NAMES, "Convergence of the sliding surface s(t)")}

    def design(self, context: DesignContext, settings: SlidingSettings) -> SlidingDesign:
        return design_sliding_gains(context.Am, context.B, settings)

    def checks(self, context, design):
        bound = rho_bound(design.lambda_B, design.lambda_, context.alpha_m, context.alpha_u,
                          design.eta)
        invertible = design.lambda_B_inv is not None
        ok = design.rho_min >= bound
        return [hurwitz_check("sliding_hurwitz", "Am + B Ke", design.eigenvalues),
                Check("sliding_lambda_B_nonsingular", invertible,
                      f"cond(lambda B) = {design.lambda_B_condition:.6g}"
                      + ("" if invertible else "; lambda B must be invertible")),
                Check("sliding_rho_bound", bool(ok),
                      f"min eig(rho) = {design.rho_min:.6g} {'>=' if ok else '<'} "
                      f"{bound:.6g} = ||lambda B|| alpha_m + ||lambda|| alpha_u + eta"),
                m_check("sliding_M_positive", design.M)]

    def describe(self, context, design):
        s = design
        bound = rho_bound(s.lambda_B, s.lambda_, context.alpha_m, context.alpha_u, s.eta)
        lines = describe_matrix("Ke", s.Ke)
        lines.append("eig(Am + B Ke) = " + eigenvalue_text(s.eigenvalues))
        lines += describe_matrix("lambda", s.lambda_) + describe_matrix("lambda B", s.lambda_B)
        lines.append(f"cond(lambda B) = {s.lambda_B_condition:.6g}")
        lines += describe_matrix("rho", s.rho)
        lines.append(f"rho bound = ||lambda B|| alpha_m + ||lambda|| alpha_u + eta = "
                     f"{bound:.6g} (alpha_m = {context.alpha_m:.6g}, "
                     f"alpha_u = {context.alpha_u:.6g}, eta = {s.eta:.6g})")
        lines.append(f"epsilon = {s.epsilon:.6g}")
        lines += describe_matrix("M", s.M)
        data = {"Ke": s.Ke.tolist(), "eigenvalues": np.asarray(s.eigenvalues, complex),
                "lambda": s.lambda_.tolist(),
                "lambda_B": s.lambda_B.tolist(), "lambda_B_condition": s.lambda_B_condition,
                "rho": s.rho.tolist(), "rho_bound": bound, "alpha_m": context.alpha_m,
                "alpha_u": context.alpha_u, "eta": s.eta, "epsilon": s.epsilon,
                "M": s.M.tolist()}
        return lines, data

    def check_simulation(self, settings: SlidingSettings) -> None:
        if settings.epsilon == 0.0:
            raise ParameterError(
                "sliding.epsilon",
                "epsilon = 0 (the discontinuous law, eq 24) cannot be integrated faithfully "
                "by the variable-step solvers: BDF returns spurious results and the others "
                "stall in the chattering; simulate its limit with a thin boundary layer "
                "instead (e.g. epsilon = 1e-4), whose results converge as epsilon -> 0")

    def long_run_warning(self, settings, t_final, budget):
        # The solver resolves the boundary layer's time constant epsilon / rho.
        if settings.epsilon == 0.0:
            return None
        rho = float(np.max(np.abs(settings.rho)))
        layers = t_final * rho / settings.epsilon
        if layers <= LONG_BOUNDARY_LAYER:
            return None
        return (f"sliding: the horizon is {layers:.3g} boundary-layer time constants "
                f"(epsilon / rho = {settings.epsilon / rho:.3g}); the run may take very long "
                f"({budget})")

    def block(self, context, design, settings):
        return sliding_block(design, context.B, context.reference, name=self.name,
                             sigma=settings.sigma, K_prior=context.K0)

    def lyapunov(self, design, e, K_tilde, signals):
        # ``V = s^T s / 2 + tr(K~ M^-1 K~^T) / 2`` (Theorem 2); nan for singular M.
        gain_term = gain_lyapunov_term(design.M, K_tilde)
        if gain_term is None:
            return np.full(len(e), np.nan)
        return 0.5 * (signals["s1"] ** 2 + signals["s2"] ** 2) + gain_term

    def search_grid(self, quick: bool = False) -> dict:
        """The design search's grid for this law (:mod:`gyroctl.studies.designsearch`).

        Adaptation gains ``M = m I``, switching gains ``rho`` and boundary layers
        ``epsilon`` at one pole bandwidth of ``Ke``; ``lambda`` is ``((1, 1, 0, 0),
        (0, 0, 1, 1))`` unless the grid gives one: ``lambda B = I``. Only ``lambda B``
        enters the surface dynamics and the update law (29), so this normalises it
        and leaves the scale of the identifier to ``M epsilon / rho``.

        Parameters
        ----------
        quick : bool
            The small grid around the chosen designs instead of the documented one.

        Returns
        -------
        dict
            ``{"gains", "rhos", "epsilons", "bandwidth"}`` (optionally ``"lambda"``
            and ``"eta"``, default 1).
        """
        if quick:
            return {"gains": (300.0,), "rhos": (30.0, 100.0), "epsilons": (1.0,),
                    "bandwidth": 2.0}
        return {"gains": (100.0, 300.0, 1000.0), "rhos": (10.0, 30.0, 100.0, 300.0),
                "epsilons": (0.3, 1.0, 3.0), "bandwidth": 2.0}

    def candidates(self, grid: dict | None = None) -> list[tuple[str, dict]]:
        """The design search's candidates: ``[sliding]`` tables and their labels.

        Parameters
        ----------
        grid : dict, optional
            Shaped like :meth:`search_grid` (its documented grid by default).

        Returns
        -------
        list of (str, dict)
            ``(label, table)`` for every combination, ``M``-major; a table sets
            ``poles, lambda, rho, epsilon, M, eta``.

        Examples
        --------
        >>> [label for label, _ in SlidingController().candidates(
        ...     {"gains": [300.0], "rhos": [100.0], "epsilons": [1.0], "bandwidth": 2.0})]
        ['M=300 rho=100 eps=1']
        """
        from ..design import bandwidth_poles

        g = self.search_grid() if grid is None else grid
        lam = g.get("lambda", ((1.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 1.0)))
        poles, eta = bandwidth_poles(g["bandwidth"]), float(g.get("eta", 1.0))
        rhos, epsilons = [float(r) for r in g["rhos"]], [float(e) for e in g["epsilons"]]
        return [(f"M={m:g} rho={r:g} eps={e:g}",
                 {"poles": poles, "lambda": lam, "rho": r, "epsilon": e, "M": float(m),
                  "eta": eta})
                for m in g["gains"] for r in rhos for e in epsilons]

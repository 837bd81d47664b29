"""``design-check``: every number and condition of a design, before any simulation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import Scenario
from .design import (
    LYAPUNOV_RTOL,
    AdaptiveDesign,
    SlidingDesign,
    design_adaptive_gains,
    design_sliding_gains,
    rho_bound,
)
from .disturbance import held_disturbance
from .errors import ParameterError
from .matching import MatchingResult, matching_gain
from .plant import NondimensionalParameters, plant_matrices
from .uncertainty import draw_true_plant

__all__ = ["Check", "DesignReport", "check_design"]


@dataclass(frozen=True)
class Check:
    """One condition: its name, whether it holds, and the numbers behind it.

    Parameters
    ----------
    name : str
        Name of the condition, for example ``"adaptive_hurwitz"`` (the checks are
        listed in the CLI reference).
    passed : bool
        Whether the condition holds.
    detail : str
        One line with the numbers behind the verdict.
    """

    name: str
    passed: bool
    detail: str


@dataclass(frozen=True)
class DesignReport:
    """Everything :func:`check_design` computed.

    Attributes
    ----------
    scenario : Scenario
    nominal : NondimensionalParameters
        The nominal plant, scaled.
    A, B, Am : ndarray
    matching : MatchingResult
        ``K*^T`` of the nominal plant and its residual.
    adaptive : AdaptiveDesign
    sliding : SlidingDesign
    alpha_m, alpha_u : float
        Realised disturbance bounds over the horizon (see
        :func:`~gyroctl.disturbance.held_disturbance`).
    rho_bound : float
        ``||lambda B|| alpha_m + ||lambda|| alpha_u + eta``.
    checks : tuple of Check
    """

    scenario: Scenario
    nominal: NondimensionalParameters
    A: np.ndarray
    B: np.ndarray
    Am: np.ndarray
    matching: MatchingResult
    adaptive: AdaptiveDesign
    sliding: SlidingDesign
    alpha_m: float
    alpha_u: float
    rho_bound: float
    checks: tuple[Check, ...]

    @property
    def passed(self) -> bool:
        """True when every check passes."""
        return all(c.passed for c in self.checks)

    def failed(self) -> list[Check]:
        """The checks that do not pass, in order.

        Returns
        -------
        list of Check
            Empty when every check passes.
        """
        return [c for c in self.checks if not c.passed]

    def to_dict(self) -> dict:
        """A JSON-ready dict (the ``--json`` output)."""
        a, s = self.adaptive, self.sliding
        return {
            "scenario": self.scenario.name,
            "passed": self.passed,
            "checks": [{"name": c.name, "passed": c.passed, "detail": c.detail}
                       for c in self.checks],
            "plant": {"si": self.scenario.plant.as_dict(),
                      "nondimensional": self.nominal.as_dict()},
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "Am": self.Am.tolist(),
            "K_star": self.matching.K_star.tolist(),
            "matching_residual": self.matching.residual,
            "adaptive": {
                "Kf": a.Kf.tolist(),
                "eigenvalues": _eig_list(a.eigenvalues),
                "Q": a.Q.tolist(),
                "P": None if a.P is None else a.P.tolist(),
                "P_eigenvalues": None if a.P is None else a.P_eigenvalues.tolist(),
                "lyapunov_residual": None if a.P is None else a.lyapunov_residual,
                "M": a.M.tolist(),
            },
            "sliding": {
                "Ke": s.Ke.tolist(),
                "eigenvalues": _eig_list(s.eigenvalues),
                "lambda": s.lambda_.tolist(),
                "lambda_B": s.lambda_B.tolist(),
                "lambda_B_condition": _finite_or_none(s.lambda_B_condition),
                "rho": s.rho.tolist(),
                "rho_bound": self.rho_bound,
                "alpha_m": self.alpha_m,
                "alpha_u": self.alpha_u,
                "eta": s.eta,
                "epsilon": s.epsilon,
                "M": s.M.tolist(),
            },
        }

    def to_text(self) -> str:
        """The human-readable report."""
        a, s = self.adaptive, self.sliding
        out = [f"gyroctl design-check: {self.scenario.name}", ""]
        nd = self.nominal.as_dict()
        out.append("plant (non-dimensional): "
                   + ", ".join(f"{k} = {v:.6g}" for k, v in nd.items()))
        out += _block("A", self.A) + _block("B", self.B) + _block("Am", self.Am)
        out += _block("K*^T (rows ux, uy)", self.matching.K_star)
        out.append(f"matching residual ||A + B K*^T - Am|| = {self.matching.residual:.3e}")
        out += ["", "adaptive controller"]
        out += _block("Kf", a.Kf)
        out.append("eig(Am + B Kf) = " + _eig_text(a.eigenvalues))
        out += _block("Q", a.Q)
        if a.P is not None:
            out += _block("P", a.P)
            out.append("eig(P) = " + np.array2string(a.P_eigenvalues, precision=6))
            out.append(f"Lyapunov relative residual = {a.lyapunov_residual:.3e}")
        else:
            out.append(f"P: {a.lyapunov_error}")
        out += _block("M", a.M)
        out += ["", "sliding-mode controller"]
        out += _block("Ke", s.Ke)
        out.append("eig(Am + B Ke) = " + _eig_text(s.eigenvalues))
        out += _block("lambda", s.lambda_) + _block("lambda B", s.lambda_B)
        out.append(f"cond(lambda B) = {s.lambda_B_condition:.6g}")
        out += _block("rho", s.rho)
        out.append(f"rho bound = ||lambda B|| alpha_m + ||lambda|| alpha_u + eta = "
                   f"{self.rho_bound:.6g} (alpha_m = {self.alpha_m:.6g}, "
                   f"alpha_u = {self.alpha_u:.6g}, eta = {s.eta:.6g})")
        out.append(f"epsilon = {s.epsilon:.6g}")
        out += _block("M", s.M)
        out += ["", "checks"]
        width = max(len(c.name) for c in self.checks)
        for c in self.checks:
            out.append(f"  {'PASS' if c.passed else 'FAIL'}  {c.name:<{width}}  {c.detail}")
        n_fail = len(self.failed())
        out += ["", "all checks passed" if n_fail == 0 else f"{n_fail} check(s) FAILED"]
        return "\n".join(out)


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _eig_list(eig: np.ndarray) -> list[list[float]]:
    eig = np.sort_complex(np.asarray(eig, dtype=complex))
    return [[float(z.real), float(z.imag)] for z in eig]


def _eig_text(eig: np.ndarray) -> str:
    eig = np.sort_complex(np.asarray(eig, dtype=complex))
    return ", ".join(f"{z.real:.6g}{z.imag:+.6g}j" if z.imag else f"{z.real:.6g}" for z in eig)


def _block(label: str, m: np.ndarray) -> list[str]:
    text = np.array2string(np.asarray(m), precision=6, max_line_width=100, suppress_small=False)
    lines = text.splitlines()
    return [f"{label} ="] + ["    " + line for line in lines]


def _m_check(name: str, M: np.ndarray) -> Check:
    eig = np.linalg.eigvalsh(M)
    ok = bool(eig.min() > 0.0)
    return Check(name, ok, f"eig(M) = {np.array2string(eig, precision=6)}"
                 + ("" if ok else "; M must be positive definite (M = 0 switches adaptation "
                    "off, so the parameters are not identified)"))


def check_design(scenario: Scenario) -> DesignReport:
    """Compute the designs of ``scenario`` and check every condition of the paper.

    Parameters
    ----------
    scenario : Scenario
        The scenario to check; nothing is simulated.

    Returns
    -------
    DesignReport
        The designs, the numbers behind each condition and one :class:`Check` per
        condition.

    Raises
    ------
    ParameterError, MatchingError
        If the poles cannot be placed or matching is impossible (configuration errors).

    Examples
    --------
    >>> from gyroctl import load_scenario
    >>> report = check_design(load_scenario("fei2012"))
    >>> report.passed, [c.name for c in report.checks][:2]
    (True, ['persistent_excitation', 'matching'])
    """
    if not isinstance(scenario, Scenario):
        raise ParameterError("scenario", f"expected a Scenario (load_scenario), got "
                             f"{type(scenario).__name__}")
    nominal = scenario.plant.nondimensional()
    A, B = plant_matrices(nominal)
    Am = scenario.reference.Am
    matching = matching_gain(A, B, Am)
    adaptive = design_adaptive_gains(Am, B, scenario.adaptive)
    sliding = design_sliding_gains(Am, B, scenario.sliding)
    if scenario.disturbance.active:
        dist = held_disturbance(scenario.disturbance, scenario.simulation.t_final)
        alpha_m, alpha_u = dist.alpha_m, dist.alpha_u
    else:
        alpha_m = alpha_u = 0.0
    bound = rho_bound(sliding.lambda_B, sliding.lambda_, alpha_m, alpha_u, sliding.eta)

    checks = []
    pe_ok, pe_detail = scenario.reference.persistent_excitation()
    checks.append(Check("persistent_excitation", pe_ok, pe_detail))
    scale = max(np.linalg.norm(A), np.linalg.norm(Am))
    checks.append(Check("matching", True,
                        f"||A + B K*^T - Am|| = {matching.residual:.3e} "
                        f"(relative {matching.residual / scale:.1e})"))
    checks.append(_hurwitz_check("adaptive_hurwitz", "Am + B Kf", adaptive.eigenvalues))
    if adaptive.P is None:
        checks.append(Check("adaptive_lyapunov", False, adaptive.lyapunov_error or "no P"))
    else:
        res_ok = adaptive.lyapunov_residual <= LYAPUNOV_RTOL
        pd = adaptive.P_positive_definite
        checks.append(Check(
            "adaptive_lyapunov", bool(res_ok and pd),
            f"min eig(P) = {adaptive.P_eigenvalues.min():.6g} ({'> 0' if pd else '<= 0'}), "
            f"relative residual {adaptive.lyapunov_residual:.2e} "
            f"({'<=' if res_ok else '>'} {LYAPUNOV_RTOL:g})"))
    checks.append(_m_check("adaptive_M_positive", adaptive.M))
    checks.append(_hurwitz_check("sliding_hurwitz", "Am + B Ke", sliding.eigenvalues))
    invertible = sliding.lambda_B_inv is not None
    checks.append(Check("sliding_lambda_B_nonsingular", invertible,
                        f"cond(lambda B) = {sliding.lambda_B_condition:.6g}"
                        + ("" if invertible else "; lambda B must be invertible")))
    ok = sliding.rho_min >= bound
    checks.append(Check("sliding_rho_bound", bool(ok),
                        f"min eig(rho) = {sliding.rho_min:.6g} {'>=' if ok else '<'} "
                        f"{bound:.6g} = ||lambda B|| alpha_m + ||lambda|| alpha_u + eta"))
    checks.append(_m_check("sliding_M_positive", sliding.M))
    checks.append(_true_plant_check(scenario, nominal))
    return DesignReport(scenario=scenario, nominal=nominal, A=A, B=B, Am=Am, matching=matching,
                        adaptive=adaptive, sliding=sliding, alpha_m=alpha_m,
                        alpha_u=alpha_u, rho_bound=bound, checks=tuple(checks))


def _true_plant_check(scenario: Scenario, nominal: NondimensionalParameters) -> Check:
    unc = scenario.uncertainty
    if not unc.enabled:
        return Check("true_plant_valid", True, "no uncertainty: the true plant is the nominal one")
    try:
        draw_true_plant(nominal, unc)
    except ParameterError as exc:
        return Check("true_plant_valid", False,
                     f"the plant drawn within +-{unc.fraction:g} (seed {unc.seed}) is not "
                     f"valid: {exc}")
    return Check("true_plant_valid", True,
                 f"the plant drawn within +-{unc.fraction:g} (seed {unc.seed}) is valid")


def _hurwitz_check(name: str, what: str, eig: np.ndarray) -> Check:
    worst = float(np.max(np.real(eig)))
    ok = worst < 0.0
    return Check(name, ok, f"max Re eig({what}) = {worst:.6g}"
                 + (" < 0" if ok else " >= 0: not Hurwitz"))

"""``design-check``: every number and condition of a design, before any simulation.

:func:`check_design` returns a :class:`DesignReport` (data, with its JSON form);
:func:`gyroctl.report.check.design_text` renders it as ``gyroctl design-check``
prints it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import Scenario
from .controllers import DesignContext, get_controller, resolve_controllers
from .controllers.base import law_call
from .controllers.checks import Check
from .disturbance import held_disturbance
from .errors import ParameterError
from .matching import MatchingResult, ideal_gain, matching_gain
from .plant import NondimensionalParameters, plant_matrices
from .uncertainty import draw_true_plant

__all__ = ["DesignReport", "check_design", "design_context", "json_ready"]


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
    context : DesignContext
        What every law's design step saw (plant, reference, disturbance bounds).
    designs : dict
        Law name -> its design (``report.designs["adaptive"]``, also
        ``report.adaptive``), for every law checked.
    descriptions : dict
        Law name -> ``(text lines, JSON object)`` of its design.
    checks : tuple of Check
    """

    scenario: Scenario
    nominal: NondimensionalParameters
    A: np.ndarray
    B: np.ndarray
    Am: np.ndarray
    matching: MatchingResult
    context: DesignContext
    designs: dict
    descriptions: dict
    checks: tuple[Check, ...]

    def __getattr__(self, name: str):
        designs = self.__dict__.get("designs") or {}
        if name in designs:
            return designs[name]
        raise AttributeError(name)

    @property
    def alpha_m(self) -> float:
        """Realised matched-disturbance bound over the horizon."""
        return self.context.alpha_m

    @property
    def alpha_u(self) -> float:
        """Realised unmatched-disturbance bound over the horizon."""
        return self.context.alpha_u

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
        """A JSON-ready dict (the ``--json`` output; non-finite numbers are null)."""
        out = {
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
            "alpha_m": self.alpha_m,
            "alpha_u": self.alpha_u,
        }
        for name, (_, data) in self.descriptions.items():
            out[name] = data
        return json_ready(out)


def json_ready(value: object) -> object:
    """``value`` with arrays as lists, complex eigenvalues as sorted ``[re, im]`` pairs
    and non-finite numbers as ``None`` (strict JSON).

    Parameters
    ----------
    value : object
        Nested dicts, lists, tuples, arrays and numbers.

    Returns
    -------
    object
    """
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        if np.iscomplexobj(value):
            eig = np.sort_complex(value.astype(complex).ravel())
            return [[json_ready(float(z.real)), json_ready(float(z.imag))] for z in eig]
        return json_ready(value.tolist())
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def design_context(scenario: Scenario, t_final: float | None = None) -> DesignContext:
    """What every law's design step sees for ``scenario`` (the nominal plant's view).

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    t_final : float, optional
        Horizon of the disturbance bounds; default ``scenario.simulation.t_final``.

    Returns
    -------
    DesignContext
    """
    nominal = scenario.plant.nondimensional()
    A, B = plant_matrices(nominal)
    T = scenario.simulation.t_final if t_final is None else t_final
    if scenario.disturbance.active:
        dist = held_disturbance(scenario.disturbance, T)
        alpha_m, alpha_u = dist.alpha_m, dist.alpha_u
    else:
        alpha_m = alpha_u = 0.0
    K0 = scenario.simulation.k0_scale * ideal_gain(nominal, scenario.reference)
    return DesignContext(scenario=scenario, nominal=nominal, A=A, B=B,
                         reference=scenario.reference, alpha_m=alpha_m, alpha_u=alpha_u,
                         K0=K0)


def check_design(scenario: Scenario, controllers: object = "all") -> DesignReport:
    """Compute the designs of ``scenario`` and check every condition of every law.

    Parameters
    ----------
    scenario : Scenario
        The scenario to check; nothing is simulated.
    controllers : str or sequence of str
        The laws to design and check (default every registered law).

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
        raise ParameterError("scenario", f"expected a Scenario (gyroctl.load_scenario), got "
                             f"{type(scenario).__name__}")
    names = resolve_controllers(controllers)
    context = design_context(scenario)
    nominal, A, B, Am = context.nominal, context.A, context.B, context.Am
    matching = matching_gain(A, B, Am)

    checks = []
    pe_ok, pe_detail = scenario.reference.persistent_excitation()
    checks.append(Check("persistent_excitation", pe_ok, pe_detail))
    scale = max(np.linalg.norm(A), np.linalg.norm(Am))
    checks.append(Check("matching", True,
                        f"||A + B K*^T - Am|| = {matching.residual:.3e} "
                        f"(relative {matching.residual / scale:.1e})"))
    designs, descriptions = {}, {}
    for name in names:
        law = get_controller(name)
        design = law_call(law, "design", context, scenario.settings(name))
        designs[name] = design
        descriptions[name] = law_call(law, "describe", context, design)
        checks += law_call(law, "checks", context, design)
    checks.append(_true_plant_check(scenario, nominal))
    return DesignReport(scenario=scenario, nominal=nominal, A=A, B=B, Am=Am, matching=matching,
                        context=context, designs=designs, descriptions=descriptions,
                        checks=tuple(checks))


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

"""The paper's four study conditions, as overrides of a user's scenario.

Fei & Yang (2012, Section 5) compare the laws on one plant under four conditions;
:func:`condition_overrides` turns a scenario into each of them:

``nominal``
    ``[uncertainty] enabled = false`` and ``[disturbance] matched_std =
    unmatched_std = 0`` (and ``psd = 0`` for ``kind = "white"``): the true plant is
    the nominal one, nothing disturbs it.
``uncertain``
    The true plant drawn within ``+-fraction`` of the nominal one (``[uncertainty]
    enabled = true``, the scenario's ``fraction`` and ``seed``; a scenario whose
    ``fraction`` is 0 gets the paper's 0.1), undisturbed.
``disturbed``
    The scenario's disturbance (held: standard deviations, hold, seed; white: its
    ``psd``); a scenario without one gets the paper's: a held scenario its
    unit-variance matched disturbance (``matched_std = 1``), a white one
    (``kind = "white"``, ``psd = 0``) white noise of the same low-frequency power,
    ``psd = matched_std**2 * hold = 0.1`` of the paper's hold 0.1
    (:data:`PAPER_PSD`); the true plant is the nominal one.
``both``
    The ``uncertain`` plant and the ``disturbed`` disturbance together: "the paper's
    conditions".

Everything else (gains, reference, solver, seeds) is the scenario's, the same in
every condition, so the conditions differ only as listed.
"""

from __future__ import annotations

from ..config import Scenario
from ..errors import ParameterError

__all__ = ["CONDITIONS", "PAPER_FRACTION", "PAPER_MATCHED_STD", "PAPER_PSD",
           "parse_conditions", "condition_overrides"]

#: The paper's four conditions, in the order of its comparison.
CONDITIONS = ("nominal", "uncertain", "disturbed", "both")

#: Uncertainty fraction used when the scenario's is 0 (the paper's +-10 %).
PAPER_FRACTION = 0.1

#: Matched disturbance standard deviation used when the scenario has no disturbance
#: (the paper's unit-variance random signal).
PAPER_MATCHED_STD = 1.0

#: Matched power spectral density used when a ``kind = "white"`` scenario has none:
#: the paper's held disturbance's low-frequency power, ``std**2 * hold`` (hold 0.1).
PAPER_PSD = PAPER_MATCHED_STD**2 * 0.1

def parse_conditions(text: str, option: str = "--scenarios") -> tuple[str, ...]:
    """Conditions from a comma-separated list (``"nominal,both"``).

    Parameters
    ----------
    text : str
        Names from :data:`CONDITIONS`, separated by commas, each at most once.
    option : str
        Name of the option or argument, for the error message.

    Returns
    -------
    tuple of str
        The names, in the order given.

    Raises
    ------
    ParameterError
        Naming ``option``, for an empty list, an unknown or a repeated name.

    Examples
    --------
    >>> parse_conditions("nominal, both")
    ('nominal', 'both')
    """
    names = tuple(n.strip() for n in str(text).split(","))
    return _conditions(names, option)


def _conditions(conditions: object, field: str = "conditions") -> tuple[str, ...]:
    if isinstance(conditions, str):
        conditions = (conditions,)
    try:
        names = tuple(conditions)  # type: ignore[arg-type]
    except TypeError:
        raise ParameterError(field, f"expected condition names, got {conditions!r}") from None
    if not names or names == ("",):
        raise ParameterError(field, "give at least one of " + ", ".join(CONDITIONS))
    for n in names:
        if n not in CONDITIONS:
            raise ParameterError(field, f"unknown condition {n!r}; expected names from "
                                 + ", ".join(CONDITIONS))
    if len(set(names)) != len(names):
        raise ParameterError(field, f"each condition once, got {', '.join(names)}")
    return names


def condition_overrides(scenario: Scenario, condition: str) -> dict[str, dict]:
    """The overrides that turn ``scenario`` into ``condition`` (see the module notes).

    Parameters
    ----------
    scenario : Scenario
        The study's scenario; its fraction, seeds and disturbance are kept where
        the condition uses them.
    condition : str
        One of :data:`CONDITIONS`.

    Returns
    -------
    dict
        ``{"uncertainty": {...}, "disturbance": {...}}`` for
        :meth:`Scenario.with_overrides`.

    Raises
    ------
    ParameterError
        For an unknown condition.

    Examples
    --------
    >>> from gyroctl import load_scenario
    >>> condition_overrides(load_scenario("fei2012"), "nominal")
    {'uncertainty': {'enabled': False}, 'disturbance': {'matched_std': 0.0, 'unmatched_std': 0.0}}
    """
    (condition,) = _conditions((condition,), "condition")
    uncertain = condition in ("uncertain", "both")
    disturbed = condition in ("disturbed", "both")
    unc: dict = {"enabled": uncertain}
    if uncertain and scenario.uncertainty.fraction == 0.0:
        unc["fraction"] = PAPER_FRACTION
    dist = _disturbance_overrides(scenario, disturbed)
    return {"uncertainty": unc, "disturbance": dist} if dist else {"uncertainty": unc}


def _disturbance_overrides(scenario: Scenario, disturbed: bool) -> dict:
    # The one rule of the conditions' disturbance: off, kept, or the paper's, in the
    # scenario's kind (a white disturbance is set by psd, never by matched_std).
    white = scenario.disturbance.kind == "white"
    if not disturbed:
        off = {"matched_std": 0.0, "unmatched_std": 0.0}
        return {**off, "psd": 0.0} if white else off
    if scenario.disturbance.active:
        return {}
    return {"psd": PAPER_PSD} if white else {"matched_std": PAPER_MATCHED_STD}

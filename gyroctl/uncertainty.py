"""Parameter uncertainty: the true plant drawn, seeded, around the nominal one.

The paper varies "the spring and damping coefficients and the coupling terms" by
+-10 %. Each of ``dxx, dyy, dxy, wx2, wy2, wxy`` is multiplied by an independent
factor drawn uniformly from ``[1 - fraction, 1 + fraction]``; ``omega_z`` (the
quantity to be measured) is not perturbed. The controllers only know the nominal
plant; every identification error is measured against the drawn one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _checks
from .errors import ParameterError
from .plant import NondimensionalParameters
from .schema import Range, key

__all__ = ["UncertaintySettings", "UNCERTAIN_PARAMETERS", "draw_true_plant"]

#: The coefficients that are perturbed, in the order the factors are drawn.
UNCERTAIN_PARAMETERS = ("dxx", "dyy", "dxy", "wx2", "wy2", "wxy")


@dataclass(frozen=True)
class UncertaintySettings:
    """The ``[uncertainty]`` section.

    Parameters
    ----------
    enabled : bool
        Whether the true plant differs from the nominal one.
    fraction : float
        Half-width of the relative perturbation, in ``[0, 1)``.
    seed : int
        Seed of the draw, ``>= 0``.
    """

    # Each key of [uncertainty], declared once (gyroctl.schema.key).
    enabled: bool = key(False)
    fraction: float = key(0.1, range=Range(
        0.0, 1.0, "a relative perturbation of each parameter; from 1 on a parameter may "
        "vanish or change sign", high_open=True))
    seed: int = key(0, range=_checks.SEED_RANGE)

    def __post_init__(self) -> None:
        pre = "uncertainty."
        if not isinstance(self.enabled, (bool, np.bool_)):
            raise ParameterError(pre + "enabled", f"expected true or false, got {self.enabled!r}")
        frac = _checks.nonnegative(pre + "fraction", self.fraction)
        if frac >= 1.0:
            raise ParameterError(pre + "fraction", f"must be < 1, got {frac!r}")
        object.__setattr__(self, "fraction", frac)
        _checks.coerce(self, pre, {"seed": _checks.seed})


def draw_true_plant(nominal: NondimensionalParameters,
                    settings: UncertaintySettings) -> NondimensionalParameters:
    """The true plant: ``nominal`` itself, or a seeded draw within ``fraction`` of it.

    Parameters
    ----------
    nominal : NondimensionalParameters
        The plant the controllers know.
    settings : UncertaintySettings
        Whether to perturb, by how much and with which seed.

    Returns
    -------
    NondimensionalParameters
        ``nominal`` when uncertainty is disabled; otherwise each of
        :data:`UNCERTAIN_PARAMETERS` multiplied by a factor drawn uniformly from
        ``[1 - fraction, 1 + fraction]`` (``omega_z`` is not perturbed).

    Raises
    ------
    ParameterError
        If the drawn plant is not valid (its stiffness matrix not positive definite).

    Examples
    --------
    >>> p = NondimensionalParameters(0.01, 0.01, 0.002, 355.3, 532.9, 70.99, 0.1)
    >>> q = draw_true_plant(p, UncertaintySettings(enabled=True, fraction=0.1, seed=3))
    >>> abs(q.wx2 / p.wx2 - 1) <= 0.1, q.omega_z == p.omega_z
    (True, True)
    """
    _checks.instance("nominal", nominal, NondimensionalParameters)
    _checks.instance("settings", settings, UncertaintySettings)
    if not settings.enabled or settings.fraction == 0.0:
        return nominal
    rng = np.random.default_rng(settings.seed)
    factors = 1.0 + settings.fraction * rng.uniform(-1.0, 1.0, len(UNCERTAIN_PARAMETERS))
    pairs = zip(UNCERTAIN_PARAMETERS, factors, strict=True)
    changes = {name: getattr(nominal, name) * f for name, f in pairs}
    return nominal.replace(**changes)

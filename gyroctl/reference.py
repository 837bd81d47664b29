"""The reference model of eq (6): two sinusoids the gyroscope is made to track."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import _checks
from .plant import STATE_NAMES
from .schema import Range, key

if TYPE_CHECKING:  # python-control is imported where it is used (1.9 s, scipy.signal)
    import control

__all__ = ["ReferenceModel", "REFERENCE_STATE_NAMES"]

#: Names of the reference states ``Xm = [xm, xm', ym, ym']``.
REFERENCE_STATE_NAMES = tuple(f"{name}_m" for name in STATE_NAMES)


# Measured: the sliding loop over 0.5 time units takes 5.8 s at amplitude 100, 39 s at 1000.
_AMPLITUDE = Range(0.0, 100.0, "non-dimensional (units of q0); the gains are tuned for "
                   "amplitudes of order 1 and the sliding loop slows down as the amplitude "
                   "grows; also amplitude times max(1, frequency) below divergence_bound / 2")
_FREQUENCY = Range(0.0, _checks.MAX_SCALED_RATE, "non-dimensional (units of w0); "
                   + _checks.STIFF, low_open=True)


@dataclass(frozen=True)
class ReferenceModel:
    """``xm = x_amplitude sin(x_frequency t)``, ``ym = y_amplitude sin(y_frequency t)``.

    All values are non-dimensional (frequencies in units of ``w0``, amplitudes in
    units of ``q0``).

    Parameters
    ----------
    x_amplitude, y_amplitude : float
        Amplitudes ``A1``, ``A2`` of the x and y references, in units of ``q0``;
        finite (a zero amplitude fails the ``persistent_excitation`` check).
    x_frequency, y_frequency : float
        Angular frequencies ``omega1``, ``omega2``, in units of ``w0``, ``> 0``
        (equal frequencies fail the ``persistent_excitation`` check).

    Raises
    ------
    ParameterError
        If a value is not finite or a frequency is not positive.

    Examples
    --------
    >>> ref = ReferenceModel(1.0, 6.71, 1.2, 5.11)
    >>> ref.state(0.0)
    array([0.   , 6.71 , 0.   , 6.132])
    """

    x_amplitude: float = key(unit="q0", range=_AMPLITUDE)
    x_frequency: float = key(unit="w0", range=_FREQUENCY)
    y_amplitude: float = key(unit="q0", range=_AMPLITUDE)
    y_frequency: float = key(unit="w0", range=_FREQUENCY)

    def __post_init__(self) -> None:
        pre = "reference."
        _checks.coerce(self, pre, {**dict.fromkeys(("x_amplitude", "y_amplitude"), _checks.finite),
                                   **dict.fromkeys(("x_frequency", "y_frequency"),
                                                   _checks.positive)})

    @property
    def Am(self) -> np.ndarray:
        """The 4x4 matrix of ``Xm' = Am Xm``."""
        w1, w2 = self.x_frequency, self.y_frequency
        return np.array(
            [
                [0.0, 1.0, 0.0, 0.0],
                [-(w1**2), 0.0, 0.0, 0.0],
                [0.0, 0.0, 0.0, 1.0],
                [0.0, 0.0, -(w2**2), 0.0],
            ]
        )

    def state_space(self, name: str = "reference") -> control.StateSpace:
        """``Xm' = Am Xm`` as an autonomous ``StateSpace`` with named states (no inputs).

        Parameters
        ----------
        name : str, optional
            Name of the system (for ``control.interconnect``).

        Returns
        -------
        control.StateSpace
            States and outputs named :data:`REFERENCE_STATE_NAMES`.
        """
        import control  # deferred: python-control loads scipy.signal (1.9 s)

        return control.ss(
            self.Am,
            np.zeros((4, 0)),
            np.eye(4),
            np.zeros((4, 0)),
            states=list(REFERENCE_STATE_NAMES),
            outputs=list(REFERENCE_STATE_NAMES),
            name=name,
        )

    def initial_state(self) -> np.ndarray:
        """``Xm(0)``."""
        return self.state(0.0)

    def state(self, t: float | np.ndarray) -> np.ndarray:
        """``Xm(t)`` from the closed form; shape (4,) for scalar ``t``, else (4, n).

        Parameters
        ----------
        t : float or ndarray, shape (n,)
            Non-dimensional time(s).

        Returns
        -------
        ndarray, shape (4,) or (4, n)
            ``[xm, xm', ym, ym']`` at ``t``.

        Examples
        --------
        >>> ReferenceModel(1.0, 6.71, 1.2, 5.11).state([0.0, 1.0]).shape
        (4, 2)
        """
        t = np.asarray(t, dtype=float)
        a1, w1, a2, w2 = self.x_amplitude, self.x_frequency, self.y_amplitude, self.y_frequency
        return np.array(
            [
                a1 * np.sin(w1 * t),
                a1 * w1 * np.cos(w1 * t),
                a2 * np.sin(w2 * t),
                a2 * w2 * np.cos(w2 * t),
            ]
        )

    def persistent_excitation(self) -> tuple[bool, str]:
        """Whether ``Xm`` is persistently exciting for the 4 regressors of each row of K.

        Each row of ``K^T X`` has four unknowns; ``Xm`` excites them all only when both
        sinusoids are present and their frequencies differ.

        Returns
        -------
        passed : bool
            Whether both amplitudes are non-zero and the frequencies differ.
        detail : str
            The condition and the numbers behind it.
        """
        w1, w2 = self.x_frequency, self.y_frequency
        if self.x_amplitude == 0.0 or self.y_amplitude == 0.0:
            return False, (
                f"a zero amplitude (x_amplitude = {self.x_amplitude:g}, "
                f"y_amplitude = {self.y_amplitude:g}) leaves parameters unexcited"
            )
        gap = abs(w1 - w2) / max(w1, w2)
        if gap <= 1e-9:
            return False, (
                f"x_frequency = y_frequency = {w1:g}: equal frequencies do not excite "
                "all parameters (the estimates need not converge)"
            )
        return True, f"x_frequency = {w1:g} != y_frequency = {w2:g}, amplitudes non-zero"

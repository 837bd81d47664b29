"""The optional capabilities of an identification law, one mix-in each.

A law needs only what :class:`~gyroctl.controllers.base.Controller` requires: its
``name``, ``description``, ``Settings`` and :meth:`~gyroctl.controllers.base.Controller.block`
(and :meth:`~gyroctl.controllers.base.Controller.design`, if its block reads gains).
Everything else is a capability it opts into, in the spirit of diffrax's separate
adaptive and implicit solver bases: inherit the mix-in, next to ``Controller``, and
implement its members.

.. list-table::
   :header-rows: 1

   * - mix-in
     - members
     - what gyroctl does with them
   * - :class:`DesignChecks`
     - ``checks(context, design)``
     - PASS/FAIL lines of ``design-check``
   * - :class:`DesignDescription`
     - ``describe(context, design)``
     - the design's numbers in ``design-check`` (text and ``--json``)
   * - :class:`LyapunovFunction`
     - ``lyapunov(design, e, K_tilde, signals)``
     - :attr:`SimulationResult.V <gyroctl.results.SimulationResult.V>`
   * - :class:`ExtraSignals`
     - ``signals``, ``signal_arrays``, ``figures``
     - recorded, written to ``<law>.npz`` and drawn
   * - :class:`CompiledKernels`
     - ``compiled(context, design, settings)``
     - ``[simulation] engine = "compiled"`` (else the law runs on ``fused``)
   * - :class:`SearchGrid`
     - ``search_grid(quick)``, ``candidates(grid)``
     - the design search (:mod:`gyroctl.studies.designsearch`)
   * - :class:`SimulationLimits`
     - ``check_simulation(settings)``, ``long_run_warning(settings, t_final, budget)``
     - refusing, or warning about, settings before a run

A capability is recognised by its members (a protocol): a law written before the
mix-ins existed, a ``Controller`` subclass that defines ``checks`` or ``signals``
itself, provides the same capability (:func:`provides`). Each mix-in's members have
neutral defaults (no checks, no signals, ...), which are what gyroctl uses for a law
without the capability (:func:`member`); a law that inherits a mix-in must implement
its first member (the registry refuses it otherwise).

Examples
--------
>>> from gyroctl.controllers import get_controller
>>> [c.__name__ for c in capabilities(get_controller("sliding"))]  # doctest: +NORMALIZE_WHITESPACE
['DesignChecks', 'DesignDescription', 'LyapunovFunction', 'ExtraSignals',
 'CompiledKernels', 'SearchGrid', 'SimulationLimits']
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from ..compiled import CompiledLaw
    from .base import DesignContext
    from .checks import Check

__all__ = ["DesignChecks", "DesignDescription", "LyapunovFunction", "ExtraSignals",
           "CompiledKernels", "SearchGrid", "SimulationLimits", "CAPABILITIES", "MEMBERS",
           "provides", "capabilities", "member", "is_member"]


class DesignChecks:
    """A law that adds PASS/FAIL conditions to ``design-check``.

    The helpers of :mod:`gyroctl.controllers.checks` word the conditions the
    built-in laws share (Hurwitz, Lyapunov, ``M > 0``).
    """

    def checks(self, context: DesignContext, design: Any) -> list[Check]:
        """The PASS/FAIL conditions this law adds to ``design-check``.

        Parameters
        ----------
        context : DesignContext
            What the design step saw.
        design : object
            The result of :meth:`~gyroctl.controllers.base.Controller.design`.

        Returns
        -------
        list of Check
            Named ``<name>_<condition>``.
        """
        return []


class DesignDescription:
    """A law that shows its design's numbers in ``design-check``."""

    def describe(self, context: DesignContext, design: Any) -> tuple[list[str], dict]:
        """The design's numbers for ``design-check``: text lines and a JSON object.

        Parameters
        ----------
        context, design : DesignContext, object
            As for :meth:`DesignChecks.checks`.

        Returns
        -------
        lines : list of str
            Text lines for the human-readable report.
        data : dict
            The JSON object of ``design-check --json`` (arrays allowed; non-finite
            numbers become null).
        """
        return [], {}


class LyapunovFunction:
    """A law whose stability proof has a Lyapunov function, evaluated along each run."""

    def lyapunov(self, design: Any, e: np.ndarray, K_tilde: np.ndarray | None,
                 signals: dict[str, np.ndarray]) -> np.ndarray | None:
        """The Lyapunov function of the law's stability proof along a run, if any.

        Parameters
        ----------
        design : object
            The result of :meth:`~gyroctl.controllers.base.Controller.design`.
        e : ndarray, shape (n, 4)
            Tracking error.
        K_tilde : ndarray, shape (n, 2, 4) or None
            ``K^T - K*^T`` of the true plant (None when the law has no ``K`` states).
        signals : dict of str to ndarray
            Every recorded signal by name.

        Returns
        -------
        ndarray, shape (n,) or None
            None (or nan) where the law has none.
        """
        return None


class ExtraSignals:
    """A law whose block has outputs of its own, to record, write and draw.

    Attributes
    ----------
    signals : tuple of str
        Extra outputs of the block to record, after the control and before the
        estimates (the sliding law's ``("s1", "s2")``); each is a signal of the run
        (``result["s1"]``).
    signal_arrays : dict of str to tuple of str
        Named arrays of several signals side by side: written to ``<law>.npz`` under
        that name and read as ``result.<name>`` (the sliding law's
        ``{"s": ("s1", "s2")}`` gives ``result.s``, shape ``(n, 2)``).
    figures : dict
        Extra figures: file stem -> ``(signal names, title)``, drawn by
        ``simulate`` next to every law's own (:func:`gyroctl.report.figures.figures_for`).
    """

    signals: ClassVar[tuple[str, ...]] = ()
    signal_arrays: ClassVar[dict[str, tuple[str, ...]]] = {}
    figures: ClassVar[dict[str, tuple[tuple[str, ...], str]]] = {}


class CompiledKernels:
    """A law that runs on the compiled engine (``[simulation] engine = "compiled"``)."""

    def compiled(self, context: DesignContext, design: Any, settings: Any
                 ) -> CompiledLaw | None:
        """The law's closed loop as compiled kernels, for ``engine = "compiled"``.

        Without it (or when it returns None) the law runs on the Python ``fused``
        engine, with a one-line note. The kernels must compute exactly what
        :meth:`~gyroctl.controllers.base.Controller.block` computes (the built-in
        laws call the same kernels from both).

        Parameters
        ----------
        context : DesignContext
            The nominal plant, the reference, ``K(0)``.
        design : object
            The result of :meth:`~gyroctl.controllers.base.Controller.design`.
        settings : Settings
            The law's section.

        Returns
        -------
        CompiledLaw or None
            A :class:`gyroctl.compiled.CompiledLaw`.
        """
        return None


class SearchGrid:
    """A law that takes part in the design search (:mod:`gyroctl.studies.designsearch`)."""

    def candidates(self, grid: dict | None = None) -> list:
        """The designs of ``grid`` as ``(label, section table)`` pairs.

        Parameters
        ----------
        grid : dict, optional
            Shaped like :meth:`search_grid`'s (default that).

        Returns
        -------
        list of (str, dict)
            A law that returns none is not searched.
        """
        return []

    def search_grid(self, quick: bool = False) -> dict | None:
        """The documented grid of the design search for this law (None: not searched).

        Parameters
        ----------
        quick : bool
            A small grid around the chosen designs, for a quick check of the search.

        Returns
        -------
        dict or None
        """
        return None


class SimulationLimits:
    """A law with settings that cannot be simulated faithfully, or only at length."""

    def check_simulation(self, settings: Any) -> None:
        """Refuse settings that cannot be simulated faithfully (raise ParameterError).

        Parameters
        ----------
        settings : Settings
            The law's section.
        """

    def long_run_warning(self, settings: Any, t_final: float, budget: str) -> str | None:
        """Why these settings make a run very long, if they do (shown before the run).

        Parameters
        ----------
        settings : Settings
            The law's section.
        t_final : float
            The horizon.
        budget : str
            How the work budget ends such a run, to quote in the message.

        Returns
        -------
        str or None
        """
        return None


#: Every capability, in the order of the table above.
CAPABILITIES: tuple[type, ...] = (DesignChecks, DesignDescription, LyapunovFunction,
                                  ExtraSignals, CompiledKernels, SearchGrid,
                                  SimulationLimits)

#: Each capability's members; a law that defines any of them provides the capability,
#: and one that inherits the mix-in must define the first.
MEMBERS: dict[type, tuple[str, ...]] = {
    DesignChecks: ("checks",), DesignDescription: ("describe",),
    LyapunovFunction: ("lyapunov",), ExtraSignals: ("signals", "signal_arrays", "figures"),
    CompiledKernels: ("compiled",), SearchGrid: ("candidates", "search_grid"),
    SimulationLimits: ("check_simulation", "long_run_warning"),
}
_OWNER = {name: cap for cap, names in MEMBERS.items() for name in names}


def _defined(law: object, name: str) -> bool:
    # The law defines ``name`` itself (not only the mix-in's neutral default), not None.
    own = getattr(law, "__dict__", {})
    if name in own:
        return own[name] is not None
    for klass in type(law).__mro__:
        if name in vars(klass):
            return klass is not _OWNER[name] and vars(klass)[name] is not None
    return False


def provides(law: object, capability: type) -> bool:
    """Whether ``law`` provides ``capability`` (by the mix-in or by its members).

    Parameters
    ----------
    law : Controller
        A law.
    capability : type
        One of :data:`CAPABILITIES`.

    Returns
    -------
    bool
        True when the law defines one of the capability's members itself (set to
        something other than None).

    Examples
    --------
    >>> from gyroctl.controllers import get_controller
    >>> provides(get_controller("adaptive"), ExtraSignals)
    False
    """
    return any(_defined(law, name) for name in MEMBERS[capability])


def capabilities(law: object) -> tuple[type, ...]:
    """The capabilities ``law`` provides, in the order of :data:`CAPABILITIES`.

    Parameters
    ----------
    law : Controller
        A law.

    Returns
    -------
    tuple of type
    """
    return tuple(c for c in CAPABILITIES if provides(law, c))


def member(law: object, name: str) -> Any:
    """The law's capability member ``name``, or the capability's neutral default.

    What gyroctl reads of a law's optional capabilities: ``member(law, "checks")``
    is the law's ``checks`` method if it has one, else one returning ``[]``;
    ``member(law, "signals")`` its extra signals, else ``()``.

    Parameters
    ----------
    law : Controller
        A law.
    name : str
        A member of one of :data:`CAPABILITIES` (``"checks"``, ``"signals"``, ...).

    Returns
    -------
    object
        A bound method, or the attribute's value.

    Raises
    ------
    KeyError
        For a name that is no capability's member.

    Examples
    --------
    >>> from gyroctl.controllers import get_controller
    >>> member(get_controller("sliding"), "signals"), member(get_controller("adaptive"),
    ...                                                        "signals")
    (('s1', 's2'), ())
    """
    owner = _OWNER[name]
    if _defined(law, name):
        return getattr(law, name)
    default = vars(owner)[name]
    return default.__get__(law, type(law)) if callable(default) else default


def is_member(name: str) -> bool:
    """Whether ``name`` is a member of one of :data:`CAPABILITIES`.

    Parameters
    ----------
    name : str
        An attribute name.

    Returns
    -------
    bool

    Examples
    --------
    >>> is_member("checks"), is_member("block")
    (True, False)
    """
    return name in _OWNER

"""The interface of an identification law: what every law declares.

A law is a :class:`Controller` that declares four things: its name and
description, its settings (a frozen dataclass that is its own TOML section) and the
:class:`~gyroctl.blocks.Block` that computes it, plus its design step if the block
reads gains. Its optional capabilities (design checks, description, Lyapunov
function, extra signals and figures, compiled kernels, search grid, simulation
limits) are mix-ins of :mod:`gyroctl.controllers.capabilities`. The simulation, the
results, the metrics, the figures, ``compare``, ``monte_carlo``, the design search,
the configuration reference and the command line read all of it from the registry
(:mod:`gyroctl.controllers.registry`), so a law registered with
:func:`~gyroctl.register_controller` works everywhere the built-in ones do.

The contract of the block
-------------------------
- inputs: any of the plant's measured state ``x, x_dot, y, y_dot``
  (:data:`~gyroctl.plant.STATE_NAMES`) and the reference state
  ``xm, xm_dot, ym, ym_dot`` (:data:`~gyroctl.systems.REFERENCE_NAMES`);
- outputs: the control ``ux, uy`` (:data:`~gyroctl.plant.INPUT_NAMES`), the seven
  estimates ``<parameter>_hat`` (:data:`~gyroctl.controllers.gainlaw.ESTIMATE_NAMES`)
  and the law's own signals
  (:attr:`ExtraSignals.signals <gyroctl.controllers.capabilities.ExtraSignals.signals>`);
- the block's name is the law's name (the closed loop names its states
  ``<name>_<state>``); Jacobians are optional: without them the fused engine
  differentiates the block numerically (:func:`~gyroctl.blocks.fuse`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from .. import schema
from ..errors import GyroctlError, LawError, NonFiniteSignalError, ParameterError
from ..schema import SectionKey
from . import capabilities
from .gainlaw import GAIN_STATE_NAMES

if TYPE_CHECKING:  # pragma: no cover
    from ..blocks import Block
    from ..config import Scenario
    from ..plant import NondimensionalParameters
    from ..reference import ReferenceModel

__all__ = ["Controller", "DesignContext", "SectionKey"]


@dataclass(frozen=True)
class DesignContext:
    """What a law's design step may use: the nominal plant, the reference, the bounds.

    Parameters
    ----------
    scenario : Scenario
        The whole scenario (for settings other laws do not need).
    nominal : NondimensionalParameters
        The plant the controller knows.
    A, B : ndarray
        The nominal plant's matrices (eq 5).
    reference : ReferenceModel
        The reference model; ``reference.Am`` is eq (6).
    alpha_m, alpha_u : float
        Realised bounds of the matched and unmatched disturbance (0 without one).
    K0 : ndarray, shape (2, 4)
        The initial estimate ``K^T(0)`` (``k0_scale`` times the nominal ``K*``).
    """

    scenario: Scenario
    nominal: NondimensionalParameters
    A: np.ndarray
    B: np.ndarray
    reference: ReferenceModel
    alpha_m: float
    alpha_u: float
    K0: np.ndarray

    @property
    def Am(self) -> np.ndarray:
        """The reference-model matrix of eq (6)."""
        return self.reference.Am


class Controller:
    """Base class of an identification law: what every law declares (see the module notes).

    A law needs four things: a :attr:`name`, a :attr:`description`, its
    :attr:`Settings` and its :meth:`block`, plus :meth:`design` if its block reads
    gains. Subclass it, set the class attributes, implement :meth:`block` (and
    :meth:`design`), then register an instance with :func:`~gyroctl.register_controller`;
    the registry refuses a law that lacks one of them, saying which.

    Everything else is optional and comes as a mix-in of
    :mod:`gyroctl.controllers.capabilities`, inherited next to ``Controller``:
    :class:`~gyroctl.controllers.capabilities.DesignChecks` (``checks``),
    :class:`~gyroctl.controllers.capabilities.DesignDescription` (``describe``),
    :class:`~gyroctl.controllers.capabilities.LyapunovFunction` (``lyapunov``),
    :class:`~gyroctl.controllers.capabilities.ExtraSignals` (``signals``,
    ``signal_arrays``, ``figures``),
    :class:`~gyroctl.controllers.capabilities.CompiledKernels` (``compiled``),
    :class:`~gyroctl.controllers.capabilities.SearchGrid` (``search_grid``,
    ``candidates``) and :class:`~gyroctl.controllers.capabilities.SimulationLimits`
    (``check_simulation``, ``long_run_warning``). A law that defines those members
    on a plain ``Controller`` subclass, as laws written before the mix-ins do,
    provides the same capabilities.

    Attributes
    ----------
    name : str
        Required. Registry name, TOML section, block name and file prefix (lowercase
        letters, digits and ``_``, starting with a letter; not a name with another
        meaning, such as ``all``, ``both``, a core section or a signal).
    description : str
        Required. One line, shown by ``gyroctl controllers``.
    Settings : type
        Required. A frozen dataclass whose fields are the TOML section's keys; every
        field has a default or the section must give it.
    title : str
        Optional. Figure titles ("Control input using <title>"; default the name).
    section : dict of str to SectionKey
        Optional. The section's keys, with their kinds and admissible ranges
        (:class:`~gyroctl.schema.Range`). When empty, they are derived from
        ``Settings``: the fields declared with :func:`gyroctl.schema.key` (kind,
        unit, range), else every field, of the kind its annotation or default tells
        (:func:`gyroctl.schema.field_kind`).
    alternatives : tuple of str
        Optional. Two keys of which a file gives one (a later file's one replaces the
        other), e.g. ``("Kf", "poles")``.

    Examples
    --------
    The smallest law: its name, description, settings and block (here a law that
    applies no control and estimates nothing new: ``K`` stays ``K(0)``).

    >>> from dataclasses import dataclass
    >>> import numpy as np
    >>> import gyroctl
    >>> @dataclass(frozen=True)
    ... class HoldSettings:
    ...     pass
    >>> class Hold(gyroctl.Controller):
    ...     name, description, Settings = "hold", "K held at K(0)", HoldSettings
    ...     def block(self, context, design, settings):
    ...         w1, w2 = context.reference.x_frequency, context.reference.y_frequency
    ...         return gyroctl.Block(
    ...             self.name, inputs=gyroctl.STATE_NAMES, states=gyroctl.GAIN_STATE_NAMES,
    ...             outputs=gyroctl.INPUT_NAMES + gyroctl.ESTIMATE_NAMES,
    ...             update=lambda t, k, u, p: np.zeros(8),
    ...             output=lambda t, k, u, p: np.concatenate(
    ...                 [np.zeros(2), gyroctl.estimate_vector(k.reshape(2, 4), w1**2, w2**2)]))
    >>> gyroctl.register_controller(Hold)
    <controller 'hold': K held at K(0)>
    >>> gyroctl.unregister_controller("hold")
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    title: ClassVar[str] = ""
    Settings: ClassVar[type] = type(None)
    section: ClassVar[dict[str, SectionKey]] = {}
    alternatives: ClassVar[tuple[str, ...]] = ()

    # --------------------------------------------------------------- settings
    def section_keys(self) -> dict[str, SectionKey]:
        """The keys of this law's TOML section (:attr:`section`, or from ``Settings``),
        with each key's default and doc read from ``Settings``.

        Returns
        -------
        dict of str to SectionKey
        """
        if self.section:
            return schema.bind(self.section, self.Settings)
        return schema.section_keys(self.Settings)

    def settings_from_section(self, table: dict) -> Any:
        """Build the settings from a TOML table (validated by ``Settings`` itself).

        Parameters
        ----------
        table : dict
            ``{key: value}`` as read from the law's section.

        Returns
        -------
        Settings
        """
        keys = self.section_keys()
        kwargs = {(keys[k].attribute or k) if k in keys else k: v for k, v in table.items()}
        try:
            return self.Settings(**kwargs)
        except TypeError as exc:  # a required key is missing
            raise ParameterError(self.name, f"incomplete section: {exc}") from None

    # ----------------------------------------------------------------- design
    def design(self, context: DesignContext, settings: Any) -> Any:
        """Compute the law's design (gains, P, lambda B, ...) from its settings.

        Required when the block reads its ``design`` argument (the default returns
        the settings themselves).

        Parameters
        ----------
        context : DesignContext
            The nominal plant, the reference and the disturbance bounds.
        settings : Settings
            The law's section.

        Returns
        -------
        object
            Whatever :meth:`block` (and the law's capabilities) need; recorded, not
            raised: a design that fails a condition is reported by its checks
            (:class:`~gyroctl.controllers.capabilities.DesignChecks`).
        """
        return settings

    # ------------------------------------------------------------- simulation
    def block(self, context: DesignContext, design: Any, settings: Any) -> Block:
        """Required. The law as a :class:`~gyroctl.blocks.Block` (see the module notes).

        Parameters
        ----------
        context : DesignContext
            The nominal plant, the reference, ``K(0)``.
        design : object
            The result of :meth:`design`.
        settings : Settings
            The law's section.

        Returns
        -------
        Block
        """
        raise NotImplementedError(f"controller {self.name!r} has no block")

    def initial_state(self, context: DesignContext, block: Block) -> np.ndarray:
        """The block's initial state: ``K^T(0)`` in the gain states, zero elsewhere.

        Parameters
        ----------
        context : DesignContext
            Holds ``K0``, the initial estimate.
        block : Block
            The law's block (its state names).

        Returns
        -------
        ndarray, shape (len(block.states),)
        """
        k0 = dict(zip(GAIN_STATE_NAMES, context.K0.reshape(8), strict=True))
        return np.array([k0.get(s, 0.0) for s in block.states], dtype=float)

    def __repr__(self) -> str:
        return f"<controller {self.name!r}: {self.description}>"

    def __init_subclass__(cls, **kwargs) -> None:
        # An override without a docstring documents itself by the base method's, or
        # by the capability's that declares it (a law written before the mix-ins).
        super().__init_subclass__(**kwargs)
        for attr, value in vars(cls).items():
            base = getattr(Controller, attr, None)
            if base is None:
                base = next((vars(c)[attr] for c in capabilities.CAPABILITIES
                             if attr in vars(c)), None)
            if callable(value) and base is not None and not getattr(value, "__doc__", None):
                value.__doc__ = base.__doc__


def law_failure(law: str, method: str, exc: BaseException, time: float | None = None
                ) -> Exception:
    """The error for ``exc`` raised by the law ``law``'s ``method`` (the one wording).

    Parameters
    ----------
    law : str
        The law's name.
    method : str
        What failed (``"design"``, ``"update"``, ``"output"``, ...).
    exc : BaseException
        What the law raised (``SystemExit`` included).
    time : float, optional
        The simulated time, for a failure during a run.

    Returns
    -------
    LawError
        Naming ``<law>.<method>``; raise it ``from exc`` to keep the traceback.
    """
    when = "" if time is None else f" at t = {float(time):.6g}"
    return LawError(f"{law}.{method}", f"the law's {method} failed{when}: "
                    f"{type(exc).__name__}: {exc}")


def law_call(law: Controller, method: str, *args: Any) -> Any:
    """``law.<method>(*args)``, a failure of the law's own code reported as the law's.

    gyroctl's errors pass through; any other exception (a plug-in's bug,
    ``SystemExit`` included) becomes a :class:`~gyroctl.errors.LawError` naming
    ``<law>.<method>`` (:func:`law_failure`), so the command line reports it in one
    line instead of a traceback.

    Parameters
    ----------
    law : Controller
        The law.
    method : str
        One of its methods (``"design"``, ``"block"``, ...), or a capability's
        (``"checks"``, ``"describe"``, ...: the capability's neutral default when the
        law has none, :func:`~gyroctl.controllers.capabilities.member`).
    *args
        Its arguments.

    Returns
    -------
    object
        What the method returns.
    """
    try:
        fn = getattr(law, method) if not capabilities.is_member(method) else \
            capabilities.member(law, method)
        return fn(*args)
    except GyroctlError:
        raise
    except (Exception, SystemExit) as exc:
        raise law_failure(law.name, method, exc) from exc


def guard_block(law: str, block: Block) -> Block:
    """``block`` with the law's functions guarded for use in a run.

    A function that raises (``SystemExit`` included) raises :func:`law_failure`'s
    error, with the time; one that returns NaN or inf from finite inputs raises
    :class:`~gyroctl.errors.NonFiniteSignalError` naming the first non-finite value,
    so that the run ends there (non-finite inputs come from elsewhere: the
    engine's own checks judge them). The values returned are the function's own.

    Parameters
    ----------
    law : str
        The law's name.
    block : Block
        Its block.

    Returns
    -------
    Block
    """
    def first_non_finite(value, names, method) -> str | None:
        # Which entry is NaN or inf, if one is (a Jacobian is a pair of arrays).
        for part in value if isinstance(value, tuple) else (value,):
            try:
                bad = np.flatnonzero(~np.isfinite(np.asarray(part, dtype=float).ravel()))
            except (TypeError, ValueError):  # not real numbers: the engine reports it
                return None
            if bad.size:
                return names[bad[0]] if bad[0] < len(names) else method
        return None

    def guarded(fn, method, names):
        if fn is None:
            return None

        def call(t, x, u, params):
            try:
                value = fn(t, x, u, params)
            except GyroctlError:
                raise
            except (Exception, SystemExit) as exc:
                raise law_failure(law, method, exc, t) from exc
            try:  # the hot path: NaN or inf make the sum so (overflow raises)
                if math.isfinite(math.fsum(value.ravel().tolist())):
                    return value
            except (AttributeError, TypeError, ValueError, OverflowError):
                pass  # not an array of real numbers, or huge ones: look closer
            name = first_non_finite(value, names, method)
            if name is not None and np.all(np.isfinite(u)):
                raise NonFiniteSignalError(law, float(t), name)
            return value

        return call

    derivatives = tuple(f"d{s}/dt" for s in block.states)
    return dataclasses.replace(
        block, update=guarded(block.update, "update", derivatives),
        output=guarded(block.output, "output", block.outputs),
        update_jacobian=guarded(block.update_jacobian, "update_jacobian", ()),
        output_jacobian=guarded(block.output_jacobian, "output_jacobian", ()))


def gain_lyapunov_term(M: np.ndarray, K_tilde: np.ndarray) -> np.ndarray | None:
    """``tr(K~ M^-1 K~^T) / 2`` along a run; None when ``M`` is singular.

    Parameters
    ----------
    M : ndarray, shape (2, 2)
        Adaptation gain.
    K_tilde : ndarray, shape (n, 2, 4)
        ``K^T - K*^T`` along the run.

    Returns
    -------
    ndarray, shape (n,) or None
    """
    if np.linalg.matrix_rank(M) < 2:
        return None
    Minv = np.linalg.inv(M)
    return 0.5 * np.einsum("nij,ik,nkj->n", K_tilde, Minv, K_tilde)

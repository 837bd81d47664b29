"""Blocks: one definition of each subsystem, two ways to run a closed loop.

A :class:`Block` holds a subsystem's equations once: its named inputs, states and
outputs, its update and output functions in python-control's ``(t, x, u, params)``
convention, and their Jacobians. From it come

- :meth:`Block.nlsys`, a :class:`control.NonlinearIOSystem` for
  :func:`control.interconnect` (the model of record), and
- :func:`fuse`, which joins blocks into one closed-loop right-hand side by
  evaluating each block's output once, in dependency order, and chains the blocks'
  Jacobians into the closed loop's Jacobian. It calls the very same functions, so
  the two paths integrate the same equations; the fused one skips python-control's
  per-call signal fixed-point iteration, and gives implicit solvers an exact
  Jacobian instead of finite differences.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # python-control is imported where it is used (1.9 s, scipy.signal)
    import control

__all__ = ["Block", "FusedSystem", "fuse", "with_jacobians", "NumericalJacobianWarning"]


class NumericalJacobianWarning(UserWarning):
    """A block has no Jacobian: the fused engine differentiates it numerically."""


_WARNED: set[str] = set()
# Central differences: the step balancing truncation (h^2) against round-off (eps / h).
_FD_STEP = float(np.finfo(float).eps) ** (1.0 / 3.0)


def _central(fun, z: np.ndarray, n_out: int) -> np.ndarray:
    """``d fun / d z`` by central differences, a step per entry from its scale."""
    J = np.empty((n_out, z.size))
    for j in range(z.size):
        h = _FD_STEP * max(1.0, abs(z[j]))
        zp, zm = z.copy(), z.copy()
        zp[j] += h
        zm[j] -= h
        J[:, j] = (np.asarray(fun(zp), float) - np.asarray(fun(zm), float)) / (zp[j] - zm[j])
    return J


def with_jacobians(block: Block) -> Block:
    """``block``, with central-difference Jacobians where it has none of its own.

    A block with states needs ``update_jacobian`` and one whose output depends on
    its states or inputs needs ``output_jacobian`` for the implicit solvers; where
    one is missing it is computed by central differences (step
    ``eps**(1/3) * max(1, |z_j|)`` per entry), and a
    :class:`NumericalJacobianWarning` says once per block name that the run will be
    slower. The right-hand side itself is untouched.

    Parameters
    ----------
    block : Block
        The subsystem.

    Returns
    -------
    Block
        ``block`` itself when nothing is missing.
    """
    needs_f = bool(block.states) and block.update is not None and block.update_jacobian is None
    needs_g = block.output is not None and block.output_jacobian is None \
        and (block.feedthrough or bool(block.states))
    if not (needs_f or needs_g):
        return block
    if block.name not in _WARNED:
        _WARNED.add(block.name)
        warnings.warn(f"block {block.name!r} has no Jacobian of its own: the fused engine "
                      "differentiates it numerically (central differences), so the run is "
                      "slower", NumericalJacobianWarning, stacklevel=3)
    changes = {}
    nx = len(block.states)
    if needs_f:
        f = block.update

        def update_jacobian(t, x, u, p, f=f):
            return (_central(lambda z: f(t, z, u, p), np.asarray(x, float), nx),
                    _central(lambda z: f(t, x, z, p), np.asarray(u, float), nx))

        changes["update_jacobian"] = update_jacobian
    if needs_g:
        g, ny = block.output, len(block.outputs)

        def output_jacobian(t, x, u, p, g=g):
            gx = _central(lambda z: g(t, z, u, p), np.asarray(x, float), ny) if nx \
                else np.zeros((ny, 0))
            return gx, _central(lambda z: g(t, x, z, p), np.asarray(u, float), ny)

        changes["output_jacobian"] = output_jacobian
    return dataclasses.replace(block, **changes)

Function = Callable[[float, np.ndarray, np.ndarray, dict], np.ndarray]
Jacobian = Callable[[float, np.ndarray, np.ndarray, dict], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True, eq=False)
class Block:
    """One subsystem: named signals, equations and their Jacobians.

    Parameters
    ----------
    name : str
        Subsystem name (the ``name=`` of its ``NonlinearIOSystem``).
    inputs, states, outputs : tuple of str
        Signal names. A closed loop wires an input to the output of the same name.
    update : callable or None
        ``update(t, x, u, params) -> dx/dt``; ``None`` for a static block.
    output : callable or None
        ``output(t, x, u, params) -> y``; ``None`` means ``y = x``.
    update_jacobian : callable or None
        ``(t, x, u, params) -> (df/dx, df/du)``; without it :func:`fuse`
        differentiates the block numerically (:func:`with_jacobians`).
    output_jacobian : callable or None
        ``(t, x, u, params) -> (dg/dx, dg/du)``; ``None`` means the output depends
        on neither (a source such as a function of time) or, with ``output=None``,
        that it is the state.
    feedthrough : bool
        Whether the output depends on the inputs (it decides the evaluation order).
    params : dict
        Default parameters (as for :func:`control.nlsys`).
    step : callable or None
        ``step(t, x, u, params, Ts) -> (y, next x)``: the block's own discrete step for
        a sampled run (:mod:`gyroctl.sampled`: its output at the sample and its state
        at the next); ``None`` means forward Euler on ``update`` with ``output``.
    """

    name: str
    inputs: tuple[str, ...]
    states: tuple[str, ...]
    outputs: tuple[str, ...]
    update: Function | None = None
    output: Function | None = None
    update_jacobian: Jacobian | None = None
    output_jacobian: Jacobian | None = None
    feedthrough: bool = False
    params: dict = field(default_factory=dict)
    step: Callable[[float, np.ndarray, np.ndarray, dict, float],
                   tuple[np.ndarray, np.ndarray]] | None = None

    def nlsys(self) -> control.NonlinearIOSystem:
        """This block as a :class:`control.NonlinearIOSystem` (signals named).

        Returns
        -------
        control.NonlinearIOSystem
        """
        import control  # deferred: python-control loads scipy.signal (1.9 s)

        states = {"states": list(self.states)} if self.states else {}
        return control.nlsys(
            self.update, self.output, name=self.name, inputs=list(self.inputs),
            outputs=list(self.outputs), params=dict(self.params), **states)


class FusedSystem:
    """The closed loop of a set of blocks as one right-hand side with its Jacobian.

    Built by :func:`fuse`. The state is the blocks' states concatenated in the order
    the blocks were given (as :func:`control.interconnect` orders them).

    Parameters
    ----------
    blocks : sequence of Block
        The subsystems; every input is wired to the output of the same name.
    outputs : sequence of str
        Signals returned by :meth:`outputs`.
    name : str
        Name of the closed loop.

    Attributes
    ----------
    blocks : tuple of Block
    state_names : tuple of str
    output_names : tuple of str
    params : dict
        The blocks' default parameters merged.
    """

    def __init__(self, blocks: Sequence[Block], outputs: Sequence[str], name: str):
        self.name = name
        self.blocks = tuple(with_jacobians(b) for b in blocks)
        self.params: dict = {}
        for b in self.blocks:
            self.params.update(b.params)
        # Every signal is some block's output; inputs are wired by name.
        signal: dict[str, int] = {}
        for b in self.blocks:
            for y in b.outputs:
                if y in signal:
                    raise ValueError(f"signal {y!r} is an output of two blocks")
                signal[y] = len(signal)
        self._n_signals = len(signal)
        offset = 0
        self._state_slices = []
        for b in self.blocks:
            self._state_slices.append(slice(offset, offset + len(b.states)))
            offset += len(b.states)
        self.nstates = offset
        # Named as control.interconnect names them.
        self.state_names = tuple(f"{b.name}_{s}" for b in self.blocks for s in b.states)
        self._in_idx, self._out_idx = [], []
        for b in self.blocks:
            missing = [u for u in b.inputs if u not in signal]
            if missing:
                raise ValueError(f"block {b.name!r}: inputs {missing} are nobody's output")
            self._in_idx.append(np.array([signal[u] for u in b.inputs], dtype=int))
            self._out_idx.append(np.array([signal[y] for y in b.outputs], dtype=int))
        self._order = self._evaluation_order()
        # d signal / d q of the blocks whose output is their state (constant rows).
        self._D_const = np.zeros((self._n_signals, self.nstates))
        for i, b in enumerate(self.blocks):
            if b.output is None:
                sl = self._state_slices[i]
                self._D_const[self._out_idx[i], sl] = np.eye(sl.stop - sl.start)
        self.output_names = tuple(outputs)
        self._outlist = np.array([signal[y] for y in outputs], dtype=int)
        self.n_rhs = 0
        self.n_jac = 0

    def _evaluation_order(self) -> list[int]:
        # Outputs without feedthrough depend on states and time only, so they come
        # first; the rest in an order where every input is already known.
        done = set()
        known: set[str] = set()
        order = []
        for i, b in enumerate(self.blocks):
            if not b.feedthrough:
                order.append(i)
                done.add(i)
                known.update(b.outputs)
        while len(order) < len(self.blocks):
            ready = [i for i, b in enumerate(self.blocks)
                     if i not in done and all(u in known for u in b.inputs)]
            if not ready:
                rest = [self.blocks[i].name for i in range(len(self.blocks)) if i not in done]
                raise ValueError(f"algebraic loop through blocks {rest}")
            for i in ready:
                order.append(i)
                done.add(i)
                known.update(self.blocks[i].outputs)
        return order

    def _signals(self, t: float, q: np.ndarray, params: dict) -> np.ndarray:
        sig = np.empty(self._n_signals)
        for i in self._order:
            b = self.blocks[i]
            x = q[self._state_slices[i]]
            if b.output is None:
                sig[self._out_idx[i]] = x
            else:
                sig[self._out_idx[i]] = b.output(t, x, sig[self._in_idx[i]], params)
        return sig

    def _params(self, params: dict | None) -> dict:
        if not params:
            return self.params
        merged = dict(self.params)
        merged.update(params)
        return merged

    def bind(self, params: dict | None = None):
        """``(rhs(t, q), jacobian(t, q), outputs(t, q))`` with ``params`` fixed.

        The solver's hot path: the parameters are merged once, not at every call.

        Parameters
        ----------
        params : dict, optional
            Passed to every block (merged over the blocks' defaults).

        Returns
        -------
        tuple of callable
        """
        p = self._params(params)
        return (lambda t, q: self._rhs(t, q, p), lambda t, q: self._jacobian(t, q, p),
                lambda t, q: self._signals(t, q, p)[self._outlist])

    def rhs(self, t: float, q: np.ndarray, params: dict | None = None) -> np.ndarray:
        """``dq/dt`` of the closed loop.

        Parameters
        ----------
        t : float
            Time.
        q : ndarray, shape (nstates,)
            Closed-loop state (the blocks' states in order).
        params : dict, optional
            Passed to every block (merged over the blocks' defaults).

        Returns
        -------
        ndarray, shape (nstates,)
        """
        return self._rhs(t, q, self._params(params))

    def _rhs(self, t: float, q: np.ndarray, p: dict) -> np.ndarray:
        self.n_rhs += 1
        sig = self._signals(t, q, p)
        dq = np.empty(self.nstates)
        for i, b in enumerate(self.blocks):
            if b.states:
                sl = self._state_slices[i]
                dq[sl] = b.update(t, q[sl], sig[self._in_idx[i]], p)
        return dq

    def outputs(self, t: float, q: np.ndarray, params: dict | None = None) -> np.ndarray:
        """The listed output signals at ``(t, q)``.

        Parameters
        ----------
        t : float
            Time.
        q : ndarray, shape (nstates,)
            Closed-loop state (the blocks' states in order).
        params : dict, optional
            Passed to every block (merged over the blocks' defaults).

        Returns
        -------
        ndarray, shape (len(output_names),)
        """
        return self._signals(t, q, self._params(params))[self._outlist]

    def jacobian(self, t: float, q: np.ndarray, params: dict | None = None) -> np.ndarray:
        """``d(dq/dt)/dq``, chained from the blocks' Jacobians.

        Parameters
        ----------
        t : float
            Time.
        q : ndarray, shape (nstates,)
            Closed-loop state (the blocks' states in order).
        params : dict, optional
            Passed to every block (merged over the blocks' defaults).

        Returns
        -------
        ndarray, shape (nstates, nstates)
        """
        return self._jacobian(t, q, self._params(params))

    def _jacobian(self, t: float, q: np.ndarray, p: dict) -> np.ndarray:
        self.n_jac += 1
        sig = self._signals(t, q, p)
        n = self.nstates
        D = self._D_const.copy()  # d signal / d q
        for i in self._order:
            b = self.blocks[i]
            sl = self._state_slices[i]
            if b.output is not None and b.output_jacobian is not None:
                gx, gu = b.output_jacobian(t, q[sl], sig[self._in_idx[i]], p)
                row = gu @ D[self._in_idx[i]]
                if sl.stop > sl.start:
                    row[:, sl] += gx
                D[self._out_idx[i]] = row
        J = np.zeros((n, n))
        for i, b in enumerate(self.blocks):
            sl = self._state_slices[i]
            if not b.states:
                continue
            fx, fu = b.update_jacobian(t, q[sl], sig[self._in_idx[i]], p)
            J[sl] = fu @ D[self._in_idx[i]]
            J[sl, sl] += fx
        return J

    def nlsys(self) -> control.NonlinearIOSystem:
        """The fused closed loop as one :class:`control.NonlinearIOSystem` (no inputs).

        Returns
        -------
        control.NonlinearIOSystem
        """
        import control  # deferred: python-control loads scipy.signal (1.9 s)

        return control.nlsys(
            lambda t, q, u, params: self.rhs(t, q, params),
            lambda t, q, u, params: self.outputs(t, q, params),
            name=self.name, inputs=0, states=list(self.state_names),
            outputs=list(self.output_names), params=dict(self.params))


def fuse(blocks: Sequence[Block], outputs: Sequence[str], name: str = "loop") -> FusedSystem:
    """Join ``blocks`` into one closed loop, wiring inputs to outputs by name.

    Parameters
    ----------
    blocks : sequence of Block
        Every input of every block must be the output of exactly one block.
    outputs : sequence of str
        Signals returned by :meth:`FusedSystem.outputs`.
    name : str
        Name of the closed loop (of its ``nlsys``).

    Returns
    -------
    FusedSystem

    Raises
    ------
    ValueError
        If a signal is unconnected or produced twice, or the feedthrough blocks form
        an algebraic loop. A block without Jacobians is differentiated numerically
        (:func:`with_jacobians`, with a :class:`NumericalJacobianWarning`).

    Examples
    --------
    >>> import numpy as np
    >>> integ = Block("integ", inputs=("u",), states=("x",), outputs=("x",),
    ...               update=lambda t, x, u, p: u,
    ...               update_jacobian=lambda t, x, u, p: (np.zeros((1, 1)), np.eye(1)))
    >>> gain = Block("gain", inputs=("x",), states=(), outputs=("u",),
    ...              output=lambda t, x, u, p: -2.0 * u,
    ...              output_jacobian=lambda t, x, u, p: (np.zeros((1, 0)), -2.0 * np.eye(1)),
    ...              feedthrough=True)
    >>> loop = fuse([integ, gain], outputs=["x"])
    >>> loop.rhs(0.0, np.array([1.5])), loop.jacobian(0.0, np.array([1.5]))
    (array([-3.]), array([[-2.]]))
    """
    return FusedSystem(blocks, outputs, name)

"""The shared block equations as kernels: plain functions of arrays and floats.

Each kernel is written once, in the subset of NumPy that numba compiles, and named
after the equation it implements. :func:`kernel` wraps it with
``numba.njit(cache=True)``: the ``compiled`` engine (:mod:`gyroctl.compiled`) calls
the compiled form from its closed-loop kernels, while the Python blocks of
:mod:`gyroctl.systems` and :mod:`gyroctl.controllers` call the very same source as
Python (``kernel.python``), so the ``fused`` and ``interconnect`` engines neither
pay numba's compile time nor change a bit of their numbers.

Compiled kernels are inlined into the kernels that call them (numba's
``inline="always"``): a law's closed-loop right-hand side is one piece of machine
code, with no arrays passed from kernel to kernel at every evaluation (measured in
``benchmarks/PROFILE.md``).

With ``GYROCTL_FAST_COMPILE=1`` (``kernels.FAST_COMPILE``, a prototype, off by default),
a slice store (``J[0:4, :] = value``, ``fu[0:8, 0:4] += dX``, ``ys[j, :] =
row``) is a plain loop: the kernel's compiled form is its source with every store
into a slice rewritten as a call of :func:`put` (``+=``: :func:`put_add`), whose
compiled form loops over the value's shape (:func:`compiled_source`). numba's own
slice assignment generates broadcasting checks, an overlap test, a copying path and
a formatted shape-mismatch error at every store, a large part of numba's compile
time (``benchmarks/PROFILE.md``); the loop stores the same
values, so the numbers do not change. The Python form is the source as written.

Compilation is lazy: numba compiles a kernel at its first compiled call and keeps
the machine code on disk (``cache=True``), so only the first process that uses the
compiled engine pays for it. Without numba, :func:`kernel` returns the function
itself (with ``python`` pointing to it): everything runs, the compiled engine at
Python speed (:data:`HAVE_NUMBA` says which).
"""

from __future__ import annotations

import ast
import gc
import inspect
import os
import textwrap
import types
from collections.abc import Callable

import numpy as np

try:  # numba is a dependency; the fallback keeps gyroctl usable where it has no wheel
    import numba as _numba
except ImportError:  # pragma: no cover - exercised only without numba
    _numba = None

if _numba is not None:
    from numba.core import event as _event

    class _NoCollectionWhileCompiling(_event.Listener):
        """Python's cyclic garbage collector off while numba compiles (issue 21).

        numba's compiler makes millions of short-lived objects; in a process that
        holds gyroctl, SciPy and numba, each of the collector's full passes walks
        them all, about 15 % of a law's first compile (``benchmarks/PROFILE.md``).
        The collector is switched off at the start of the outermost compile and
        back on (if it was on) at its end; nothing else changes.
        """

        def __init__(self):
            self.depth, self.was_enabled = 0, False

        def on_start(self, ev):
            if self.depth == 0:
                self.was_enabled = gc.isenabled()
                gc.disable()
            self.depth += 1

        def on_end(self, ev):
            self.depth -= 1
            if self.depth == 0 and self.was_enabled:
                gc.enable()

    _event.register("numba:compile", _NoCollectionWhileCompiling())

__all__ = ["HAVE_NUMBA", "kernel", "dot", "zeros", "put", "put_add", "put_column",
           "put_add_column",
           "compiled_source", "plant_derivative", "state_out_of_bound",
           "reference_derivative", "rate_offset", "rate_coupling", "gain_law_derivative",
           "gain_law_jacobian", "control_gain_jacobian"]

#: Whether numba is installed (the compiled engine then runs compiled code).
HAVE_NUMBA = _numba is not None

#: The compile-time prototype of issue 21 (``GYROCTL_FAST_COMPILE=1`` in the
#: environment; off by default, measured in ``benchmarks/PROFILE.md``): the compiled
#: forms store into slices by loops (:func:`compiled_source`) and :func:`dot` and the
#: stores are compiled once per signature and called (LLVM inlines them) instead of
#: being inlined into every caller by numba. The numbers are the same. numba's disk
#: cache does not tell the two apart for a kernel without slice stores: clear it
#: (``NUMBA_CACHE_DIR``) when switching.
FAST_COMPILE = os.environ.get("GYROCTL_FAST_COMPILE", "") not in ("", "0")


class _PythonNamespace(dict):
    """A module's globals as a kernel's Python form sees them: kernels by their Python form.

    So a kernel that calls another one runs, as Python, the other one's Python form
    too: nothing is compiled on the Python path.
    """

    def __init__(self, module_globals: dict):
        super().__init__(__builtins__=module_globals["__builtins__"],
                         __name__=module_globals["__name__"])
        self._module = module_globals

    def __getitem__(self, name: str):
        value = self._module[name]
        return getattr(value, "python", value)


def kernel(function: Callable | None = None, **options) -> Callable:
    """``function`` compiled by numba (lazily, cached on disk); its Python form as ``.python``.

    The compiled form (the returned dispatcher) is compiled at its first call and
    calls other kernels compiled; ``.python`` runs the same source as Python and
    calls other kernels' Python forms, so the Python engines pay no compile time and
    keep NumPy's arithmetic bit for bit.

    Parameters
    ----------
    function : callable
        A plain function of arrays and floats in numba's subset of NumPy.
    **options
        Further options of ``numba.njit`` (``@kernel(error_model="numpy")``).

    Returns
    -------
    callable
        A numba dispatcher, or ``function`` itself without numba; either way with
        ``.python``, the uncompiled form.

    Examples
    --------
    A kernel of this module, run as Python (its compiled form is the kernel itself):

    >>> reference_derivative.python(2.0 * np.eye(4), np.ones(4))
    array([2., 2., 2., 2.])
    """
    if function is None:  # @kernel(error_model="numpy"): numba options
        return lambda f: kernel(f, **options)
    if _numba is None:  # pragma: no cover
        function.python = function
        return function
    dispatcher = _numba.njit(**{"cache": True, "inline": "always", **options})(
        _compiled_form(function) if FAST_COMPILE else function)
    dispatcher.python = types.FunctionType(
        function.__code__, _PythonNamespace(function.__globals__), function.__name__,
        function.__defaults__, function.__closure__)
    dispatcher.python.__doc__ = function.__doc__
    dispatcher.python.__qualname__ = function.__qualname__
    return dispatcher


class _SliceStores(ast.NodeTransformer):
    """Rewrites ``a[i:, j:k] = v`` as ``put(a, v, i, j)`` and ``+=`` as ``put_add``.

    Only stores whose index is one slice, two slices, or an index and a slice (a
    row) are rewritten; any other store is left to numba.
    """

    rewritten = 0

    @staticmethod
    def _starts(index):
        """``(starts, column)`` of a store's index, or None if it is not rewritten."""
        parts = index.elts if isinstance(index, ast.Tuple) else [index]
        slices = [isinstance(p, ast.Slice) for p in parts]
        if len(parts) not in (1, 2) or not any(slices) \
                or any(p.step is not None for p in parts if isinstance(p, ast.Slice)) \
                or any(isinstance(p, ast.Starred) for p in parts):
            return None
        starts = [(p.lower or ast.Constant(0)) if isinstance(p, ast.Slice) else p
                  for p in parts]
        return starts, slices == [True, False]  # a slice of a column

    def _store(self, node, target, value, helper):
        if not isinstance(target, ast.Subscript) or isinstance(value, ast.Constant):
            return node
        found = self._starts(target.slice)
        if found is None:
            return node
        starts, column = found
        self.rewritten += 1
        name = helper + ("_column" if column else "")
        call = ast.Call(ast.Name(name, ast.Load()), [target.value, value, *starts], [])
        return ast.copy_location(ast.Expr(call), node)

    def visit_Assign(self, node):
        if len(node.targets) != 1:
            return node
        return self._store(node, node.targets[0], node.value, "_kernel_put")

    def visit_AugAssign(self, node):
        if not isinstance(node.op, ast.Add):
            return node
        return self._store(node, node.target, node.value, "_kernel_put_add")


def compiled_source(function: Callable) -> str:
    """The source of ``function``'s compiled form: slice stores as :func:`put` calls.

    Parameters
    ----------
    function : callable
        A kernel's Python form (a plain function, its source in a file).

    Returns
    -------
    str

    Examples
    --------
    >>> print(compiled_source(rate_coupling.python).splitlines()[-1])
        return dX
    >>> print(compiled_source(control_gain_jacobian.python).splitlines()[-3])
        _kernel_put(dk, X, 0, 0)
    """
    tree, _ = _rewritten(function)
    return ast.unparse(tree)


def _rewritten(function: Callable):
    lines, first = inspect.getsourcelines(function)
    tree = ast.parse(textwrap.dedent("".join(lines)))
    ast.increment_lineno(tree, first - 1)
    definition = tree.body[0]
    definition.decorator_list = []
    definition.body = [s for i, s in enumerate(definition.body)  # no docstring
                       if not (i == 0 and isinstance(s, ast.Expr)
                               and isinstance(s.value, ast.Constant))] or [ast.Pass()]
    stores = _SliceStores()
    tree = ast.fix_missing_locations(stores.visit(tree))
    return tree, stores.rewritten


def _compiled_form(function: Callable) -> Callable:
    """``function`` with its slice stores rewritten (:func:`compiled_source`).

    The same function when it has none (or its source cannot be read). The new
    function has the same name, file, line numbers and module globals, which gain
    the two helpers: numba's cache finds it by its file and name.
    """
    try:
        tree, rewritten = _rewritten(function)
    except (OSError, TypeError, SyntaxError):  # pragma: no cover - no source
        return function
    if not rewritten or function.__closure__:
        return function
    namespace = function.__globals__
    namespace.setdefault("_kernel_put", put)
    namespace.setdefault("_kernel_put_add", put_add)
    namespace.setdefault("_kernel_put_column", put_column)
    namespace.setdefault("_kernel_put_add_column", put_add_column)
    code = compile(tree, function.__code__.co_filename, "exec")
    scope: dict = {}
    exec(code, namespace, scope)
    compiled = scope[function.__name__]
    compiled.__defaults__ = function.__defaults__
    compiled.__qualname__ = function.__qualname__
    compiled.__doc__ = function.__doc__
    compiled.__module__ = function.__module__
    return compiled


def put(dest: np.ndarray, value: np.ndarray, i, j=0) -> None:
    """``dest[i:i + m] = value`` (1-D), ``dest[i:i + m, j:j + n] = value``, ``dest[i, j:j + n]``.

    The slice store of a kernel's compiled form (:func:`compiled_source`): the
    block of ``dest`` that starts at ``i`` (row ``i``, column ``j`` of a matrix) and
    has ``value``'s shape (a vector ``value`` into a matrix: part of row ``i``).
    As Python it is NumPy's slice assignment; compiled, a loop (no shape checks:
    the kernels' shapes are fixed).

    Parameters
    ----------
    dest : ndarray, 1-D or 2-D
        Changed in place.
    value : ndarray
        The values.
    i, j : int
        Where the block starts.

    Examples
    --------
    >>> a = np.zeros((2, 3))
    >>> put(a, np.ones(2), 1, 1)
    >>> a
    array([[0., 0., 0.],
           [0., 1., 1.]])
    """
    if dest.ndim == 1:
        dest[i:i + value.shape[0]] = value
    elif value.ndim == 1:
        dest[i, j:j + value.shape[0]] = value
    else:
        dest[i:i + value.shape[0], j:j + value.shape[1]] = value


def put_add(dest: np.ndarray, value: np.ndarray, i, j=0) -> None:
    """:func:`put` with ``+=``: the block of ``dest`` plus ``value``, element by element.

    Parameters
    ----------
    dest : ndarray, 1-D or 2-D
        Changed in place.
    value : ndarray
        The block added.
    i, j : int
        Where the block starts: its first row (and column; ``j`` unused for a 1-D ``dest``).

    Examples
    --------
    >>> a = np.ones(3)
    >>> put_add(a, np.ones(2), 1)
    >>> a
    array([1., 2., 2.])
    """
    if dest.ndim == 1:
        dest[i:i + value.shape[0]] += value
    elif value.ndim == 1:
        dest[i, j:j + value.shape[0]] += value
    else:
        dest[i:i + value.shape[0], j:j + value.shape[1]] += value


def put_column(dest: np.ndarray, value: np.ndarray, i, j) -> None:
    """``dest[i:i + m, j] = value``: a vector into part of column ``j`` (as :func:`put`).

    Parameters
    ----------
    dest : ndarray, 1-D or 2-D
        Changed in place.
    value : ndarray
        The block, a vector.
    i, j : int
        Where the block starts: its first row (and the column).

    Examples
    --------
    >>> a = np.zeros((3, 2))
    >>> put_column(a, np.ones(2), 1, 1)
    >>> a[:, 1]
    array([0., 1., 1.])
    """
    dest[i:i + value.shape[0], j] = value


def put_add_column(dest: np.ndarray, value: np.ndarray, i, j) -> None:
    """``dest[i:i + m, j] += value`` (as :func:`put_column`).

    Parameters
    ----------
    dest : ndarray, 1-D or 2-D
        Changed in place.
    value : ndarray
        The block added, a vector.
    i, j : int
        Where the block starts: its first row (and the column).
    """
    dest[i:i + value.shape[0], j] += value


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The matrix product ``a @ b`` of the kernels (``b`` a vector or a matrix).

    As Python it is NumPy's ``a @ b``. Compiled, it is a plain loop: numba's ``@``
    calls BLAS, whose call overhead (about 0.45 us) is what a 4x4 product costs a
    hundred times over, and the kernels make a dozen such products per evaluation.
    The loop sums in index order; results agree with BLAS to round-off.

    Parameters
    ----------
    a : ndarray, shape (m, n)
        Matrix.
    b : ndarray, shape (n,) or (n, k)
        Vector or matrix.

    Returns
    -------
    ndarray, shape (m,) or (m, k)

    Examples
    --------
    >>> dot(np.eye(2), np.array([1.0, 2.0]))
    array([1., 2.])
    """
    return a @ b


def zeros(rows: int, columns: int) -> np.ndarray:
    """``np.zeros((rows, columns))``: every array the flat closed-loop kernels make.

    As Python it is ``np.zeros``. Compiled, it is ``np.empty`` of a pair zeroed by
    a loop, compiled once and called (a numba overload, which types its arguments
    without their literal values): one allocation of one type for all the kernels
    of a law, so numba compiles NumPy's allocation once, not once per shape type
    (``np.zeros`` and ``np.empty`` of a vector and of a pair, about 0.1 s each;
    ``benchmarks/PROFILE.md``, issue 21). A kernel takes row 0 for a vector.

    Parameters
    ----------
    rows, columns : int

    Returns
    -------
    ndarray, shape (rows, columns)

    Examples
    --------
    >>> zeros(1, 3)[0]
    array([0., 0., 0.])
    """
    return np.zeros((rows, columns))


if _numba is not None:
    from numba.extending import overload as _overload

    @_overload(zeros, inline="never")
    def _zeros_compiled(rows, columns):
        def zeros_loop(rows, columns):
            a = np.empty((rows, columns))
            for i in range(rows):
                for j in range(columns):
                    a[i, j] = 0.0
            return a
        return zeros_loop

    @_overload(dot, inline="never" if FAST_COMPILE else "always")
    def _dot_compiled(a, b):
        if b.ndim == 1:
            def matvec(a, b):
                out = np.zeros(a.shape[0])
                for i in range(a.shape[0]):
                    for j in range(a.shape[1]):
                        out[i] += a[i, j] * b[j]
                return out
            return matvec

        def matmat(a, b):
            out = np.zeros((a.shape[0], b.shape[1]))
            for i in range(a.shape[0]):
                for k in range(a.shape[1]):
                    aik = a[i, k]
                    for j in range(b.shape[1]):
                        out[i, j] += aik * b[k, j]
            return out
        return matmat


    def _store_loops(add: bool):
        def overload_store(dest, value, i, j=0):
            if dest.ndim == 1:
                def store1(dest, value, i, j=0):
                    for k in range(value.shape[0]):
                        dest[i + k] = dest[i + k] + value[k] if add else value[k]
                return store1
            if value.ndim == 1:
                def store_row(dest, value, i, j=0):
                    for k in range(value.shape[0]):
                        dest[i, j + k] = dest[i, j + k] + value[k] if add else value[k]
                return store_row

            def store2(dest, value, i, j=0):
                for r in range(value.shape[0]):
                    for c in range(value.shape[1]):
                        dest[i + r, j + c] = (dest[i + r, j + c] + value[r, c] if add
                                              else value[r, c])
            return store2
        return overload_store

    def _column_loop(add: bool):
        def overload_column(dest, value, i, j):
            def store_column(dest, value, i, j):
                for k in range(value.shape[0]):
                    dest[i + k, j] = dest[i + k, j] + value[k] if add else value[k]
            return store_column
        return overload_column

    _INL = "never"  # each store compiled once per signature; LLVM inlines the loops
    _overload(put, inline=_INL)(_store_loops(False))
    _overload(put_add, inline=_INL)(_store_loops(True))
    _overload(put_column, inline=_INL)(_column_loop(False))
    _overload(put_add_column, inline=_INL)(_column_loop(True))


@kernel
def plant_derivative(A: np.ndarray, input_matrix: np.ndarray, X: np.ndarray,
                     u: np.ndarray) -> np.ndarray:
    """Eq (5): ``X' = A X + B (u + fm) + fu`` with ``input_matrix = [B, B, I4]``.

    Parameters
    ----------
    A : ndarray, shape (4, 4)
        Plant matrix.
    input_matrix : ndarray, shape (4, 8)
        ``[B, B, I4]``: ``d X' / d [u, fm, fu]``.
    X : ndarray, shape (4,)
        Plant state.
    u : ndarray, shape (8,)
        ``[ux, uy, fm1, fm2, fu1 .. fu4]``.

    Returns
    -------
    ndarray, shape (4,)

    Examples
    --------
    >>> plant_derivative.python(-np.eye(4), np.ones((4, 8)), np.ones(4), np.zeros(8))
    array([-1., -1., -1., -1.])
    """
    return dot(A, X) + dot(input_matrix, u)


@kernel
def rate_offset(t, a, b, amplitude, omega):
    """The change of the angular rate from its base: ``a + b t + amplitude sin(omega t)``.

    One piece of a :class:`gyroctl.rate.RateProfile` (non-dimensional); every engine
    evaluates the rate through it.

    Parameters
    ----------
    t : float or ndarray
        Non-dimensional time.
    a, b : float or ndarray
        The piece's line.
    amplitude, omega : float
        The sine.

    Returns
    -------
    float or ndarray

    Examples
    --------
    >>> float(rate_offset.python(2.0, 0.5, 0.25, 0.0, 0.0))
    1.0
    """
    return a + b * t + amplitude * np.sin(omega * t)


@kernel
def rate_coupling(dX: np.ndarray, X: np.ndarray, delta: float) -> np.ndarray:
    """``dX`` plus the Coriolis terms of a rate ``delta`` above the base rate.

    The plant matrix carries ``+2 Omega_z`` in ``d x'' / d y'`` and ``-2 Omega_z`` in
    ``d y'' / d x'`` (:func:`gyroctl.plant.plant_matrices`); a rate ``delta`` above
    the one in ``A`` adds ``2 delta y'`` to ``x''`` and ``-2 delta x'`` to ``y''``.

    Parameters
    ----------
    dX : ndarray, shape (4,)
        ``A X + ...`` at the base rate (changed in place and returned).
    X : ndarray, shape (4,)
        Plant state.
    delta : float
        ``Omega_z(t) - Omega_z`` of ``A`` (non-dimensional).

    Returns
    -------
    ndarray, shape (4,)

    Examples
    --------
    >>> rate_coupling.python(np.zeros(4), np.array([0.0, 1.0, 0.0, 2.0]), 0.5)
    array([ 0.,  2.,  0., -1.])
    """
    dX[1] += 2.0 * delta * X[3]
    dX[3] -= 2.0 * delta * X[1]
    return dX


@kernel
def state_out_of_bound(X: np.ndarray, bound: float) -> bool:
    """Whether a state is NaN, infinite or beyond ``bound`` in magnitude.

    Parameters
    ----------
    X : ndarray
        The state.
    bound : float
        The divergence bound.

    Returns
    -------
    bool

    Examples
    --------
    >>> state_out_of_bound.python(np.array([1.0, np.nan]), 10.0)
    True
    """
    return not np.abs(X).max() <= bound  # also catches NaN


@kernel
def reference_derivative(Am: np.ndarray, Xm: np.ndarray) -> np.ndarray:
    """Eq (6) integrated: ``Xm' = Am Xm``.

    Parameters
    ----------
    Am : ndarray, shape (4, 4)
        Reference-model matrix.
    Xm : ndarray, shape (4,)
        Reference state.

    Returns
    -------
    ndarray, shape (4,)

    Examples
    --------
    >>> reference_derivative.python(np.eye(4), np.arange(4.0))
    array([0., 1., 2., 3.])
    """
    return dot(Am, Xm)


@kernel
def gain_law_derivative(v: np.ndarray, X: np.ndarray) -> np.ndarray:
    """The gradient gain law ``vec(K^T)' = vec(-outer(v, X))`` (eqs 16, 29).

    Parameters
    ----------
    v : ndarray, shape (2,)
        The gain-law vector (``M B^T P e`` or ``M B^T lambda^T s``).
    X : ndarray, shape (4,)
        The regressor.

    Returns
    -------
    ndarray, shape (8,)

    Examples
    --------
    >>> gain_law_derivative.python(np.array([1.0, 2.0]), np.ones(4))
    array([-1., -1., -1., -1., -2., -2., -2., -2.])
    """
    dk = np.empty(8)
    for i in range(2):  # element by element: the products -np.outer(v, X) makes, no temporaries
        for j in range(4):
            dk[4 * i + j] = -(v[i] * X[j])
    return dk


@kernel
def gain_law_jacobian(v: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians of ``vec(-outer(v, X))`` (8) with respect to ``v`` (2) and ``X`` (4).

    Parameters
    ----------
    v : ndarray, shape (2,)
        The gain-law vector (e.g. ``M B^T P e``).
    X : ndarray, shape (4,)
        The regressor.

    Returns
    -------
    dv : ndarray, shape (8, 2)
        ``-kron(I2, X[:, None])``.
    dX : ndarray, shape (8, 4)
        ``-kron(v[:, None], I4)``.

    Examples
    --------
    >>> v, X = np.array([2.0, -1.0]), np.array([1.0, 2.0, 3.0, 4.0])
    >>> dv, dX = gain_law_jacobian.python(v, X)
    >>> bool(np.array_equal(dv, -np.kron(np.eye(2), X[:, None])))
    True
    >>> bool(np.array_equal(dX, -np.kron(v[:, None], np.eye(4))))
    True
    """
    # Built by slicing: np.kron costs ~40 us a call, and this is in every Jacobian.
    dv = np.zeros((8, 2))
    dv[0:4, 0] = -X
    dv[4:8, 1] = -X
    dX = np.zeros((8, 4))
    for i in range(4):
        dX[i, i] = -v[0]
        dX[4 + i, i] = -v[1]
    return dv, dX


@kernel
def control_gain_jacobian(KT: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians of ``K^T X`` (2) with respect to ``vec(K^T)`` (8) and ``X`` (4).

    Parameters
    ----------
    KT : ndarray, shape (2, 4)
        The gain ``K^T``.
    X : ndarray, shape (4,)
        The regressor.

    Returns
    -------
    dk : ndarray, shape (2, 8)
        ``kron(I2, X[None, :])``.
    dX : ndarray, shape (2, 4)
        ``K^T``.

    Examples
    --------
    >>> X = np.array([1.0, 2.0, 3.0, 4.0])
    >>> dk, _ = control_gain_jacobian.python(np.zeros((2, 4)), X)
    >>> bool(np.array_equal(dk, np.kron(np.eye(2), X[None, :])))
    True
    """
    dk = np.zeros((2, 8))
    dk[0, 0:4] = X
    dk[1, 4:8] = X
    return dk, KT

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

The compiled engine's closed-loop kernels (each law's right-hand side, Jacobian and
signals) are *flat*: loops over the state and the parameter vector that compute the
products of the block kernels in the same order, without views or array
temporaries, which numba compiles in a fraction of the time (``benchmarks/PROFILE.md``,
issue 21). Their helpers are *macros* (``@kernel(macro=True)``): in a kernel's compiled
form each call of one is replaced by the helper's statements (:func:`compiled_source`),
since numba's own inlining copies the helper's IR and re-runs its passes at every
call site. The Python form calls the helper.

Compilation is lazy: numba compiles a kernel at its first compiled call and keeps
the machine code on disk (``cache=True``), so only the first process that uses the
compiled engine pays for it. Without numba, :func:`kernel` returns the function
itself (with ``python`` pointing to it): everything runs, the compiled engine at
Python speed (:data:`HAVE_NUMBA` says which).
"""

from __future__ import annotations

import ast
import copy
import functools
import gc
import importlib.util
import inspect
import textwrap
import types
from collections.abc import Callable

import numpy as np

#: numba, once a kernel's compiled form is first needed (:func:`_numba_module`):
#: importing it costs 0.3-0.5 s, which commands that compile nothing do not pay.
_numba = None


def _gc_listener(event):
    """Python's cyclic garbage collector off while numba compiles (issue 21).

    numba's compiler makes millions of short-lived objects; in a process that
    holds gyroctl, SciPy and numba, each of the collector's full passes walks
    them all, about 15 % of a law's first compile (``benchmarks/PROFILE.md``).
    The collector is switched off at the start of the outermost compile and
    back on (if it was on) at its end; nothing else changes.
    """

    class _NoCollectionWhileCompiling(event.Listener):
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

    return _NoCollectionWhileCompiling()


__all__ = ["HAVE_NUMBA", "kernel", "dot", "zeros", "compiled_source", "plant_derivative",
           "state_out_of_bound",
           "reference_derivative", "rate_offset", "rate_coupling", "gain_law_derivative",
           "gain_law_jacobian", "control_gain_jacobian"]

#: Whether numba is installed (the compiled engine then runs compiled code). numba is a
#: dependency; without it (a platform with no wheel) everything runs, the compiled
#: engine at Python speed.
HAVE_NUMBA = importlib.util.find_spec("numba") is not None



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


def kernel(function: Callable | None = None, *, macro: bool = False,
           **options) -> Callable:
    """``function`` compiled by numba (lazily, cached on disk); its Python form as ``.python``.

    The compiled form (the returned dispatcher) is compiled at its first call and
    calls other kernels compiled; ``.python`` runs the same source as Python and
    calls other kernels' Python forms, so the Python engines pay no compile time and
    keep NumPy's arithmetic bit for bit.

    Parameters
    ----------
    function : callable
        A plain function of arrays and floats in numba's subset of NumPy.
    macro : bool
        A helper of the flat kernels: in other kernels' compiled forms a call of it
        is replaced by its statements (:func:`compiled_source`). Its body may
        return only at its end and may not rebind its parameters.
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
        return lambda f: kernel(f, macro=macro, **options)
    if not HAVE_NUMBA:  # pragma: no cover
        function.python = function
        return function
    python = types.FunctionType(
        function.__code__, _PythonNamespace(function.__globals__), function.__name__,
        function.__defaults__, function.__closure__)
    python.__doc__ = function.__doc__
    python.__qualname__ = function.__qualname__
    lazy = _Kernel(function, python, macro, options)
    _KERNELS.append(lazy)
    return lazy


#: Every kernel made by :func:`kernel`, in the order they were defined.
_KERNELS: list[_Kernel] = []


class _Kernel:
    """A kernel whose numba dispatcher is made at its first compiled use.

    Calling it, or asking for a dispatcher's attribute (``overloads``, ``compile``),
    imports numba, makes its dispatcher and those of the kernels its compiled form
    calls, and replaces them in the module namespaces where kernels are defined
    (:func:`_materialize`): numba then finds dispatchers where a kernel calls another.
    ``.python`` is the Python form, ``.macro`` the macro body (``kernel(macro=True)``)
    or None.
    """

    def __init__(self, function: Callable, python: Callable, macro: bool, options: dict):
        functools.update_wrapper(self, function)
        self.function, self.python, self.options = function, python, options
        self.dispatcher = None
        self._is_macro, self._macro = macro, None

    @property
    def macro(self):
        if self._is_macro and self._macro is None:
            self._macro = _macro_body(self.function)
        return self._macro

    def __call__(self, *args, **kwargs):
        return compiled(self)(*args, **kwargs)

    def __getattr__(self, name: str):
        if name.startswith("_") or name in ("function", "python", "dispatcher", "options"):
            raise AttributeError(name)
        return getattr(compiled(self), name)

    def __repr__(self) -> str:
        return f"<kernel {self.__qualname__}>"


def compiled(function: Callable) -> Callable:
    """The numba dispatcher of a kernel (made, with every other kernel's, on first use).

    Parameters
    ----------
    function : callable
        A kernel made by :func:`kernel`; anything else is returned as it is.

    Returns
    -------
    callable
        The dispatcher (compiled at its first call, from numba's disk cache when
        it is there).
    """
    if isinstance(function, _Kernel):
        if function.dispatcher is None:
            _materialize(function)
        return function.dispatcher
    return function


def _numba_module():
    """numba, imported once, with the compiled forms of :func:`dot` and :func:`zeros` and
    the collector switched off while it compiles."""
    global _numba
    if _numba is None:
        # deferred: numba (0.6 s), an optional dependency loaded at the first compile
        import numba
        from numba.core import event

        _register_overloads(numba)
        event.register("numba:compile", _gc_listener(event))
        _numba = numba
    return _numba


def _materialize(root: _Kernel) -> None:
    """Give ``root`` its dispatcher, and every kernel its compiled form calls.

    Only those: expanding a kernel's macros (:func:`_compiled_form`) costs a few
    milliseconds, and a law's first compile needs its own three kernels, not the
    sixty-odd of every law (0.25 s for all, issue 21). The new dispatchers replace
    their kernels in the namespaces where kernels are defined.
    """
    numba = _numba_module()
    todo = [root]
    while todo:
        k = todo.pop()
        if k.dispatcher is not None:
            continue
        form = _compiled_form(k.function)
        k.dispatcher = numba.njit(**{"cache": True, "inline": "always", **k.options})(form)
        k.dispatcher.python = k.python
        if k.macro is not None:
            k.dispatcher.macro = k.macro
        todo += [v for v in map(form.__globals__.get, _global_names(form.__code__))
                 if isinstance(v, _Kernel) and v.dispatcher is None]
    for namespace in {id(k.function.__globals__): k.function.__globals__
                      for k in _KERNELS}.values():
        for name, value in list(namespace.items()):
            if isinstance(value, _Kernel) and value.dispatcher is not None:
                namespace[name] = value.dispatcher


def _global_names(code: types.CodeType) -> set:
    """The global (and attribute) names ``code`` and the code nested in it refer to."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _global_names(const)
    return names


def _function_tree(function: Callable):
    """``function``'s source as a module tree and its definition (no decorator, docstring)."""
    lines, first = inspect.getsourcelines(function)
    tree = ast.parse(textwrap.dedent("".join(lines)))
    ast.increment_lineno(tree, first - 1)
    definition = tree.body[0]
    definition.decorator_list = []
    definition.body = [s for i, s in enumerate(definition.body)  # no docstring
                       if not (i == 0 and isinstance(s, ast.Expr)
                               and isinstance(s.value, ast.Constant))] or [ast.Pass()]
    return tree, definition


class _Rename(ast.NodeTransformer):
    def __init__(self, mapping: dict):
        self.mapping = mapping

    def visit_Name(self, node):
        if node.id in self.mapping:
            return ast.copy_location(ast.Name(self.mapping[node.id], node.ctx), node)
        return node


def _names(nodes, ctx) -> set:
    return {n.id for node in nodes for n in ast.walk(node)
            if isinstance(n, ast.Name) and isinstance(n.ctx, ctx)}


class _Macro:
    """A macro kernel's parameters, statements, result and globals (``kernel(macro=True)``)."""

    def __init__(self, function: Callable):
        _, definition = _function_tree(function)
        self.name, self.module = function.__name__, function.__globals__
        _expand(definition, self.module)  # macros it calls
        self.params = [a.arg for a in definition.args.args]
        body, self.result = definition.body, None
        if isinstance(body[-1], ast.Return):
            body, self.result = body[:-1], body[-1].value
        self.body = body
        if any(isinstance(n, ast.Return) for s in body for n in ast.walk(s)):
            raise ValueError(f"macro kernel {self.name}: it may return only at its end")
        self.locals = _names(body, ast.Store)
        if self.locals & set(self.params):
            raise ValueError(f"macro kernel {self.name}: it may not rebind its parameters")
        parts = body + ([self.result] if self.result is not None else [])
        self.free = _names(parts, ast.Load) - self.locals - set(self.params)
        self.expansions = 0

    def expand(self, call: ast.Call, target, caller_globals: dict) -> list:
        """The statements that replace ``target = call`` (``target`` None: ``call``)."""
        if call.keywords or len(call.args) != len(self.params):
            raise ValueError(f"macro kernel {self.name}: call it with all its arguments, "
                             "by position")
        self.expansions += 1
        prefix = f"_{self.name}{self.expansions}_"
        mapping, statements = {}, []
        for param, arg in zip(self.params, call.args, strict=True):
            if isinstance(arg, ast.Name):
                mapping[param] = arg.id
            else:  # evaluated once, as a call does
                mapping[param] = prefix + param
                statements.append(ast.Assign([ast.Name(prefix + param, ast.Store())], arg))
        mapping.update({name: prefix + name for name in self.locals})
        for name in self.free & set(self.module):  # its module's globals, by their objects
            value = self.module[name]
            if caller_globals.get(name, self) is not value:
                alias = f"_{self.name}_{name}"
                caller_globals.setdefault(alias, value)
                mapping[name] = alias
        rename = _Rename(mapping)
        statements += [rename.visit(copy.deepcopy(s)) for s in self.body]
        if target is not None:
            if self.result is None:
                raise ValueError(f"macro kernel {self.name} returns nothing")
            statements.append(ast.Assign([target], rename.visit(copy.deepcopy(self.result))))
        for statement in statements:
            for node in ast.walk(statement):
                if "lineno" in node._attributes:
                    ast.copy_location(node, call)
        return statements


def _macro_of(node, module: dict):
    """The :class:`_Macro` that ``node`` calls, or None."""
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
        return getattr(module.get(node.func.id), "macro", None)
    return None


def _expand(definition, module: dict) -> int:
    """Replaces, in place, every call of a macro kernel in ``definition``'s statements.

    Returns the number of calls replaced. A call of a macro must be a statement of its
    own or the whole value of an assignment to one target.
    """
    count = 0

    def block(statements):
        nonlocal count
        out = []
        for s in statements:
            if isinstance(s, ast.Expr) and (m := _macro_of(s.value, module)):
                out += m.expand(s.value, None, module)
                count += 1
                continue
            if isinstance(s, ast.Assign) and len(s.targets) == 1 and (
                    m := _macro_of(s.value, module)):
                for e in m.expand(s.value, s.targets[0], module):
                    out += _unpacked(e)
                count += 1
                continue
            for field in ("body", "orelse", "finalbody"):
                if isinstance(getattr(s, field, None), list):
                    setattr(s, field, block(getattr(s, field)))
            if any(_macro_of(n, module) for n in ast.walk(s)):
                raise ValueError(f"a macro kernel called inside an expression "
                                 f"(line {s.lineno}): call it as a statement or assign "
                                 "its result")
            out += _unpacked(s)
        return out

    definition.body = block(definition.body)
    return count


def _unpacked(s: ast.stmt) -> list:
    """``a, b = x, y`` as ``a = x; b = y`` when that is the same; else ``[s]`` (or [] for none).

    numba builds and unpacks a tuple for the former, a few typed statements per element
    that every kernel pays at its first compile (a macro's results are such an
    assignment). The same when no value reads a name an earlier target binds, and a
    value after a store into an array reads no array (no subscript, call or
    attribute). A target ``_`` of a name or a constant is dropped.
    """
    if not (isinstance(s, ast.Assign) and len(s.targets) == 1
            and isinstance(s.targets[0], ast.Tuple) and isinstance(s.value, ast.Tuple)
            and len(s.targets[0].elts) == len(s.value.elts)):
        return [s]
    bound, stored, out = set(), False, []
    for target, value in zip(s.targets[0].elts, s.value.elts, strict=True):
        simple = isinstance(value, ast.Name | ast.Constant)
        reads = any(isinstance(n, ast.Subscript | ast.Call | ast.Attribute)
                    for n in ast.walk(value))
        if _names([value], ast.Load) & bound or (stored and reads):
            return [s]
        if isinstance(target, ast.Name):
            bound.add(target.id)
            if target.id == "_" and simple:
                continue
        elif isinstance(target, ast.Subscript):
            stored = True
        else:
            return [s]
        out.append(ast.copy_location(ast.Assign([target], value), s))
    return out


def _macro_body(function: Callable) -> _Macro:
    return _Macro(function)


def _calls_macro(function: Callable) -> bool:
    module = function.__globals__
    return any(getattr(module.get(name), "macro", None) is not None
               for name in function.__code__.co_names)


def compiled_source(function: Callable) -> str:
    """The source of a kernel's compiled form: every call of a macro kernel expanded.

    Parameters
    ----------
    function : callable
        A kernel (or the plain function it was made from).

    Returns
    -------
    str

    Examples
    --------
    >>> from gyroctl.controllers.adaptive import adaptive_loop_signals
    >>> "adaptive_flat_control(" in compiled_source(adaptive_loop_signals)  # expanded
    False
    """
    function = getattr(function, "py_func", function)
    tree, definition = _function_tree(function)
    _expand(definition, function.__globals__)
    return ast.unparse(tree)


def _compiled_form(function: Callable) -> Callable:
    """``function`` with its calls of macro kernels expanded (:func:`compiled_source`).

    The same function when it calls none. The new function has the same name, file,
    line numbers and module globals: numba's cache finds it by its file and name.
    """
    if not _calls_macro(function) or function.__closure__:
        return function
    tree, definition = _function_tree(function)
    _expand(definition, function.__globals__)
    code = compile(ast.fix_missing_locations(tree), function.__code__.co_filename, "exec")
    scope: dict = {}
    exec(code, function.__globals__, scope)
    compiled = scope[function.__name__]
    compiled.__defaults__ = function.__defaults__
    compiled.__qualname__ = function.__qualname__
    compiled.__doc__ = function.__doc__
    compiled.__module__ = function.__module__
    return compiled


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

    As Python it is ``np.zeros``. Compiled, it is lowered in place (numba's
    low-level extension API, ``_register_overloads``): one allocation from numba's
    runtime (``NRT_MemInfo_alloc_aligned``, the allocator of numba's ``np.empty``)
    zeroed by a ``memset``, with no compiled function of its own. numba's
    ``np.zeros`` and ``np.empty`` are overloads: each shape type compiles NumPy's
    allocation again, four functions of some 0.2 s together in a law's first compile
    (``benchmarks/PROFILE.md``, issue 21). A kernel takes row 0 for a vector.

    Parameters
    ----------
    rows, columns : int
        The shape.

    Returns
    -------
    ndarray, shape (rows, columns)

    Examples
    --------
    >>> zeros(1, 3)[0]
    array([0., 0., 0.])
    """
    return np.zeros((rows, columns))


def _register_overloads(numba) -> None:
    """The compiled forms of :func:`zeros` (typed and lowered in place) and :func:`dot`."""
    # deferred: numba (0.6 s), an optional dependency loaded at the first compile
    from numba.core import cgutils, types
    from numba.core.imputils import impl_ret_new_ref, lower_builtin
    from numba.extending import overload as _overload
    from numba.extending import type_callable
    from numba.np.arrayobj import make_array, populate_array

    @type_callable(zeros)
    def _zeros_type(context):
        def typer(rows, columns):
            if isinstance(rows, types.Integer) and isinstance(columns, types.Integer):
                return types.Array(types.float64, 2, "C")
            return None
        return typer

    @lower_builtin(zeros, types.Integer, types.Integer)
    def _zeros_lowered(context, builder, sig, args):
        # numba's _empty_nd_impl (np.empty's lowering) without its compiled allocator
        # call, then zeroed as np.zeros zeroes (memset)
        shape = [context.cast(builder, a, t, types.intp)
                 for a, t in zip(args, sig.args, strict=True)]
        item = context.get_abi_sizeof(context.get_data_type(types.float64))
        itemsize = context.get_constant(types.intp, item)
        size = builder.mul(builder.mul(shape[0], shape[1]), itemsize)
        meminfo = context.nrt.meminfo_alloc_aligned(
            builder, size, context.get_preferred_array_alignment(types.float64))
        data = context.nrt.meminfo_data(builder, meminfo)
        cgutils.memset(builder, data, size, 0)
        array = make_array(sig.return_type)(context, builder)
        populate_array(array, data=builder.bitcast(data, array.data.type),
                       shape=shape, strides=[builder.mul(shape[1], itemsize), itemsize],
                       itemsize=itemsize, meminfo=meminfo)
        return impl_ret_new_ref(context, builder, sig.return_type, array._getvalue())

    @_overload(dot, inline="always")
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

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

Compilation is lazy: numba compiles a kernel at its first compiled call and keeps
the machine code on disk (``cache=True``), so only the first process that uses the
compiled engine pays for it. Without numba, :func:`kernel` returns the function
itself (with ``python`` pointing to it): everything runs, the compiled engine at
Python speed (:data:`HAVE_NUMBA` says which).
"""

from __future__ import annotations

import types
from collections.abc import Callable

import numpy as np

try:  # numba is a dependency; the fallback keeps gyroctl usable where it has no wheel
    import numba as _numba
except ImportError:  # pragma: no cover - exercised only without numba
    _numba = None

__all__ = ["HAVE_NUMBA", "kernel", "dot", "plant_derivative", "state_out_of_bound",
           "reference_derivative", "rate_offset", "rate_coupling", "gain_law_derivative",
           "gain_law_jacobian", "control_gain_jacobian"]

#: Whether numba is installed (the compiled engine then runs compiled code).
HAVE_NUMBA = _numba is not None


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


def kernel(function: Callable) -> Callable:
    """``function`` compiled by numba (lazily, cached on disk); its Python form as ``.python``.

    The compiled form (the returned dispatcher) is compiled at its first call and
    calls other kernels compiled; ``.python`` runs the same source as Python and
    calls other kernels' Python forms, so the Python engines pay no compile time and
    keep NumPy's arithmetic bit for bit.

    Parameters
    ----------
    function : callable
        A plain function of arrays and floats in numba's subset of NumPy.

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
    if _numba is None:  # pragma: no cover
        function.python = function
        return function
    dispatcher = _numba.njit(cache=True, inline="always")(function)
    dispatcher.python = types.FunctionType(
        function.__code__, _PythonNamespace(function.__globals__), function.__name__,
        function.__defaults__, function.__closure__)
    dispatcher.python.__doc__ = function.__doc__
    dispatcher.python.__qualname__ = function.__qualname__
    return dispatcher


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


if _numba is not None:
    from numba.extending import overload as _overload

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

"""Gain-law algebra shared by the identification laws built on ``u = K^T X + ...``.

Each law adapts ``K^T`` (2x4, one row per input) and reads the seven parameter
estimates back from it (:func:`estimate_vector`, the map of
:func:`gyroctl.matching.estimates_from_gain`). The Jacobians of the two products
every such law has, ``K^T X`` and ``-outer(v, X)``, are here once, as are the
sigma-modification's leakage term, the feedback gain given or placed
(:func:`feedback_gain`), the arrays every such law's kernels read
(:func:`gain_law_arrays`) and the block made of a law's four block kernels
(:func:`kernel_block`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from .. import kernels as _kernels
from ..blocks import Block
from ..design import place_gain
from ..plant import INPUT_NAMES, PARAMETER_NAMES, STATE_NAMES
from ..systems import REFERENCE_NAMES

if TYPE_CHECKING:  # pragma: no cover
    from ..reference import ReferenceModel

# gain_law_jacobian and control_gain_jacobian stay importable from here; they are
# documented where they are defined, in gyroctl.kernels.
__all__ = ["GAIN_STATE_NAMES", "ESTIMATE_NAMES", "estimate_vector", "estimate_matrix",
           "leakage", "feedback_gain", "gain_law_arrays", "kernel_block"]

#: Names of the 8 entries of ``K^T`` (row-major: row = input, column = state).
GAIN_STATE_NAMES = tuple(f"K_{u}_{x}" for u in INPUT_NAMES for x in STATE_NAMES)
#: Names of the parameter-estimate outputs.
ESTIMATE_NAMES = tuple(f"{p}_hat" for p in PARAMETER_NAMES)


def estimate_vector(KT: np.ndarray, w1_sq: float, w2_sq: float) -> np.ndarray:
    """``[dxx, dyy, dxy, wx2, wy2, wxy, omega_z]`` read from ``K^T`` (2x4).

    The same map as :func:`gyroctl.matching.estimates_from_gain`, written for one
    ``K^T`` in the hot path of the simulation.

    Parameters
    ----------
    KT : ndarray, shape (2, 4)
        The adaptive gain ``K^T`` (row = input, column = state).
    w1_sq, w2_sq : float
        Squared reference frequencies (``x`` and ``y`` axes).

    Returns
    -------
    ndarray, shape (7,)
        The estimates, in the order of :data:`ESTIMATE_NAMES`.

    Examples
    --------
    >>> KT = np.array([[-1.0, -2.0, 0.0, 4.0], [0.0, 2.0, -6.0, -3.0]])
    >>> estimate_vector(KT, 45.0, 26.0)
    array([-2. , -3. ,  3. , 44. , 20. ,  0. , -0.5])
    """
    return np.array([
        KT[0, 1],
        KT[1, 3],
        0.5 * (KT[1, 1] + KT[0, 3]),
        KT[0, 0] + w1_sq,
        KT[1, 2] + w2_sq,
        0.5 * (KT[0, 2] + KT[1, 0]),
        0.25 * (KT[1, 1] - KT[0, 3]),
    ])


def estimate_matrix(w1_sq: float, w2_sq: float) -> np.ndarray:
    """The 7x8 matrix ``E`` with ``estimate_vector(K^T) = E k + c``, ``k = vec(K^T)``.

    Built from :func:`estimate_vector` itself (the map is affine), so the two cannot
    disagree.

    Parameters
    ----------
    w1_sq, w2_sq : float
        Squared reference frequencies.

    Returns
    -------
    ndarray, shape (7, 8)
    """
    base = estimate_vector(np.zeros((2, 4)), w1_sq, w2_sq)
    return np.column_stack([estimate_vector(np.eye(8)[j].reshape(2, 4), w1_sq, w2_sq) - base
                            for j in range(8)])


def leakage(M: np.ndarray, sigma: float, K_prior: np.ndarray | None):
    """The sigma-modification term ``sigma M (K^T - K_prior)`` in ``vec(K^T)`` form.

    Parameters
    ----------
    M : ndarray, shape (2, 2)
        Adaptation gain.
    sigma : float
        Leakage, ``>= 0``.
    K_prior : ndarray, shape (2, 4) or None
        Where the leakage pulls ``K^T``; ``None`` for zero.

    Returns
    -------
    L : ndarray, shape (8, 8) or None
        ``sigma kron(M, I4)`` (``None`` when ``sigma = 0``).
    jacobian : ndarray, shape (8, 8)
        ``-L`` (zeros when ``sigma = 0``).
    k_prior : ndarray, shape (8,)
        ``vec(K_prior)``.
    """
    k_prior = np.zeros(8) if K_prior is None else np.asarray(K_prior, float).reshape(8)
    if sigma == 0.0:
        return None, np.zeros((8, 8)), k_prior
    L = sigma * np.kron(M, np.eye(4))
    return L, -L, k_prior


def feedback_gain(Am: np.ndarray, B: np.ndarray, settings
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A law's feedback gain ``G`` (given or placed), ``Acl = Am + B G`` and its eigenvalues.

    Parameters
    ----------
    Am, B : array_like, shapes (4, 4) and (4, 2)
        The reference model's matrix (eq 6) and the input matrix (eq 5), as for
        :func:`gyroctl.design.place_gain`.
    settings : dataclass instance
        The law's settings: ``section``, ``gain_name``, that gain (2x4 or None) and
        ``poles`` (exactly one given, :func:`gyroctl.design.gain_or_poles`).

    Returns
    -------
    G : ndarray, shape (2, 4)
        The settings' gain, or the one placed at their poles.
    Acl : ndarray, shape (4, 4)
        ``Am + B G``.
    eigenvalues : ndarray, shape (4,)
        Eigenvalues of ``Acl``.

    Raises
    ------
    ParameterError
        If requested poles cannot be placed.
    """
    G = getattr(settings, settings.gain_name)
    if G is None:
        G = place_gain(Am, B, settings.poles, fieldname=f"{settings.section}.poles")
    Acl = Am + B @ G
    return G, Acl, np.linalg.eigvals(Acl)


def gain_law_arrays(M: np.ndarray, sigma: float, K_prior: np.ndarray | None,
                    reference: ReferenceModel) -> dict:
    """The arrays every gain law's kernels read: the estimate map and the leakage.

    Parameters
    ----------
    M : ndarray, shape (2, 2)
        Adaptation gain.
    sigma : float
        Leakage of the sigma-modification, ``>= 0``.
    K_prior : ndarray, shape (2, 4) or None
        Where the leakage pulls ``K^T``; ``None`` for zero.
    reference : ReferenceModel
        Its frequencies turn ``K^T`` into stiffness estimates.

    Returns
    -------
    dict
        ``E`` and ``E_offset`` (the affine map from ``vec(K^T)`` to the estimates,
        :func:`estimate_matrix`, :func:`estimate_vector`), ``leak`` (``sigma kron(M,
        I4)``, zeros when ``sigma = 0``), ``leak_jacobian``, ``k_prior`` and ``leaky``
        (whether ``sigma > 0``), as :func:`leakage` gives them.
    """
    w1_sq, w2_sq = reference.x_frequency**2, reference.y_frequency**2
    leak, leak_jacobian, k_prior = leakage(M, sigma, K_prior)
    return {"E": estimate_matrix(w1_sq, w2_sq),
            "E_offset": estimate_vector(np.zeros((2, 4)), w1_sq, w2_sq),
            "leak": np.zeros((8, 8)) if leak is None else leak,
            "leak_jacobian": leak_jacobian, "k_prior": k_prior, "leaky": leak is not None}


def kernel_block(name: str, states: Sequence[str], outputs: Sequence[str],
                 update: tuple, output: tuple, update_jacobian: tuple,
                 output_jacobian: tuple) -> Block:
    """A law's :class:`~gyroctl.blocks.Block` made of its four block kernels, run as Python.

    The block's inputs are the plant's and the reference's states, ``[X, Xm]``; each
    function calls its kernel's Python form as ``kernel(x, X, Xm, *arrays)``, with
    the law's state ``x`` and the arrays derived once from the design.

    Parameters
    ----------
    name : str
        Name of the block (the law's name).
    states, outputs : sequence of str
        The block's state and output names.
    update, output, update_jacobian, output_jacobian : tuple
        ``(kernel, arrays)``: a kernel of :func:`gyroctl.kernels.kernel` and the tuple
        of its arguments after ``x, X, Xm``.

    Returns
    -------
    Block
        With feedthrough (the control reads ``X``).
    """
    def bind(spec) -> Callable:
        function, arrays = spec[0].python, tuple(spec[1])

        def call(t, x, u, _params):
            return function(x, u[0:4], u[4:8], *arrays)

        return call

    return Block(name, inputs=STATE_NAMES + REFERENCE_NAMES, states=tuple(states),
                 outputs=tuple(outputs), update=bind(update), output=bind(output),
                 update_jacobian=bind(update_jacobian),
                 output_jacobian=bind(output_jacobian), feedthrough=True)


#: Jacobians of the two products of every gain law (Python forms of the kernels).
gain_law_jacobian = _kernels.gain_law_jacobian.python
control_gain_jacobian = _kernels.control_gain_jacobian.python

"""Gain design: the algebra every identification law's design step uses.

Pole placement (:func:`place_gain`, by ``control.place``), the Lyapunov equation
(:func:`solve_lyapunov`, by ``control.lyap``), the Hurwitz test and the pole
pattern of the design search. Each law's own settings, design and algebra live in
its module of :mod:`gyroctl.controllers` (Theorem 2's switching-gain bound, for
example, in :mod:`gyroctl.controllers.sliding`); what the user specifies is kept
apart from what is computed from it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import _checks
from .errors import DesignError, ParameterError

if TYPE_CHECKING:  # python-control is imported where it is used (1.9 s, scipy.signal)
    pass

__all__ = [
    "LYAPUNOV_RTOL",
    "gain_or_poles",
    "place_gain",
    "solve_lyapunov",
    "is_hurwitz",
    "POLE_SHAPE",
    "bandwidth_poles",
]

#: Largest relative residual of an accepted Lyapunov solution: a backward-stable
#: solver leaves a few n eps relative to ``||P|| ||Acl|| + ||Q||``; 1e-10 leaves five
#: orders of magnitude of margin above that.
LYAPUNOV_RTOL = 1e-10


def _poles(fieldname: str, poles) -> tuple[complex, ...]:
    """Validate requested closed-loop poles: 4 values, complex ones in conjugate pairs."""
    if isinstance(poles, (str, bytes, dict)) or not hasattr(poles, "__iter__"):
        raise ParameterError(fieldname, f"expected 4 poles, got {_checks.show(poles)}")
    out = []
    for i, p in enumerate(poles):
        if isinstance(p, complex):
            out.append(p)
            continue
        if isinstance(p, (list, tuple, np.ndarray)):
            if len(p) != 2:
                raise ParameterError(
                    f"{fieldname}[{i}]", f"a complex pole is [real, imag], got {list(p)!r}"
                )
            re = _checks.finite(f"{fieldname}[{i}]", p[0])
            im = _checks.finite(f"{fieldname}[{i}]", p[1])
            out.append(complex(re, im))
        else:
            out.append(complex(_checks.finite(f"{fieldname}[{i}]", p), 0.0))
    if len(out) != 4:
        raise ParameterError(fieldname, f"expected 4 poles, got {len(out)}")
    remaining = list(out)
    while remaining:
        p = remaining.pop(0)
        if p.imag != 0.0:
            match = [q for q in remaining if abs(q - p.conjugate()) <= 1e-12 * max(abs(p), 1)]
            if not match:
                raise ParameterError(
                    fieldname, f"complex pole {p} has no conjugate; poles must come in pairs"
                )
            remaining.remove(match[0])
    return tuple(out)


def gain_or_poles(settings) -> None:
    """Validate the ``<gain> | poles`` pair of a law's settings (exactly one given).

    The settings class names its section (``section``) and its gain field
    (``gain_name``); the given one is stored validated (a 2x4 array, or poles).

    Parameters
    ----------
    settings : dataclass instance
        Frozen settings with ``section``, ``gain_name``, that gain and ``poles``.

    Raises
    ------
    ParameterError
        Naming the key, when both or neither are given or either is malformed.
    """
    sec, gname = settings.section, settings.gain_name
    gain, poles = getattr(settings, gname), settings.poles
    if gain is not None and poles is not None:
        raise ParameterError(f"{sec}.{gname}", f"give either {gname} or poles, not both")
    if gain is None and poles is None:
        raise ParameterError(f"{sec}.{gname}", f"give either {gname} (2x4) or poles (4 values)")
    if gain is not None:
        object.__setattr__(settings, gname, _checks.matrix(f"{sec}.{gname}", gain, (2, 4)))
    else:
        object.__setattr__(settings, "poles", _poles(f"{sec}.poles", poles))


def place_gain(Am: np.ndarray, B: np.ndarray, poles, *, fieldname: str = "poles") -> np.ndarray:
    """The gain ``G`` (2x4) with ``eig(Am + B G) = poles``, by ``control.place``.

    ``control.place`` returns ``K`` with ``eig(A - B K) = poles``; ``G = -K``.

    Parameters
    ----------
    Am : array_like, shape (4, 4)
        Reference-model matrix of eq (6).
    B : array_like, shape (4, 2)
        Input matrix of eq (5).
    poles : sequence
        Four requested eigenvalues of ``Am + B G``: numbers, complex numbers or
        ``[real, imag]`` pairs, complex ones in conjugate pairs.
    fieldname : str, optional
        Name of the setting the poles came from, used in error messages (for
        example ``"adaptive.poles"``).

    Returns
    -------
    ndarray, shape (2, 4)
        The gain ``G``.

    Raises
    ------
    ParameterError
        If the poles are malformed or cannot be placed (e.g. a pole repeated more
        often than ``rank(B) = 2``).

    Examples
    --------
    >>> from gyroctl import ReferenceModel
    >>> Am = ReferenceModel(1.0, 6.71, 1.2, 5.11).Am
    >>> B = np.array([[0, 0], [1, 0], [0, 0], [0, 1.0]])
    >>> G = place_gain(Am, B, [-1, -2, [-3, 1], [-3, -1]])
    >>> np.sort_complex(np.linalg.eigvals(Am + B @ G)).round(8)
    array([-3.-1.j, -3.+1.j, -2.+0.j, -1.+0.j])
    """
    p = _poles(fieldname, poles)
    Am = _checks.array("Am", Am, shape=(4, 4), finite_entries=True)
    B = _checks.array("B", B, shape=(4, 2), finite_entries=True)
    import control  # deferred: python-control loads scipy.signal (1.9 s)

    try:
        K = control.place(Am, B, np.array(p))
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ParameterError(fieldname, f"cannot place poles {list(p)}: {exc}") from None
    G = -np.asarray(K, dtype=float)
    # control.place can return a gain that does not place the poles (ill-conditioned
    # requests); a silent misplacement would only show later as a failed check.
    placed = np.all(np.isfinite(G))
    if placed:
        achieved = list(np.linalg.eigvals(np.asarray(Am, float) + np.asarray(B, float) @ G))
        scale = max(1.0, max(abs(q) for q in p))
        for q in p:  # each requested pole matched to the nearest achieved one
            j = int(np.argmin([abs(a - q) for a in achieved]))
            placed = placed and abs(achieved.pop(j) - q) <= 1e-6 * scale
    if not placed:
        raise ParameterError(fieldname, f"cannot place poles {list(p)}: the placement is "
                             "numerically inaccurate (choose poles of moderate size, not "
                             "repeated more often than rank(B) = 2)")
    return G


#: Shape of four real closed-loop poles of bandwidth ``a``: ``-a * POLE_SHAPE``
#: (distinct, since ``rank B = 2`` allows a pole at most twice).
POLE_SHAPE = (1.0, 1.25, 1.5, 1.75)


def bandwidth_poles(bandwidth: float) -> list[float]:
    """Four real poles ``-bandwidth * POLE_SHAPE``, for designs of one bandwidth number.

    Parameters
    ----------
    bandwidth : float
        The slowest pole's magnitude, ``> 0``.

    Returns
    -------
    list of float
        The poles, slowest first.

    Raises
    ------
    ValueError
        For a bandwidth that is not ``> 0``.

    Examples
    --------
    >>> bandwidth_poles(4.0)
    [-4.0, -5.0, -6.0, -7.0]
    """
    if not bandwidth > 0.0:
        raise ValueError(f"bandwidth must be > 0, got {bandwidth!r}")
    return [-bandwidth * k for k in POLE_SHAPE]


def is_hurwitz(eigenvalues: np.ndarray) -> bool:
    """True when every eigenvalue has a strictly negative real part.

    Parameters
    ----------
    eigenvalues : array_like
        Eigenvalues, real or complex.

    Returns
    -------
    bool
        Whether all real parts are ``< 0``.

    Examples
    --------
    >>> is_hurwitz([-1.0, -2 + 3j, -2 - 3j]), is_hurwitz([-1.0, 0.0])
    (True, False)
    """
    eigenvalues = _checks.array("eigenvalues", eigenvalues, dtype=complex)
    return bool(np.all(np.real(eigenvalues) < 0.0))


def solve_lyapunov(Acl: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, float]:
    """``P`` with ``P Acl + Acl^T P + Q = 0`` (``control.lyap``) and its relative residual.

    Parameters
    ----------
    Acl : array_like, shape (n, n)
        Closed-loop matrix, ``Am + B Kf`` for the adaptive controller.
    Q : array_like, shape (n, n)
        Right-hand side ``Q = Q^T > 0``.

    Returns
    -------
    P : ndarray, shape (4, 4)
        Symmetrised solution.
    residual : float
        ``||P Acl + Acl^T P + Q|| / (2 ||P|| ||Acl|| + ||Q||)`` (Frobenius norms).

    Raises
    ------
    DesignError
        If the equation has no unique solution (``Acl`` and ``-Acl`` share an
        eigenvalue).

    Examples
    --------
    >>> P, res = solve_lyapunov(np.array([[-1.0, 0.0], [0.0, -2.0]]), np.eye(2))
    >>> P.round(6), res < 1e-12
    (array([[0.5 , 0.  ],
           [0.  , 0.25]]), True)
    """
    Acl = _checks.array("Acl", Acl, ndim=2, finite_entries=True)
    Q = _checks.array("Q", Q, shape=Acl.shape, finite_entries=True)
    if Acl.shape[0] != Acl.shape[1]:
        raise ParameterError("Acl", f"expected a square matrix, got shape {Acl.shape}")
    # The equation is singular when two eigenvalues of Acl sum to zero; scipy would only
    # warn and return a meaningless P, so refuse at a round-off-relative margin.
    eig = np.linalg.eigvals(Acl)
    gap = float(np.min(np.abs(eig[:, None] + eig[None, :])))
    if gap <= LYAPUNOV_RTOL * max(float(np.linalg.norm(Acl)), 1.0):
        raise DesignError(
            "Lyapunov equation P Acl + Acl^T P = -Q has no unique solution: two eigenvalues "
            f"of Acl sum to {gap:.3g} (about zero)"
        )
    import control  # deferred: python-control loads scipy.signal (1.9 s)

    try:
        # control.lyap(A, Q) solves A X + X A^T + Q = 0; here A = Acl^T.
        P = np.asarray(control.lyap(Acl.T, Q), dtype=float)
    except (ValueError, np.linalg.LinAlgError, control.ControlArgument) as exc:
        raise DesignError(
            f"Lyapunov equation P Acl + Acl^T P = -Q has no solution: {exc}"
        ) from None
    P = 0.5 * (P + P.T)
    r = P @ Acl + Acl.T @ P + Q
    denom = 2.0 * np.linalg.norm(P) * np.linalg.norm(Acl) + np.linalg.norm(Q)
    return P, float(np.linalg.norm(r) / denom)

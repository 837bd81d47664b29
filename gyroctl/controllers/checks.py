"""The design conditions the laws share, as ``design-check`` lines.

:class:`Check` is the value a law's design check returns (the law interface; the
design report of :mod:`gyroctl.check` collects them). Each function here returns a
``Check`` named by the law that uses it, so a condition is computed and worded once
however many laws check it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..design import LYAPUNOV_RTOL

__all__ = ["Check", "hurwitz_check", "lyapunov_check", "m_check", "describe_matrix",
           "eigenvalue_text"]



@dataclass(frozen=True)
class Check:
    """One condition: its name, whether it holds, and the numbers behind it.

    Parameters
    ----------
    name : str
        Name of the condition, for example ``"adaptive_hurwitz"`` (the checks are
        listed in the CLI reference).
    passed : bool
        Whether the condition holds.
    detail : str
        One line with the numbers behind the verdict.
    """

    name: str
    passed: bool
    detail: str


def hurwitz_check(name: str, what: str, eig: np.ndarray) -> Check:
    """``max Re eig < 0``.

    Parameters
    ----------
    name : str
        The check's name.
    what : str
        The matrix, as shown (``"Am + B Kf"``).
    eig : ndarray
        Its eigenvalues.

    Returns
    -------
    Check
    """
    worst = float(np.max(np.real(eig)))
    ok = worst < 0.0
    return Check(name, ok, f"max Re eig({what}) = {worst:.6g}"
                 + (" < 0" if ok else " >= 0: not Hurwitz"))


def lyapunov_check(name: str, P: np.ndarray | None, P_eigenvalues: np.ndarray | None,
                   residual: float, error: str | None) -> Check:
    """``P = P^T > 0`` solves the Lyapunov equation to :data:`~gyroctl.design.LYAPUNOV_RTOL`.

    Parameters
    ----------
    name : str
        The check's name.
    P, P_eigenvalues : ndarray or None
        The solution and its eigenvalues (None when there is none).
    residual : float
        Its relative residual.
    error : str or None
        Why there is no solution.

    Returns
    -------
    Check
    """
    if P is None:
        return Check(name, False, error or "no P")
    res_ok = residual <= LYAPUNOV_RTOL
    pd = bool(P_eigenvalues.min() > 0.0)
    return Check(name, bool(res_ok and pd),
                 f"min eig(P) = {P_eigenvalues.min():.6g} ({'> 0' if pd else '<= 0'}), "
                 f"relative residual {residual:.2e} ({'<=' if res_ok else '>'} "
                 f"{LYAPUNOV_RTOL:g})")


def m_check(name: str, M: np.ndarray) -> Check:
    """The adaptation gain ``M`` is positive definite.

    Parameters
    ----------
    name : str
        The check's name.
    M : ndarray, shape (2, 2)
        The adaptation gain.

    Returns
    -------
    Check
    """
    eig = np.linalg.eigvalsh(M)
    ok = bool(eig.min() > 0.0)
    return Check(name, ok, f"eig(M) = {np.array2string(eig, precision=6)}"
                 + ("" if ok else "; M must be positive definite (M = 0 switches adaptation "
                    "off, so the parameters are not identified)"))


def describe_matrix(label: str, m: np.ndarray) -> list[str]:
    """``label =`` and the matrix, indented, as ``design-check`` prints it.

    Parameters
    ----------
    label : str
        Name shown before the matrix.
    m : array_like
        The matrix.

    Returns
    -------
    list of str
    """
    text = np.array2string(np.asarray(m), precision=6, max_line_width=100, suppress_small=False)
    return [f"{label} ="] + ["    " + line for line in text.splitlines()]


def eigenvalue_text(eig: np.ndarray) -> str:
    """Eigenvalues sorted, as ``a, b+cj, b-cj``.

    Parameters
    ----------
    eig : array_like
        Eigenvalues.

    Returns
    -------
    str
    """
    eig = np.sort_complex(np.asarray(eig, dtype=complex))
    return ", ".join(f"{z.real:.6g}{z.imag:+.6g}j" if z.imag else f"{z.real:.6g}" for z in eig)

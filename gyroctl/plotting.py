"""Figures of a simulation, after the paper's Figs 4-11.

Only this module imports matplotlib, and lazily. Every function takes ``ax=`` (or
creates a figure) and returns the figure.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .plant import INPUT_NAMES, STATE_NAMES

if TYPE_CHECKING:  # pragma: no cover
    from .results import SimulationResult

__all__ = [
    "plot_tracking_error",
    "plot_omega_estimate",
    "plot_parameters",
    "plot_sliding_surface",
    "plot_control_input",
    "FIGURES",
    "figures_for",
]

_TITLES = {"adaptive": "adaptive control", "sliding": "adaptive sliding mode control"}


def _axes(ax, nrows: int = 1):
    """The given axes, or a new (pyplot-free) figure with ``nrows`` shared-x axes."""
    if ax is not None:
        axes = np.atleast_1d(ax)
        return axes[0].figure, axes
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 2.4 * nrows + 0.8), layout="tight")
    return fig, np.atleast_1d(fig.subplots(nrows, 1, sharex=True))


def plot_tracking_error(result: SimulationResult, ax=None):
    """Figs 4-5: tracking errors ``e1 = x - xm`` and ``e3 = y - ym`` (two axes).

    Parameters
    ----------
    result : SimulationResult
        A simulated run.
    ax : Axes or array of Axes, optional
        Where to draw: two axes, for ``e1`` and ``e3``. A new figure when omitted.

    Returns
    -------
    Figure
        The figure drawn on.
    """
    fig, axes = _axes(ax, 2)
    e = result.e
    for a, i, label in zip(axes, (0, 2), ("e1 = x - xm", "e3 = y - ym"), strict=True):
        a.plot(result.t, e[:, i], lw=0.8)
        a.set_ylabel(label)
        a.grid(True, alpha=0.3)
    axes[0].set_title(f"Tracking error using {_TITLES[result.controller]}")
    axes[-1].set_xlabel("time (non-dimensional)")
    return fig


def plot_omega_estimate(result: SimulationResult, ax=None):
    """Figs 6-7: the estimate of ``omega_z`` against the truth.

    Parameters
    ----------
    result : SimulationResult
        A simulated run.
    ax : Axes or array of Axes, optional
        Where to draw: one axes. A new figure when omitted.

    Returns
    -------
    Figure
        The figure drawn on.
    """
    fig, axes = _axes(ax, 1)
    a = axes[0]
    a.plot(result.t, result.estimates["omega_z"], lw=0.8, label="estimate")
    a.axhline(result.truth.omega_z, color="k", ls="--", lw=0.8, label="truth")
    a.set_ylabel("omega_z (non-dimensional)")
    a.set_xlabel("time (non-dimensional)")
    a.set_title(f"Adaptation of angular velocity using {_TITLES[result.controller]}")
    a.legend(loc="best")
    a.grid(True, alpha=0.3)
    return fig


def plot_parameters(result: SimulationResult, ax=None):
    """Figs 8-9: the eight controller parameters ``K^T(t)`` against ``K*`` (2x4 axes).

    The entries of ``K*`` span six decades, so each gets its own axis with the true
    value as a dashed line.

    Parameters
    ----------
    result : SimulationResult
        A simulated run.
    ax : Axes or array of Axes, optional
        Where to draw: 8 axes, reshaped to 2x4 (row = input, column = state). A new
        figure when omitted.

    Returns
    -------
    Figure
        The figure drawn on.
    """
    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(11, 5), layout="tight")
        axes = fig.subplots(2, 4, sharex=True)
    else:
        axes = np.asarray(ax).reshape(2, 4)
        fig = axes[0, 0].figure
    for row in range(2):
        for col, state in enumerate(STATE_NAMES):
            a = axes[row, col]
            a.plot(result.t, result.K[:, row, col], lw=0.8)
            a.axhline(result.K_star[row, col], color="k", ls="--", lw=0.7)
            a.set_title(f"K[{INPUT_NAMES[row]}, {state}]", fontsize="small")
            a.tick_params(labelsize="x-small")
            a.grid(True, alpha=0.3)
    for a in axes[1]:
        a.set_xlabel("time", fontsize="small")
    fig.suptitle(f"Adaptation of control parameters using {_TITLES[result.controller]} "
                 "(dashed: K* of the true plant)", fontsize="medium")
    return fig


def plot_sliding_surface(result: SimulationResult, ax=None):
    """Fig 10: the sliding surface ``s(t)`` (sliding controller only).

    Parameters
    ----------
    result : SimulationResult
        A simulated run.
    ax : Axes or array of Axes, optional
        Where to draw: one axes. A new figure when omitted.

    Returns
    -------
    Figure
        The figure drawn on.

    Raises
    ------
    ValueError
        If ``result`` is not of the sliding controller.
    """
    if result.s is None:
        raise ValueError("the sliding surface exists only for the sliding controller")
    fig, axes = _axes(ax, 1)
    a = axes[0]
    for i in range(2):
        a.plot(result.t, result.s[:, i], lw=0.8, label=f"s{i + 1}")
    a.set_title("Convergence of the sliding surface s(t)")
    a.set_xlabel("time (non-dimensional)")
    a.legend(loc="best")
    a.grid(True, alpha=0.3)
    return fig


def plot_control_input(result: SimulationResult, ax=None):
    """Fig 11: the control input ``u(t)``.

    Parameters
    ----------
    result : SimulationResult
        A simulated run.
    ax : Axes or array of Axes, optional
        Where to draw: two axes, for ``ux`` and ``uy``. A new figure when omitted.

    Returns
    -------
    Figure
        The figure drawn on.
    """
    fig, axes = _axes(ax, 2)
    for i, a in enumerate(axes):
        a.plot(result.t, result.u[:, i], lw=0.8)
        a.set_ylabel(INPUT_NAMES[i])
        a.grid(True, alpha=0.3)
    axes[0].set_title(f"Control input using {_TITLES[result.controller]}")
    axes[-1].set_xlabel("time (non-dimensional)")
    return fig


#: Figure file stem -> plotting function, per controller.
FIGURES = {
    "tracking_error": plot_tracking_error,
    "omega_z": plot_omega_estimate,
    "parameters": plot_parameters,
    "sliding_surface": plot_sliding_surface,
    "control_input": plot_control_input,
}


def figures_for(controller: str) -> list[str]:
    """Names of the figures drawn for ``controller``.

    Parameters
    ----------
    controller : str
        ``"adaptive"`` or ``"sliding"``.

    Returns
    -------
    list of str
        Keys of :data:`FIGURES`; ``sliding_surface`` only for ``"sliding"``.

    Examples
    --------
    >>> figures_for("adaptive")
    ['tracking_error', 'omega_z', 'parameters', 'control_input']
    """
    return [n for n in FIGURES if n != "sliding_surface" or controller == "sliding"]

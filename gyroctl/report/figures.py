"""Figures of a simulation, after the paper's Figs 4-11, and of the operation studies.

Only this module imports matplotlib, and lazily. Every function takes ``ax=`` (or
creates a figure) and returns the figure. :func:`bode_figure` draws a rate-bandwidth
study's frequency responses (:mod:`gyroctl.bandwidth`), :func:`allan_figure` an Allan
deviation (:mod:`gyroctl.allan`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from .. import _checks
from ..allan import BIAS_INSTABILITY_FACTOR, AllanResult, BiasInstability, bias_instability
from ..bandwidth import HALF_POWER, check_responses, half_power_bandwidth
from ..controllers import get_controller
from ..controllers.capabilities import member
from ..errors import ParameterError
from ..plant import INPUT_NAMES, PARAMETER_NAMES, STATE_NAMES

if TYPE_CHECKING:  # pragma: no cover
    from ..results import SimulationResult

__all__ = [
    "plot_tracking_error",
    "plot_omega_estimate",
    "plot_parameters",
    "plot_law_figure",
    "plot_signals",
    "plot_control_input",
    "FIGURES",
    "figures_for",
    "draw_figure",
    "plot_tracking_comparison",
    "plot_omega_comparison",
    "plot_parameter_error_comparison",
    "COMPARISON_FIGURES",
    "bode_figure",
    "allan_figure",
]

#: The time axis' label of every figure of a run.
_TIME = "time (non-dimensional)"
#: The tracking-error panels: the column of ``e`` and its label.
_TRACKING_PANELS = ((0, "e1 = x - xm"), (2, "e3 = y - ym"))


def _title(result: SimulationResult) -> str:
    """The law's figure title ("adaptive control"), from the registry."""
    try:
        return get_controller(result.controller).title or result.controller
    except Exception:  # a result of a law that is not registered in this process
        return result.controller


def _axes(ax, nrows: int = 1):
    """The given axes, or a new (pyplot-free) figure with ``nrows`` shared-x axes."""
    if ax is not None:
        axes = np.atleast_1d(ax)
        return axes[0].figure, axes
    # deferred: matplotlib (0.7 s), loaded only to draw
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 2.4 * nrows + 0.8), layout="tight")
    return fig, np.atleast_1d(fig.subplots(nrows, 1, sharex=True))


def _parameter_axes(ax):
    """The given axes as 2x4, or a new figure of 2x4 shared-x axes (one per parameter)."""
    if ax is None:
        # deferred: matplotlib (0.7 s), loaded only to draw
        from matplotlib.figure import Figure

        fig = Figure(figsize=(11, 5), layout="tight")
        return fig, fig.subplots(2, 4, sharex=True)
    axes = np.asarray(ax).reshape(2, 4)
    return axes[0, 0].figure, axes


def plot_tracking_error(result: SimulationResult, ax=None):
    """Figs 4-5: tracking errors ``e1 = x - xm`` and ``e3 = y - ym`` (two axes).

    ``x, y`` are the true state, also with ``[sensing]`` noise (the title says so).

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
    for a, (i, label) in zip(axes, _TRACKING_PANELS, strict=True):
        a.plot(result.t, e[:, i], lw=0.8)
        a.set_ylabel(label)
        a.grid(True, alpha=0.3)
    # With [sensing] noise the controller sees X + n; the error shown is the true one.
    state = " (true state; the controller sees it with noise)" \
        if result.scenario.sensing.active else ""
    axes[0].set_title(f"Tracking error using {_title(result)}{state}")
    axes[-1].set_xlabel(_TIME)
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
    if result.scenario.rate.varies:  # the truth over time ([rate] profile)
        a.plot(result.t, result.omega_z_true, color="k", ls="--", lw=0.8,
               label=f"truth ({result.scenario.rate.profile} profile)")
    else:
        a.axhline(result.truth.omega_z, color="k", ls="--", lw=0.8, label="truth")
    a.set_ylabel("omega_z (non-dimensional)")
    a.set_xlabel(_TIME)
    a.set_title(f"Adaptation of angular velocity using {_title(result)}")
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
    fig, axes = _parameter_axes(ax)
    if result.K is None:  # a law without K^T states: its seven estimates against the truth
        truth = result.true_values
        for a, p in zip(axes.ravel(), PARAMETER_NAMES, strict=False):
            a.plot(result.t, result.estimates[p], lw=0.8)
            a.plot(result.t, truth[p], color="k", ls="--", lw=0.7)
            a.set_title(f"{p} estimate", fontsize="small")
            a.tick_params(labelsize="x-small")
            a.grid(True, alpha=0.3)
        axes.ravel()[-1].set_axis_off()
        fig.suptitle(f"Parameter estimates using {_title(result)} (dashed: the truth)",
                     fontsize="medium")
        return fig
    K = result.K
    for row in range(2):
        for col, state in enumerate(STATE_NAMES):
            a = axes[row, col]
            a.plot(result.t, K[:, row, col], lw=0.8)
            if result.scenario.rate.varies:
                a.plot(result.t, result.K_star_history[:, row, col], color="k", ls="--",
                       lw=0.7)
            else:
                a.axhline(result.K_star[row, col], color="k", ls="--", lw=0.7)
            a.set_title(f"K[{INPUT_NAMES[row]}, {state}]", fontsize="small")
            a.tick_params(labelsize="x-small")
            a.grid(True, alpha=0.3)
    for a in axes[1]:
        a.set_xlabel("time", fontsize="small")
    fig.suptitle(f"Adaptation of control parameters using {_title(result)} "
                 "(dashed: K* of the true plant)", fontsize="medium")
    return fig


def plot_signals(result: SimulationResult, names, title: str, ax=None):
    """A law's own signals over time (e.g. Fig 10, the sliding surface ``s1, s2``).

    Parameters
    ----------
    result : SimulationResult
        A simulated run.
    names : sequence of str
        Signals of the run to draw on one axes.
    title : str
        The axes' title.
    ax : Axes, optional
        Where to draw. A new figure when omitted.

    Returns
    -------
    Figure
        The figure drawn on.

    Raises
    ------
    KeyError
        If a signal is not recorded in ``result``.
    """
    fig, axes = _axes(ax, 1)
    a = axes[0]
    for name in names:
        a.plot(result.t, result[name], lw=0.8, label=name)
    a.set_title(title)
    a.set_xlabel(_TIME)
    a.legend(loc="best")
    a.grid(True, alpha=0.3)
    return fig


def plot_law_figure(result: SimulationResult, name: str, ax=None):
    """One of the law's own figures (its ``figures``; Fig 10, the sliding surface, is
    the sliding law's ``"sliding_surface"``).

    Parameters
    ----------
    result : SimulationResult
        A simulated run.
    name : str
        A key of the law's
        :attr:`ExtraSignals.figures <gyroctl.controllers.capabilities.ExtraSignals.figures>`.
    ax : Axes, optional
        Where to draw. A new figure when omitted.

    Returns
    -------
    Figure
        The figure drawn on.

    Raises
    ------
    ValueError
        If the run's law has no figure ``name``.
    """
    figures = member(get_controller(result.controller), "figures")
    if name not in figures:
        raise ValueError(f"the {result.controller} law has no figure {name!r} (its figures: "
                         f"{', '.join(figures) or 'none'})")
    signals, title = figures[name]
    return plot_signals(result, signals, title, ax)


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
    axes[0].set_title(f"Control input using {_title(result)}")
    axes[-1].set_xlabel(_TIME)
    return fig


#: Figure file stem -> plotting function, drawn for every law.
FIGURES = {
    "tracking_error": plot_tracking_error,
    "omega_z": plot_omega_estimate,
    "parameters": plot_parameters,
    "control_input": plot_control_input,
}


def figures_for(controller: str) -> list[str]:
    """Names of the figures drawn for ``controller``: :data:`FIGURES` and the law's own.

    Parameters
    ----------
    controller : str
        A registered law's name.

    Returns
    -------
    list of str
        :data:`FIGURES`' keys, then the keys of the law's ``figures``
        (``sliding_surface`` for ``"sliding"``).

    Examples
    --------
    >>> figures_for("adaptive")
    ['tracking_error', 'omega_z', 'parameters', 'control_input']
    """
    return list(FIGURES) + list(member(get_controller(controller), "figures"))


def draw_figure(result: SimulationResult, name: str):
    """Draw the figure ``name`` of :func:`figures_for` for ``result``.

    Parameters
    ----------
    result : SimulationResult
        A simulated run.
    name : str
        A key of :data:`FIGURES` or of the law's ``figures``.

    Returns
    -------
    Figure
    """
    if name in FIGURES:
        return FIGURES[name](result)
    return plot_law_figure(result, name)


# ------------------------------------------------------------------ comparisons
# Overlays of several runs (one per controller, same condition) on shared axes, for
# ``gyroctl compare``. Each run is labelled by its controller.


def _runs(results: Sequence[SimulationResult]) -> list[SimulationResult]:
    runs = list(results)
    if not runs:
        raise ValueError("give at least one simulation result to compare")
    return runs


def plot_tracking_comparison(results: Sequence[SimulationResult], ax=None, *,
                             title: str | None = None):
    """Tracking errors ``e1 = x - xm`` and ``e3 = y - ym`` of several runs, overlaid.

    Parameters
    ----------
    results : sequence of SimulationResult
        The runs (e.g. both controllers under one condition), labelled by controller.
    ax : array of Axes, optional
        Two axes, for ``e1`` and ``e3``. A new figure when omitted.
    title : str, optional
        Appended to the figure's title (e.g. the condition).

    Returns
    -------
    Figure
        The figure drawn on.

    Raises
    ------
    ValueError
        If ``results`` is empty.
    """
    runs = _runs(results)
    fig, axes = _axes(ax, 2)
    for a, (i, label) in zip(axes, _TRACKING_PANELS, strict=True):
        for r in runs:
            a.plot(r.t, r.e[:, i], lw=0.8, label=r.controller)
        a.set_ylabel(label)
        a.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    axes[0].set_title("Tracking error" + (f": {title}" if title else ""))
    axes[-1].set_xlabel(_TIME)
    return fig


def plot_omega_comparison(results: Sequence[SimulationResult], ax=None, *,
                          title: str | None = None):
    """The ``omega_z`` estimates of several runs, overlaid, with the truth.

    Parameters
    ----------
    results : sequence of SimulationResult
        The runs, labelled by controller; the truth is drawn for each distinct value.
    ax : Axes, optional
        One axes. A new figure when omitted.
    title : str, optional
        Appended to the figure's title.

    Returns
    -------
    Figure
        The figure drawn on.

    Raises
    ------
    ValueError
        If ``results`` is empty.
    """
    runs = _runs(results)
    fig, axes = _axes(ax, 1)
    a = axes[0]
    for r in runs:
        a.plot(r.t, r.estimates["omega_z"], lw=0.8, label=f"{r.controller} estimate")
    for value in sorted({r.truth.omega_z for r in runs}):
        a.axhline(value, color="k", ls="--", lw=0.8, label="truth")
    a.set_ylabel("omega_z (non-dimensional)")
    a.set_xlabel(_TIME)
    a.set_title("Estimate of the angular velocity" + (f": {title}" if title else ""))
    a.legend(loc="best", fontsize="small")
    a.grid(True, alpha=0.3)
    return fig


def plot_parameter_error_comparison(results: Sequence[SimulationResult], ax=None, *,
                                    title: str | None = None):
    """Relative errors ``|p_hat - p| / |p|`` of the seven parameters over time (log scale).

    One axes per parameter of :data:`~gyroctl.plant.PARAMETER_NAMES`, every run on
    each; a parameter whose truth is 0 has no relative error and is left empty,
    as are exact zeros of the error (a log scale has no 0).

    Parameters
    ----------
    results : sequence of SimulationResult
        The runs, labelled by controller.
    ax : array of Axes, optional
        Eight axes, reshaped to 2x4 (the eighth holds the legend). A new figure
        when omitted.
    title : str, optional
        Appended to the figure's title.

    Returns
    -------
    Figure
        The figure drawn on.

    Raises
    ------
    ValueError
        If ``results`` is empty.
    """
    runs = _runs(results)
    fig, axes = _parameter_axes(ax)
    flat = axes.ravel()
    for a, p in zip(flat, PARAMETER_NAMES, strict=False):
        for r in runs:
            truth = getattr(r.truth, p)
            if truth == 0.0:
                continue
            err = np.abs(np.asarray(r.estimates[p]) - truth) / abs(truth)
            a.plot(r.t, np.where(err > 0.0, err, np.nan), lw=0.8, label=r.controller)
        a.set_yscale("log")
        a.set_title(p, fontsize="small")
        a.tick_params(which="both", labelsize="x-small")
        a.grid(True, alpha=0.3)
    handles, labels = flat[0].get_legend_handles_labels()
    flat[-1].axis("off")
    if handles:
        flat[-1].legend(handles, labels, loc="center")
    for a in axes[1]:
        a.set_xlabel("time", fontsize="small")
    fig.suptitle("Relative parameter errors |p_hat - p| / |p|"
                 + (f": {title}" if title else ""), fontsize="medium")
    return fig


#: Comparison figure file stem -> plotting function (each takes a sequence of runs).
COMPARISON_FIGURES = {
    "tracking_error": plot_tracking_comparison,
    "omega_z": plot_omega_comparison,
    "parameter_errors": plot_parameter_error_comparison,
}


# ------------------------------------------------------------------ operation studies

def bode_figure(responses: Mapping[str, object], title: str = "Rate estimate: frequency "
                "response", ax=None):
    """Bode plot of each law's measured response overlaid, -3 dB points marked.

    Drawn by :func:`control.bode_plot` with the frequency in Hz; each law's
    bandwidth is an ``x`` on its magnitude curve (at ``1/sqrt(2)`` of its
    reference gain).

    Parameters
    ----------
    responses : mapping of str to control.FrequencyResponseData
        Label (a law's name) -> its measured response.
    title : str
        The figure's title.
    ax : array of Axes, shape (2, 1), optional
        Magnitude and phase axes; a new figure when omitted.

    Returns
    -------
    Figure
        The figure drawn on.

    Raises
    ------
    ParameterError
        For an empty mapping or a value that is not a frequency response.
    """
    # deferred: python-control loads scipy.signal (1.9 s)
    import control

    responses = check_responses(responses)
    if ax is None:
        # deferred: matplotlib (0.7 s), loaded only to draw
        from matplotlib.figure import Figure

        fig = Figure(figsize=(7, 5.5), layout="tight")
        ax = fig.subplots(2, 1, sharex=True, squeeze=False)
    ax = np.asarray(ax).reshape(2, 1)
    cplt = control.bode_plot(list(responses.values()), Hz=True, ax=ax,
                             label=list(responses), title=title)
    mag = ax[0, 0]
    for k, r in enumerate(responses.values()):
        bw = half_power_bandwidth(r)
        if bw.hz is not None:
            color = cplt.lines[0, 0][k].get_color()
            mag.plot([bw.hz], [bw.reference_gain * HALF_POWER], ls="none", marker="x",
                     ms=9, mew=2, color=color, label=f"-3 dB: {bw.hz:.3g} Hz")
    mag.legend(fontsize="small")
    return cplt.figure


def allan_figure(results: Mapping[str, AllanResult], title: str = "Allan deviation of the "
                 "rate estimate", ax=None, floors: Mapping[str, object] | None = None,
                 bias: Mapping[str, BiasInstability] | None = None):
    """``sigma(tau)`` of each law overlaid (log-log), with its ARW line and BI marker.

    The dashed line is ``N / sqrt(tau)`` over the fitted region extended to
    ``tau = 1 s`` (where it reads ``N``); the marker is ``sigma_min`` (hollow when it
    is only an upper bound of ``B``: :func:`gyroctl.allan.bias_instability`). With ``floors``, the
    dotted black ``-1/2`` line is the thermomechanical floor ``N_floor / sqrt(tau)``
    (:class:`gyroctl.information.ThermalFloor`): no unbiased estimator lies below it.

    Parameters
    ----------
    results : mapping of str to AllanResult
        Label (a law's name) -> its Allan deviation.
    title : str
        The axes' title.
    ax : Axes, optional
        Where to draw; a new figure when omitted.
    floors : mapping of str to ThermalFloor, optional
        Label -> the floor of its record (the records of one study share one floor to
        the digits shown: the lowest is drawn).
    bias : mapping of str to BiasInstability, optional
        Label -> what its minimum is (``AllanStudy.bias_instability``,
        :class:`~gyroctl.studies.operation.AllanStudy`); without it, or for a
        label it lacks, the curve alone judges (flicker source unknown).

    Returns
    -------
    Figure
        The figure drawn on.

    Raises
    ------
    ParameterError
        If ``results`` is empty or holds something else than :class:`AllanResult`.
    """
    if not results:
        raise ParameterError("results", "expected at least one AllanResult")
    for name, res in results.items():
        _checks.instance(f"results[{name!r}]", res, AllanResult)
    if ax is None:
        # deferred: matplotlib (0.7 s), loaded only to draw
        from matplotlib.figure import Figure

        fig = Figure(figsize=(7, 4.5), layout="tight")
        ax = fig.subplots()
    fig = ax.figure
    for name, res in results.items():
        (line,) = ax.loglog(res.tau_s, res.adev_rad_s, marker=".", lw=1.0, label=name)
        color = line.get_color()
        if res.arw_rad_per_sqrt_s is not None:
            lo, hi = res.arw_tau_range_s
            span = np.geomspace(min(lo, 1.0), max(hi, 1.0), 20)
            ax.loglog(span, res.arw_rad_per_sqrt_s / np.sqrt(span), ls="--", lw=0.8,
                      color=color, label=f"{name}: N = {res.arw_deg_per_sqrt_h:.3g} deg/sqrt(h)")
        bi = (bias or {}).get(name) or bias_instability(res)
        upper = bi.kind == "upper_bound"
        ax.loglog([res.tau_at_minimum_s], [res.bias_instability_rad_s * BIAS_INSTABILITY_FACTOR],
                  ls="none", marker="o", ms=7, color=color,
                  markerfacecolor="none" if upper else color,
                  label=f"{name}: B {'<' if upper else '='} {bi.bound_deg_per_h:.3g} deg/h"
                  + (" (upper bound: no flat)" if upper else ""))
    drawn = [f for f in (floors or {}).values() if f is not None]
    if drawn:
        floor = min(drawn, key=lambda f: f.arw_floor_rad_per_sqrt_s)
        lo = min(float(r.tau_s[0]) for r in results.values())
        hi = max(float(r.tau_s[-1]) for r in results.values())
        span = np.geomspace(lo, hi, 20)
        ax.loglog(span, floor.omega_sigma_rad_s(span), ls=":", lw=1.5, color="black",
                  label=f"thermomechanical floor ({floor.temperature:g} K): "
                  f"{floor.arw_floor_deg_per_sqrt_h:.3g} deg/sqrt(h)")
    ax.set_xlabel("averaging time tau (s)")
    ax.set_ylabel("Allan deviation sigma(tau) (rad/s)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    return fig

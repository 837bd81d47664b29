"""The gyroscope in operation: rate step and sine responses, rate bandwidth, Allan deviation.

On ``<preset>-identify`` (the plant of ``--preset`` with the gains that identify it,
docs/identification.rst) and for every registered law, starting converged (the
nominal condition, ``x0 = Xm(0)``, ``k0_scale = 1``, the ``compiled`` engine):

* a rate step of ``--step`` (relative, default +10 %) at half the horizon and a rate
  sine of ``--sine-amplitude`` (relative, default 10 %) at ``--sine-hz``, each with
  the estimate against the true rate, and the RMS, peak and delay of the estimate's
  error over the last three quarters of the horizon
  (:func:`gyroctl.metrics.rate_tracking_error`);
* the Bode plot of :func:`gyroctl.studies.operation.rate_bandwidth` at
  ``--frequencies`` (default: the study's eleven);
* the Allan deviation of :func:`gyroctl.studies.operation.allan_study` over
  ``--allan-t-final`` time units, under the preset's own disturbance (the paper's
  held, unit-variance one, with its +-10 % uncertainty) or, with ``--white-psd S``,
  under white matched noise of spectral density ``S`` and no uncertainty.

A horizon below 20 time units (a smoke test) also cuts the studies to the least:
the highest test frequency and an Allan record of 100 time units. For example::

    python examples/operation.py --preset benchmark --out figs
    python examples/operation.py --preset fei2012 --white-psd 1e-4 --out figs
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import gyroctl
from gyroctl.metrics import rate_tracking_error
from gyroctl.report.figures import allan_figure, bode_figure
from gyroctl.report.operation import allan_text, bandwidth_text
from gyroctl.studies.conditions import condition_overrides
from gyroctl.studies.operation import (
    DEFAULT_ALLAN_T_FINAL,
    allan_study,
    default_frequencies,
    rate_bandwidth,
)

#: Below this horizon (time units) the run is a smoke test: the studies are cut short.
SMOKE_HORIZON = 20.0


def converged(scenario: gyroctl.Scenario) -> gyroctl.Scenario:
    """``scenario`` under the nominal condition, started on the reference with ``K*``."""
    overrides = condition_overrides(scenario, "nominal")
    overrides["simulation"] = {"k0_scale": 1.0, "x0": scenario.reference.state(0.0).tolist(),
                               "engine": "compiled"}
    return scenario.with_overrides(overrides)


def responses(scenario: gyroctl.Scenario, rate: dict, t_final: float) -> dict:
    """Each law's run under the ``[rate]`` table ``rate``: ``{law: SimulationResult}``."""
    run = scenario.with_overrides({"rate": rate})
    return {law: gyroctl.simulate(run, law, t_final=t_final)
            for law in gyroctl.controller_names()}


def response_figure(results: dict, title: str, w0: float, zoom: tuple[float, float]):
    """The estimates (solid) against the true rate (dashed), in rad/s against ms:
    the whole run above, ``zoom`` (time units) below, both scaled to the true rate."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 6), layout="tight")
    axes = fig.subplots(2, 1)
    first = next(iter(results.values()))
    ms = 1e3 / w0  # one time unit in ms
    for ax, (lo, hi) in zip(axes, [(first.t[0], first.t[-1]), zoom], strict=True):
        keep = (first.t >= lo) & (first.t <= hi)
        for law, r in results.items():
            ax.plot(r.t[keep] * ms, r.estimates["omega_z"][keep] * w0, lw=1.2,
                    label=f"{law} estimate")
        ax.plot(first.t[keep] * ms, first.omega_z_true[keep] * w0, "k--", lw=1.0,
                label="true rate")
        ax.set_xlabel("t (ms)")
        ax.set_ylabel("Omega_z (rad/s)")
        # The scale of the rate's change: a law's start transient may run off it.
        lo_rate, hi_rate = first.omega_z_true.min() * w0, first.omega_z_true.max() * w0
        span = max(hi_rate - lo_rate, 0.1 * abs(hi_rate), 1e-12)
        ax.set_ylim(lo_rate - 0.6 * span, hi_rate + 0.6 * span)
    axes[0].set_title(title)
    axes[1].set_title(f"zoom: {lo * ms:.3g} to {hi * ms:.3g} ms")
    axes[0].legend(fontsize="small")
    return fig


def print_tracking(results: dict, what: str, w0: float) -> None:
    """RMS, peak and delay of each law's estimate over the last three quarters."""
    for law, r in results.items():
        window = (0.25 * r.t[-1], r.t[-1])
        m = rate_tracking_error(r.t, r.estimates["omega_z"], r.omega_z_true, window)
        delay = "-" if m.delay is None else f"{m.delay:.3g} ({m.delay / w0 * 1e3:.3g} ms)"
        print(f"  {what:<5} {law:<10} rms {m.rms * w0:9.3g} rad/s  peak {m.peak * w0:9.3g} "
              f"rad/s  delay {delay}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--preset", default="benchmark", choices=["benchmark", "fei2012"],
                        help="plant; runs the preset <plant>-identify (default benchmark)")
    parser.add_argument("--t-final", type=float, default=100.0,
                        help="horizon of the step and sine runs, time units (default 100)")
    parser.add_argument("--step", type=float, default=0.1,
                        help="rate step, relative to omega_z (default 0.1)")
    parser.add_argument("--sine-amplitude", type=float, default=0.1,
                        help="amplitude of the rate sine, relative to omega_z (default 0.1)")
    parser.add_argument("--sine-hz", type=float, default=400.0,
                        help="frequency of the rate sine, Hz (default 400)")
    parser.add_argument("--frequencies", default=None, metavar="F1,F2,...",
                        help="test frequencies of the rate bandwidth, Hz "
                             "(default: the study's, 0.01 to 3 times the drive frequency)")
    parser.add_argument("--allan-t-final", type=float, default=None,
                        help=f"horizon of the Allan runs, time units (default "
                             f"{DEFAULT_ALLAN_T_FINAL:g})")
    parser.add_argument("--white-psd", type=float, default=None,
                        help="Allan runs under white matched noise of this spectral "
                             "density and no uncertainty (default: the preset's own "
                             "disturbance and uncertainty)")
    parser.add_argument("--out", type=Path, default=Path("."), help="folder for the PNGs")
    args = parser.parse_args(argv)
    shipped = gyroctl.load_scenario(f"{args.preset}-identify")
    scenario = converged(shipped)
    w0, omega0 = scenario.plant.w0, scenario.plant.omega_z  # rad/s
    T = args.t_final
    smoke = T < SMOKE_HORIZON
    args.out.mkdir(parents=True, exist_ok=True)

    print(f"{shipped.name}: omega_z = {omega0:g} rad/s, w0 = {w0:g} rad/s "
          f"(1 time unit = {1e3 / w0:g} ms), horizon {T:g} ({T / w0 * 1e3:g} ms)")
    step = responses(scenario, {"profile": "step", "step_to": omega0 * (1.0 + args.step),
                                "step_time": 0.5 * T / w0}, T)
    sine = responses(scenario, {"profile": "sine", "amplitude": args.sine_amplitude * omega0,
                                "frequency": args.sine_hz}, T)
    print("rate tracking over the last three quarters of the horizon:")
    print_tracking(step, "step", w0)
    print_tracking(sine, "sine", w0)
    # Zooms: a few time units about the step; the last four periods of the sine.
    period = w0 / args.sine_hz  # time units
    response_figure(step, f"Rate step {args.step:+.0%} at t = {0.5 * T / w0 * 1e3:g} ms, "
                    f"{shipped.name}", w0, (max(0.0, 0.5 * T - 1.0), min(T, 0.5 * T + 4.0))
                    ).savefig(args.out / "operation_1_step.png", dpi=150)
    response_figure(sine, f"Rate sine {args.sine_amplitude:.0%} at {args.sine_hz:g} Hz, "
                    f"{shipped.name}", w0, (max(0.0, T - 4.0 * period), T)
                    ).savefig(args.out / "operation_2_sine.png", dpi=150)

    if args.frequencies is not None:
        freqs = [float(f) for f in args.frequencies.split(",")]
    else:
        freqs = list(default_frequencies(scenario))[-1:] if smoke else None
    bw = rate_bandwidth(scenario, frequencies_hz=freqs)
    print(bandwidth_text(bw), end="")
    bode_figure(bw.responses, title=f"Rate estimate: frequency response, {shipped.name}"
                ).savefig(args.out / "operation_3_bode.png", dpi=150)

    noisy = shipped
    if args.white_psd is not None:
        noisy = shipped.with_overrides({
            "disturbance": {"kind": "white", "matched_std": 0.0, "psd": args.white_psd},
            "uncertainty": {"enabled": False}})
    allan_T = args.allan_t_final
    if allan_T is None:
        allan_T = 100.0 if smoke else DEFAULT_ALLAN_T_FINAL
    allan = allan_study(noisy, t_final=allan_T)
    print(allan_text(allan), end="")
    noise = "the preset's disturbance" if args.white_psd is None \
        else f"white noise, S = {args.white_psd:g}"
    allan_figure(allan.results, title=f"Allan deviation of the rate estimate\n"
                 f"{shipped.name}, {noise}, {allan_T / w0:g} s record"
                 ).savefig(args.out / "operation_4_allan.png", dpi=150)
    print(f"figures in {args.out}/operation_[1-4]_*.png (sine period {period / w0 * 1e3:g} "
          f"ms = {period:g} time units, {math.floor(T / period)} periods in the horizon)")


if __name__ == "__main__":
    main()

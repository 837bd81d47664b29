"""The tables and files of the operation studies: the rate bandwidth and the Allan deviation.

:func:`bandwidth_text` and :func:`allan_text` are what ``gyroctl bandwidth`` and
``gyroctl allan`` print. The files are written as every study is
(:mod:`gyroctl.report.files`): the folder is checked for the whole set before any
run, each file is rendered in memory, then all are written atomically.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from .. import _checks
from ..bandwidth import bandwidth_rows
from ..config import scenario_to_toml
from .figures import allan_figure, bode_figure
from .files import check_outputs, png_bytes, write_named
from .tables import csv_text

if TYPE_CHECKING:  # pragma: no cover
    from ..studies.operation import AllanStudy, RateBandwidth

__all__ = ["bandwidth_text", "bandwidth_csv", "bandwidth_files", "write_bandwidth",
           "allan_text", "allan_files", "write_allan"]

_BANDWIDTH = ("bandwidth.json", "bandwidth.csv", "bandwidth_bode.png",
              "bandwidth_study.json", "bandwidth_scenario.toml")
_ALLAN = ("allan.json", "allan.csv", "allan.png", "allan_scenario.toml")


def bandwidth_csv(responses: Mapping[str, object]) -> str:
    """:func:`gyroctl.bandwidth.bandwidth_rows` as CSV text (``bandwidth.csv``).

    Parameters
    ----------
    responses : mapping of str to control.FrequencyResponseData
        Label (a law's name) -> its measured response.

    Returns
    -------
    str
        A header ``law,frequency_hz,gain,phase_deg,bandwidth_hz`` and the rows.

    Raises
    ------
    ParameterError
        As for :func:`gyroctl.bandwidth.bandwidth_records`.
    """
    return csv_text(bandwidth_rows(responses),
                    ["law", "frequency_hz", "gain", "phase_deg", "bandwidth_hz"])


def bandwidth_text(study: RateBandwidth) -> str:
    """What ``gyroctl bandwidth`` prints: the bandwidth of each law and its run time.

    Parameters
    ----------
    study : RateBandwidth
        From :func:`gyroctl.studies.operation.rate_bandwidth`.

    Returns
    -------
    str
    """
    lines = [f"rate bandwidth: {study.scenario.name}, condition {study.condition}, "
             f"test sine {study.amplitude_rad_s:g} rad/s about the base rate"]
    for law, bw in study.bandwidth.items():
        value = f"{bw.hz:.4g} Hz" if bw.hz is not None else f"not found ({bw.reason})"
        lines.append(f"  {law:<10} -3 dB bandwidth {value}  "
                     f"({study.run_seconds.get(law, float('nan')):.1f} s of runs)")
    lines += [f"  {law:<10} {why}" for law, why in study.failures.items()]
    return "\n".join(lines) + "\n"


def allan_text(study: AllanStudy) -> str:
    """What ``gyroctl allan`` prints: angle random walk and bias instability per law.

    Parameters
    ----------
    study : AllanStudy
        From :func:`gyroctl.studies.operation.allan_study`.

    Returns
    -------
    str
    """
    sim = study.scenario.simulation
    lines = [f"Allan deviation of the rate estimate: {study.scenario.name}, "
             f"t_final = {sim.t_final:g} ({sim.t_final / study.scenario.plant.w0:g} s), "
             f"after t = {study.transient:g}",
             f"  {'law':<14} {'ARW (deg/sqrt h)':>17} {'floor':>9} {'efficiency':>10} "
             f"{'bias inst. (deg/h)':>19} {'at tau (s)':>11} {'mean error (rad/s)':>19}"]

    def num(v, fmt=".4g"):
        return "-" if v is None else format(v, fmt)

    bias = study.bias_instability
    for law, r in study.results.items():
        f = study.floors.get(law)
        bi = ("<" if bias[law].kind == "upper_bound" else "") + \
            f"{bias[law].bound_deg_per_h:.4g}"
        lines.append(f"  {law:<14} {num(r.arw_deg_per_sqrt_h):>17} "
                     f"{num(f and f.floor_deg_per_sqrt_h):>9} "
                     f"{num(f and f.efficiency, '.3g'):>10} {bi:>19} "
                     f"{r.tau_at_minimum_s:>11.4g} {study.mean_error_rad_s[law]:>19.4g}")
        ls = study.baseline.get(law)
        if ls is not None:
            lines.append(f"  {'  LS (' + law + ')':<14} {num(ls.arw_deg_per_sqrt_h):>17} "
                         f"{num(ls.floor_deg_per_sqrt_h):>9} "
                         f"{num(ls.efficiency, '.3g'):>10}")
    lines += [f"  {law:<14} {why}" for law, why in study.failures.items()]
    bounds = {b.reason.partition(": ")[0] for b in bias.values() if b.kind == "upper_bound"}
    for why in sorted(bounds):  # the reason's head (without the law's numbers), once
        lines.append(f"  < an upper bound, not a bias instability (the curve has no flat): "
                     f"{why}")
    reasons = {f.floor_reason for f in study.floors.values() if f and f.floor_reason}
    for why in sorted(reasons):
        lines.append(f"  floor: {why}")
    if any(ls is not None for ls in study.baseline.values()):
        lines.append("  LS: the least-squares baseline on the same record (its spread "
                     "over blocks)")
    return "\n".join(lines) + "\n"


def bandwidth_files(out: str | os.PathLike) -> list[Path]:
    """The files :func:`write_bandwidth` writes into ``out``.

    Parameters
    ----------
    out : path
        The output folder.

    Returns
    -------
    list of Path
    """
    return [Path(out) / name for name in _BANDWIDTH]


def allan_files(out: str | os.PathLike) -> list[Path]:
    """The files :func:`write_allan` writes into ``out``.

    Parameters
    ----------
    out : path
        The output folder.

    Returns
    -------
    list of Path
    """
    return [Path(out) / name for name in _ALLAN]


def write_bandwidth(out: str | os.PathLike, study: RateBandwidth, *,
                    force: bool = False) -> list[Path]:
    """Write a rate-bandwidth study: JSON, CSV, the Bode plot, how it ran, its scenario.

    Parameters
    ----------
    out : path
        The output folder; created if needed.
    study : RateBandwidth
        From :func:`gyroctl.studies.operation.rate_bandwidth`.
    force : bool
        Whether existing outputs may be overwritten.

    Returns
    -------
    list of Path

    Raises
    ------
    OutputError
        If ``out`` is unusable or (without ``force``) an output exists.
    """
    out = Path(out)
    check_outputs(out, bandwidth_files(out), force)
    title = (f"Rate estimate: frequency response ({study.scenario.name}, "
             f"{study.condition})")
    contents = {
        "bandwidth.json": _checks.json_text(study.to_dict()) + "\n",
        "bandwidth.csv": bandwidth_csv(study.responses) if study.responses else None,
        "bandwidth_bode.png": png_bytes(bode_figure(study.responses, title=title))
        if study.responses else None,
        "bandwidth_study.json": _checks.json_text(study.metadata()) + "\n",
        "bandwidth_scenario.toml": scenario_to_toml(study.scenario),
    }
    return write_named(out, contents)


def write_allan(out: str | os.PathLike, study: AllanStudy, *, force: bool = False
                ) -> list[Path]:
    """Write an Allan-deviation study: JSON, CSV (tau and sigma per law), the plot, its scenario.

    Parameters
    ----------
    out : path
        The output folder; created if needed.
    study : AllanStudy
        From :func:`gyroctl.studies.operation.allan_study`.
    force : bool
        Whether existing outputs may be overwritten.

    Returns
    -------
    list of Path

    Raises
    ------
    OutputError
        If ``out`` is unusable or (without ``force``) an output exists.
    """
    out = Path(out)
    check_outputs(out, allan_files(out), force)
    rows = [{"law": law, "tau_s": float(tau), "adev_rad_s": float(sigma)}
            for law, r in study.results.items()
            for tau, sigma in zip(r.tau_s, r.adev_rad_s, strict=True)]
    title = f"Allan deviation of the rate estimate ({study.scenario.name})"
    contents = {
        "allan.json": _checks.json_text(study.to_dict()) + "\n",
        "allan.csv": csv_text(rows),
        "allan.png": png_bytes(allan_figure(study.results, title=title, floors={
            law: f.floor for law, f in study.floors.items()}, bias=study.bias_instability))
        if study.results else None,
        "allan_scenario.toml": scenario_to_toml(study.scenario),
    }
    return write_named(out, contents)

"""The files of the operation studies: the rate bandwidth and the Allan deviation.

Written as every study is (:mod:`gyroctl.report.studies`): the folder is checked for
the whole set before any run, each file is rendered in memory, then all are written
atomically.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from .. import _checks
from ..config import scenario_to_toml
from .files import write_atomically
from .studies import _png, check_outputs

if TYPE_CHECKING:  # pragma: no cover
    from ..studies.operation import AllanStudy, RateBandwidth

__all__ = ["bandwidth_files", "write_bandwidth", "allan_files", "write_allan"]

_BANDWIDTH = ("bandwidth.json", "bandwidth.csv", "bandwidth_bode.png",
              "bandwidth_study.json", "bandwidth_scenario.toml")
_ALLAN = ("allan.json", "allan.csv", "allan.png", "allan_scenario.toml")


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


def _rendered(out: Path, contents: dict[str, str | bytes]) -> list[tuple[Path, bytes]]:
    """``contents`` (file name -> text or bytes) as :func:`write_atomically` takes it."""
    return [(out / k, v.encode("utf-8") if isinstance(v, str) else v)
            for k, v in contents.items()]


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
    from ..bandwidth import bandwidth_csv, bode_figure

    out = Path(out)
    check_outputs(out, bandwidth_files(out), force)
    title = (f"Rate estimate: frequency response ({study.scenario.name}, "
             f"{study.condition})")
    contents = {
        "bandwidth.json": _checks.json_text(study.to_dict()) + "\n",
        "bandwidth.csv": bandwidth_csv(study.responses),
        "bandwidth_bode.png": _png(bode_figure(study.responses, title=title)),
        "bandwidth_study.json": _checks.json_text(study.metadata()) + "\n",
        "bandwidth_scenario.toml": scenario_to_toml(study.scenario),
    }
    return write_atomically(out, _rendered(out, contents))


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
    from ..allan import allan_figure
    from .tables import csv_text

    out = Path(out)
    check_outputs(out, allan_files(out), force)
    rows = [{"law": law, "tau_s": float(tau), "adev_rad_s": float(sigma)}
            for law, r in study.results.items()
            for tau, sigma in zip(r.tau_s, r.adev_rad_s, strict=True)]
    title = f"Allan deviation of the rate estimate ({study.scenario.name})"
    contents = {
        "allan.json": _checks.json_text(study.to_dict()) + "\n",
        "allan.csv": csv_text(rows),
        "allan.png": _png(allan_figure(study.results, title=title, floors={
            law: f.floor for law, f in study.floors.items()})),
        "allan_scenario.toml": scenario_to_toml(study.scenario),
    }
    return write_atomically(out, _rendered(out, contents))

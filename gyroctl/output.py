"""Writing simulation outputs safely: temporary files renamed into place.

Nothing is written until every file's content is ready; each file is first written
to a temporary name in the output folder and then renamed over its final name, so a
failure leaves either the old file or the new one, never half of one.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .errors import GyroctlError
from .results import SimulationResult

__all__ = ["OutputExistsError", "output_files", "write_outputs"]


class OutputExistsError(GyroctlError):
    """An output file exists and ``force`` was not given."""


def output_files(out: Path, controllers: list[str], plots: bool) -> list[Path]:
    """The files :func:`write_outputs` will write for ``controllers``."""
    from .plotting import figures_for

    files = [out / "scenario.toml"]
    for c in controllers:
        files += [out / f"{c}.npz", out / f"{c}_summary.json"]
        if plots:
            files += [out / f"{c}_{name}.png" for name in figures_for(c)]
    return files


def check_writable(out: Path, controllers: list[str], plots: bool, force: bool) -> None:
    """Raise before any work if outputs exist (without ``force``) or ``out`` is a file."""
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"--out: {out} exists and is not a folder")
    existing = [p for p in output_files(out, controllers, plots) if p.exists()]
    if existing and not force:
        raise OutputExistsError(
            f"--out: {existing[0]} exists ({len(existing)} output file(s) in {out}); "
            "use --force to overwrite")


def _render_npz(result: SimulationResult) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, **result.arrays())
    return buf.getvalue()


def _render_png(result: SimulationResult, name: str) -> bytes:
    from .plotting import FIGURES

    fig = FIGURES[name](result)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def write_outputs(out: Path, results: list[SimulationResult], scenario_toml: str, *,
                  plots: bool = True, force: bool = False) -> list[Path]:
    """Write every output of ``results`` into ``out``; return the paths written.

    Raises
    ------
    OutputExistsError
        If an output exists and ``force`` is false.
    """
    out = Path(out)
    controllers = [r.controller for r in results]
    check_writable(out, controllers, plots, force)
    from .plotting import figures_for

    contents: list[tuple[Path, Callable[[], bytes]]] = [
        (out / "scenario.toml", lambda: scenario_toml.encode("utf-8"))]
    for r in results:
        c = r.controller
        contents.append((out / f"{c}.npz", lambda r=r: _render_npz(r)))
        contents.append((out / f"{c}_summary.json",
                         lambda r=r: (json.dumps(r.summary(), indent=2) + "\n").encode()))
        if plots:
            for name in figures_for(c):
                contents.append((out / f"{c}_{name}.png",
                                 lambda r=r, name=name: _render_png(r, name)))
    # Render everything first: a failure here writes nothing.
    rendered = [(path, make()) for path, make in contents]
    out.mkdir(parents=True, exist_ok=True)
    temps: list[tuple[str, Path]] = []
    try:
        for path, data in rendered:
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=out)
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            temps.append((tmp, path))
        for tmp, path in temps:
            os.replace(tmp, path)
    finally:
        for tmp, _ in temps:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return [path for path, _ in rendered]

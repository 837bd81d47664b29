"""Writing simulation outputs safely: temporary files renamed into place.

Nothing is written until every file's content is ready. Each file is first written
to a temporary name in the output folder and then renamed over its final name, so a
failure leaves either the old file or the new one, never half of one. Each
controller's outputs form one set (``<controller>.npz``, ``_summary.json``,
``_scenario.toml`` and the figures): with ``force``, files of the set that the new
run does not write (figures after ``--no-plots``) are removed, so a set never mixes
two runs.
"""

from __future__ import annotations

import io
import multiprocessing
import os
import pickle
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from .._checks import json_text
from ..config import scenario_to_toml
from ..errors import GyroctlError
from ..results import SimulationResult
from .figures import draw_figure, figures_for

__all__ = ["OutputError", "output_files", "check_writable", "check_outputs", "write_outputs",
           "write_atomically", "write_named", "write_file", "png_bytes", "render_all",
           "FiguresAhead",
           "probe_writable", "sweep_stale_temporaries"]


class OutputError(GyroctlError):
    """The output folder cannot be used (exists without ``force``, or not writable)."""


def output_files(out: Path, controllers: list[str], plots: bool) -> list[Path]:
    """The files :func:`write_outputs` writes for ``controllers``.

    Parameters
    ----------
    out : path
        The output folder.
    controllers : list of str
        Controller names (``"adaptive"``, ``"sliding"``).
    plots : bool
        Whether the figures are written too.

    Returns
    -------
    list of Path
        Data, summary and scenario file (and the figures) of each controller.
    """
    files = []
    for c in controllers:
        files += [out / f"{c}.npz", out / f"{c}_summary.json", out / f"{c}_scenario.toml"]
        if plots:
            files += [out / f"{c}_{name}.png" for name in figures_for(c)]
    return files


def check_writable(out: Path, controllers: list[str], plots: bool, force: bool) -> None:
    """Raise :class:`OutputError` before any work if ``out`` cannot take the outputs.

    ``out`` must be a folder or creatable as one, writable, and (without ``force``)
    hold none of the output files.

    Parameters
    ----------
    out : path
        The output folder.
    controllers : list of str
        Controller names whose outputs would be written.
    plots : bool
        Whether the figures would be written (an existing figure of the set counts
        as an existing output either way).
    force : bool
        Whether existing outputs may be overwritten.

    Raises
    ------
    OutputError
        If ``out`` cannot be used.
    """
    if str(out) == "":
        raise OutputError("out: empty folder name")
    out = Path(out)
    try:
        if out.exists() and not out.is_dir():
            raise OutputError(f"out: {out} exists and is not a folder")
        parent = out
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            raise OutputError(f"out: cannot create {out}: {parent} is not a folder")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise OutputError(f"out: cannot write to {parent}")
        probe_writable(out)
        existing = [p for p in output_files(out, controllers, True) if p.exists()]
    except OSError as exc:  # a name too long, a loop of links, ...
        raise OutputError(f"out: cannot use {out}: {exc.strerror or exc}") from None
    if existing and not force:
        raise OutputError(
            f"out: {existing[0]} exists ({len(existing)} output file(s) in {out}); "
            "use --force to overwrite")


def check_outputs(out: str | os.PathLike, files: Sequence[Path], force: bool) -> None:
    """Raise before any work if ``out`` cannot take ``files``: a study's whole set.

    Parameters
    ----------
    out : path
        The output folder: a folder or creatable as one, and writable.
    files : sequence of Path
        The files that would be written.
    force : bool
        Whether existing files may be overwritten.

    Raises
    ------
    OutputError
        If ``out`` is unusable, or (without ``force``) one of ``files`` exists.
    """
    out = Path(out)
    check_writable(out, [], False, force)  # the folder checks alone
    existing = [p for p in files if p.exists()]
    if existing and not force:
        raise OutputError(f"out: {existing[0]} exists ({len(existing)} output file(s) in "
                          f"{out}); use --force to overwrite")


def probe_writable(out: Path) -> None:
    """Prove that files can be created in ``out``: create and remove a probe file.

    Missing folders are created for the probe and removed again, so a later
    failure leaves no empty folder behind. ``os.access`` alone is not proof
    (``/proc``, ``/sys``, a dangling link, a read-only mount, an ACL).

    Parameters
    ----------
    out : path
        The output folder (it may not exist yet).

    Raises
    ------
    OutputError
        If the folder cannot be created or a file cannot be created in it.
    """
    out = Path(out)
    for attempt in range(_PROBE_ATTEMPTS):
        created = []
        try:
            missing = []
            folder = out
            while not folder.exists() and folder != folder.parent:
                missing.append(folder)
                folder = folder.parent
            for folder in reversed(missing):
                folder.mkdir(exist_ok=True)  # exist_ok: a concurrent writer made it
                created.append(folder)
            fd, probe = tempfile.mkstemp(prefix=".gyroctl-probe.", suffix=".tmp", dir=out)
            os.close(fd)
            os.unlink(probe)
            return
        except FileNotFoundError as exc:
            # A concurrent writer's probe removed the folder it had created between our
            # look and our probe: look again (a folder that is really missing, e.g. a
            # dangling link, fails every attempt).
            if attempt + 1 == _PROBE_ATTEMPTS:
                raise OutputError(f"out: cannot write to {out}: "
                                  f"{exc.strerror or exc}") from None
        except OSError as exc:
            raise OutputError(f"out: cannot write to {out}: {exc.strerror or exc}") from None
        finally:
            for folder in reversed(created):
                try:
                    folder.rmdir()
                except OSError:  # another writer put something there meanwhile
                    pass


#: How often :func:`probe_writable` looks again for a folder a concurrent writer removed.
_PROBE_ATTEMPTS = 5


def _temp_prefix(path: Path) -> str:
    # The writer's pid in the name: a later writer can tell a killed write's leftover
    # (its pid no longer runs) from a concurrent writer's file in progress.
    return f".{path.name}.{os.getpid()}."


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


# A temporary file without a pid (written by gyroctl before 0.2) is stale after this.
_STALE_SECONDS = 600.0


def sweep_stale_temporaries(folder: Path, names: Iterable[str]) -> list[Path]:
    """Remove the temporary files ``.<name>.*.tmp`` that killed writes left in ``folder``.

    A temporary file is stale when the process that wrote it no longer runs (its pid
    is part of the name), or, for a name without a pid, when it is older than ten
    minutes. Files of a concurrent writer are left alone.

    Parameters
    ----------
    folder : path
        The output folder.
    names : iterable of str
        Names of the output files whose temporaries are looked for.

    Returns
    -------
    list of Path
        The files removed.
    """
    folder = Path(folder)
    removed = []
    if not folder.is_dir():
        return removed
    wanted = set(names)
    for entry in folder.iterdir():
        name = entry.name
        if not (name.startswith(".") and name.endswith(".tmp")):
            continue
        owner = next((n for n in wanted if name.startswith(f".{n}.")), None)
        if owner is None:
            continue
        middle = name[len(owner) + 2:-4].split(".")
        try:
            stale = not _pid_alive(int(middle[0])) if len(middle) == 2 else (
                time.time() - entry.stat().st_mtime > _STALE_SECONDS)
            if stale:
                entry.unlink()
                removed.append(entry)
        except (ValueError, OSError):
            continue
    return removed


def _render_npz(result: SimulationResult) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, **result.arrays())
    return buf.getvalue()


def png_bytes(fig, dpi: int = 110, metadata: dict | None = None) -> bytes:
    """A figure as PNG bytes: how every figure gyroctl writes is saved.

    Parameters
    ----------
    fig : Figure
        The figure.
    dpi : int
        Resolution (110: the figures of the command line).
    metadata : dict, optional
        PNG metadata as ``savefig`` takes it (``{"Software": None}``: none).

    Returns
    -------
    bytes
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata=metadata)
    return buf.getvalue()


def _render_png(result: SimulationResult, name: str) -> bytes:
    return png_bytes(draw_figure(result, name))


#: Figures fewer than this are drawn in this process (forking costs more than it saves).
_PARALLEL_FIGURES = 4
#: The renderers of the figures a forked worker draws (set in the parent just before
#: the fork, so that the workers inherit them instead of receiving pickled results).
_JOBS: list[Callable[[], bytes]] = []


def _run_job(index: int) -> bytes:
    return _JOBS[index]()


def _workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        return os.cpu_count() or 1


def render_all(makers: Sequence[Callable[[], bytes]], figures: Sequence[bool]) -> list[bytes]:
    """Each maker's bytes, in order; the figures drawn in forked processes where safe.

    A figure costs 0.3-1.1 s to draw (the tight layout draws it twice), most of a short
    ``simulate``'s time: with several figures and several CPUs, they are drawn by
    ``fork``-ed workers, which inherit the results instead of receiving them pickled.
    Only where ``fork`` exists and this process runs no other thread (a fork then
    copies no lock held by another thread); otherwise, and for fewer than
    ``_PARALLEL_FIGURES`` figures, here. The bytes are the same either way.

    Parameters
    ----------
    makers : sequence of callable
        Each returns one file's bytes.
    figures : sequence of bool
        Which makers draw a figure (the others run here).

    Returns
    -------
    list of bytes
    """
    heavy = [i for i, f in enumerate(figures) if f]
    out: list[bytes | None] = [None] * len(makers)
    workers = min(_workers(), len(heavy) // 2)
    if (len(heavy) >= _PARALLEL_FIGURES and workers >= 2 and hasattr(os, "fork")
            and threading.active_count() == 1):
        global _JOBS
        _JOBS = [makers[i] for i in heavy]
        try:
            with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context(
                    "fork")) as pool:
                for i, data in zip(heavy, pool.map(_run_job, range(len(heavy))),
                                   strict=True):
                    out[i] = data
        finally:
            _JOBS = []
    for i, make in enumerate(makers):
        if out[i] is None:
            out[i] = make()
    return out


class FiguresAhead:
    """One result's figures drawn by a forked child while this process goes on.

    ``gyroctl simulate`` of several laws starts one as each law's run ends, so that its
    figures are drawn while the next law runs (or waits for its compile,
    :mod:`gyroctl.warmup`), instead of all at the end. The child writes the figures'
    bytes to a private temporary file; :func:`write_outputs` takes them from there
    (:meth:`take`), or draws them itself where the child failed or could not start
    (no ``fork``, another thread running). The bytes are the same either way. Use it as
    a context manager, or call :meth:`discard`, so that no child or file outlives it.

    Parameters
    ----------
    result : SimulationResult
        The run whose figures (:func:`~gyroctl.report.figures.figures_for`) are drawn.
    """

    def __init__(self, result: SimulationResult):
        self.controller = result.controller
        self.pid: int | None = None
        self.path: str | None = None
        if not hasattr(os, "fork") or threading.active_count() > 1:
            return
        fd, self.path = tempfile.mkstemp(prefix="gyroctl-figures-", suffix=".pickle")
        os.close(fd)
        try:
            pid = os.fork()
        except OSError:
            self.discard()
            return
        if pid == 0:  # the child: draw, write, and leave without the parent's exit code
            code = 1
            try:
                figures = {name: _render_png(result, name)
                           for name in figures_for(result.controller)}
                with open(self.path, "wb") as fh:
                    pickle.dump(figures, fh, protocol=pickle.HIGHEST_PROTOCOL)
                code = 0
            except BaseException:  # noqa: BLE001, S110 - the parent draws them then
                pass
            finally:
                os._exit(code)
        self.pid = pid

    def take(self) -> dict[str, bytes]:
        """Wait for the child; its figures by name (empty where it failed)."""
        figures: dict[str, bytes] = {}
        if self.pid is not None:
            try:
                _, status = os.waitpid(self.pid, 0)
            except ChildProcessError:
                status = 1
            self.pid = None
            if status == 0:
                try:
                    with open(self.path, "rb") as fh:
                        figures = pickle.load(fh)  # noqa: S301 - our own child's file
                except (OSError, pickle.UnpicklingError, EOFError):
                    figures = {}
        self.discard()
        return figures

    def discard(self) -> None:
        """Stop the child if it still runs, reap it and remove its file."""
        if self.pid is not None:
            try:
                os.kill(self.pid, 9)
                os.waitpid(self.pid, 0)
            except (OSError, ChildProcessError):
                pass
            self.pid = None
        if self.path is not None:
            try:
                os.unlink(self.path)
            except OSError:
                pass
            self.path = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.discard()
        return False


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_outputs(out: Path, results: list[SimulationResult], *, plots: bool = True,
                  force: bool = False,
                  ahead: Iterable[FiguresAhead] = ()) -> list[Path]:
    """Write every output of ``results`` into ``out``; return the paths written.

    Parameters
    ----------
    out : path
        The output folder; created if needed.
    results : list of SimulationResult
        One result per controller.
    plots : bool, optional
        Whether to write the figures too (default True).
    force : bool, optional
        Whether to overwrite existing outputs (default False).
    ahead : iterable of FiguresAhead, optional
        Figures already being drawn (:class:`FiguresAhead`), taken instead of drawn.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    OutputError
        If an output exists and ``force`` is false, or ``out`` is not usable.
    """
    out = Path(out)
    controllers = [r.controller for r in results]
    check_writable(out, controllers, plots, force)
    ahead = {a.controller: a for a in ahead}
    contents: list[tuple[Path, Callable[[], bytes]]] = []
    figures: list[bool] = []
    later: dict[int, tuple[str, str]] = {}  # figures drawn ahead: index -> (law, figure)
    for r in results:
        c = r.controller
        contents.append((out / f"{c}.npz", lambda r=r: _render_npz(r)))
        figures.append(False)
        contents.append((out / f"{c}_summary.json",
                         lambda r=r: (json_text(r.summary()) + "\n").encode()))
        figures.append(False)
        # The law's own section too when the configuration left it to its defaults:
        # the file pins what ran, whatever the law's defaults become.
        contents.append((out / f"{c}_scenario.toml", lambda r=r, c=c: scenario_to_toml(
            r.scenario.with_overrides({c: {}})).encode("utf-8")))
        figures.append(False)
        if plots:
            for name in figures_for(c):
                if c in ahead:
                    later[len(contents)] = (c, name)
                contents.append((out / f"{c}_{name}.png",
                                 lambda r=r, name=name: _render_png(r, name)))
                figures.append(c not in ahead)
    # Render everything first: a failure here writes nothing. The figures drawn ahead
    # are taken last, their children drawing meanwhile; any a child failed, drawn here.
    data = render_all([(lambda: b"") if i in later else make
                       for i, (_, make) in enumerate(contents)], figures)
    taken = {(c, name): png for c, a in ahead.items() for name, png in a.take().items()}
    for i, key in later.items():
        data[i] = taken[key] if key in taken else contents[i][1]()
    rendered = [(path, d) for (path, _), d in zip(contents, data, strict=True)]
    stale = set(output_files(out, controllers, True)) - {p for p, _ in rendered}
    return write_atomically(out, rendered, stale)


def write_named(out: str | os.PathLike, contents: Mapping[str, str | bytes | None],
                stale: Iterable[Path] = ()) -> list[Path]:
    """:func:`write_atomically` of ``contents``, each file by its name in ``out``.

    Text is written as UTF-8; a ``None`` is not written (a figure or table of no law,
    when every law's runs failed). Returns the paths written; raises
    :class:`OutputError` as :func:`write_atomically` does.

    Parameters
    ----------
    out : path
        The folder; created if needed.
    contents : mapping of str to str, bytes or None
        File name -> its complete content.
    stale : iterable of Path
        As for :func:`write_atomically`.
    """
    out = Path(out)
    return write_atomically(out, [(out / k, v.encode("utf-8") if isinstance(v, str) else v)
                                  for k, v in contents.items() if v is not None], stale)


def write_file(path: str | os.PathLike, data: str | bytes) -> Path:
    """:func:`write_named` of one file: ``path``, returned once written.

    Parameters
    ----------
    path : path
        The file; its folder is created if needed.
    data : str or bytes
        Its complete content (text as UTF-8).
    """
    path = Path(path)
    return write_named(path.parent, {path.name: data})[0]


def write_atomically(out: Path, rendered: Sequence[tuple[Path, bytes]],
                     stale: Iterable[Path] = ()) -> list[Path]:
    """Write rendered files into ``out`` all or nothing, as far as the OS allows.

    Every file is first written to a temporary file next to it (with the mode the
    umask gives, synced to disk), then all are renamed into place, then the
    ``stale`` files of an earlier run are removed. A failure before the renames
    leaves every existing file untouched and removes the temporary files.

    Parameters
    ----------
    out : path
        The folder; created if needed.
    rendered : sequence of (Path, bytes)
        Each file's path (inside ``out``) and its complete content.
    stale : iterable of Path
        Files to remove once the new ones are in place (if they exist).

    Returns
    -------
    list of Path
        The paths written.

    Raises
    ------
    OutputError
        If the folder or a file cannot be written.
    """
    out = Path(out)
    mode = 0o666 & ~_umask()
    temps: list[tuple[str, Path]] = []
    created: list[Path] = []
    done = False
    try:
        folder = out
        while not folder.exists() and folder != folder.parent:
            created.append(folder)
            folder = folder.parent
        out.mkdir(parents=True, exist_ok=True)
        for path, data in rendered:
            path.parent.mkdir(parents=True, exist_ok=True)
            sweep_stale_temporaries(path.parent, [path.name])
            fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(path), suffix=".tmp",
                                       dir=path.parent)
            temps.append((tmp, path))
            with os.fdopen(fd, "wb") as fh:
                os.fchmod(fh.fileno(), mode)  # mkstemp creates 0600
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
        for tmp, path in temps:
            os.replace(tmp, path)
        for path in stale:
            if path.exists():
                path.unlink()
        done = True
    except OSError as exc:
        raise OutputError(f"out: cannot write {out}: {exc.strerror or exc}") from None
    finally:
        for tmp, _ in temps:
            if os.path.exists(tmp):
                os.unlink(tmp)
        if not done:  # no empty folder left behind by a failed write
            for folder in created:
                try:
                    folder.rmdir()
                except OSError:
                    break
    return [path for path, _ in rendered]

"""The examples gallery: every script of ``examples/`` run by sphinx-gallery at build time.

The scripts stay plain command-line programs (pysindy's habit): a one-line module
docstring, an ``argparse`` command line (``--preset``, ``--t-final``, ``--out``) and
figures written with ``Figure.savefig``, never through pyplot. Three things adapt
them to sphinx-gallery without changing them:

* **sources** — :func:`gallery_conf` copies ``examples/*.py`` into
  ``docs/_build/gallery-src/`` with the module docstring's first line made the page
  title (an RST heading) and indented command lines made literal blocks; the code is
  byte-for-byte the script's, and the copy is what the page offers for download;
* **arguments** — sphinx-gallery's ``reset_argv`` gives each script the command line
  listed in ``conf.py`` (short horizons) plus ``--out figures``; the page says which;
* **figures** — :class:`SavedFigures`, the image scraper, collects the PNGs the
  script wrote to ``figures/`` and shows each as a figure whose caption names the
  controller and whose alt text describes the panels (their titles and axis labels,
  recorded as ``Figure.savefig`` ran).

A script without a module docstring fails the build.
"""

from __future__ import annotations

import ast
import re
import shutil
from pathlib import Path

#: What the gallery's index page says above the thumbnails.
HEADER = """\
Examples
========

Plain scripts in ``examples/``, one per figure group of the paper and one per study
beyond it. Each takes ``--preset``, ``--t-final`` and ``--out`` and writes its
figures to ``--out``::

    python examples/fig06_07_omega_estimate.py --preset fei2012 --out figs

The pages below are the scripts run when these docs were built, on the command
line each page states (the paper's figures over the presets' own 20 time units,
the studies on shorter horizons than their defaults so the build stays short), with
the text they printed and the figures they wrote. The test suite runs every script
too (``tests/test_examples.py``, 0.1 time units). Download a script at the bottom of
its page, or the whole set below.
"""

#: Words of a figure file's name that name a controller, for the captions.
CONTROLLER_WORDS = {"adaptive": "adaptive controller (MRAC, Section 3)",
                    "sliding": "adaptive sliding-mode controller (Section 4)"}

_SAVED: dict[str, list[str]] = {}  # PNG path -> description of its panels


def _describe(fig) -> list[str]:
    """A few words per panel of a Matplotlib figure: title, y label against x label."""
    words = []
    suptitle = fig._suptitle.get_text() if getattr(fig, "_suptitle", None) else ""
    if suptitle:
        words.append(suptitle.rstrip("."))
    for ax in fig.axes:
        y, x = ax.get_ylabel(), ax.get_xlabel()
        title = ax.get_title()
        part = title or y or "panel"
        if y and title:
            part = f"{title}: {y}"
        if x:
            part += f" against {x}"
        if ax.get_legend() is not None:
            labels = [t.get_text() for t in ax.get_legend().get_texts()]
            if labels:
                part += " (" + ", ".join(labels) + ")"
        words.append(part)
    return words


def _record_savefig() -> None:
    """Make ``Figure.savefig`` remember what it drew, for the alt texts (idempotent)."""
    from matplotlib.figure import Figure

    if getattr(Figure.savefig, "_gyroctl_recording", False):
        return
    original = Figure.savefig

    def savefig(self, fname, *args, **kwargs):
        out = original(self, fname, *args, **kwargs)
        if isinstance(fname, (str, Path)):
            try:
                _SAVED[str(Path(fname).resolve())] = _describe(self)
            except Exception:  # noqa: BLE001 - a description is a nicety, never an error
                pass
        return out

    savefig._gyroctl_recording = True
    Figure.savefig = savefig


def _plain(text: str) -> str:
    """Text for an attribute or a caption: no RST markup, one line."""
    text = re.sub(r"``([^`]*)``", r"\1", text)
    text = re.sub(r":\w+:`~?([^`]*)`", r"\1", text)
    return " ".join(text.replace("$", "").split())


def _escape(text: str) -> str:
    """Plain text safe inside RST (a caption): inline markup characters escaped."""
    return re.sub(r"([*`|_\\])", r"\\\1", text)


def _title(path: Path) -> tuple[str, str]:
    """The script's docstring: first line (the title) and the rest."""
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8")))
    if not doc:
        raise ValueError(f"examples/{path.name} has no module docstring")
    first, _, rest = doc.partition("\n")
    return first.strip().rstrip("."), rest.strip()


def _literal_blocks(text: str) -> str:
    """Indented paragraphs (command lines) become literal blocks."""
    out: list[str] = []
    lines = text.splitlines()
    for i, line in enumerate(lines):
        starts_block = (line.startswith("    ") and (i == 0 or not lines[i - 1].strip()))
        if starts_block:
            previous = next((ln for ln in reversed(out) if ln.strip()), "")
            if not previous.rstrip().endswith("::"):
                out += ["::", ""]
        out.append(line)
    return "\n".join(out)


def gallery_source(path: Path, argv: list[str]) -> str:
    """The copy of one script that sphinx-gallery runs and offers for download."""
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source)
    node = tree.body[0]
    title, rest = _title(path)
    command = " ".join(["python", f"examples/{path.name}", *argv])
    doc = "\n".join([title, "=" * len(title), "", _literal_blocks(rest), "",
                     "Run for this page as::", "", f"    {command}", ""])
    lines = source.splitlines(keepends=True)
    head = "".join(lines[:node.lineno - 1])
    tail = "".join(lines[node.end_lineno:])
    return head + '"""\n' + doc.replace("\\", "\\\\").replace('"""', '\\"\\"\\"') + '"""\n' + tail


class ArgvPerScript:
    """sphinx-gallery's ``reset_argv``: each script's command line, then ``--out``."""

    def __init__(self, argv: dict[str, list[str]], default: list[str]):
        self.argv, self.default = argv, default

    def arguments(self, stem: str) -> list[str]:
        return [*self.argv.get(stem, self.default), "--out", "figures"]

    def __call__(self, gallery_conf, script_vars):
        # sphinx-gallery runs a script with __doc__ = "" and no __file__; these
        # scripts use both (argparse's description, files next to the script), as
        # any script may. Called just before the script runs, with its globals.
        src = Path(script_vars["src_file"])
        example_globals = script_vars.get("example_globals")
        if example_globals is not None:
            example_globals["__doc__"] = ast.get_docstring(
                ast.parse(src.read_text(encoding="utf-8")), clean=False)
            example_globals["__file__"] = str(src)
        return self.arguments(src.stem)

    def __repr__(self):  # sphinx-gallery keys its cache on the configuration's repr
        return f"ArgvPerScript({self.argv!r}, {self.default!r})"


def reset_figures(gallery_conf, fname):
    """Before each script: an empty ``figures/``, ``savefig`` recording, and only the
    built-in identification laws registered (the scripts run in one process, and one
    of them registers a law of its own)."""
    from gyroctl.controllers import controller_names, unregister_controller
    from gyroctl.controllers.registry import BUILT_IN

    for name in controller_names():
        if name not in BUILT_IN:
            unregister_controller(name)
    _record_savefig()
    figures = Path(gallery_conf["examples_dirs"][0]) / "figures"
    shutil.rmtree(figures, ignore_errors=True)
    figures.mkdir(parents=True)


class SavedFigures:
    """Image scraper: the PNGs a script wrote to ``figures/``, as captioned figures."""

    def __repr__(self):
        return "SavedFigures()"

    def __call__(self, block, block_vars, gallery_conf):
        src = Path(block_vars["src_file"])
        figures = src.parent / "figures"
        pngs = sorted(figures.glob("*.png")) if figures.is_dir() else []
        if not pngs:
            return ""
        title, _ = _title(src)
        srcdir = Path(gallery_conf["src_dir"])
        out = []
        for png in pngs:
            target = Path(next(block_vars["image_path_iterator"]))
            shutil.copyfile(png, target)
            controller = next((v for k, v in CONTROLLER_WORDS.items()
                               if png.stem.endswith(k) or f"_{k}_" in png.stem), "")
            caption = _escape(_plain(title)) + (f", {controller}" if controller else "")
            panels = _SAVED.get(str(png.resolve()), [])
            alt = (f"Plot of {_plain(title)}" + (f", {controller}" if controller else "")
                   + (". Panels: " + "; ".join(_plain(p) for p in panels) if panels else ""))
            rel = "/" + target.relative_to(srcdir).as_posix()
            out += [f".. figure:: {rel}", f"   :alt: {alt}", "   :width: 100%", "",
                    f"   {caption} (``{png.name}``).", ""]
            png.unlink()
        return "\n".join(out)


def prepare_sources(examples: Path, target: Path, argv: ArgvPerScript) -> None:
    """Fill ``target`` with the gallery's copies of the scripts, the helpers and the header."""
    shutil.rmtree(target, ignore_errors=True)
    target.mkdir(parents=True)
    (target / "GALLERY_HEADER.rst").write_text(HEADER, encoding="utf-8")
    for path in sorted(examples.glob("*.py")):
        if path.name.startswith("_"):  # helpers (_common.py): imported, not shown
            shutil.copyfile(path, target / path.name)
        else:
            (target / path.name).write_text(
                gallery_source(path, argv.arguments(path.stem)), encoding="utf-8")
    for path in examples.iterdir():  # data the scripts read (identifying_design.toml)
        if path.suffix not in (".py", ".pyc") and path.is_file():
            shutil.copyfile(path, target / path.name)


def gallery_conf(*, examples: str, gallery: str, argv: dict[str, list[str]],
                 default_argv: list[str]) -> dict:
    """``sphinx_gallery_conf`` for conf.py; writes the sources it points to."""
    examples_dir = Path(examples).resolve()
    target = Path(gallery).resolve().parent / "_build" / "gallery-src"
    per_script = ArgvPerScript(argv, default_argv)
    prepare_sources(examples_dir, target, per_script)
    return {
        "examples_dirs": [str(target)],
        "gallery_dirs": [str(Path(gallery).resolve())],
        "filename_pattern": r".*",  # run every script
        "ignore_pattern": r"^_|__init__\.py",  # _common.py is a helper, not an example
        "reset_argv": per_script,
        "reset_modules": ("matplotlib", reset_figures),
        "image_scrapers": (SavedFigures(),),
        "capture_repr": (),
        "download_all_examples": True,
        # No notebooks: these are command-line scripts (argparse), not notebooks.
        "notebook_extensions": set(),
        "remove_config_comments": True,
        "abort_on_example_error": True,
        "within_subsection_order": "FileNameSortKey",
        "show_memory": False,
        "min_reported_time": 1,
        # Off: the timing pages sphinx-gallery writes load jQuery and DataTables
        # from CDNs, and the site must not (tests/test_docs_offline.py).
        "write_computation_times": False,
        "plot_gallery": "True",
        "first_notebook_cell": None,
        "default_thumb_file": None,
    }


def _thumbnail_alt(app, doctree):
    """Give the gallery's thumbnails alt text (sphinx-gallery leaves it empty)."""
    from docutils import nodes

    for image in doctree.findall(nodes.image):
        uri = image.get("uri", "")
        match = re.search(r"sphx_glr_(\w+?)_thumb\.\w+$", uri)
        if match and not image.get("alt"):
            src = Path(app.config.sphinx_gallery_conf["examples_dirs"][0]) / \
                f"{match.group(1)}.py"
            title = _plain(_title(src)[0]) if src.is_file() else match.group(1)
            image["alt"] = f"Thumbnail of the example: {title}"


def setup(app):
    app.connect("doctree-read", _thumbnail_alt)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}

"""Facts the pages state, taken from the code or from measurements, never typed.

Substitutions, available on every page (``rst_epilog``):

``|n_presets|``, ``|n_presets_word|``, ``|N_presets_word|``
    how many presets ship (``len(gyroctl.PRESETS)``), as a numeral, a word and a
    capitalised word;
``|preset_list|``
    their names, each as a literal, joined with commas and "and";
``|n_controllers_word|``, ``|controller_list|``
    the same for the registered laws (``gyroctl.controller_names()``);
``|release|``
    the release.

The directive ``.. gyroctl-benchmark:: <file>`` renders the saved output of
``benchmarks/bench_engines.py`` (written by ``scripts/make_performance_page.py``)
as tables: one row per case, the Monte Carlo throughput, and how and where it was
measured.
"""

from __future__ import annotations

import json
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective

import gyroctl

_WORDS = ["zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine",
          "ten", "eleven", "twelve"]


def _word(n: int) -> str:
    return _WORDS[n] if n < len(_WORDS) else str(n)


def _listing(names) -> str:
    names = [f"``{n}``" for n in names]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def substitutions() -> dict[str, str]:
    """Substitution name -> text."""
    presets = list(gyroctl.PRESETS)
    return {
        "n_presets": str(len(presets)),
        "n_presets_word": _word(len(presets)),
        "N_presets_word": _word(len(presets)).capitalize(),
        "preset_list": _listing(presets),
        "n_controllers_word": _word(len(gyroctl.controller_names())),
        "controller_list": _listing(gyroctl.controller_names()),
        "release": gyroctl.__version__,
    }


def _add_epilog(app, config):
    lines = [f".. |{k}| replace:: {v}" for k, v in substitutions().items()]
    config.rst_epilog = (config.rst_epilog or "") + "\n" + "\n".join(lines) + "\n"


def _table(title: str, header: list[str] | None, rows: list[list[str]],
           widths=None) -> list[str]:
    from gyroctl.report.tables import rst_list_table

    return rst_list_table(header, rows, title=title, widths=widths, escape=False)


CASE_TITLES = {"adaptive-nominal": "adaptive, nominal",
               "adaptive-disturbed": "adaptive, disturbed",
               "sliding-nominal": "sliding, nominal",
               "sliding-disturbed": "sliding, disturbed"}


def benchmark_lines(data: dict) -> list[str]:
    """RST tables of one saved benchmark run (see scripts/make_performance_page.py)."""
    cases = data["cases"]
    lines = _table(
        "Wall time and work, straightforward python-control path against gyroctl's "
        "default path (one run each)",
        ["case", "straightforward", "default", "ratio", "RHS evaluations (straight / "
         "default)"],
        [[CASE_TITLES.get(c["case"], c["case"]), f"{c['straight_s']:.2f} s",
          f"{c['default_s']:.2f} s", f"**{c['straight_s'] / c['default_s']:.1f}x**",
          f"{c['straight_rhs']:,} / {c['default_rhs']:,}".replace(",", "\u2009")]
         for c in cases],
        widths=[22, 16, 14, 10, 30])
    lines += _table(
        "Peak Python memory and agreement of the final states (largest difference "
        "relative to the largest component)",
        ["case", "peak memory (straight / default)", "final X", "final K"],
        [[CASE_TITLES.get(c["case"], c["case"]), f"{c['straight_mb']:.1f} / "
          f"{c['default_mb']:.1f} MB", f"{c['rel_x']:.1e}", f"{c['rel_k']:.1e}"]
         for c in cases],
        widths=[22, 30, 16, 16])
    mc = data.get("monte_carlo")
    if mc:
        lines += _table(
            "Monte Carlo throughput, disturbed sliding runs",
            ["path", "runs", "processes", "runs per second"],
            [["straightforward", str(mc["straight_runs"]), "1 (one after another)",
              f"{mc['straight_rate']:.4f}"],
             ["default", str(mc["runs"]), str(mc["workers"]), f"{mc['default_rate']:.4f}"],
             ["ratio", "", "", f"**{mc['default_rate'] / mc['straight_rate']:.1f}x**"]],
            widths=[22, 12, 26, 20])
    env = data["environment"]
    lines += _table(
        "How and where it was measured",
        None,
        [["command", f"``{data['command']}``"],
         ["measured", env["date"]],
         ["versions", f"gyroctl {env['gyroctl']}, python-control {env['control']}, "
                      f"NumPy {env['numpy']}, SciPy {env['scipy']}, Python {env['python']}"],
         ["machine", f"{env['cpus']} CPUs ({env['cpu_model']})"],
         ["load average", f"{env['load_before']:.2f} before, {env['load_after']:.2f} after "
                          "(1-minute; 0 is an idle machine)"],
         ["horizon and disturbance", f"``fei2012``, {data['t_final']:g} time units, "
                                     f"hold {data['hold']:g}"]],
        widths=[25, 75])
    return lines


class Benchmark(SphinxDirective):
    required_arguments = 1
    has_content = False

    def run(self):
        rel, path = self.env.relfn2path(self.arguments[0])
        self.env.note_dependency(path)
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        container = nodes.section()
        self.state.nested_parse(StringList(benchmark_lines(data), source=rel),
                                self.content_offset, container)
        return container.children


class ProjectLinks(SphinxDirective):
    """The repository and issue tracker links, or a clear statement that there are none.

    Both come from ``repository_url`` in ``conf.py`` (the one place they are
    configured, from ``GYROCTL_REPOSITORY_URL``).
    """

    has_content = False

    def run(self):
        url = self.config.repository_url
        if url:
            lines = [f"* Source code: `{url} <{url}>`_",
                     f"* Issue tracker: `{url}/issues <{url}/issues>`_",
                     "* Changelog: :doc:`changelog` (``CHANGELOG.md`` in the repository)"]
        else:
            lines = [".. note::", "",
                     "   The public repository's address is not published yet, so these "
                     "pages link to no repository or issue tracker rather than to a "
                     "guessed one. It is configured in one place: ``repository_url`` in "
                     "``docs/conf.py``, set from the environment variable "
                     "``GYROCTL_REPOSITORY_URL`` (for example "
                     "``https://github.com/<owner>/gyroctl``) when the published docs "
                     "are built; the navigation bar, this page and the changelog then "
                     "link to the repository and to its ``/issues``.", "",
                     "* Source code: the repository these pages were built from "
                     "(``git clone <repository>``).",
                     "* Issue tracker: the repository's issues (``<repository>/issues``).",
                     "* Changelog: :doc:`changelog` (``CHANGELOG.md`` in the repository)."]
        container = nodes.section()
        self.state.nested_parse(StringList(lines, source="gyroctl-project-links"),
                                self.content_offset, container)
        return container.children


class Timing(SphinxDirective):
    """``.. gyroctl-timing:: ARGS``: run a gyroctl command now and say how long it took.

    The sentence names the machine's CPU count and load, since the wall time
    depends on both (and on the horizon and the number of runs). The command runs in
    a temporary folder, as ``.. gyroctl-command::`` does; it is meant for the one or
    two commands whose run time the pages quote.
    """

    required_arguments = 1
    final_argument_whitespace = True
    has_content = False

    def run(self):
        import os
        import shlex

        from gyroctl_cli_output import run_command

        argv = shlex.split(self.arguments[0])
        load = os.getloadavg()[0]
        code, output, seconds = run_command(argv)
        if code != 0:
            raise self.error(f"gyroctl {self.arguments[0]} exited with {code}:\n{output}")
        text = (f"Timed when these pages were built: ``gyroctl {self.arguments[0]}`` took "
                f"{seconds:.0f} s on {os.cpu_count()} CPUs (1-minute load average "
                f"{load:.1f} when it started; it runs the simulations of every condition and "
                "controller one after another in one process, "
                "so a loaded or slower machine takes longer).")
        container = nodes.section()
        self.state.nested_parse(StringList([text], source="gyroctl-timing"),
                                self.content_offset, container)
        return container.children


def setup(app):
    app.add_directive("gyroctl-timing", Timing)
    app.add_config_value("repository_url", "", "html")
    app.add_config_value("issues_url", "", "html")
    app.connect("config-inited", _add_epilog)
    app.add_directive("gyroctl-project-links", ProjectLinks)
    app.add_directive("gyroctl-benchmark", Benchmark)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}

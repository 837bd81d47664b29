"""``.. gyroctl-command:: ARGS``: run a gyroctl command at build time, show what it printed.

The command runs in-process (:func:`gyroctl.cli.main` with ``ARGS`` split like a
shell would), with standard output and standard error captured together, in a fresh
temporary working directory (so files it writes go nowhere), with ``COLUMNS=80`` for
a stable ``--help`` layout. The page shows the command, its real output and its
exit code. Options:

``:exit: N``
    The exit code the page expects (default 0). Any other code is a build warning
    (an error under ``-W``), so the page cannot silently go stale.
``:max-lines: N``
    Show only the first ``N`` lines of the output, then ``...``.
``:tail: N``
    Show only the last ``N`` lines of the output, after ``...``.
``:file: NAME``
    Write the directive's content to ``NAME`` in the working directory first (a
    config file for ``--config NAME``); the page shows it too.

Use it for fast commands only: each one runs on every full build.
"""

from __future__ import annotations

import contextlib
import io
import os
import shlex
import tempfile
import time

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

logger = logging.getLogger(__name__)


def run_command(argv: list[str], files: dict[str, str] | None = None
                ) -> tuple[int, str, float]:
    """Run ``gyroctl ARGV`` in-process; (exit code, combined output, seconds).

    ``files`` (name -> text) are written to the temporary working directory first.
    """
    os.environ.setdefault("MPLBACKEND", "Agg")
    from gyroctl.cli import main

    buffer = io.StringIO()
    old_cwd, old_columns = os.getcwd(), os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "80"
    start = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="gyroctl-docs-") as tmp:
            os.chdir(tmp)
            for name, text in (files or {}).items():
                with open(name, "w", encoding="utf-8") as f:
                    f.write(text)
            with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(buffer):
                code = main(argv)
    finally:
        os.chdir(old_cwd)
        if old_columns is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old_columns
    return code, buffer.getvalue(), time.perf_counter() - start


class GyroctlCommand(SphinxDirective):
    """Show a command, its real output and its exit code."""

    required_arguments = 1
    final_argument_whitespace = True
    has_content = True
    option_spec = {"exit": directives.nonnegative_int, "max-lines": directives.positive_int,
                   "tail": directives.positive_int, "file": directives.unchanged_required}

    def run(self) -> list[nodes.Node]:
        argv = shlex.split(self.arguments[0])
        files, shown = {}, []
        if "file" in self.options:
            content = "\n".join(self.content) + "\n"
            files[self.options["file"]] = content
            shown = [f"$ cat {self.options['file']}", *content.rstrip("\n").splitlines()]
        code, output, seconds = run_command(argv, files)
        logger.verbose("gyroctl %s: exit %d in %.2f s", " ".join(argv), code, seconds)
        expected = self.options.get("exit", 0)
        if code != expected:
            logger.warning("gyroctl-command: 'gyroctl %s' exited with %d, the page expects %d:"
                           "\n%s", " ".join(argv), code, expected, output,
                           location=self.get_location(), type="gyroctl", subtype="cli")
        lines = output.rstrip("\n").splitlines()
        limit = self.options.get("max-lines")
        if limit is not None and len(lines) > limit:
            lines = lines[:limit] + ["..."]
        tail = self.options.get("tail")
        if tail is not None and len(lines) > tail:
            lines = ["...", *lines[-tail:]]
        text = "\n".join([*shown, f"$ gyroctl {shlex.join(argv)}", *lines, "$ echo $?", str(code)])
        block = nodes.literal_block(text, text)
        block["language"] = "console"
        self.set_source_info(block)
        return [block]


def setup(app):
    app.add_directive("gyroctl-command", GyroctlCommand)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}

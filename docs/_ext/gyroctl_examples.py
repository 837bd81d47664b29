"""The ``.. gyroctl-examples::`` directive: one section per script in ``examples/``.

Each section shows the script's module docstring (its first line as the title) and
the script itself, so a new example appears in the docs without editing a page.
A script without a docstring fails the build.
"""

from __future__ import annotations

import ast
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


class GyroctlExamples(SphinxDirective):
    has_content = False

    def run(self):
        lines: list[str] = []
        for path in sorted(EXAMPLES.glob("[!_]*.py")):
            self.env.note_dependency(str(path))
            doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8")))
            if not doc:
                raise self.error(f"examples/{path.name} has no module docstring")
            first, _, rest = doc.partition("\n")
            title = f"``{path.name}``"
            lines += [title, "-" * len(title), "", first.strip(), ""]
            if rest.strip():  # the rest of the docstring, verbatim
                lines += ["::", ""] + [f"    {ln}" if ln else ""
                                       for ln in rest.strip().splitlines()] + [""]
            lines += [f".. literalinclude:: /../examples/{path.name}", "   :language: python",
                      ""]
        container = nodes.section()
        self.state.nested_parse(StringList(lines, source="gyroctl-examples"), self.content_offset,
                                container, match_titles=True)
        return container.children


def setup(app):
    app.add_directive("gyroctl-examples", GyroctlExamples)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}

"""``.. gyroctl-config-reference:: SECTION``: the key table of a configuration section.

The table is generated from the code (:mod:`gyroctl_config_schema`): one row per key
of ``gyroctl.config.sections()``, from the key's one declaration (its
``gyroctl.schema.SectionKey``): its kind and unit, its value in each shipped preset
(or the default it runs with), its admissible range with the reason (what the loader
checks) and its doc, the description of its parameter in the settings class's
numpydoc docstring. A key added to the schema appears without editing the docs; a
key whose parameter has no
description, a section no directive renders and an unknown section are build
warnings (errors under ``-W``, as in CI), so the reference cannot silently drift
from the code.
"""

from __future__ import annotations

import gyroctl_config_schema as schema
from docutils import nodes
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

logger = logging.getLogger(__name__)


def _indent(lines: list[str], prefix: str) -> list[str]:
    return [prefix + line if line.strip() else "" for line in lines]


class ConfigReference(SphinxDirective):
    """Render the key table of one section."""

    required_arguments = 1
    has_content = False

    def run(self) -> list[nodes.Node]:
        section = self.arguments[0]
        sections, problems = schema.config_reference()
        if section not in sections:
            logger.warning("gyroctl-config-reference: unknown section %r; known: %s",
                           section, ", ".join(sections), location=self.get_location(),
                           type="gyroctl", subtype="config")
            return []
        for cls in schema.section_classes().values():
            self.env.note_dependency(__import__(cls.__module__, fromlist=["_"]).__file__)
        self.env.note_dependency(schema.config.__file__)
        rendered = getattr(self.env, "gyroctl_config_sections", {})
        rendered[section] = self.env.docname
        self.env.gyroctl_config_sections = rendered

        for problem in problems:
            if problem.startswith(f"[{section}] "):
                logger.warning("configuration reference: %s", problem,
                               location=self.get_location(), type="gyroctl", subtype="config")
        rows = sections[section]
        # Four columns, so the table fits the text column: the presets' values share
        # one cell (one value when they agree, one line per preset when not).
        lines = [".. list-table::", "   :header-rows: 1", "   :class: gyroctl-config",
                 "   :widths: 20 12 26 42", "",
                 "   * - key", "     - kind", "     - value in the presets",
                 "     - description", ""]
        for row in rows:
            lines.append(f"   * - ``{row.key}``")
            lines.append(f"     - {row.kind}" + (f" ({row.unit})" if row.unit else ""))
            by_value: dict[str, list[str]] = {}
            for name, v in row.defaults.items():
                by_value.setdefault(schema.preset_cell(row, v), []).append(name)
            if len(by_value) == 1:
                lines.append(f"     - {next(iter(by_value))} (all)")
            else:
                for i, (value, names) in enumerate(by_value.items()):
                    lines.append(("     - " if i == 0 else "       ")
                                 + f"| {value}: {', '.join(names)}")
            desc = row.description or ["**undocumented**"]
            lines.append("     - " + desc[0].strip())
            lines += _indent([line.strip() for line in desc[1:]], "       ")
            if row.range:  # the admissible range the loader checks, and why
                reason = row.range_reason.replace("|", "\\|")  # |x| is not a substitution
                lines += ["", f"       *Admissible:* ``{row.range}``: {reason}."]
        return self.parse_text_to_nodes("\n".join(lines))


def _check_all_rendered(app, env) -> None:
    rendered = getattr(env, "gyroctl_config_sections", {})
    for section in schema.config.sections():
        if section not in rendered:
            logger.warning("configuration reference: section [%s] is in gyroctl.config.sections() "
                           "but no '.. gyroctl-config-reference:: %s' renders it",
                           section, section, type="gyroctl", subtype="config")


def _merge(app, env, docnames, other) -> None:
    merged = getattr(env, "gyroctl_config_sections", {})
    merged.update(getattr(other, "gyroctl_config_sections", {}))
    env.gyroctl_config_sections = merged


def _purge(app, env, docname) -> None:
    rendered = getattr(env, "gyroctl_config_sections", {})
    for section in [s for s, d in rendered.items() if d == docname]:
        del rendered[section]


def setup(app):
    app.add_directive("gyroctl-config-reference", ConfigReference)
    app.connect("env-check-consistency", _check_all_rendered)
    app.connect("env-merge-info", _merge)
    app.connect("env-purge-doc", _purge)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}

"""The configuration reference as data: every key of every section, from the code.

Pure Python (gyroctl only, no Sphinx), so that both the ``gyroctl-config-reference``
directive and the test suite can use it. Everything comes from the one declaration of
each key, :func:`gyroctl.config.sections` (:mod:`gyroctl.schema`):

* the sections and keys, each key's kind, unit, default and admissible range with its
  reason: the :class:`gyroctl.schema.SectionKey` of the key (a core section's
  settings field declared with :func:`gyroctl.schema.key`, a law's ``section``);
* a key's description: :attr:`~gyroctl.schema.SectionKey.doc`, the entry of its
  parameter in the numpydoc docstring of the section's settings class (named as the
  key, or, for a key that is a Python keyword such as ``lambda``, the key followed by
  ``_``, as :func:`gyroctl.config.scenario_from_dict` passes it);
* the values of each shipped preset (:data:`gyroctl.config.PRESETS`).
"""

from __future__ import annotations

import dataclasses
import keyword

from gyroctl import config
from gyroctl.schema import NO_DEFAULT

#: Marks a key that is not set by a preset.
NOT_SET = None


@dataclasses.dataclass(frozen=True)
class KeyDoc:
    """One key: where it lives, its kind and unit, the presets' values and its description."""

    section: str
    key: str
    parameter: str
    kind: str
    description: list[str]
    defaults: dict[str, object]
    range: str = ""
    range_reason: str = ""
    unit: str = ""
    default: object = NO_DEFAULT


def section_classes() -> dict[str, type]:
    """Section name -> settings class: the core sections' and each registered law's."""
    from gyroctl.controllers import controller_names, get_controller

    out = dict(config._CORE_TYPES)
    out.update({name: get_controller(name).Settings for name in controller_names()})
    return {section: out[section] for section in config.sections()}


def parameter_name(key: str) -> str:
    """The settings-class parameter that a config key sets (``lambda`` -> ``lambda_``)."""
    return key + "_" if keyword.iskeyword(key) else key


def config_reference() -> tuple[dict[str, list[KeyDoc]], list[str]]:
    """Every section's keys, documented, and a list of problems (undocumented keys)."""
    presets = {name: config.preset_dict(name) for name in config.PRESETS}
    classes = section_classes()
    sections: dict[str, list[KeyDoc]] = {}
    problems: list[str] = []
    for section, keys in config.sections().items():
        cls = classes[section]
        rows = []
        for key, declared in keys.items():
            pname = parameter_name(key)
            if not declared.doc.strip():
                problems.append(f"[{section}] {key}: no description of parameter {pname!r} "
                                f"in the docstring of {cls.__module__}.{cls.__qualname__}")
            defaults = {name: data.get(section, {}).get(key, NOT_SET)
                        for name, data in presets.items()}
            rng = declared.range
            if declared.kind in ("number", "integer", "array", "gain") and rng is None:
                problems.append(f"[{section}] {key}: no admissible range (declare it with "
                                "the key: gyroctl.schema.key, or the law's SectionKey.range)")
            rows.append(KeyDoc(section, key, pname, declared.kind, declared.doc.splitlines(),
                               defaults, "" if rng is None else rng.text(),
                               "" if rng is None else rng.reason, declared.unit,
                               declared.default))
        sections[section] = rows
    return sections, problems


def format_value(value: object) -> str:
    """A preset value as it is written in TOML."""
    if value is NOT_SET:
        return "(not set)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return repr(value)


def preset_cell(row: KeyDoc, value: object) -> str:
    """A preset's value of ``row``'s key as reST: a literal, or, for a key the preset
    does not set, the declared default it runs with."""
    if value is not NOT_SET:
        return f"``{format_value(value)}``"
    default = row.default
    if default is NO_DEFAULT or default is None:
        return "(not set)"
    if hasattr(default, "tolist"):
        default = default.tolist()
    return f"``{format_value(default)}`` (default)"

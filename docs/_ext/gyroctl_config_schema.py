"""The configuration reference as data: every key of every section, from the code.

Pure Python (gyroctl and ``numpydoc.docscrape``, no Sphinx), so that both the
``gyroctl-config-reference`` directive and the test suite can use it.

* The sections and keys, and the kind of each value, are ``gyroctl.config.schema()``
  (the core sections and one per registered identification law).
* The settings class of a section is the type of the :class:`gyroctl.config.Scenario`
  field of the same name.
* A key's description is the entry of its parameter in the Parameters (or
  Attributes) section of that class's numpydoc docstring. The parameter is named as
  the key, or, for a key that is a Python keyword (``lambda``), the key followed by
  ``_``, as :func:`gyroctl.config.scenario_from_dict` passes it.
* The defaults are the values of each shipped preset (:data:`gyroctl.config.PRESETS`).
* The admissible range of a numeric key, and its reason, is
  ``gyroctl.config.range_for(key)``: the very declaration the loader checks.
"""

from __future__ import annotations

import dataclasses
import keyword

from numpydoc.docscrape import NumpyDocString

from gyroctl import config

#: Marks a key that is not set by a preset.
NOT_SET = None


@dataclasses.dataclass(frozen=True)
class KeyDoc:
    """One key: where it lives, its kind, the presets' values and its description."""

    section: str
    key: str
    parameter: str
    kind: str
    type: str
    description: list[str]
    defaults: dict[str, object]
    range: str = ""
    range_reason: str = ""


def section_classes() -> dict[str, type]:
    """Section name -> settings class: the core sections' and each registered law's."""
    from gyroctl.controllers import controller_names, get_controller

    out = dict(config._CORE_TYPES)
    out.update({name: get_controller(name).Settings for name in controller_names()})
    return {section: out[section] for section in config.schema()}


def parameter_name(key: str) -> str:
    """The settings-class parameter that a config key sets (``lambda`` -> ``lambda_``)."""
    return key + "_" if keyword.iskeyword(key) else key


def documented_parameters(cls: type) -> dict[str, tuple[str, list[str]]]:
    """Parameter name -> (type, description lines), from the class docstring."""
    doc = NumpyDocString(cls.__doc__ or "")
    out: dict[str, tuple[str, list[str]]] = {}
    for section in ("Attributes", "Parameters"):  # Parameters win
        for names, type_, desc in doc[section]:
            for name in names.split(","):
                out[name.strip()] = (type_, list(desc))
    return out


def config_reference() -> tuple[dict[str, list[KeyDoc]], list[str]]:
    """Every section's keys, documented, and a list of problems (undocumented keys)."""
    presets = {name: config.preset_dict(name) for name in config.PRESETS}
    classes = section_classes()
    sections: dict[str, list[KeyDoc]] = {}
    problems: list[str] = []
    for section, keys in config.schema().items():
        cls = classes[section]
        params = documented_parameters(cls)
        rows = []
        for key, kind in keys.items():
            pname = parameter_name(key)
            type_, desc = params.get(pname, ("", []))
            if not any(line.strip() for line in desc):
                problems.append(f"[{section}] {key}: no description of parameter {pname!r} "
                                f"in the docstring of {cls.__module__}.{cls.__qualname__}")
            defaults = {name: data.get(section, {}).get(key, NOT_SET)
                        for name, data in presets.items()}
            rng = config.range_for(f"{section}.{key}")
            if kind in ("number", "integer", "array", "gain") and rng is None:
                problems.append(f"[{section}] {key}: no admissible range (gyroctl._checks."
                                "RANGES, or the law's SectionKey.range)")
            rows.append(KeyDoc(section, key, pname, kind, type_, desc, defaults,
                               "" if rng is None else rng.text(),
                               "" if rng is None else rng.reason))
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

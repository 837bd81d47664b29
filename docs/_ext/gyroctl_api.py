"""What the API reference documents, found from the package rather than listed.

``conf.py`` passes :func:`autosummary_context` to the autosummary templates in
``docs/_templates/autosummary/``: every public module of gyroctl (found with
``pkgutil``, so a new module appears without editing the docs) and, for each name
in ``gyroctl.__all__``, the module that defines it. The stub pages are generated at
build time into ``docs/generated/`` (git-ignored).

Modules are found with ``pkgutil`` and imported one by one instead of with
autosummary's ``:recursive:`` option, which imports every submodule, including
``gyroctl.__main__`` (importing it runs the command line).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import gyroctl


def public_modules() -> list[str]:
    """Every module of gyroctl whose name has no part starting with ``_``."""
    return [info.name for info in pkgutil.walk_packages(gyroctl.__path__, prefix="gyroctl.")
            if not any(part.startswith("_") for part in info.name.split("."))]


def _defining_module(name: str, obj: object, modules: list[str]) -> str:
    module = getattr(obj, "__module__", None)
    if (inspect.isclass(obj) or inspect.isfunction(obj)) and module:
        return module
    for modname in modules:  # a constant: the module whose __all__ holds the same object
        mod = importlib.import_module(modname)
        if name in getattr(mod, "__all__", ()) and getattr(mod, name) is obj:
            return modname
    return "gyroctl"


def exports() -> list[str]:
    """``module.name`` for every name of ``gyroctl.__all__``, where it is defined."""
    modules = public_modules()
    return [f"{_defining_module(n, getattr(gyroctl, n), modules)}.{n}"
            for n in sorted(gyroctl.__all__, key=str.lower) if not n.startswith("_")]


def autosummary_context() -> dict[str, list[str]]:
    """Variables for the autosummary templates, relative to the package ``gyroctl``.

    The package page's current module is ``gyroctl``, and autosummary wants its
    items relative to it (``config.load_scenario``, not ``gyroctl.config...``).
    """
    def relative(name: str) -> str:
        return name.removeprefix("gyroctl.")

    return {"gyroctl_modules": [relative(m) for m in public_modules()],
            "gyroctl_exports": [relative(e) for e in exports()]}


def xref_aliases() -> dict[str, str]:
    """numpydoc type aliases: each public gyroctl class by its short name, numpy types.

    numpydoc's own Python aliases name the inventory (``:class:`python:float```),
    which an offline build, without that inventory, shows as ``python:float``, and
    some are ``:ref:`` or ``:term:`` roles, which warn when unresolved. They are
    replaced by unprefixed object references, which intersphinx resolves in any
    inventory when there is one and which are plain names otherwise.
    """
    from numpydoc.xref import DEFAULT_LINKS

    aliases = {k: v.replace("python:", "") for k, v in DEFAULT_LINKS.items()
               if ":ref:" not in v and ":term:" not in v}
    aliases |= {"bool": "bool", "boolean": "bool", "iterable": "collections.abc.Iterable",
               "sequence": "collections.abc.Sequence", "generator": "collections.abc.Generator",
               "path": "pathlib.Path", "Path": "pathlib.Path",
               "array_like": "numpy.typing.ArrayLike",
               "Axes": "matplotlib.axes.Axes", "Figure": "matplotlib.figure.Figure"}
    for modname in public_modules():
        mod = importlib.import_module(modname)
        for name in getattr(mod, "__all__", ()):
            obj = getattr(mod, name)
            if inspect.isclass(obj) and obj.__module__ == modname:
                aliases[name] = f"{modname}.{name}"
    return aliases


# --- References to gyroctl's re-exported names ------------------------------------
#
# The docs and the docstrings say ``gyroctl.simulate`` or, inside gyroctl, just
# ``Scenario.with_overrides`` or ``ENGINES``: the public, re-exported names. Sphinx
# knows each object only under its defining module (``gyroctl.simulation.simulate``),
# so those references would not resolve. ``resolve_export`` maps them, using the
# same table as the API pages (``exports()``), so it follows modules that move.


def export_targets() -> dict[str, str]:
    """Public short name -> full name where Sphinx documents it."""
    return {full.rsplit(".", 1)[1]: full for full in exports()}


def _candidates(target: str, targets: dict[str, str], module: str | None,
                klass: str | None) -> list[str]:
    """Full names a gyroctl reference may mean, most specific first."""
    name = target.removeprefix("gyroctl.")
    head, dot, rest = name.partition(".")
    out = []
    if module and klass:
        out.append(f"{module}.{klass}.{target}")
    if module:
        out.append(f"{module}.{target}")
    if head in targets:  # a re-exported name: gyroctl.simulate, Scenario.with_overrides
        out.append(targets[head] + dot + rest)
    out.append(target)
    return out


def _field_owner(domain, full: str):
    """The documented class whose dataclass field (or Attributes entry) ``full`` names.

    numpydoc lists a dataclass's fields in its Attributes section, which creates no
    target; a reference to ``Class.field`` then links to the class.
    """
    import dataclasses

    parent, _, field = full.rpartition(".")
    entry = domain.objects.get(parent)
    if entry is None or entry.objtype not in ("class", "exception"):
        return None
    modname, _, clsname = parent.rpartition(".")
    try:
        cls = getattr(importlib.import_module(modname), clsname)
    except (ImportError, AttributeError):
        return None
    fields = {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else set()
    documented = field in fields or f"{field} :" in (inspect.getdoc(cls) or "")
    return entry if documented else None


def resolve_export(app, env, node, contnode):
    """``missing-reference`` handler for references to gyroctl objects.

    Resolves, in order: the name in the reference's module and class context; a
    re-exported name (``gyroctl.simulate``, ``Scenario.with_overrides``, ``ENGINES``);
    the only gyroctl object whose full name ends with ``.<target>``; a dataclass
    field or Attributes entry, to its class. Whatever the role (``:attr:`` for a
    method is fine). Anything else stays unresolved and fails a ``-n`` build.
    """
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "").lstrip("~.")
    if not target:
        return None
    domain = env.get_domain("py")
    from sphinx.util.nodes import make_refnode

    def link(full, entry):
        return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id,
                            contnode, full)

    candidates = _candidates(target, _cached_targets(), node.get("py:module"),
                             node.get("py:class"))
    for full in candidates:
        entry = domain.objects.get(full)
        if entry is not None:
            return link(full, entry)
    suffix = "." + target
    matches = [k for k in domain.objects if k.startswith("gyroctl.") and k.endswith(suffix)]
    if len(matches) == 1:
        return link(matches[0], domain.objects[matches[0]])
    for full in candidates + matches:
        entry = _field_owner(domain, full)
        if entry is not None:
            return link(full, entry)
    return None


_TARGETS: dict[str, str] | None = None


def _cached_targets() -> dict[str, str]:
    global _TARGETS
    if _TARGETS is None:
        _TARGETS = export_targets()
    return _TARGETS


# --- The task-grouped reference ------------------------------------------------------


def listed_exports(text: str) -> set[str]:
    """The ``gyroctl.<name>`` entries of the autosummary tables in an RST text."""
    import re

    return set(re.findall(r"^\s+gyroctl\.(\w+)\s*$", text, flags=re.MULTILINE))


def constant_doc(name: str) -> list[str] | None:
    """The ``#:`` doc comment of an exported constant, from the module that defines it.

    autosummary documents ``gyroctl.ENGINES`` through the package, whose
    ``__init__`` has no comment for it, and falls back to the value's type
    (a tuple's "Built-in immutable sequence."); the comment is in the defining module.
    """
    from sphinx.pycode import ModuleAnalyzer

    full = _cached_targets().get(name.removeprefix("gyroctl."))
    if full is None:
        return None
    module, _, attr = full.rpartition(".")
    try:
        docs = ModuleAnalyzer.for_module(module).find_attr_docs()
    except Exception:  # noqa: BLE001 - no source: keep what autodoc found
        return None
    lines = docs.get(("", attr))
    return list(lines) if lines else None


def _constant_docstring(app, what, name, obj, options, lines):
    if what in ("data", "attribute") and name.startswith("gyroctl.") and name.count(".") == 1:
        doc = constant_doc(name)
        if doc:
            lines[:] = doc


def setup(app):
    from docutils.statemachine import StringList
    from sphinx.util.docutils import SphinxDirective

    class UngroupedExports(SphinxDirective):
        """An autosummary of every export the page's task tables do not list.

        A name added to ``gyroctl.__all__`` appears here until it is given a task,
        so the reference never silently misses one.
        """

        has_content = False

        def run(self):
            from docutils import nodes

            source = self.env.doc2path(self.env.docname)
            listed = listed_exports(open(source, encoding="utf-8").read())
            missing = sorted((n for n in gyroctl.__all__ if not n.startswith("_")
                              and n not in listed), key=str.lower)
            if not missing:
                return [nodes.paragraph(text="Every public name has its task above.")]
            lines = ["Names not yet given a task above:", "",
                     ".. autosummary::", "   :nosignatures:", ""]
            lines += [f"   gyroctl.{n}" for n in missing]
            container = nodes.section()
            self.state.nested_parse(StringList(lines, source="gyroctl-ungrouped"),
                                    self.content_offset, container)
            return container.children

    app.add_directive("gyroctl-ungrouped-exports", UngroupedExports)
    app.connect("missing-reference", resolve_export)
    app.connect("autodoc-process-docstring", _constant_docstring)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}

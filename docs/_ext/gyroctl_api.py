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

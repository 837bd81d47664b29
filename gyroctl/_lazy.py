"""Lazy access to a package's submodules (PEP 562), for ``import gyroctl`` in a blink.

``gyroctl.studies.montecarlo`` worked after a plain ``import gyroctl`` while the package
imported everything up front; :func:`submodule` keeps such attribute access working
now that the package imports a module only on the first use of a name.
"""

from __future__ import annotations

import importlib
from types import ModuleType


def submodule(package: str, name: str) -> ModuleType:
    """The submodule ``name`` of ``package``, imported now, or ``AttributeError``."""
    if not name.startswith("__"):
        try:
            return importlib.import_module(f"{package}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{package}.{name}":
                raise
    raise AttributeError(f"module {package!r} has no attribute {name!r}")

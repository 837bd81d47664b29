"""Identification laws: the interface, its optional capabilities, the registry and the laws.

- :class:`Controller` is the interface a law implements (:mod:`.base`): a name, a
  description, its settings and its block (and its design, if it has gains);
- :mod:`.capabilities` holds the optional capabilities a law opts into (design
  checks, description, Lyapunov function, extra signals and figures, compiled
  kernels, search grid, simulation limits);
- :func:`register_controller`, :func:`get_controller`, :func:`controller_names`
  and :func:`resolve_controllers` are the registry (:mod:`.registry`), which imports
  each built-in law on its first look-up;
- the built-in laws: ``adaptive`` (:mod:`.adaptive`, the paper's Section 3),
  ``sliding`` (:mod:`.sliding`, Section 4) and ``composite`` (:mod:`.composite`,
  composite MRAC with filtered regressors, beyond the paper);
- :mod:`.gainlaw` holds the gain-law algebra they share and :mod:`.checks` the
  design conditions they share.
"""

import importlib as _importlib

from .._lazy import submodule as _submodule
from .base import Controller as Controller
from .base import DesignContext as DesignContext
from .base import SectionKey as SectionKey
from .registry import ENTRY_POINT_GROUP as ENTRY_POINT_GROUP
from .registry import controller_names as controller_names
from .registry import ensure_registered as ensure_registered
from .registry import get_controller as get_controller
from .registry import load_plugin as load_plugin
from .registry import plugin_files as plugin_files
from .registry import register_controller as register_controller
from .registry import resolve_controllers as resolve_controllers
from .registry import unregister_controller as unregister_controller

# The built-in laws' classes, imported on first use like the laws themselves (PEP 562):
# importing the registry, to list names, imports no law.
_LAW_CLASSES = {"AdaptiveController": "adaptive", "SlidingController": "sliding",
                "CompositeController": "composite"}


def __getattr__(name: str):
    """A built-in law's class (``AdaptiveController``, ...) or a submodule, on first use."""
    if name in _LAW_CLASSES:
        return getattr(_importlib.import_module(f".{_LAW_CLASSES[name]}", __name__), name)
    return _submodule(__name__, name)


# The names above are documented where they are defined (base, registry) and
# exported by gyroctl itself; this package lists no names of its own.
__all__: list[str] = []

"""Identification laws: the interface, the registry and the built-in laws.

- :class:`Controller` is the interface a law implements (:mod:`.base`);
- :func:`register_controller`, :func:`get_controller`, :func:`controller_names`
  and :func:`resolve_controllers` are the registry (:mod:`.registry`);
- the built-in laws: ``adaptive`` (:mod:`.adaptive`, the paper's Section 3),
  ``sliding`` (:mod:`.sliding`, Section 4) and ``composite`` (:mod:`.composite`,
  composite MRAC with filtered regressors, beyond the paper);
- :mod:`.gainlaw` holds the gain-law algebra they share and :mod:`.checks` the
  design conditions they share.
"""

from .adaptive import AdaptiveController
from .base import Controller, DesignContext, SectionKey
from .composite import CompositeController
from .registry import (
    ENTRY_POINT_GROUP,
    controller_names,
    ensure_registered,
    get_controller,
    load_plugin,
    plugin_files,
    register_controller,
    resolve_controllers,
    unregister_controller,
)
from .sliding import SlidingController

# The built-in laws, in the order they are listed and run.
register_controller(AdaptiveController())
register_controller(SlidingController())
register_controller(CompositeController())

__all__ = [
    "Controller",
    "DesignContext",
    "SectionKey",
    "ENTRY_POINT_GROUP",
    "controller_names",
    "ensure_registered",
    "get_controller",
    "load_plugin",
    "plugin_files",
    "register_controller",
    "resolve_controllers",
    "unregister_controller",
]

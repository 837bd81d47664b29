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
from .base import Controller as Controller
from .base import DesignContext as DesignContext
from .base import SectionKey as SectionKey
from .composite import CompositeController
from .registry import ENTRY_POINT_GROUP as ENTRY_POINT_GROUP
from .registry import controller_names as controller_names
from .registry import ensure_registered as ensure_registered
from .registry import get_controller as get_controller
from .registry import load_plugin as load_plugin
from .registry import plugin_files as plugin_files
from .registry import register_controller as register_controller
from .registry import resolve_controllers as resolve_controllers
from .registry import unregister_controller as unregister_controller
from .sliding import SlidingController

# The built-in laws, in the order they are listed and run.
register_controller(AdaptiveController())
register_controller(SlidingController())
register_controller(CompositeController())

# The names above are documented where they are defined (base, registry) and
# exported by gyroctl itself; this package lists no names of its own.
__all__: list[str] = []

"""The registry of identification laws.

The built-in laws are listed once, in :data:`BUILT_IN_LAWS` (name to
``"module:Class"``, the form of an entry point), and each is imported on its first
look-up by :func:`get_controller`: listing the names (:func:`controller_names`,
``gyroctl presets``) imports no law. Third-party laws register with
:func:`register_controller`, or are found through the entry-point group
``gyroctl.controllers`` (the packaging convention for plug-ins:
``[project.entry-points."gyroctl.controllers"] mylaw = "mypkg:MyLaw"``, loaded on the
first look-up), or are loaded from a Python file with :func:`load_plugin`
(``gyroctl --plugin FILE``). Every law is checked against the contract of
:class:`~gyroctl.controllers.base.Controller` when it is registered or loaded.
"""

from __future__ import annotations

import dataclasses
import dis
import importlib
import importlib.util
import re
import sys
import warnings
from collections.abc import Iterable
from pathlib import Path

from ..errors import ParameterError
from ..schema import one_of
from ..settings import CORE_SECTIONS
from . import capabilities
from .base import Controller

__all__ = ["ENTRY_POINT_GROUP", "BUILT_IN_LAWS", "BUILT_IN", "register_controller",
           "unregister_controller", "get_controller", "controller_names",
           "resolve_controllers", "load_plugin",
           "plugin_files", "ensure_registered"]

#: Entry-point group through which installed packages provide laws.
ENTRY_POINT_GROUP = "gyroctl.controllers"

#: The built-in laws, in the order they are listed and run: name -> ``"module:Class"``
#: (an entry point's form), each imported on its first look-up.
BUILT_IN_LAWS: dict[str, str] = {
    "adaptive": "gyroctl.controllers.adaptive:AdaptiveController",
    "sliding": "gyroctl.controllers.sliding:SlidingController",
    "composite": "gyroctl.controllers.composite:CompositeController",
}
#: The built-in laws' names, which a plug-in may not replace.
BUILT_IN = tuple(BUILT_IN_LAWS)

# name -> the registered law, or the "module:Class" of a built-in not imported yet.
_REGISTRY: dict[str, Controller | str] = dict(BUILT_IN_LAWS)
_PLUGIN_FILES: list[str] = []
_ENTRY_POINTS_LOADED = [False]
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
# Names with another meaning where a law is named: the choices "all" and "both", the
# core sections, the other blocks of a loop and every signal, a scenario's own
# attributes, and the baseline's method name.
_RESERVED = {"all", "both", *CORE_SECTIONS,
             "least_squares", "gyro", "name", "settings", "controllers",
             "x", "x_dot", "y", "y_dot", "xm", "xm_dot", "ym", "ym_dot", "ux", "uy",
             "fm1", "fm2", "fu1", "fu2", "fu3", "fu4",
             "x_meas", "x_dot_meas", "y_meas", "y_dot_meas", "omega_z_true", "sensor"}


def register_controller(controller: Controller | type, *, replace: bool = False) -> Controller:
    """Register an identification law so that every command and study can use it.

    Parameters
    ----------
    controller : Controller or Controller subclass
        The law (a subclass is instantiated without arguments).
    replace : bool
        Replace a law already registered under the same name.

    Returns
    -------
    Controller
        The registered instance.

    Raises
    ------
    ParameterError
        For a name that is not a valid identifier, is reserved, or is taken.
    """
    if isinstance(controller, type):
        if not issubclass(controller, Controller):
            raise ParameterError("controller", f"expected a Controller subclass, got "
                                 f"{controller.__name__}")
        controller = controller()
    if not isinstance(controller, Controller):
        raise ParameterError("controller", f"expected a gyroctl Controller, got "
                             f"{type(controller).__name__}")
    name = controller.name
    if not isinstance(name, str) or not _NAME.match(name) or name in _RESERVED:
        raise ParameterError("controller.name", f"{name!r} is not a usable law name "
                             "(lowercase letters, digits and '_', starting with a letter; "
                             f"not one of {', '.join(sorted(_RESERVED))})")
    if name in _REGISTRY and _REGISTRY[name] is not controller:
        if not replace:
            raise ParameterError("controller.name", f"a controller named {name!r} is "
                                 "already registered (pass replace=True to replace it)")
        if name in BUILT_IN:
            raise ParameterError("controller.name", f"{name!r} is a built-in law; a "
                                 "plug-in cannot replace it (choose another name)")
    _check_law(controller)
    _REGISTRY[name] = controller
    return controller


def _load(name: str) -> Controller:
    """The registered law ``name``, its module imported first if it is a built-in one."""
    law = _REGISTRY[name]
    if isinstance(law, str):
        module, _, attr = law.partition(":")
        cls = getattr(importlib.import_module(module), attr)
        law = cls()
        if law.name != name:  # the table and the class disagree: a bug of gyroctl
            raise RuntimeError(f"{module}:{attr} is named {law.name!r}, listed as {name!r}")
        _check_law(law)
        _REGISTRY[name] = law
    return law


def _check_law(law: Controller) -> None:
    """A law declares what every command needs (description, settings, a block, and a
    design if its block reads one), and implements the capabilities it inherits."""
    name = law.name
    if not isinstance(law.description, str) or not law.description:
        raise ParameterError(f"{name}.description", "expected a one-line description")
    if not (isinstance(law.Settings, type) and dataclasses.is_dataclass(law.Settings)):
        raise ParameterError(f"{name}.Settings", "expected a dataclass (the law's TOML "
                             f"section), got {law.Settings!r}")
    if type(law).block is Controller.block:
        raise ParameterError(f"{name}.block", "the law has no block: implement "
                             "Controller.block")
    if type(law).design is Controller.design and _reads_argument(type(law).block, 2):
        # Without a design, block would receive the settings as its design.
        raise ParameterError(f"{name}.design", "the law's block reads its design argument, "
                             "but the law has no design: implement Controller.design to "
                             "return what block needs (its gains)")
    for capability in capabilities.CAPABILITIES:
        first = capabilities.MEMBERS[capability][0]
        # Inherited and left as the mix-in's placeholder (a member set to None is a
        # capability taken away, on purpose).
        owner = next((k for k in type(law).__mro__ if first in vars(k)), None)
        if owner is capability and first not in vars(law):
            raise ParameterError(f"{name}.{first}", f"the law inherits "
                                 f"{capability.__name__} but does not define {first}: "
                                 f"implement it, or drop the mix-in")
    for attr in ("signals", "alternatives"):
        value = getattr(law, attr, ())
        if isinstance(value, str) or not all(isinstance(s, str) for s in value):
            raise ParameterError(f"{name}.{attr}", "expected a tuple of names")
    signals = capabilities.member(law, "signals")
    for kind in ("signal_arrays", "figures"):
        for key, entry in dict(capabilities.member(law, kind)).items():
            names = entry if kind == "signal_arrays" else entry[0]
            unknown = [n for n in names if n not in signals]
            if unknown:
                raise ParameterError(f"{name}.{kind}", f"{key!r} names {unknown}, which are "
                                     "not among the law's signals")
    law.section_keys()  # its section's declaration is usable (no key declared twice)


def _reads_argument(function: object, index: int) -> bool:
    """Whether the Python function ``function`` reads its positional argument ``index``
    (in its body or in a function defined in it); ``False`` when it cannot be told."""
    code = getattr(function, "__code__", None)
    if code is None or code.co_argcount <= index:
        return False
    name = code.co_varnames[index]
    if name in code.co_cellvars:  # read by a nested function
        return True
    for ins in dis.get_instructions(code):
        if ins.opname.startswith("LOAD_FAST") or ins.opname in ("LOAD_DEREF",
                                                                "LOAD_CLOSURE"):
            names = ins.argval if isinstance(ins.argval, tuple) else (ins.argval,)
            if name in names:
                return True
    return False


def unregister_controller(name: str) -> None:
    """Remove a registered law (for tests and interactive sessions).

    Parameters
    ----------
    name : str
        A registered name (unknown names are ignored).
    """
    _REGISTRY.pop(name, None)


def entry_points(**selection):
    """:func:`importlib.metadata.entry_points`, imported on first use (60 ms at start-up)."""
    # deferred: importlib.metadata (60 ms at start-up)
    from importlib.metadata import entry_points as read

    return read(**selection)


def _load_entry_points() -> None:
    if _ENTRY_POINTS_LOADED[0]:
        return
    _ENTRY_POINTS_LOADED[0] = True
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in _REGISTRY:
            continue
        try:
            register_controller(ep.load())
        except Exception as exc:  # a broken plug-in must not break gyroctl
            warnings.warn(f"gyroctl: cannot load controller plug-in {ep.name!r} "
                          f"({ep.value}): {exc}", RuntimeWarning, stacklevel=2)


def controller_names() -> tuple[str, ...]:
    """Names of the registered laws, built-in ones first, in registration order.

    Returns
    -------
    tuple of str

    Examples
    --------
    >>> controller_names()[:3]
    ('adaptive', 'sliding', 'composite')
    """
    _load_entry_points()
    return tuple(_REGISTRY)


def get_controller(name: object, field: str = "controller") -> Controller:
    """The registered law called ``name``.

    Parameters
    ----------
    name : str or Controller
        A registered name (a registered instance is returned as it is).
    field : str
        The argument or key named in the error message.

    Returns
    -------
    Controller

    Raises
    ------
    ParameterError
        Naming ``field``, for an unknown name.
    """
    if isinstance(name, Controller) and _REGISTRY.get(name.name) is name:
        return name
    _load_entry_points()
    if not isinstance(name, str) or name not in _REGISTRY:
        one_of(field, name, _REGISTRY)  # raises, naming the registered laws
    return _load(name)


def _named(item: object, law: str) -> str:
    return f"as {item!r}" if item == law else f"in {item!r}"


def resolve_controllers(names: object, field: str = "controllers") -> tuple[str, ...]:
    """Law names from ``"all"``, one name, a comma-separated list or a sequence.

    Parameters
    ----------
    names : str or sequence of str
        ``"all"`` (every registered law), ``"both"`` (the paper's two laws),
        a name, ``"a,b"`` or a sequence of names and aliases. The aliases expand
        to their laws and each law may be named once: ``"both,all"``,
        ``"all,adaptive"``, ``"both,sliding"`` and ``"adaptive,adaptive"`` are
        all refused.
    field : str
        The argument or key named in error messages.

    Returns
    -------
    tuple of str

    Raises
    ------
    ParameterError
        For an empty list, an unknown or a repeated name.

    Examples
    --------
    >>> resolve_controllers("adaptive, sliding")
    ('adaptive', 'sliding')
    """
    if isinstance(names, str):
        items: Iterable = [n.strip() for n in names.split(",")]
    elif isinstance(names, Controller):
        items = [names.name]
    else:
        try:
            items = list(names)  # type: ignore[call-overload]
        except TypeError:
            raise ParameterError(field, f"expected controller names, got {names!r}") from None
    # One rule for every command and study: the aliases expand to their laws, and a law
    # named twice after the expansion (by name or through an alias) is refused.
    out: list[str] = []
    given: dict[str, str] = {}  # law -> the item that named it
    for n in items:
        if isinstance(n, Controller):
            n = get_controller(n, field).name
        if n == "all":
            laws = controller_names()
        elif n == "both":  # the paper's two laws (kept from the first releases)
            laws = ("adaptive", "sliding")
        else:
            laws = (get_controller(n, field).name,)
        for law in laws:
            if law in given:
                how = "" if given[law] == n == law else \
                    f": {_named(given[law], law)} and {_named(n, law)}"
                raise ParameterError(field, f"each controller once (after expanding 'all' "
                                     f"and 'both'), got {law!r} twice{how}")
            given[law] = n
            out.append(law)
    if not out:
        raise ParameterError(field, "give at least one of " + ", ".join(controller_names()))
    return tuple(out)


def load_plugin(path: str | Path) -> None:
    """Import a Python file that registers laws (``gyroctl --plugin FILE``).

    Parameters
    ----------
    path : path
        A ``.py`` file; importing it must call :func:`register_controller`.

    Raises
    ------
    ParameterError
        Naming ``plugin``, if the file cannot be read, fails on import or registers
        no law.
    """
    p = Path(path).resolve()
    if str(p) in _PLUGIN_FILES:
        return
    if not p.is_file():
        raise ParameterError("plugin", f"no such file: {p}")
    name = f"gyroctl_plugin_{re.sub(r'[^0-9a-zA-Z_]', '_', p.stem)}"
    spec = importlib.util.spec_from_file_location(name, p)
    if spec is None or spec.loader is None:
        raise ParameterError("plugin", f"cannot import {p} (not a Python file?)")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # so its classes pickle into worker processes
    before = set(_REGISTRY)
    try:
        spec.loader.exec_module(module)
    except (Exception, SystemExit) as exc:
        sys.modules.pop(name, None)
        raise ParameterError("plugin", f"{p} failed on import: "
                             f"{type(exc).__name__}: {exc}") from None
    if set(_REGISTRY) == before and not any(isinstance(v, type) and issubclass(v, Controller)
                                            and v.__module__ == name
                                            for v in vars(module).values()):
        raise ParameterError("plugin", f"{p} registers no identification law (call "
                             "gyroctl.register_controller in it)")
    _PLUGIN_FILES.append(str(p))


def plugin_files() -> tuple[str, ...]:
    """The plug-in files loaded so far (worker processes load them too).

    Returns
    -------
    tuple of str
    """
    return tuple(_PLUGIN_FILES)


def ensure_registered(plugins: Iterable[str], controllers: Iterable[Controller]) -> None:
    """Make a worker process know the laws of its parent.

    Parameters
    ----------
    plugins : iterable of str
        Plug-in files to load (:func:`plugin_files` of the parent).
    controllers : iterable of Controller
        Laws to register when no law of that name is known yet.
    """
    for f in plugins:
        load_plugin(f)
    for c in controllers:
        if c.name not in _REGISTRY:
            register_controller(c)

"""Scenarios: one TOML file with the sections of a complete study.

A scenario file may set any subset of keys; the rest come from a shipped preset. The
sections are ``[plant]`` (SI), ``[reference]``, ``[simulation]``, ``[rate]``,
``[sensing]``, ``[controller]``, ``[disturbance]``, ``[uncertainty]`` and one per
registered identification law, named after it (:mod:`gyroctl.controllers`). Each key
is declared once (:mod:`gyroctl.schema`): a core section's keys are the fields of its
settings class, a law's those of its settings or its ``section``; :func:`sections`
lists them all, with kind, unit, default, admissible range and doc, and the loader,
the configuration reference, ``gyroctl presets show`` and :func:`ranges` derive from
it.

A :class:`Scenario` holds its settings once, typed; its dict and TOML forms are
derived from them (:meth:`Scenario.to_dict`, :func:`scenario_to_toml`).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import json
import math
import types
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from . import _checks
from ._files import read_user_text
from .controllers.registry import controller_names, get_controller
from .disturbance import DisturbanceSettings
from .errors import ConfigError, HorizonError, ParameterError
from .plant import GyroParameters
from .rate import RateSettings, check_rate, check_resolved, rate_profile
from .reference import ReferenceModel
from .schema import Range, SectionKey, check_kind, is_number
from .schema import section_keys as section_keys_of
from .sensing import (
    MAX_SAMPLES,
    MAX_STREAM_SAMPLES,
    ControllerSettings,
    SensingSettings,
    check_pickoff,
    streams,
)
from .settings import CORE_SECTIONS, SimulationSettings
from .thermal import check_thermal, held_realisation
from .uncertainty import UncertaintySettings

__all__ = [
    "Scenario",
    "schema",
    "PRESETS",
    "load_scenario",
    "scenario_data",
    "scenario_from_dict",
    "scenario_to_toml",
    "preset_text",
    "shown_preset",
    "sections",
    "section_keys",
    "ranges",
    "preset_dict",
]

#: Shipped presets: name -> one-line description.
PRESETS = {
    "fei2012": "Fei & Yang (2012) as printed, w0 = 1000 rad/s, Q = I, K(0) = 0.95 K*",
    "benchmark": "the widely used second device (wx2 = 355.3, wy2 = 532.9, omega_z = 0.1) "
                 "with the fei2012 reference model and gains",
    "fei2012-identify": "fei2012 with pole-placed gains that identify the plant (nominal, "
                        "t = 100; docs/identification)",
    "benchmark-identify": "benchmark with pole-placed gains that identify the plant "
                          "(nominal, t = 100; docs/identification)",
}

_NUM, _INT, _BOOL, _STR, _ARRAY, _GAIN = "number", "integer", "boolean", "string", "array", "gain"

# The core sections (gyroctl.settings.CORE_SECTIONS, in order), each paired with the
# settings class that declares its keys (gyroctl.schema.key: kind, unit, default,
# admissible range and reason, doc); the laws' sections come from the registry
# (:func:`sections`).
_CORE_TYPES = dict(zip(CORE_SECTIONS, (
    GyroParameters, ReferenceModel, SimulationSettings, DisturbanceSettings,
    UncertaintySettings, RateSettings, SensingSettings, ControllerSettings), strict=True))
#: Sections a scenario may leave out: their defaults are the paper's case (a constant
#: rate, an exact measurement, a continuous-time controller).
_OPTIONAL = ("rate", "sensing", "controller")
# The order of the sections in a written scenario (the laws' sections come after
# reference, in registry order).
_HEAD, _TAIL = ("plant", "reference"), ("simulation", "rate", "sensing", "controller",
                                         "disturbance", "uncertainty")


@functools.cache
def _core_keys(section: str) -> types.MappingProxyType:
    # A core section's declaration never changes: read it once.
    return types.MappingProxyType(section_keys_of(_CORE_TYPES[section]))


def section_keys(section: str) -> dict[str, SectionKey]:
    """The declared keys of one section: a core section's or a registered law's.

    Parameters
    ----------
    section : str
        A section name (``"plant"``, ``"adaptive"``, ...).

    Returns
    -------
    dict of str to SectionKey
        Each key's kind, unit, default, admissible range and doc, in the order a
        written scenario lists them.

    Raises
    ------
    ParameterError
        For a section that is neither a core section nor a registered law.

    Examples
    --------
    >>> k = section_keys("plant")["m"]
    >>> k.kind, k.unit, k.range.text()
    ('number', 'kg', '1e-15 <= v <= 1000')
    """
    if section in _CORE_TYPES:
        return dict(_core_keys(section))
    return get_controller(section, "section").section_keys()


def sections() -> dict[str, dict[str, SectionKey]]:
    """Every section a scenario file may have, with its declared keys.

    The one schema that the loader checks, the configuration reference documents,
    ``gyroctl presets show`` completes and :func:`ranges` tabulates.

    Returns
    -------
    dict
        ``{section: {key: SectionKey}}``: the core sections and one per registered
        law, in the order a written scenario lists them.

    Examples
    --------
    >>> list(sections())[:3]
    ['plant', 'reference', 'adaptive']
    """
    order = (*_HEAD, *controller_names(), *_TAIL)
    return {s: section_keys(s) for s in order}


def schema() -> dict[str, dict[str, str]]:
    """Every section and key a scenario file may set, with its kind.

    Returns
    -------
    dict
        ``{section: {key: kind}}``: the core sections and one per registered law
        (:func:`sections`, kinds only).

    Examples
    --------
    >>> schema()["sliding"]["lambda"]
    'array'
    """
    return {s: {k: v.kind for k, v in keys.items()} for s, keys in sections().items()}


def ranges() -> dict[str, Range]:
    """The range table: the admissible range of every key that declares one.

    Returns
    -------
    dict
        ``{"section.key": Range}``, derived from the declarations (:func:`sections`).

    Examples
    --------
    >>> ranges()["plant.kxx"].text()
    '0 < v <= 1e+12'
    """
    return {f"{s}.{k}": v.range for s, keys in sections().items() for k, v in keys.items()
            if v.range is not None}


def _kinds(section: str) -> dict[str, str]:
    return {k: v.kind for k, v in section_keys(section).items()}


def _alternatives(section: str) -> tuple[str, ...]:
    if section in _CORE_TYPES:
        return ()
    return get_controller(section).alternatives if section in controller_names() else ()


@dataclass(frozen=True, init=False, eq=False)
class Scenario:
    """A complete, validated scenario, holding each setting once.

    Parameters
    ----------
    plant : GyroParameters
        The nominal plant (SI), the one the controllers know.
    reference : ReferenceModel
        The reference model (``[reference]``).
    simulation : SimulationSettings
        How to simulate (``[simulation]``).
    disturbance : DisturbanceSettings
        The held disturbance (``[disturbance]``).
    uncertainty : UncertaintySettings
        The drawn true plant (``[uncertainty]``).
    controllers : dict, optional
        Law name -> its settings (e.g. ``{"adaptive": AdaptiveSettings(...)}``); a
        registered law without an entry uses its settings' defaults.
    name : str
        Where it came from (preset and config file).
    rate : RateSettings, optional
        The angular rate over time (``[rate]``; default constant).
    sensing : SensingSettings, optional
        Noise on the measured state (``[sensing]``; default none).
    controller : ControllerSettings, optional
        Continuous or sampled controller (``[controller]``; default continuous).
    **sections
        A law's settings by its name (``adaptive=AdaptiveSettings(...)``), so that
        ``dataclasses.replace(s, adaptive=...)`` replaces that law's settings.

    Attributes
    ----------
    <law> : settings
        Each registered law's settings, by its name (``scenario.adaptive``).

    Raises
    ------
    ParameterError
        For a section of an unknown law or settings of the wrong type.
    """

    plant: GyroParameters
    reference: ReferenceModel
    simulation: SimulationSettings
    disturbance: DisturbanceSettings
    uncertainty: UncertaintySettings
    controllers: dict
    name: str
    rate: RateSettings
    sensing: SensingSettings
    controller: ControllerSettings

    def __init__(self, plant: GyroParameters, reference: ReferenceModel,
                 simulation: SimulationSettings, disturbance: DisturbanceSettings,
                 uncertainty: UncertaintySettings, controllers: dict | None = None,
                 name: str = "scenario", *, rate: RateSettings | None = None,
                 sensing: SensingSettings | None = None,
                 controller: ControllerSettings | None = None, **sections: Any) -> None:
        rate = RateSettings() if rate is None else rate
        sensing = SensingSettings() if sensing is None else sensing
        controller = ControllerSettings() if controller is None else controller
        for section, value in (("plant", plant), ("reference", reference),
                               ("simulation", simulation), ("disturbance", disturbance),
                               ("uncertainty", uncertainty), ("rate", rate),
                               ("sensing", sensing), ("controller", controller)):
            if not isinstance(value, _CORE_TYPES[section]):
                raise ParameterError(section, f"expected {_CORE_TYPES[section].__name__}, "
                                     f"got {type(value).__name__}")
            object.__setattr__(self, section, value)
        merged = dict(controllers or {})
        merged.update(sections)
        for law, settings in merged.items():
            expected = get_controller(law, "scenario section").Settings
            if not isinstance(settings, expected):
                raise ParameterError(law, f"expected {expected.__name__}, got "
                                     f"{type(settings).__name__}")
        # Only the laws the scenario sets: a law it does not set runs with its defaults
        # (settings()), and equals them (__eq__), so that a scenario does not depend on
        # which plug-ins were registered when it was built.
        object.__setattr__(self, "controllers", types.MappingProxyType(merged))
        if not isinstance(name, str):
            raise ParameterError("name", f"expected a string, got {type(name).__name__}")
        object.__setattr__(self, "name", name)

    def __getattr__(self, attr: str) -> Any:
        # A law's settings by its name; dunders and the fields themselves never get here
        # once the instance is built (unpickling looks up __setstate__ before that).
        if attr.startswith("__") or "controllers" not in self.__dict__:
            raise AttributeError(attr)
        if attr in self.__dict__["controllers"] or attr in controller_names():
            return self.settings(attr)
        raise AttributeError(f"{type(self).__name__!r} has no attribute {attr!r}")

    def settings(self, law: str) -> Any:
        """The settings of the law called ``law`` (its defaults when the scenario has none).

        Parameters
        ----------
        law : str
            A registered law's name.

        Returns
        -------
        settings
            An instance of that law's ``Settings``.

        Raises
        ------
        ParameterError
            For an unknown law, or a law whose settings have no defaults and that the
            scenario does not set.
        """
        if law in self.controllers:
            return self.controllers[law]
        controller = get_controller(law)
        try:
            return controller.Settings()
        except (TypeError, ParameterError) as exc:
            raise ParameterError(law, f"the scenario has no [{law}] section and its "
                                 f"settings have no defaults ({exc})") from None

    def to_dict(self) -> dict:
        """The scenario as ``{section: {key: value}}``, derived from its settings.

        Every core section and one per law the scenario sets; loading it
        (:func:`scenario_from_dict`) gives an equal scenario.

        Returns
        -------
        dict

        Examples
        --------
        >>> load_scenario("fei2012").to_dict()["adaptive"]["M"]
        20.0
        """
        out = {s: _section_dict(getattr(self, s), _kinds(s)) for s in _HEAD}
        laws = [c for c in controller_names() if c in self.controllers]
        laws += [c for c in self.controllers if c not in laws]
        for law in laws:
            keys = get_controller(law).section_keys()
            out[law] = _section_dict(self.controllers[law], {k: v.kind for k, v in keys.items()},
                                     {k: v.attribute for k, v in keys.items() if v.attribute})
        out.update({s: _section_dict(getattr(self, s), _kinds(s)) for s in _TAIL})
        return out

    def with_overrides(self, overrides: dict) -> Scenario:
        """A new scenario: this one with ``overrides`` (``{section: {key: value}}``) merged.

        Parameters
        ----------
        overrides : dict
            ``{section: {key: value}}``, any subset of the keys; each value replaces
            this scenario's (nothing is merged inside a value).

        Returns
        -------
        Scenario
            A new scenario with the same name; this one is unchanged.

        Raises
        ------
        ConfigError, ParameterError
            For unknown sections or keys, wrong kinds of value or out-of-range values;
            the message names the key.

        Examples
        --------
        >>> s = load_scenario("fei2012").with_overrides({"simulation": {"t_final": 1.0}})
        >>> s.simulation.t_final
        1.0
        """
        _check_types(overrides, "overrides")
        return scenario_from_dict(_merge(self.to_dict(), overrides), name=self.name)

    def __eq__(self, other: object) -> bool:
        # A law a scenario does not set runs with its defaults: equal to setting them.
        if not isinstance(other, Scenario):
            return False
        a, b = (dataclasses.replace(s, controllers=_with_defaults(dict(s.controllers)))
                for s in (self, other))
        return _canonical(a.to_dict()) == _canonical(b.to_dict())

    __hash__ = None  # type: ignore[assignment]

    def __reduce__(self):
        # The read-only mapping of the laws' settings does not pickle; its dict does.
        return (_rebuild_scenario, (self.plant, self.reference, self.simulation,
                                    self.disturbance, self.uncertainty,
                                    dict(self.controllers), self.name, self.rate,
                                    self.sensing, self.controller))


def _rebuild_scenario(plant, reference, simulation, disturbance, uncertainty, controllers,
                      name, rate=None, sensing=None, controller=None):
    return Scenario(plant, reference, simulation, disturbance, uncertainty, controllers,
                    name, rate=rate, sensing=sensing, controller=controller)


def _with_defaults(controllers: dict) -> dict:
    """``controllers`` and, for every other registered law, its default settings."""
    out = dict(controllers)
    for law in controller_names():
        if law not in out:
            try:
                out[law] = get_controller(law).Settings()
            except (TypeError, ParameterError):
                continue  # a law whose settings have no defaults: nothing to fill in
    return out


def _toml_ready(value: Any, kind: str) -> Any:
    """A settings value as the TOML value that builds it again."""
    if value is None:
        return None
    if kind == _GAIN:
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 2 and arr.shape[0] == arr.shape[1]:
            d = np.diag(arr)
            if np.array_equal(arr, np.diag(d)):  # diagonal: its entries, or one number
                return float(d[0]) if np.all(d == d[0]) else d.tolist()
        return arr.tolist()
    if kind == _ARRAY:
        if isinstance(value, tuple) and value and all(isinstance(v, complex) for v in value):
            return [v.real if v.imag == 0.0 else [v.real, v.imag] for v in value]
        return np.asarray(value, dtype=float).tolist()
    if kind == _NUM:
        return float(value)
    if kind == _INT:
        return int(value)
    return value


def _section_dict(settings: Any, kinds: dict[str, str],
                  attributes: dict[str, str] | None = None) -> dict:
    out = {}
    for key, kind in kinds.items():
        attr = (attributes or {}).get(key, key)
        if not hasattr(settings, attr):
            continue
        value = _toml_ready(getattr(settings, attr), kind)
        if value is not None:
            out[key] = value
    return out


def _canonical(d: dict) -> str:
    # 5 and 5.0 are the same value of a numeric key; integer keys (seeds) stay exact.
    def num(v: Any) -> Any:
        return [num(x) for x in v] if isinstance(v, list) else float(v) if is_number(v) else v

    kinds = schema()
    norm = {sec: {k: v if kinds.get(sec, {}).get(k) == _INT else num(v)
                  for k, v in table.items()} if isinstance(table, dict) else table
            for sec, table in d.items()}
    return json.dumps(norm, sort_keys=True, default=float)


def _check_types(data: dict, origin: str) -> None:
    """Unknown sections/keys and wrong kinds of value are errors naming the key."""
    if not isinstance(data, dict):
        raise ConfigError(origin, "a scenario must be a TOML table")
    declared = sections()
    for section, table in data.items():
        keys = _known_section(declared, section, table, origin)
        for key, value in table.items():
            if key not in keys:
                raise ConfigError(f"{section}.{key}", f"unknown key in {origin}; known keys "
                                  f"of [{section}]: " + ", ".join(keys))
            check_kind(f"{section}.{key}", keys[key].kind, value)
        a, b = _alternatives(section) or (None, None)
        if a in table and b in table:
            raise ConfigError(f"{section}.{a}", f"give either {a} or {b}, not both "
                              f"(in {origin})")


def _known_section(declared: dict, section: str, table: Any, origin: str) -> dict:
    """The declared keys of ``section``, or the error for an unknown section or a value
    that is not a table."""
    if section not in declared:
        raise ConfigError(section, f"unknown section in {origin}; known sections: "
                          + ", ".join(f"[{s}]" for s in declared)
                          + " (a plug-in law's section needs the law registered first, "
                          "e.g. with --plugin)")
    if not isinstance(table, dict):
        raise ConfigError(section, f"expected a [{section}] table, got {table!r}")
    return declared[section]


def _merge(base: dict, override: dict) -> dict:
    merged = copy.deepcopy(base)
    for section, table in override.items():
        target = merged.setdefault(section, {})
        if section == "rate" and isinstance(table, dict) and "profile" in table:
            target.clear()  # a profile's keys belong to it: a new profile starts afresh
        for alternative in _alternatives(section):
            if any(k in table for k in _alternatives(section)):
                target.pop(alternative, None)
        target.update(copy.deepcopy(table))
    return merged


#: The most dotted parts a TOML key or table header may have. A scenario's keys have
#: two (``[section] key``); tomllib's time grows with the square of the parts (a header
#: of 100,000 parts took 52 s), so a longer one is refused before parsing.
MAX_KEY_PARTS = 64


def _read_toml(text: str, origin: str) -> dict:
    for number, line in enumerate(text.splitlines(), 1):
        stripped = line.lstrip()
        key = stripped.split("]", 1)[0] if stripped.startswith("[") else (
            stripped.split("=", 1)[0] if "=" in stripped else "")
        if key.count(".") >= MAX_KEY_PARTS:
            raise ConfigError(origin, f"not usable TOML: line {number} has a key or table "
                              f"header of more than {MAX_KEY_PARTS} dotted parts (a "
                              "scenario's keys are '[section]' and 'key')")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(origin, f"not valid TOML: {exc}") from None
    except ValueError as exc:  # an integer of more than 4300 digits
        raise ConfigError(origin, f"not usable TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(origin, "not usable TOML: arrays or tables nested too deeply"
                          ) from None


def preset_text(name: str) -> str:
    """The TOML text of a shipped preset.

    Parameters
    ----------
    name : str
        Name of the preset (a key of :data:`PRESETS`).

    Returns
    -------
    str
        The preset file's contents.

    Raises
    ------
    ConfigError
        If there is no preset of that name.
    """
    if not isinstance(name, str) or name not in PRESETS:
        raise ConfigError("preset", f"unknown preset {_checks.show(name)}; available: "
                          f"{', '.join(PRESETS)}")
    return resources.files("gyroctl.presets").joinpath(f"{name}.toml").read_text("utf-8")


def preset_dict(name: str) -> dict:
    """The parsed data of a shipped preset.

    Parameters
    ----------
    name : str
        Name of the preset (a key of :data:`PRESETS`).

    Returns
    -------
    dict
        ``{section: {key: value}}`` as read from the preset's TOML (not validated).

    Raises
    ------
    ConfigError
        If there is no preset of that name.

    Examples
    --------
    >>> preset_dict("fei2012")["simulation"]["method"]
    'LSODA'
    """
    return _read_toml(preset_text(name), f"preset {name}")


def shown_preset(name: str) -> str:
    """The TOML that ``gyroctl presets show NAME`` prints: the preset, completed.

    The preset's file as written, with every declared key (:func:`sections`) that it
    leaves out and the value the preset runs with: inside a section the file has,
    after the section's last key; a section it does not have (an optional core
    section, a registered law), as a table after the file. A key without a value (a
    ``[rate]`` key of another profile) is named in a comment. Loading the text gives
    the preset's scenario.

    Parameters
    ----------
    name : str
        Name of the preset (a key of :data:`PRESETS`).

    Returns
    -------
    str

    Raises
    ------
    ConfigError
        If there is no preset of that name.

    Examples
    --------
    >>> text = shown_preset("fei2012")
    >>> "max_evaluations = 5000000" in text and "[composite]" in text
    True
    """
    data = preset_dict(name)
    scenario = load_scenario(name)
    runs = dataclasses.replace(scenario, controllers=_with_defaults(
        dict(scenario.controllers))).to_dict()
    declared = sections()
    lines = preset_text(name).splitlines()
    for section, end in reversed(_section_ends(lines)):  # bottom-up: the indices hold
        missing = _unset_lines(section, declared.get(section, {}), data[section],
                               runs.get(section, {}))
        if missing:
            lines[end:end] = ["# not in the preset file: the defaults it runs with", *missing]
    for section, keys in declared.items():
        if section not in data and section in runs:
            lines += ["", f"# [{section}] is not set by this preset; it runs with these "
                      "defaults:", f"[{section}]", *_unset_lines(section, keys, {},
                                                                   runs[section])]
    return "\n".join(lines) + "\n"


def _section_ends(lines: list[str]) -> list[tuple[str, int]]:
    """``(section, index after its last line that is not a comment)`` of a TOML text."""
    out: list[tuple[str, int]] = []
    for i, line in enumerate(lines):
        text = line.split("#", 1)[0].strip()
        if text.startswith("[") and not text.startswith("[["):
            out.append((text.strip("[] "), i + 1))
        elif text and out:
            out[-1] = (out[-1][0], i + 1)
    return out


def _unset_lines(section: str, keys: dict[str, SectionKey], given: dict, runs: dict
                 ) -> list[str]:
    """``key = value  # unit`` for each declared key not in ``given``, with the value
    it runs with (``runs``); a comment naming the keys without one."""
    alternatives = _alternatives(section)
    lines, unset = [], []
    for key, declared in keys.items():
        if key in given:
            continue
        if key in runs:
            unit = f"  # {declared.unit}" if declared.unit else ""
            lines.append(f"{key} = {_toml_value(runs[key])}{unit}")
        elif not (key in alternatives and any(a in given or a in runs for a in alternatives)):
            unset.append(key)
    if unset:
        lines.append(f"# not set: {', '.join(unset)}")
    return lines


def _build(section: str, factory, data: dict, rename: dict[str, str] | None = None):
    kwargs = {(rename or {}).get(k, k): v for k, v in data.get(section, {}).items()}
    try:
        return factory(**kwargs)
    except TypeError as exc:  # a required key is missing
        raise ConfigError(section, f"incomplete section: {exc}") from None


def range_for(key: str) -> Range | None:
    """The admissible range of config key ``"section.key"``, as its section declares it
    (:func:`section_keys`: a core section's settings class, or a law's).

    Parameters
    ----------
    key : str
        The key, ``"section.key"``.

    Returns
    -------
    Range or None

    Examples
    --------
    >>> range_for("plant.m").low, range_for("adaptive.M") is not None
    (1e-15, True)
    """
    section, _, name = key.partition(".")
    if section not in _CORE_TYPES and section not in controller_names():
        return None
    entry = section_keys(section).get(name)
    return None if entry is None else entry.range


def scenario_from_dict(data: dict, *, name: str = "scenario") -> Scenario:
    """Validate merged scenario data (every section present) and build a :class:`Scenario`.

    Parameters
    ----------
    data : dict
        ``{section: {key: value}}`` with every section (e.g. a preset's data merged
        with overrides); it is copied, not kept.
    name : str
        Name of the scenario (shown in reports and written by :func:`scenario_to_toml`).

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError, ParameterError
        Naming the offending key.
    """
    _check_types(data, name)
    for section in _CORE_TYPES:
        if section not in data and section not in _OPTIONAL:
            raise ConfigError(section, f"missing section [{section}]")
    core = {s: _build(s, _CORE_TYPES[s], data) for s in _CORE_TYPES}
    laws = {s: get_controller(s).settings_from_section(table)
            for s, table in data.items() if s not in _CORE_TYPES}
    scenario = Scenario(**core, controllers=laws, name=name)
    for section, table in data.items():  # the admissible ranges, with their reasons
        for key, value in table.items():
            _checks.check_range(f"{section}.{key}", value, range_for(f"{section}.{key}"))
    _check_combinations(scenario)
    return scenario


def _check_combinations(s: Scenario) -> None:
    """Ranges that involve two keys, each error naming a key the user wrote."""
    nd = s.plant.nondimensional()  # the scaled model must be usable; errors name SI keys
    for derived, key, formula in (("wx2", "kxx", "kxx / (m w0^2)"),
                                  ("wy2", "kyy", "kyy / (m w0^2)"),
                                  ("wxy", "kxy", "|kxy| / (m w0^2)"),
                                  ("omega_z", "omega_z", "|omega_z| / w0"),
                                  ("dxx", "dxx", "dxx / (m w0)"), ("dyy", "dyy", "dyy / (m w0)"),
                                  ("dxy", "dxy", "|dxy| / (m w0)")):
        value = abs(getattr(nd, derived))
        limit = _checks.MAX_SCALED_PLANT if derived[0] != "d" else _checks.MAX_SCALED_DAMPING
        if value > limit:
            raise ParameterError(
                f"plant.{key}", f"the scaled {formula} = {value:.4g} is beyond {limit:g}: "
                "the matching gain K* then cancels terms so large that round-off dominates "
                "and the run does not end in reasonable time; choose w0 nearer the natural "
                "frequency sqrt(kxx / m)")
    sim = s.simulation
    ref = s.reference
    for key, amplitude, frequency in (("x_amplitude", ref.x_amplitude, ref.x_frequency),
                                      ("y_amplitude", ref.y_amplitude, ref.y_frequency)):
        peak = amplitude * max(1.0, frequency)  # of the position and of the velocity
        if peak >= 0.5 * sim.divergence_bound:
            raise ParameterError(f"reference.{key}", f"the reference reaches {peak:g} "
                                 f"(amplitude times frequency), not below half of "
                                 f"divergence_bound = {sim.divergence_bound:g}: a loop that "
                                 "tracks it would be judged diverged; raise the bound or "
                                 "lower the amplitude")
    if float(np.max(np.abs(sim.x0))) >= sim.divergence_bound:
        raise ParameterError("simulation.x0", f"|x0| = {np.max(np.abs(sim.x0)):g} is not below "
                             f"divergence_bound = {sim.divergence_bound:g}: the run would "
                             "have diverged before it starts")
    if s.rate.varies:
        check_rate(rate_profile(s.rate, s.plant.omega_z, s.plant.w0), s.rate, nd.wx2, nd.wy2,
                   sim.t_final)
    check_resolved(s.rate, rate_profile(s.rate, s.plant.omega_z, s.plant.w0),
                   sim.t_final / (sim.n_points - 1), s.controller.sample_time)
    limit, why = MAX_SAMPLES, "solver segments"
    if streams(s):  # one compiled loop over chunks (gyroctl.sampled): bounded memory
        limit, why = MAX_STREAM_SAMPLES, "samples of the streamed compiled loop"
    if s.sensing.active and sim.t_final / s.sensing.sample_time > limit:
        raise HorizonError("sensing.sample_time", f"t_final / sample_time = "
                             f"{sim.t_final / s.sensing.sample_time:.3g} noise samples, more "
                             f"than {limit:g} {why}; use a longer sample time")
    if s.controller.sampled and sim.t_final / s.controller.sample_time > limit:
        raise HorizonError("controller.sample_time", f"t_final / sample_time = "
                             f"{sim.t_final / s.controller.sample_time:.3g} samples, more "
                             f"than {limit:g} {why}; use a longer sample time")
    check_pickoff(s.sensing, s.controller)
    check_thermal(s)
    held = s.disturbance.active or held_realisation(s)  # thermal force held too
    if held and sim.t_final / s.disturbance.hold > 1e6:
        raise HorizonError("disturbance.hold", f"t_final / hold = "
                             f"{sim.t_final / s.disturbance.hold:.3g} hold intervals, more "
                             "than 1e6 solver segments; use a longer hold")


#: Largest config file read, in bytes (1 MiB; a complete scenario is about 3 KiB). Only
#: a regular file is read: never a device, a FIFO or a directory.
MAX_CONFIG_BYTES = 2**20


def load_scenario(preset: str = "fei2012", config: str | Path | None = None, *,
                  overrides: dict | None = None) -> Scenario:
    """The scenario of ``preset`` with the overrides of the TOML file ``config``.

    Parameters
    ----------
    preset : str
        Name of a shipped preset (see :data:`PRESETS`).
    config : path, optional
        A TOML file setting any subset of keys: a regular file of at most
        ``MAX_CONFIG_BYTES`` (1 MiB).
    overrides : dict, optional
        ``{section: {key: value}}`` merged over the file's keys before any check, so
        that every limit is judged on the settings that run (the command line's
        ``--t-final``); as :meth:`Scenario.with_overrides`.

    Raises
    ------
    ConfigError, ParameterError
        For an unknown preset, an unreadable or malformed file, unknown keys, wrong
        types or shapes and out-of-range values; the message names the key.

    Examples
    --------
    >>> s = load_scenario("benchmark")
    >>> s.plant.nondimensional().omega_z
    0.1
    """
    data, name = scenario_data(preset, config)
    if overrides is not None:
        _check_types(overrides, "overrides")
        data = _merge(data, overrides)
    return scenario_from_dict(data, name=name)


def scenario_data(preset: str = "fei2012", config: str | Path | None = None
                  ) -> tuple[dict, str]:
    """The keys of ``preset`` merged with those of the TOML file ``config``, type-checked
    but not yet judged (no range or combination check), and the scenario's name.

    What :func:`load_scenario` builds its scenario from: a study that runs on another
    horizon than the file's reads it here, so that its limits are judged on the
    horizon it runs (``gyroctl allan``).

    Parameters
    ----------
    preset : str
        Name of a shipped preset (see :data:`PRESETS`).
    config : path, optional
        A TOML file setting any subset of keys (as :func:`load_scenario`).

    Returns
    -------
    (dict, str)
        ``{section: {key: value}}`` and the scenario's name.

    Examples
    --------
    >>> data, name = scenario_data("benchmark")
    >>> data["simulation"]["t_final"], name
    (20.0, 'benchmark')
    """
    data = preset_dict(preset)
    name = preset
    if config is not None:
        if not isinstance(config, (str, Path)) and not hasattr(config, "__fspath__"):
            raise ConfigError("config", f"expected a path, got {type(config).__name__} "
                              f"{_checks.show(config)}")
        path = Path(config)
        text = read_user_text("config", path, MAX_CONFIG_BYTES, ConfigError)
        user = _read_toml(text, str(path))
        _check_types(user, str(path))
        _resolve_rate_file(user, path)
        data = _merge(data, user)
        name = f"{preset} + {path.name}"
    return data, name


def _resolve_rate_file(user: dict, config: Path) -> None:
    """A relative ``[rate] file`` is relative to the configuration file naming it."""
    rate = user.get("rate")
    if isinstance(rate, dict) and isinstance(rate.get("file"), str) and rate["file"]:
        file = Path(rate["file"])
        if not file.is_absolute():
            rate["file"] = str(config.parent / file)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if math.isnan(v):
            return "nan"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def scenario_to_toml(scenario: Scenario) -> str:
    """The scenario as a complete TOML document; loading it gives an equal scenario.

    Parameters
    ----------
    scenario : Scenario
        Every section and key (:meth:`Scenario.to_dict`) is written, preceded by a
        comment with its name.

    Returns
    -------
    str
        The TOML text.

    Examples
    --------
    >>> s = load_scenario("fei2012")
    >>> scenario_from_dict(tomllib.loads(scenario_to_toml(s))) == s
    True
    """
    _checks.instance("scenario", scenario, Scenario)
    # The name may come from a file name: a newline in it must not end the comment.
    name = "".join(c if c.isprintable() else repr(c)[1:-1] for c in scenario.name)
    lines = [f"# gyroctl scenario: {name}"]
    for section, table in scenario.to_dict().items():
        lines.append(f"\n[{section}]")
        for key, value in table.items():
            lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"

"""Scenarios: one TOML file with the sections of a complete study.

A scenario file may set any subset of keys; the rest come from a shipped preset.
Sections and keys (SI in ``[plant]``, non-dimensional elsewhere):

``[plant]`` m dxx dyy dxy kxx kyy kxy omega_z w0 q0;
``[reference]`` x_amplitude x_frequency y_amplitude y_frequency;
``[adaptive]`` Kf | poles, Q, M, sigma;
``[sliding]`` Ke | poles, lambda, rho, epsilon, M, eta, sigma;
``[simulation]`` t_final x0 k0_scale method rtol atol max_step n_points divergence_bound
engine max_evaluations;
``[disturbance]`` matched_std unmatched_std hold seed;
``[uncertainty]`` enabled fraction seed.
"""

from __future__ import annotations

import copy
import json
import math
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
from .design import AdaptiveSettings, SlidingSettings
from .disturbance import DisturbanceSettings
from .errors import ConfigError, ParameterError
from .plant import GyroParameters
from .reference import ReferenceModel
from .settings import SimulationSettings
from .uncertainty import UncertaintySettings

__all__ = [
    "Scenario",
    "PRESETS",
    "load_scenario",
    "scenario_from_dict",
    "scenario_to_toml",
    "preset_text",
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

# section -> key -> expected kind; "array" and "gain" leaves must be numbers
# (a gain may also be a single number).
_SCHEMA: dict[str, dict[str, str]] = {
    "plant": dict.fromkeys(("m", "dxx", "dyy", "dxy", "kxx", "kyy", "kxy", "omega_z",
                            "w0", "q0"), _NUM),
    "reference": dict.fromkeys(("x_amplitude", "x_frequency", "y_amplitude", "y_frequency"),
                               _NUM),
    "adaptive": {"Kf": _ARRAY, "poles": _ARRAY, "Q": _GAIN, "M": _GAIN, "sigma": _NUM},
    "sliding": {"Ke": _ARRAY, "poles": _ARRAY, "lambda": _ARRAY, "rho": _GAIN,
                "epsilon": _NUM, "M": _GAIN, "eta": _NUM, "sigma": _NUM},
    "simulation": {"t_final": _NUM, "x0": _ARRAY, "k0_scale": _NUM, "method": _STR,
                   "rtol": _NUM, "atol": _NUM, "max_step": _NUM, "n_points": _INT,
                   "divergence_bound": _NUM, "engine": _STR, "max_evaluations": _INT},
    "disturbance": {"matched_std": _NUM, "unmatched_std": _NUM, "hold": _NUM, "seed": _INT},
    "uncertainty": {"enabled": _BOOL, "fraction": _NUM, "seed": _INT},
}
# Keys that replace each other when a config overrides a preset.
_ALTERNATIVES = {"adaptive": ("Kf", "poles"), "sliding": ("Ke", "poles")}


@dataclass(frozen=True)
class Scenario:
    """A complete, validated scenario.

    Attributes
    ----------
    plant : GyroParameters
        The nominal plant (SI), the one the controllers know.
    reference : ReferenceModel
    adaptive : AdaptiveSettings
    sliding : SlidingSettings
    simulation : SimulationSettings
    disturbance : DisturbanceSettings
    uncertainty : UncertaintySettings
    source : dict
        The merged TOML data it was built from (for :func:`scenario_to_toml`).
    name : str
        Where it came from (preset and config file).
    """

    plant: GyroParameters
    reference: ReferenceModel
    adaptive: AdaptiveSettings
    sliding: SlidingSettings
    simulation: SimulationSettings
    disturbance: DisturbanceSettings
    uncertainty: UncertaintySettings
    source: dict
    name: str = "scenario"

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
        return scenario_from_dict(_merge(self.source, overrides), name=self.name)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scenario) and _canonical(self.source) == _canonical(other.source)

    __hash__ = None  # type: ignore[assignment]


def _canonical(d: dict) -> str:
    # 5 and 5.0 are the same value of a numeric key; integer keys (seeds) stay exact.
    def num(v: Any) -> Any:
        return [num(x) for x in v] if isinstance(v, list) else float(v) if _is_number(v) else v

    norm = {sec: {k: v if _SCHEMA.get(sec, {}).get(k) == _INT else num(v)
                  for k, v in table.items()} if isinstance(table, dict) else table
            for sec, table in d.items()}
    return json.dumps(norm, sort_keys=True, default=float)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_leaves(key: str, value: Any) -> None:
    try:
        for name, leaf in _checks.leaves(key, value):  # iterative: no RecursionError
            if not _is_number(leaf):
                raise ConfigError(name, f"expected numbers in the array, got "
                                  f"{_checks.show(leaf)}")
    except ParameterError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(exc.field, str(exc).split(": ", 1)[1]) from None


def _check_types(data: dict, origin: str) -> None:
    """Unknown sections/keys and wrong kinds of value are errors naming the key."""
    if not isinstance(data, dict):
        raise ConfigError(origin, "a scenario must be a TOML table")
    for section, table in data.items():
        if section not in _SCHEMA:
            raise ConfigError(section, f"unknown section in {origin}; known sections: "
                              + ", ".join(f"[{s}]" for s in _SCHEMA))
        if not isinstance(table, dict):
            raise ConfigError(section, f"expected a [{section}] table, got {table!r}")
        for key, value in table.items():
            name = f"{section}.{key}"
            kind = _SCHEMA[section].get(key)
            if kind is None:
                raise ConfigError(name, f"unknown key in {origin}; known keys of [{section}]: "
                                  + ", ".join(_SCHEMA[section]))
            shown = _checks.show(value)
            if kind == _NUM and not _is_number(value):
                raise ConfigError(name, f"expected a number, got {shown}")
            if kind == _INT and (isinstance(value, bool) or not isinstance(value, int)):
                raise ConfigError(name, f"expected an integer, got {shown}")
            if kind == _BOOL and not isinstance(value, bool):
                raise ConfigError(name, f"expected true or false, got {shown}")
            if kind == _STR and not isinstance(value, str):
                raise ConfigError(name, f"expected a string, got {shown}")
            if kind == _ARRAY:
                if not isinstance(value, list):
                    raise ConfigError(name, f"expected an array, got {shown}")
                _check_leaves(name, value)
            if kind == _GAIN:
                _check_leaves(name, value)
        a, b = _ALTERNATIVES.get(section, (None, None))
        if a in table and b in table:
            raise ConfigError(f"{section}.{a}", f"give either {a} or {b}, not both "
                              f"(in {origin})")


def _merge(base: dict, override: dict) -> dict:
    merged = copy.deepcopy(base)
    for section, table in override.items():
        target = merged.setdefault(section, {})
        for alternative in _ALTERNATIVES.get(section, ()):
            if any(k in table for k in _ALTERNATIVES[section]):
                target.pop(alternative, None)
        target.update(copy.deepcopy(table))
    return merged


def _read_toml(text: str, origin: str) -> dict:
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


def _build(section: str, factory, data: dict, rename: dict[str, str] | None = None):
    kwargs = {(rename or {}).get(k, k): v for k, v in data.get(section, {}).items()}
    try:
        return factory(**kwargs)
    except TypeError as exc:  # a required key is missing
        raise ConfigError(section, f"incomplete section: {exc}") from None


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
    for section in _SCHEMA:
        if section not in data:
            raise ConfigError(section, f"missing section [{section}]")
    scenario = Scenario(
        plant=_build("plant", GyroParameters, data),
        reference=_build("reference", ReferenceModel, data),
        adaptive=_build("adaptive", AdaptiveSettings, data),
        sliding=_build("sliding", SlidingSettings, data, {"lambda": "lambda_"}),
        simulation=_build("simulation", SimulationSettings, data),
        disturbance=_build("disturbance", DisturbanceSettings, data),
        uncertainty=_build("uncertainty", UncertaintySettings, data),
        source=copy.deepcopy(data),
        name=name,
    )
    for section, table in data.items():  # the admissible ranges, with their reasons
        for key, value in table.items():
            _checks.check_range(f"{section}.{key}", value)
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
    eps, rho = s.sliding.epsilon, float(np.max(np.abs(s.sliding.rho)))
    if 0.0 < eps < 1e-9 * rho:
        raise ParameterError("sliding.epsilon", f"{eps:g} is below 1e-9 rho = {1e-9 * rho:g}: "
                             "a boundary layer that thin cannot be resolved by the solver "
                             "(the law is then discontinuous in effect); widen it")
    if s.disturbance.active and sim.t_final / s.disturbance.hold > 1e6:
        raise ParameterError("disturbance.hold", f"t_final / hold = "
                             f"{sim.t_final / s.disturbance.hold:.3g} hold intervals, more "
                             "than 1e6 solver segments; use a longer hold")


def load_scenario(preset: str = "fei2012", config: str | Path | None = None) -> Scenario:
    """The scenario of ``preset`` with the overrides of the TOML file ``config``.

    Parameters
    ----------
    preset : str
        Name of a shipped preset (see :data:`PRESETS`).
    config : path, optional
        A TOML file setting any subset of keys.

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
    data = preset_dict(preset)
    name = preset
    if config is not None:
        if not isinstance(config, (str, Path)) and not hasattr(config, "__fspath__"):
            raise ConfigError("config", f"expected a path, got {type(config).__name__} "
                              f"{_checks.show(config)}")
        path = Path(config)
        try:
            text = path.read_text("utf-8-sig")
        except OSError as exc:
            raise ConfigError("--config", f"cannot read {path}: {exc.strerror}") from None
        except UnicodeDecodeError:
            raise ConfigError("--config", f"{path} is not UTF-8 text") from None
        except ValueError as exc:  # an embedded NUL character in the name
            raise ConfigError("--config", f"cannot read {path!r}: {exc}") from None
        user = _read_toml(text, str(path))
        _check_types(user, str(path))
        data = _merge(data, user)
        name = f"{preset} + {path.name}"
    return scenario_from_dict(data, name=name)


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
        Its source data (every section and key) is written, preceded by a comment
        with its name.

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
    for section in _SCHEMA:
        lines.append(f"\n[{section}]")
        for key, value in scenario.source[section].items():
            lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"

"""The one schema (issue 20 §2): each key declared once, everything else derived from it.

The core sections' settings classes declare their keys with :func:`gyroctl.schema.key`;
validation, the configuration reference, ``gyroctl presets show`` and the range table
(:func:`gyroctl.config.ranges`) read that declaration and nothing else.
"""

from __future__ import annotations

import dataclasses
import importlib
import sys
from pathlib import Path

import numpy as np
import pytest

import gyroctl
from gyroctl import config, schema
from gyroctl.config import (
    PRESETS,
    load_scenario,
    range_for,
    ranges,
    section_keys,
    sections,
    shown_preset,
    tomllib,
)
from gyroctl.errors import ConfigError, ParameterError
from gyroctl.schema import NO_DEFAULT, Range, SectionKey, key

DOCS_EXT = Path(__file__).resolve().parent.parent / "docs" / "_ext"

# The kinds of the core sections as the loader knew them before the schema (issue 20):
# the declarations must give the same ones, in the same order (it is the order of a
# written scenario, and so of every <law>_scenario.toml).
_N, _I, _B, _S, _A = "number", "integer", "boolean", "string", "array"
CORE_KINDS = {
    "plant": dict.fromkeys(("m", "dxx", "dyy", "dxy", "kxx", "kyy", "kxy", "omega_z", "w0",
                            "q0"), _N),
    "reference": dict.fromkeys(("x_amplitude", "x_frequency", "y_amplitude", "y_frequency"),
                               _N),
    "simulation": {"t_final": _N, "x0": _A, "k0_scale": _N, "method": _S, "rtol": _N,
                   "atol": _N, "max_step": _N, "n_points": _I, "divergence_bound": _N,
                   "engine": _S, "max_evaluations": _I},
    "rate": {"profile": _S, "step_to": _N, "step_time": _N, "slope": _N, "start": _N,
             "end": _N, "amplitude": _N, "frequency": _N, "file": _S},
    "sensing": {"position_noise": _N, "velocity_noise": _N, "sample_time": _N, "seed": _I,
                "position_density": _N, "velocity_density": _N, "flicker_corner": _N,
                "adc_bits": _I, "adc_full_scale": _N},
    "controller": {"sample_time": _N},
    "disturbance": {"matched_std": _N, "unmatched_std": _N, "hold": _N, "seed": _I,
                    "kind": _S, "psd": _N, "temperature": _N},
    "uncertainty": {"enabled": _B, "fraction": _N, "seed": _I},
}


@pytest.fixture
def registered():
    names = []

    def register(law):
        names.append(law.name)
        return gyroctl.register_controller(law)

    yield register
    for n in names:
        gyroctl.unregister_controller(n)


@pytest.fixture(scope="module")
def reference_rows():
    sys.path.insert(0, str(DOCS_EXT))
    try:
        ext = importlib.import_module("gyroctl_config_schema")
    finally:
        sys.path.remove(str(DOCS_EXT))
    return ext, *ext.config_reference()


def test_core_sections_keep_their_keys_and_kinds_in_order():
    declared = {s: {k: v.kind for k, v in keys.items()} for s, keys in sections().items()
                if s in CORE_KINDS}
    assert declared == CORE_KINDS
    for s, keys in CORE_KINDS.items():
        assert list(section_keys(s)) == list(keys)


def test_every_core_key_is_one_field_of_its_settings_class():
    # The declaration is the field itself: its name, annotation, default and metadata.
    for section, cls in config._CORE_TYPES.items():
        fields = {f.name: f for f in dataclasses.fields(cls)}
        for name, declared in section_keys(section).items():
            f = fields[name]
            assert "gyroctl.key" in f.metadata
            if f.default is not dataclasses.MISSING:
                assert declared.default == f.default or (
                    declared.default is None and f.default is None)
            elif f.default_factory is dataclasses.MISSING:
                assert declared.default is NO_DEFAULT
        # A field without a declaration is not a key ([rate] table: read from file).
        assert set(section_keys(section)) == {n for n, f in fields.items()
                                              if "gyroctl.key" in f.metadata}
    assert "table" not in section_keys("rate")


def test_there_is_no_second_table_of_keys_or_ranges():
    from gyroctl import _checks

    assert not hasattr(_checks, "RANGES") and not hasattr(config, "_CORE_SCHEMA")


def test_the_range_table_is_the_declared_ranges():
    table = ranges()
    declared = {f"{s}.{k}": v.range for s, keys in sections().items()
                for k, v in keys.items() if v.range is not None}
    assert table.keys() == declared.keys()
    for name, rng in table.items():
        assert rng is declared[name] is range_for(name)  # the same object, not a copy
        assert rng.reason
    # Every numeric key declares one (the loader checks it, the reference shows it).
    for s, keys in sections().items():
        for k, v in keys.items():
            if v.kind in ("number", "integer", "array", "gain"):
                assert f"{s}.{k}" in table


def test_every_declared_key_is_in_the_configuration_reference(reference_rows):
    ext, rows, problems = reference_rows
    assert not problems
    assert {s: [r.key for r in rs] for s, rs in rows.items()} == {
        s: list(keys) for s, keys in sections().items()}
    for section, rs in rows.items():
        for row in rs:
            declared = section_keys(section)[row.key]
            assert row.kind == declared.kind and row.unit == declared.unit
            assert row.description == declared.doc.splitlines() and row.description
            rng = declared.range
            assert (row.range, row.range_reason) == (
                ("", "") if rng is None else (rng.text(), rng.reason))


def test_the_docs_read_each_key_as_numpydoc_does():
    # Two readings of one docstring agree: gyroctl.schema's (at run time, no numpydoc)
    # and numpydoc's, which the documentation's own pages use.
    from numpydoc.docscrape import NumpyDocString

    for cls in {*config._CORE_TYPES.values(),
                *(gyroctl.get_controller(n).Settings for n in gyroctl.controller_names())}:
        doc = NumpyDocString(cls.__doc__ or "")
        expected = {}
        for part in ("Attributes", "Parameters"):
            for names, _, desc in doc[part]:
                for name in names.split(","):
                    expected[name.strip()] = "\n".join(desc).strip("\n")
        assert schema.parameter_docs(cls) == expected, cls


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_declared_key_is_in_presets_show(name):
    text = shown_preset(name)
    data = tomllib.loads(text)
    named = {k for line in text.splitlines() if line.startswith("# not set: ")
             for k in line.removeprefix("# not set: ").split(", ")}
    scenario = load_scenario(name)
    for section, keys in sections().items():
        alternatives = config._alternatives(section)
        for k in keys:
            if k in data.get(section, {}):
                continue
            if k in alternatives and any(a in data.get(section, {}) for a in alternatives):
                continue  # Kf or poles: the preset gives one
            assert k in named, (section, k)
        for k, declared in keys.items():  # units as comments, from the declaration
            if declared.unit and k in data.get(section, {}) and k not in config.preset_dict(
                    name).get(section, {}):
                assert f"{k} = " in text and f"# {declared.unit}" in text
    assert config.scenario_from_dict(data) == scenario  # what is shown is what runs


def test_a_key_declared_twice_is_refused(registered):
    @dataclasses.dataclass(frozen=True)
    class Twice:
        """Settings.

        Parameters
        ----------
        gain : float
            A gain.
        """

        gain: float = key(1.0, range=Range(0.0, 1.0, "a fraction"))

    class Law(gyroctl.Controller):
        name = "twice"
        description = "declares gain twice"
        Settings = Twice
        section = {"gain": SectionKey("number", range=Range(0.0, 2.0, "another"))}

        def block(self, context, design, settings):  # pragma: no cover - never built
            raise NotImplementedError

    with pytest.raises(ParameterError, match="declared twice"):
        gyroctl.register_controller(Law)
    # A core section's name is not a law's: its keys cannot be declared again by a law.
    for section in config._CORE_TYPES:
        Law.name = section
        with pytest.raises(ParameterError, match="not a usable law name"):
            gyroctl.register_controller(Law)


def test_a_law_may_declare_its_keys_on_its_settings(registered, write_config):
    @dataclasses.dataclass(frozen=True)
    class Declared:
        """Settings.

        Parameters
        ----------
        rate : float
            How fast, in units of w0.
        poles : tuple
            Where.
        """

        rate: float = key(0.5, unit="w0", range=Range(0.0, 1.0, "slow enough",
                                                       low_open=True))
        poles: tuple = (-1.0, -2.0)

    class Law(gyroctl.Controller):
        name = "declared"
        description = "keys declared on the settings"
        Settings = Declared

        def block(self, context, design, settings):  # pragma: no cover - never built
            raise NotImplementedError

    registered(Law)
    keys = section_keys("declared")
    assert list(keys) == ["rate"]  # a class with declarations: only those are keys
    assert (keys["rate"].unit, keys["rate"].default, keys["rate"].doc) == (
        "w0", 0.5, "How fast, in units of w0.")
    with pytest.raises(ParameterError, match=r"declared\.rate: 2\.0 is outside the "
                       r"admissible range 0 < v <= 1: slow enough"):
        load_scenario("fei2012", write_config("[declared]\nrate = 2.0\n"))
    assert "declared.rate" in ranges()


def test_kinds_from_annotations_and_defaults():
    @dataclasses.dataclass
    class S:
        a: float = 1
        b: list[float] = dataclasses.field(default_factory=list)
        c: int | None = None
        d: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(2))
        e: object = "text"
        f: object = True
        g: object = None

    kinds = {name: v.kind for name, v in schema.section_keys(S).items()}
    # list[float] is an array (it once read as a number: only X | None is unwrapped).
    assert kinds == {"a": "number", "b": "array", "c": "integer", "d": "gain",
                     "e": "string", "f": "boolean", "g": "number"}


@pytest.mark.parametrize("kind, value, message", [
    ("number", "x", "expected a number, got 'x'"),
    ("number", True, "expected a number, got True"),
    ("integer", 1.5, "expected an integer, got 1.5"),
    ("integer", False, "expected an integer, got False"),
    ("boolean", 1, "expected true or false, got 1"),
    ("string", 45, "expected a string, got 45"),
    ("array", 1.0, "expected an array, got 1.0"),
    ("array", [1.0, "a"], "expected numbers in the array, got 'a'"),
    ("gain", "a", "expected numbers in the array, got 'a'"),
    ("array", [[[[1.0]]]], "arrays nested deeper than 3 levels"),
])
def test_kind_errors_name_the_key(kind, value, message):
    with pytest.raises(ConfigError) as info:
        schema.check_kind("s.k", kind, value)
    assert str(info.value).endswith(message)
    assert info.value.field.startswith("s.k")


def test_range_is_public_and_the_private_name_is_an_alias():
    from gyroctl import _checks
    from gyroctl.controllers import SectionKey as FromControllers

    assert gyroctl.Range is schema.Range is _checks.Range
    assert gyroctl.SectionKey is schema.SectionKey is FromControllers
    assert schema.Range.__module__ == "gyroctl.schema"
    with pytest.raises(ParameterError, match="SectionKey.kind"):
        SectionKey("float")


def test_inf_is_admitted_only_where_the_range_says_no_limit(write_config):
    s = load_scenario("fei2012", write_config("[simulation]\nmax_step = inf\n"))
    assert s.simulation.max_step == np.inf
    with pytest.raises(ParameterError, match="simulation.max_step: expected a finite number, "
                       "got -inf"):
        load_scenario("fei2012", write_config("[simulation]\nmax_step = -inf\n"))
    with pytest.raises(ParameterError, match="simulation.t_final: expected a finite number"):
        load_scenario("fei2012", write_config("[simulation]\nt_final = inf\n"))

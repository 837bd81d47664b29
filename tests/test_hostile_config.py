"""Hostile configurations (issue 14): only gyroctl's documented errors, never a crash.

A property test generates TOML scenario files (every key of every section set to
extreme floats, huge integers, wrong types and shapes, nested arrays) and runs them
through the loader and the design check: each either loads, or raises a
:class:`~gyroctl.errors.GyroctlError` naming a key, in bounded time. The examples are
derandomised (the ``ci`` profile: the same examples on every run); set
``GYROCTL_HYPOTHESIS_PROFILE=explore`` for a long random search.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gyroctl import ConfigError, GyroctlError, ParameterError, check_design, load_scenario
from gyroctl._checks import json_text, show
from gyroctl.cli import main
from gyroctl.config import range_for, scenario_from_dict, scenario_to_toml, schema

settings.register_profile("ci", max_examples=150, derandomize=True, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("explore", max_examples=3000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("GYROCTL_HYPOTHESIS_PROFILE", "ci"))

KEYS = [(s, k) for s, keys in schema().items() for k in keys]

_floats = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 5e-324, 1e-300, 1e-12, 1e12, 1e150, 1e308, -1e308]),
)
_ints = st.one_of(st.integers(-10, 10), st.integers(-(2**70), 2**70),
                  st.sampled_from([10**400, -(10**400), 2**64, 2**63 - 1]))
_scalars = st.one_of(_floats, _ints, st.booleans(), st.text(max_size=5))


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) \
            else repr(v)
    if isinstance(v, str):
        return '"' + v.encode("unicode_escape").decode("ascii").replace('"', '\\"') + '"'
    return "[" + ", ".join(_toml(x) for x in v) + "]"


_values = st.recursive(_scalars, lambda inner: st.lists(inner, max_size=5), max_leaves=20)
_nested = st.integers(1, 800).map(lambda d: "[" * d + "1.0" + "]" * d)


@st.composite
def configs(draw):
    chosen = draw(st.lists(st.sampled_from(KEYS), min_size=1, max_size=4, unique=True))
    lines: dict[str, list[str]] = {}
    for section, key in chosen:
        text = draw(_nested) if draw(st.integers(0, 9)) == 0 else _toml(draw(_values))
        lines.setdefault(section, []).append(f"{key} = {text}")
    return "\n".join(f"[{s}]\n" + "\n".join(body) for s, body in lines.items()) + "\n"


@given(text=configs())
def test_any_generated_config_loads_or_raises_a_gyroctl_error(text, tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "hostile.toml"
    path.write_text(text, encoding="utf-8")
    try:
        scenario = load_scenario("fei2012", path)
    except GyroctlError as exc:
        assert isinstance(exc, ParameterError) and exc.field  # it names a key
        return
    report = check_design(scenario)  # a loaded scenario is always checkable
    json_text(report.to_dict())  # and its report strict JSON


@given(text=configs())
@settings(max_examples=40)
def test_design_check_command_never_crashes(text, tmp_path_factory):
    import contextlib
    import io

    path = tmp_path_factory.mktemp("cfg") / "hostile.toml"
    path.write_text(text, encoding="utf-8")
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["design-check", "--json", "--config", str(path)])
    assert code in (0, 1, 2), err.getvalue()
    assert "Traceback" not in err.getvalue() and "internal error" not in err.getvalue()
    if code in (0, 1):  # strict JSON: no NaN or Infinity
        assert "NaN" not in out.getvalue() and "Infinity" not in out.getvalue()


@pytest.mark.parametrize("section, key", KEYS)
@pytest.mark.parametrize("text", ["nan", "inf", "-inf", "1e308", "5e-324", "1" + "0" * 400,
                                  "1" + "0" * 5000, "[" * 600 + "1" + "]" * 600])
def test_every_key_refuses_extremes_with_its_name(section, key, text, write_config):
    path = write_config(f"[{section}]\n{key} = {text}\n")
    try:
        s = load_scenario("fei2012", path)
    except ParameterError as exc:
        # a key of the section as the user wrote it (the key itself, or the other key of
        # a combination such as dxy with dxx), or the file for what is not TOML at all
        assert exc.field.startswith(f"{section}.") or exc.field in (section, str(path))
        assert "wx2" not in exc.field and "wy2" not in exc.field
    else:
        # only a value inside the key's admissible range loads
        range_for(f"{section}.{key}").check(key, s.to_dict()[section][key]) \
            if not (key == "max_step" and text == "inf") else None


def test_every_numeric_key_has_a_range_with_a_reason():
    for section, keys in schema().items():
        for key, kind in keys.items():
            if kind in ("number", "integer", "array", "gain"):
                rng = range_for(f"{section}.{key}")
                assert rng.reason and rng.text()


def test_derived_quantities_are_reported_as_the_key_the_user_wrote(fei2012):
    from gyroctl import GyroParameters

    p = GyroParameters(**{**fei2012.plant.as_dict(), "w0": 1e-300})
    with pytest.raises(ParameterError) as info:
        p.nondimensional()  # w0**2 underflows: once a ZeroDivisionError
    assert info.value.field in ("plant.kxx", "plant.w0", "plant.dxx")
    p = GyroParameters(**{**fei2012.plant.as_dict(), "m": 1e-100, "w0": 1e-30})
    with pytest.raises(ParameterError) as info:
        p.nondimensional()  # kxx / (m w0^2) overflows: once named plant.wx2
    assert info.value.field == "plant.kxx"


@pytest.mark.filterwarnings("ignore:Convergence was not reached:UserWarning")
def test_unplaceable_poles_are_a_parameter_error(write_config):
    with pytest.raises(ParameterError, match="adaptive.poles"):
        load_scenario("fei2012", write_config(
            "[adaptive]\npoles = [[-1.0, 2e6], [-1.0, -2e6], -2.0, -3.0]\n"))  # range
    from gyroctl.design import place_gain
    s = load_scenario("fei2012")
    B = np.array([[0, 0], [1, 0], [0, 0], [0, 1.0]])
    with pytest.raises(ParameterError, match="cannot place"):
        place_gain(s.reference.Am, B, [[-1, 1e150], [-1, -1e150], -2, -3])


def test_short_messages_for_huge_values():
    assert "digits" in show(10**5000)
    assert len(show(list(range(10_000)))) <= 60


def test_non_finite_numbers_are_null_and_flagged():
    text = json_text({"a": float("nan"), "b": [1.0, float("inf")], "c": np.float32(2.0)})
    assert "NaN" not in text and "Infinity" not in text
    assert '"non_finite"' in text and '"b[1]"' in text


def test_a_scenario_name_with_a_newline_is_escaped_and_reloads(fei2012):
    import tomllib

    s = scenario_from_dict(fei2012.to_dict(), name="fei2012 + bad\nname.toml")
    text = scenario_to_toml(s)
    assert text.splitlines()[0] == "# gyroctl scenario: fei2012 + bad\\nname.toml"
    assert scenario_from_dict(tomllib.loads(text)) == s


def test_unknown_types_from_the_api_are_gyroctl_errors():
    with pytest.raises(ConfigError):
        load_scenario(config=5)
    with pytest.raises(ConfigError):
        load_scenario({"a": 1})

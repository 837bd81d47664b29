"""Shared fixtures: the shipped presets, their nominal plants and small helpers."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

# The compiled engine (the default) compiles a law's kernels on first use, here and in
# every command a test starts, whatever the cache holds: each test runs on the engine
# it asks for (gyroctl.warmup; tests/test_warmup.py tests the default policy).
os.environ["GYROCTL_COMPILE"] = "wait"

from gyroctl import NondimensionalParameters, ParameterError, Scenario, load_scenario

PRESET_NAMES = ("fei2012", "benchmark")


@pytest.fixture(scope="session")
def fei2012() -> Scenario:
    """The paper's settings as printed (preset ``fei2012``)."""
    return load_scenario("fei2012")


@pytest.fixture(scope="session")
def benchmark() -> Scenario:
    """The second device of the literature (preset ``benchmark``)."""
    return load_scenario("benchmark")


@pytest.fixture(scope="session")
def fei2012_plant(fei2012: Scenario) -> NondimensionalParameters:
    """The nominal non-dimensional plant of ``fei2012``."""
    return fei2012.plant.nondimensional()


@pytest.fixture(scope="session")
def benchmark_plant(benchmark: Scenario) -> NondimensionalParameters:
    """The nominal non-dimensional plant of ``benchmark``."""
    return benchmark.plant.nondimensional()


@pytest.fixture(scope="session", params=PRESET_NAMES)
def preset(request: pytest.FixtureRequest) -> Scenario:
    """Each shipped preset in turn (its name is ``preset.name``)."""
    return load_scenario(request.param)


@pytest.fixture
def write_config(tmp_path: Path) -> Callable[..., Path]:
    """``write_config(text, name="mine.toml")`` writes a scenario file under tmp_path."""

    def write(text: str, name: str = "mine.toml") -> Path:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path

    return write


@pytest.fixture
def raises_field() -> Callable[[type[ParameterError], str], contextlib.AbstractContextManager]:
    """``with raises_field(ConfigError, "plant.m"):`` expects exactly that class and field.

    The class must match exactly (``ConfigError`` is a subclass of ``ParameterError``,
    so ``pytest.raises`` alone would not tell them apart) and the message must start
    with the field name, which is what the command line prints.
    """

    @contextlib.contextmanager
    def check(cls: type[ParameterError], field: str) -> Iterator[pytest.ExceptionInfo]:
        with pytest.raises(cls) as info:
            yield info
        assert type(info.value) is cls, f"expected {cls.__name__}, got {info.value!r}"
        assert info.value.field == field
        assert str(info.value).startswith(f"{field}: "), str(info.value)

    return check


@pytest.fixture(autouse=True, scope="session")
def _only_built_in_laws():
    """The suite tests the built-in laws: laws that installed packages provide through
    the ``gyroctl.controllers`` entry points are not loaded (tests/test_controllers.py
    tests that mechanism with an entry point of its own)."""
    from gyroctl.controllers import registry

    registry._ENTRY_POINTS_LOADED[0] = True
    yield

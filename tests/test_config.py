"""Scenario files: presets, overrides, validation errors and the TOML round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from gyroctl import (
    PRESETS,
    ConfigError,
    ParameterError,
    Scenario,
    SimulationSettings,
    load_scenario,
    scenario_from_dict,
    scenario_to_toml,
)
from gyroctl.config import preset_dict, preset_text

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

# The keys documented in gyroctl.config (and the README): the contract of a scenario file.
DOCUMENTED_KEYS = {
    "plant": {"m", "dxx", "dyy", "dxy", "kxx", "kyy", "kxy", "omega_z", "w0", "q0"},
    "reference": {"x_amplitude", "x_frequency", "y_amplitude", "y_frequency"},
    "adaptive": {"Kf", "Q", "M", "sigma"},  # or poles instead of Kf
    "sliding": {"Ke", "lambda", "rho", "epsilon", "M", "eta", "sigma"},  # or poles instead of Ke
    "simulation": {"t_final", "x0", "k0_scale", "method", "rtol", "atol", "max_step",
                   "n_points", "divergence_bound", "engine"},
    "disturbance": {"matched_std", "unmatched_std", "hold", "seed"},
    "uncertainty": {"enabled", "fraction", "seed"},
}
POLES = "poles = [-1.0, -2.0, [-3.0, 1.0], [-3.0, -1.0]]\n"


def test_presets_are_listed_and_load(preset):
    assert set(PRESETS) == {"fei2012", "benchmark", "fei2012-identify", "benchmark-identify"}
    assert isinstance(preset, Scenario)
    assert preset.name in PRESETS


def test_presets_set_every_documented_key(preset):
    data = preset_dict(preset.name)
    assert {s: set(t) for s, t in data.items()} == DOCUMENTED_KEYS


def test_the_two_presets_differ_only_in_the_plant(fei2012, benchmark):
    assert fei2012 != benchmark
    for section in DOCUMENTED_KEYS:
        if section != "plant":
            assert fei2012.to_dict()[section] == benchmark.to_dict()[section], section


def test_default_preset_is_fei2012(fei2012):
    assert load_scenario() == fei2012


# ------------------------------------------------------------------------------ overrides


def test_a_config_sets_a_subset_and_the_rest_comes_from_the_preset(fei2012, write_config):
    s = load_scenario("fei2012", write_config("[plant]\nomega_z = 7.5\n[sliding]\neta = 3.0\n"))
    assert s.plant.omega_z == 7.5
    assert s.sliding.eta == 3.0
    assert s.plant.replace(omega_z=5.0) == fei2012.plant
    assert_array_equal(s.sliding.lambda_, fei2012.sliding.lambda_)
    for section in ("reference", "adaptive", "simulation", "disturbance", "uncertainty"):
        assert s.to_dict()[section] == fei2012.to_dict()[section], section
    assert s != fei2012
    assert s.name == "fei2012 + mine.toml"


def test_benchmark_with_overrides(benchmark, write_config):
    path = write_config("[adaptive]\n" + POLES + "M = 2000.0\n")
    s = load_scenario("benchmark", path)
    assert s.plant == benchmark.plant
    assert s.adaptive.Kf is None
    assert s.adaptive.poles == (-1 + 0j, -2 + 0j, -3 + 1j, -3 - 1j)
    assert_array_equal(s.adaptive.M, 2000.0 * np.eye(2))
    assert_array_equal(s.adaptive.Q, benchmark.adaptive.Q)
    for section in ("reference", "sliding", "simulation", "disturbance", "uncertainty"):
        assert s.to_dict()[section] == benchmark.to_dict()[section], section


@pytest.mark.parametrize("section, gain", [("adaptive", "Kf"), ("sliding", "Ke")])
def test_poles_in_a_config_override_the_preset_gain(section, gain, fei2012, write_config):
    s = load_scenario("fei2012", write_config(f"[{section}]\n{POLES}"))
    settings = getattr(s, section)
    assert getattr(settings, gain) is None
    assert len(settings.poles) == 4
    assert gain not in s.to_dict()[section]
    # The other keys of the section still come from the preset.
    assert_array_equal(settings.M, getattr(fei2012, section).M)


@pytest.mark.parametrize("section, gain", [("adaptive", "Kf"), ("sliding", "Ke")])
def test_a_gain_in_a_config_replaces_the_gain_of_the_preset(section, gain, write_config):
    s = load_scenario("fei2012", write_config(f"[{section}]\n{gain} = [[-1.0, -2.0, 0.0, 0.0], "
                                              "[0.0, 0.0, -3.0, -4.0]]\n"))
    assert_array_equal(getattr(getattr(s, section), gain), [[-1, -2, 0, 0], [0, 0, -3, -4]])
    assert getattr(s, section).poles is None


@pytest.mark.parametrize("section, gain", [("adaptive", "Kf"), ("sliding", "Ke")])
def test_gain_and_poles_in_one_file_is_an_error(section, gain, write_config, raises_field):
    path = write_config(f"[{section}]\n{gain} = [[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]\n"
                        + POLES)
    with raises_field(ConfigError, f"{section}.{gain}") as info:
        load_scenario("fei2012", path)
    assert info.match("not both")


@pytest.mark.parametrize("section, gain", [("adaptive", "Kf"), ("sliding", "Ke")])
def test_neither_gain_nor_poles_is_an_error(section, gain, raises_field):
    data = preset_dict("fei2012")
    del data[section][gain]
    with raises_field(ParameterError, f"{section}.{gain}") as info:
        scenario_from_dict(data)
    assert info.match("give either")


@pytest.mark.parametrize("shown, base", [("fei2012", "benchmark"), ("benchmark", "fei2012")])
def test_a_shown_preset_loaded_over_the_other_preset_is_that_preset(shown, base, write_config):
    path = write_config(preset_text(shown))
    assert load_scenario(base, path) == load_scenario(shown)
    assert load_scenario(base, path) != load_scenario(base)


def test_restating_a_value_as_an_integer_changes_nothing(fei2012, write_config):
    # The preset has kxy = 5.0, rho = [10000.0, 10000.0] and eta = 1.0; 5 and 5.0 are
    # the same number of a numeric key.
    s = load_scenario("fei2012", write_config("[plant]\nkxy = 5\n[sliding]\n"
                                              "rho = [10000, 10000]\neta = 1\n"))
    assert s == fei2012


def test_equality_ignores_the_name_but_not_the_values(fei2012, write_config):
    assert load_scenario("fei2012", write_config("")) == fei2012
    assert load_scenario("fei2012", write_config("[disturbance]\nseed = 2013\n")) != fei2012
    assert fei2012 != "fei2012"


# ------------------------------------------------------------------------------ TOML round trip


def round_trip(s: Scenario) -> Scenario:
    return scenario_from_dict(tomllib.loads(scenario_to_toml(s)))


def test_scenario_to_toml_round_trips_the_presets(preset):
    text = scenario_to_toml(preset)
    assert text.startswith(f"# gyroctl scenario: {preset.name}\n")
    assert round_trip(preset) == preset


def test_scenario_to_toml_round_trips_overrides(write_config):
    s = load_scenario("benchmark", write_config(
        "[adaptive]\n" + POLES + "Q = [[2.0, 0.5, 0.0, 0.0], [0.5, 2.0, 0.0, 0.0], "
        "[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]\n"
        "[sliding]\npoles = [-4.0, -5.0, -6.0, -7.0]\nrho = 1e-3\n"
        "[simulation]\nmax_step = inf\nmethod = \"Radau\"\n[uncertainty]\nenabled = false\n"))
    assert s.simulation.max_step == math.inf
    again = round_trip(s)
    assert again == s
    assert again.adaptive.poles == s.adaptive.poles
    assert again.simulation.max_step == math.inf
    assert again.uncertainty.enabled is False
    # The written text is also a valid --config file over either preset.
    assert load_scenario("fei2012", write_config(scenario_to_toml(s), "again.toml")) == s


# ------------------------------------------------------------------------------ validation


CONFIG_ERRORS = [
    # wrong types (checked when the file is read)
    ("[plant]\nm = '0.57e-8'\n", ConfigError, "plant.m", "expected a number"),
    ("[plant]\nm = true\n", ConfigError, "plant.m", "expected a number"),
    ("[reference]\nx_frequency = [6.71]\n", ConfigError, "reference.x_frequency",
     "expected a number"),
    ("[disturbance]\nseed = 1.5\n", ConfigError, "disturbance.seed", "expected an integer"),
    ("[disturbance]\nseed = 2012.0\n", ConfigError, "disturbance.seed",
     "expected an integer"),
    ("[uncertainty]\nseed = true\n", ConfigError, "uncertainty.seed", "expected an integer"),
    ("[simulation]\nn_points = 10.0\n", ConfigError, "simulation.n_points",
     "expected an integer"),
    ("[uncertainty]\nenabled = 1\n", ConfigError, "uncertainty.enabled", "true or false"),
    ("[simulation]\nmethod = 45\n", ConfigError, "simulation.method", "expected a string"),
    ("[adaptive]\nKf = 1.0\n", ConfigError, "adaptive.Kf", "expected an array"),
    ("[adaptive]\nKf = [['a', 0, 0, 0], [0, 0, 0, 0]]\n", ConfigError, "adaptive.Kf[0][0]",
     "numbers"),
    ("[adaptive]\nQ = 'identity'\n", ConfigError, "adaptive.Q", "numbers"),
    ("[sliding]\nrho = [true, 1.0]\n", ConfigError, "sliding.rho[0]", "numbers"),
    ("[adaptive]\npoles = [-1.0, -2.0, [-3.0, '1'], [-3.0, -1.0]]\n", ConfigError,
     "adaptive.poles[2][1]", "numbers"),
    # unknown sections and keys
    ("[plant]\nmass = 1.0\n", ConfigError, "plant.mass", "unknown key"),
    ("[sliding]\nlambda_ = [[0, 10, 0, 0], [0, 0, 0, 10]]\n", ConfigError,
     "sliding.lambda_", "unknown key"),
    ("[controllers]\nKf = 1.0\n", ConfigError, "controllers", "unknown section"),
    ("t_final = 5.0\n", ConfigError, "t_final", "unknown section"),
    ("plant = 5.0\n", ConfigError, "plant", "expected a \\[plant\\] table"),
    # plant values
    ("[plant]\nm = 0.0\n", ParameterError, "plant.m", "> 0"),
    ("[plant]\nm = -1e-8\n", ParameterError, "plant.m", "> 0"),
    ("[plant]\nkxx = 0.0\n", ParameterError, "plant.kxx", "> 0"),
    ("[plant]\nkyy = -71.62\n", ParameterError, "plant.kyy", "> 0"),
    ("[plant]\nw0 = 0.0\n", ParameterError, "plant.w0", "> 0"),
    ("[plant]\nq0 = -1e-6\n", ParameterError, "plant.q0", "> 0"),
    ("[plant]\ndxx = -1e-9\n", ParameterError, "plant.dxx", ">= 0"),
    ("[plant]\ndyy = -1e-9\n", ParameterError, "plant.dyy", ">= 0"),
    ("[plant]\nm = nan\n", ParameterError, "plant.m", "finite"),
    ("[plant]\nomega_z = inf\n", ParameterError, "plant.omega_z", "finite"),
    ("[plant]\nkxy = 100.0\n", ParameterError, "plant.kxy", "not positive definite"),
    ("[plant]\nkxy = -76.2\n", ParameterError, "plant.kxy", "not positive definite"),
    ("[plant]\ndxy = 1e-6\n", ParameterError, "plant.dxy", "not positive semidefinite"),
    # reference values
    ("[reference]\nx_frequency = 0.0\n", ParameterError, "reference.x_frequency", "> 0"),
    ("[reference]\ny_frequency = -5.11\n", ParameterError, "reference.y_frequency", "> 0"),
    ("[reference]\ny_amplitude = nan\n", ParameterError, "reference.y_amplitude", "finite"),
    # adaptive values and shapes
    ("[adaptive]\nKf = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]\n", ParameterError,
     "adaptive.Kf", r"shape \(2, 4\)"),
    ("[adaptive]\nKf = [[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]\n", ParameterError,
     "adaptive.Kf", "numeric array"),
    ("[adaptive]\nKf = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n", ParameterError,
     "adaptive.Kf", r"shape \(2, 4\)"),
    ("[adaptive]\nKf = [[nan, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]\n", ParameterError,
     "adaptive.Kf", "finite"),
    ("[adaptive]\npoles = [-1.0, -2.0, [-3.0, 1.0], [-3.0, 2.0]]\n", ParameterError,
     "adaptive.poles", "no conjugate"),
    ("[adaptive]\npoles = [-1.0, -2.0, -3.0]\n", ParameterError, "adaptive.poles",
     "expected 4 poles, got 3"),
    ("[adaptive]\npoles = [-1.0, -2.0, -3.0, -4.0, -5.0]\n", ParameterError,
     "adaptive.poles", "expected 4 poles, got 5"),
    ("[adaptive]\npoles = [-1.0, -2.0, -3.0, [-4.0]]\n", ParameterError, "adaptive.poles[3]",
     r"\[real, imag\]"),
    ("[adaptive]\nQ = [[1, 2, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n",
     ParameterError, "adaptive.Q", "symmetric"),
    ("[adaptive]\nQ = [1.0, 1.0, 1.0, 0.0]\n", ParameterError, "adaptive.Q",
     "positive definite"),
    ("[adaptive]\nQ = [[1, 2, 0, 0], [2, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n",
     ParameterError, "adaptive.Q", "positive definite"),
    ("[adaptive]\nQ = [1.0, 1.0]\n", ParameterError, "adaptive.Q", r"shape \(4,\)"),
    ("[adaptive]\nM = -20.0\n", ParameterError, "adaptive.M", "positive semidefinite"),
    ("[adaptive]\nM = [20.0, -1.0]\n", ParameterError, "adaptive.M", "positive semidefinite"),
    # sliding values and shapes
    ("[sliding]\nKe = [[0.0, 0.0], [0.0, 0.0]]\n", ParameterError, "sliding.Ke",
     r"shape \(2, 4\)"),
    ("[sliding]\nlambda = [0.0, 10.0, 0.0, 10.0]\n", ParameterError, "sliding.lambda",
     r"shape \(2, 4\)"),
    ("[sliding]\nlambda = [[0.0, 10.0, 0.0], [0.0, 0.0, 10.0]]\n", ParameterError,
     "sliding.lambda", r"shape \(2, 4\)"),
    ("[sliding]\nepsilon = -0.01\n", ParameterError, "sliding.epsilon", ">= 0"),
    ("[sliding]\neta = 0.0\n", ParameterError, "sliding.eta", "> 0"),
    ("[sliding]\neta = -1.0\n", ParameterError, "sliding.eta", "> 0"),
    ("[sliding]\nM = [-1.0, 20.0]\n", ParameterError, "sliding.M", "positive semidefinite"),
    ("[sliding]\nrho = -1.0\n", ParameterError, "sliding.rho", "positive semidefinite"),
    # simulation, disturbance, uncertainty values
    ("[simulation]\nx0 = [0.0, 0.0, 0.0]\n", ParameterError, "simulation.x0",
     r"shape \(4,\)"),
    ("[simulation]\nx0 = [[0.0, 0.0, 0.0, 0.0]]\n", ParameterError, "simulation.x0",
     r"shape \(4,\)"),
    ("[simulation]\nt_final = 0.0\n", ParameterError, "simulation.t_final", "> 0"),
    ("[simulation]\nmethod = \"Euler\"\n", ParameterError, "simulation.method", "BDF"),
    ("[simulation]\nn_points = 1\n", ParameterError, "simulation.n_points", "from 2 to"),
    ("[simulation]\nmax_step = 0.0\n", ParameterError, "simulation.max_step", "> 0"),
    ("[simulation]\nrtol = -1e-6\n", ParameterError, "simulation.rtol", "> 0"),
    ("[disturbance]\nhold = 0.0\n", ParameterError, "disturbance.hold", "> 0"),
    ("[disturbance]\nmatched_std = -1.0\n", ParameterError, "disturbance.matched_std",
     ">= 0"),
    ("[disturbance]\nseed = -1\n", ParameterError, "disturbance.seed", ">= 0"),
    ("[uncertainty]\nfraction = 1.0\n", ParameterError, "uncertainty.fraction", "< 1"),
]


@pytest.mark.parametrize("text, cls, field, match", CONFIG_ERRORS,
                         ids=[case[2] for case in CONFIG_ERRORS])
def test_config_errors_name_the_key(text, cls, field, match, write_config, raises_field):
    with raises_field(cls, field) as info:
        load_scenario("fei2012", write_config(text))
    assert info.match(match)


def test_invalid_toml(write_config, raises_field):
    path = write_config("[plant\nm = 1.0\n")
    with raises_field(ConfigError, str(path)) as info:
        load_scenario("fei2012", path)
    assert info.match("not valid TOML")
    assert info.match("line 1")


def test_duplicate_key_is_invalid_toml(write_config):
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scenario("fei2012", write_config("[plant]\nm = 1.0\nm = 2.0\n"))


def test_missing_file(tmp_path, raises_field):
    path = tmp_path / "nope.toml"
    with raises_field(ConfigError, "config") as info:
        load_scenario("fei2012", path)
    assert info.match("cannot read")
    assert str(path) in str(info.value)


def test_directory_is_unreadable(tmp_path, raises_field):
    with raises_field(ConfigError, "config"):
        load_scenario("fei2012", tmp_path)


def test_non_utf8_file(tmp_path, raises_field):
    path = tmp_path / "latin1.toml"
    path.write_bytes("# \xe9t\xe9\n[plant]\nm = 1e-8\n".encode("latin-1"))
    with raises_field(ConfigError, "config") as info:
        load_scenario("fei2012", path)
    assert info.match("UTF-8")


def test_unknown_preset(raises_field):
    with raises_field(ConfigError, "preset") as info:
        load_scenario("nope")
    assert info.match("fei2012") and info.match("benchmark")
    with raises_field(ConfigError, "preset"):
        preset_text("nope")


def test_missing_section_and_incomplete_section(raises_field):
    data = preset_dict("fei2012")
    del data["uncertainty"]
    with raises_field(ConfigError, "uncertainty") as info:
        scenario_from_dict(data)
    assert info.match("missing section")
    data = preset_dict("fei2012")
    del data["plant"]["kxx"]
    with raises_field(ConfigError, "plant") as info:
        scenario_from_dict(data)
    assert info.match("incomplete section")


def test_scenario_from_dict_checks_types_too(raises_field):
    data = preset_dict("fei2012")
    data["plant"]["m"] = "heavy"
    with raises_field(ConfigError, "plant.m"):
        scenario_from_dict(data)


# ------------------------------------------------------------------------- simulation settings


def test_simulation_settings_of_the_presets(preset):
    sim = preset.simulation
    assert (sim.t_final, sim.k0_scale, sim.method, sim.n_points) == (20.0, 0.95, "LSODA", 2001)
    assert_array_equal(sim.x0, np.zeros(4))


def test_simulation_settings_accept_an_infinite_max_step_only():
    assert SimulationSettings(max_step=math.inf).max_step == math.inf
    assert SimulationSettings(max_step=1).max_step == 1.0
    with pytest.raises(ParameterError, match=r"^simulation\.max_step: "):
        SimulationSettings(max_step=-math.inf)
    with pytest.raises(ParameterError, match=r"^simulation\.t_final: "):
        SimulationSettings(t_final=math.inf)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(n_points=True), "simulation.n_points"),
        (dict(n_points=2.0), "simulation.n_points"),
        (dict(k0_scale=math.nan), "simulation.k0_scale"),
        (dict(atol=0.0), "simulation.atol"),
        (dict(divergence_bound=-1.0), "simulation.divergence_bound"),
        (dict(x0=[0.0, 0.0, math.inf, 0.0]), "simulation.x0"),
        (dict(method="bdf"), "simulation.method"),
    ],
)
def test_simulation_settings_validation(kwargs, field, raises_field):
    with raises_field(ParameterError, field):
        SimulationSettings(**kwargs)

"""gyroctl: adaptive tracking and identification of a z-axis MEMS vibratory gyroscope.

Implements and checks the model-reference adaptive controller and the adaptive
sliding-mode controller of Fei & Yang (2012), and any identification law registered
through :mod:`gyroctl.controllers`. The public API is re-exported here, grouped by
task in ``__all__``.
"""

import importlib as _importlib

from . import _lazy

# The public API is re-exported lazily (PEP 562): ``import gyroctl`` loads none of
# python-control, SciPy, matplotlib or numba; the first use of a name imports the
# module that defines it (issue 21: the command line's --help and a plain import no
# longer pay 1.8 s). Each name is listed once, with its module.
_EXPORTS: dict[str, tuple[str, ...]] = {
    "allan": (
        "AllanResult", "allan_deviation",
    ),
    "bandwidth": (
        "Bandwidth", "SinusoidResponse", "bandwidth_hz", "frequency_response",
        "half_power_bandwidth", "sinusoid_response",
    ),
    "baseline": (
        "DEFAULT_FILTER_POLE", "LeastSquaresEstimate", "RecursiveEstimate",
        "filtered_regression", "identify_from_result", "least_squares_identify",
        "recursive_least_squares",
    ),
    "blocks": (
        "Block",
    ),
    "check": (
        "DesignReport", "check_design",
    ),
    "controllers.checks": (
        "Check",
    ),
    "config": (
        "PRESETS", "Scenario", "load_scenario", "scenario_from_dict", "scenario_to_toml",
    ),
    "controllers": (
        "Controller", "DesignContext", "controller_names", "get_controller",
        "load_plugin", "register_controller", "resolve_controllers", "unregister_controller",
    ),
    "controllers.adaptive": (
        "AdaptiveDesign", "AdaptiveSettings", "design_adaptive_gains",
    ),
    "controllers.composite": (
        "CompositeDesign", "CompositeSettings",
    ),
    "controllers.gainlaw": (
        "ESTIMATE_NAMES", "GAIN_STATE_NAMES", "estimate_vector",
    ),
    "controllers.sliding": (
        "SlidingDesign", "SlidingSettings", "design_sliding_gains", "rho_bound",
    ),
    "design": (
        "is_hurwitz", "place_gain", "solve_lyapunov",
    ),
    "disturbance": (
        "DisturbanceSettings", "HeldDisturbance", "held_disturbance",
    ),
    "errors": (
        "ConfigError", "DesignError", "DivergenceError", "GyroctlError", "MatchingError",
        "ParameterError", "WorkBudgetError",
    ),
    "information": (
        "THETA_NAMES", "cramer_rao_bound", "efficiency", "fisher_information",
    ),
    "matching": (
        "MatchingResult", "estimates_from_gain", "ideal_gain", "matching_gain",
        "parameters_from_gain",
    ),
    "metrics": (
        "Estimates", "LowExcitationWarning", "RateTracking", "RunMetrics", "correlation_delay",
        "rate_tracking_error", "rms_tracking_error", "run_metrics",
    ),
    "plant": (
        "INPUT_NAMES", "PARAMETER_NAMES", "STATE_NAMES", "GyroParameters",
        "NondimensionalParameters", "plant_matrices", "plant_state_space",
    ),
    "rate": (
        "RATE_PROFILES", "RateProfile", "RateSettings", "rate_profile",
    ),
    "reference": (
        "ReferenceModel",
    ),
    "results": (
        "SimulationResult",
    ),
    "schema": (
        "Range", "SectionKey",
    ),
    "sensing": (
        "ControllerSettings", "SensingNoise", "SensingSettings", "sensing_noise",
    ),
    "settings": (
        "ENGINES", "SOLVER_METHODS", "SimulationSettings",
    ),
    "simulation": (
        "simulate",
    ),
    "studies.compare": (
        "Comparison", "compare",
    ),
    "studies.datasheet": (
        "Datasheet", "datasheet", "datasheet_conditions",
    ),
    "studies.montecarlo": (
        "MonteCarloResult", "monte_carlo", "run_seeds",
    ),
    "studies.operation": (
        "AllanStudy", "RateBandwidth", "SampleTimeLimit", "allan_study", "rate_bandwidth",
        "sample_time_limit",
    ),
    "studies.reproduction": (
        "ReproductionReport", "reproduction_report",
    ),
    "systems": (
        "REFERENCE_NAMES",
    ),
    "uncertainty": (
        "UncertaintySettings", "draw_true_plant",
    ),
}

_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}


def _package_version() -> str:
    # deferred: importlib.metadata (50-90 ms at start-up). The version is defined
    # once, in pyproject.toml, and read from the installed metadata on first use.
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("gyroctl")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "0+unknown"


# Grouped by task, as docs/reference.rst is. Engine internals (the fused system, the
# closed loop's build and run steps) and the writers (tables, figures, files, in
# gyroctl.report) stay in their modules.
__all__ = [
    # the scenario: configuration, presets and the settings of each section
    "Scenario", "PRESETS", "load_scenario", "scenario_from_dict", "scenario_to_toml",
    "SimulationSettings", "SOLVER_METHODS", "ENGINES", "DisturbanceSettings",
    "UncertaintySettings", "RateSettings", "RATE_PROFILES", "SensingSettings",
    "ControllerSettings",
    # the model: plant, reference, matching, disturbance, uncertainty, rate, sensing
    "GyroParameters", "NondimensionalParameters", "ReferenceModel", "STATE_NAMES",
    "INPUT_NAMES", "PARAMETER_NAMES", "plant_matrices", "plant_state_space",
    "MatchingResult", "matching_gain", "ideal_gain", "estimates_from_gain",
    "parameters_from_gain", "HeldDisturbance", "held_disturbance", "draw_true_plant",
    "RateProfile", "rate_profile", "SensingNoise", "sensing_noise",
    # design and its checks
    "place_gain", "solve_lyapunov", "is_hurwitz", "rho_bound", "Check", "DesignReport",
    "check_design",
    # simulate
    "simulate",
    # results and metrics
    "SimulationResult", "Estimates", "RunMetrics", "run_metrics", "rms_tracking_error",
    "LowExcitationWarning",
    # studies
    "Comparison", "compare", "MonteCarloResult", "monte_carlo", "run_seeds",
    "ReproductionReport", "reproduction_report", "RateBandwidth", "rate_bandwidth",
    "AllanStudy", "allan_study", "SampleTimeLimit", "sample_time_limit",
    "Datasheet", "datasheet", "datasheet_conditions",
    # analysis: rate tracking, Allan deviation, information bound, bandwidth, baseline
    "RateTracking", "rate_tracking_error", "correlation_delay", "AllanResult",
    "allan_deviation", "THETA_NAMES", "fisher_information", "cramer_rao_bound",
    "efficiency", "SinusoidResponse", "sinusoid_response", "frequency_response",
    "Bandwidth", "half_power_bandwidth", "bandwidth_hz", "DEFAULT_FILTER_POLE",
    "LeastSquaresEstimate", "RecursiveEstimate", "filtered_regression",
    "identify_from_result", "least_squares_identify", "recursive_least_squares",
    # identification laws and their registry (what a plug-in law is written with)
    "Controller", "DesignContext", "SectionKey", "Range", "register_controller",
    "unregister_controller", "get_controller", "controller_names", "resolve_controllers",
    "load_plugin", "Block", "GAIN_STATE_NAMES", "ESTIMATE_NAMES", "REFERENCE_NAMES",
    "estimate_vector", "AdaptiveSettings", "AdaptiveDesign", "design_adaptive_gains",
    "SlidingSettings", "SlidingDesign", "design_sliding_gains", "CompositeSettings",
    "CompositeDesign",
    # errors
    "GyroctlError", "ConfigError", "ParameterError", "DesignError", "MatchingError",
    "DivergenceError", "WorkBudgetError",
    "__version__",
]


def __getattr__(name: str):
    """A public name, or a submodule, imported on first use (PEP 562)."""
    if name == "__version__":
        globals()[name] = value = _package_version()
        return value
    module = _MODULE_OF.get(name)
    if module is not None:
        value = getattr(_importlib.import_module(f".{module}", __name__), name)
        globals()[name] = value  # later lookups skip this function
        return value
    return _lazy.submodule(__name__, name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

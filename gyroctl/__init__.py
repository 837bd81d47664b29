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
        "Bandwidth", "SinusoidResponse", "bandwidth_hz", "bandwidth_records", "bandwidth_rows",
        "frequency_response", "half_power_bandwidth", "sinusoid_response",
    ),
    "baseline": (
        "DEFAULT_FILTER_POLE", "LeastSquaresEstimate", "RecursiveEstimate",
        "filtered_regression", "identify_from_result", "least_squares_identify",
        "recursive_least_squares",
    ),
    "blocks": (
        "Block", "FusedSystem", "NumericalJacobianWarning", "fuse",
    ),
    "check": (
        "Check", "DesignReport", "check_design",
    ),
    "config": (
        "PRESETS", "Scenario", "load_scenario", "scenario_from_dict", "scenario_to_toml",
    ),
    "controllers": (
        "Controller", "DesignContext", "SectionKey", "controller_names", "get_controller",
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
        "SlidingDesign", "SlidingSettings", "design_sliding_gains",
    ),
    "design": (
        "is_hurwitz", "place_gain", "rho_bound", "solve_lyapunov",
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
    "sensing": (
        "ControllerSettings", "SensingNoise", "SensingSettings", "sensing_noise",
    ),
    "settings": (
        "ENGINES", "SOLVER_METHODS", "SimulationSettings",
    ),
    "simulation": (
        "ClosedLoop", "build_closed_loop", "run_closed_loop", "simulate",
    ),
    "studies.compare": (
        "Comparison", "compare",
    ),
    "studies.montecarlo": (
        "MonteCarloResult", "monte_carlo", "run_seeds",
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
    # The version is defined once, in pyproject.toml; read from the installed
    # metadata on first use (importlib.metadata costs 50-90 ms at start-up).
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("gyroctl")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "0+unknown"

__all__ = [
    # the model: plant, reference, matching
    "GyroParameters", "NondimensionalParameters", "ReferenceModel", "STATE_NAMES",
    "INPUT_NAMES", "PARAMETER_NAMES", "plant_matrices", "plant_state_space",
    "MatchingResult", "matching_gain", "ideal_gain", "estimates_from_gain",
    "parameters_from_gain",
    # design
    "place_gain", "solve_lyapunov", "is_hurwitz", "rho_bound", "Check", "DesignReport",
    "check_design",
    # identification laws (controllers)
    "Controller", "DesignContext", "SectionKey", "register_controller",
    "unregister_controller", "get_controller", "controller_names", "resolve_controllers",
    "load_plugin", "GAIN_STATE_NAMES", "ESTIMATE_NAMES", "REFERENCE_NAMES",
    "estimate_vector", "AdaptiveSettings", "AdaptiveDesign", "design_adaptive_gains",
    "SlidingSettings", "SlidingDesign", "design_sliding_gains", "CompositeSettings",
    "CompositeDesign",
    # simulation
    "Block", "FusedSystem", "fuse", "NumericalJacobianWarning", "ClosedLoop",
    "build_closed_loop", "run_closed_loop",
    "simulate", "SimulationSettings", "SOLVER_METHODS", "ENGINES", "DisturbanceSettings",
    "HeldDisturbance", "held_disturbance", "UncertaintySettings", "draw_true_plant",
    # the gyroscope in operation: a time-varying rate, sensing noise, a sampled controller
    "RateSettings", "RateProfile", "RATE_PROFILES", "rate_profile", "SensingSettings",
    "SensingNoise", "sensing_noise", "ControllerSettings",
    # results and metrics
    "SimulationResult", "Estimates", "RunMetrics", "run_metrics", "rms_tracking_error",
    "LowExcitationWarning",
    # the gyroscope in operation: rate tracking, Allan deviation, information bound,
    # bandwidth
    "RateTracking", "rate_tracking_error", "correlation_delay", "AllanResult",
    "allan_deviation", "THETA_NAMES", "fisher_information",
    "cramer_rao_bound", "efficiency", "SinusoidResponse", "sinusoid_response",
    "frequency_response", "Bandwidth", "half_power_bandwidth", "bandwidth_hz",
    "bandwidth_records", "bandwidth_rows",
    # baseline
    "DEFAULT_FILTER_POLE", "LeastSquaresEstimate", "RecursiveEstimate",
    "filtered_regression", "identify_from_result", "least_squares_identify",
    "recursive_least_squares",
    # studies
    "Comparison", "compare", "MonteCarloResult", "monte_carlo", "run_seeds",
    "ReproductionReport", "reproduction_report",
    # configuration
    "Scenario", "PRESETS", "load_scenario", "scenario_from_dict", "scenario_to_toml",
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

"""gyroctl: adaptive tracking and identification of a z-axis MEMS vibratory gyroscope.

Implements and checks the model-reference adaptive controller and the adaptive
sliding-mode controller of Fei & Yang (2012), and any identification law registered
through :mod:`gyroctl.controllers`. The public API is re-exported here, grouped by
task in ``__all__``.
"""

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _version

from .allan import AllanResult, allan_deviation, allan_figure
from .bandwidth import (
    Bandwidth,
    SinusoidResponse,
    bandwidth_csv,
    bandwidth_hz,
    bandwidth_records,
    bandwidth_rows,
    bode_figure,
    frequency_response,
    half_power_bandwidth,
    sinusoid_response,
)
from .baseline import (
    DEFAULT_FILTER_POLE,
    LeastSquaresEstimate,
    RecursiveEstimate,
    filtered_regression,
    identify_from_result,
    least_squares_identify,
    recursive_least_squares,
)
from .blocks import Block, FusedSystem, NumericalJacobianWarning, fuse
from .check import Check, DesignReport, check_design
from .config import PRESETS, Scenario, load_scenario, scenario_from_dict, scenario_to_toml
from .controllers import (
    Controller,
    DesignContext,
    SectionKey,
    controller_names,
    get_controller,
    load_plugin,
    register_controller,
    resolve_controllers,
    unregister_controller,
)
from .controllers.adaptive import AdaptiveDesign, AdaptiveSettings, design_adaptive_gains
from .controllers.composite import CompositeDesign, CompositeSettings
from .controllers.gainlaw import ESTIMATE_NAMES, GAIN_STATE_NAMES, estimate_vector
from .controllers.sliding import SlidingDesign, SlidingSettings, design_sliding_gains
from .design import is_hurwitz, place_gain, rho_bound, solve_lyapunov
from .disturbance import DisturbanceSettings, HeldDisturbance, held_disturbance
from .errors import (
    ConfigError,
    DesignError,
    DivergenceError,
    GyroctlError,
    MatchingError,
    ParameterError,
    WorkBudgetError,
)
from .information import THETA_NAMES, cramer_rao_bound, efficiency, fisher_information
from .matching import (
    MatchingResult,
    estimates_from_gain,
    ideal_gain,
    matching_gain,
    parameters_from_gain,
)
from .metrics import (
    Estimates,
    LowExcitationWarning,
    RateTracking,
    RunMetrics,
    correlation_delay,
    rate_tracking_error,
    rms_tracking_error,
    run_metrics,
)
from .plant import (
    INPUT_NAMES,
    PARAMETER_NAMES,
    STATE_NAMES,
    GyroParameters,
    NondimensionalParameters,
    plant_matrices,
    plant_state_space,
)
from .rate import RATE_PROFILES, RateProfile, RateSettings, rate_profile
from .reference import ReferenceModel
from .results import SimulationResult
from .sensing import ControllerSettings, SensingNoise, SensingSettings, sensing_noise
from .settings import ENGINES, SOLVER_METHODS, SimulationSettings
from .simulation import ClosedLoop, build_closed_loop, run_closed_loop, simulate
from .studies.compare import Comparison, compare
from .studies.montecarlo import MonteCarloResult, monte_carlo, run_seeds
from .studies.reproduction import ReproductionReport, reproduction_report
from .systems import REFERENCE_NAMES
from .uncertainty import UncertaintySettings, draw_true_plant

try:  # the version is defined once, in pyproject.toml
    __version__ = _version("gyroctl")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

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
    "allan_deviation", "allan_figure", "THETA_NAMES", "fisher_information",
    "cramer_rao_bound", "efficiency", "SinusoidResponse", "sinusoid_response",
    "frequency_response", "Bandwidth", "half_power_bandwidth", "bandwidth_hz",
    "bandwidth_records", "bandwidth_rows", "bandwidth_csv", "bode_figure",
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

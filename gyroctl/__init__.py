"""gyroctl: adaptive tracking and identification of a z-axis MEMS vibratory gyroscope.

Implements and checks the model-reference adaptive controller and the adaptive
sliding-mode controller of Fei & Yang (2012). The public API is re-exported here.
"""

from .baseline import (
    DEFAULT_FILTER_POLE,
    LeastSquaresEstimate,
    RecursiveEstimate,
    filtered_regression,
    identify_from_result,
    least_squares_identify,
    recursive_least_squares,
)
from .blocks import Block, FusedSystem, fuse
from .check import Check, DesignReport, check_design
from .config import PRESETS, Scenario, load_scenario, scenario_from_dict, scenario_to_toml
from .design import (
    AdaptiveDesign,
    AdaptiveSettings,
    SlidingDesign,
    SlidingSettings,
    design_adaptive_gains,
    design_sliding_gains,
    is_hurwitz,
    place_gain,
    rho_bound,
    solve_lyapunov,
)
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
from .matching import (
    MatchingResult,
    estimates_from_gain,
    ideal_gain,
    matching_gain,
    parameters_from_gain,
)
from .metrics import LowExcitationWarning, RunMetrics, run_metrics
from .montecarlo import MonteCarloResult, monte_carlo, run_seeds
from .plant import (
    INPUT_NAMES,
    PARAMETER_NAMES,
    STATE_NAMES,
    GyroParameters,
    NondimensionalParameters,
    plant_matrices,
    plant_state_space,
)
from .reference import ReferenceModel
from .reproduction import ReproductionReport, reproduction_report
from .results import SimulationResult
from .settings import ENGINES, SimulationSettings
from .simulation import CONTROLLERS, ClosedLoop, build_closed_loop, run_closed_loop, simulate
from .study import Comparison, compare
from .uncertainty import UncertaintySettings, draw_true_plant

__version__ = "0.1.0"

__all__ = [
    "Block",
    "Comparison",
    "ReproductionReport",
    "compare",
    "reproduction_report",
    "DEFAULT_FILTER_POLE",
    "ENGINES",
    "FusedSystem",
    "LeastSquaresEstimate",
    "LowExcitationWarning",
    "MonteCarloResult",
    "RecursiveEstimate",
    "RunMetrics",
    "filtered_regression",
    "fuse",
    "identify_from_result",
    "least_squares_identify",
    "monte_carlo",
    "recursive_least_squares",
    "run_metrics",
    "run_seeds",
    "AdaptiveDesign",
    "CONTROLLERS",
    "ClosedLoop",
    "SimulationResult",
    "build_closed_loop",
    "run_closed_loop",
    "simulate",
    "AdaptiveSettings",
    "Check",
    "ConfigError",
    "DesignError",
    "DesignReport",
    "DisturbanceSettings",
    "DivergenceError",
    "WorkBudgetError",
    "GyroParameters",
    "GyroctlError",
    "HeldDisturbance",
    "INPUT_NAMES",
    "MatchingError",
    "MatchingResult",
    "NondimensionalParameters",
    "PARAMETER_NAMES",
    "PRESETS",
    "ParameterError",
    "ReferenceModel",
    "STATE_NAMES",
    "Scenario",
    "SimulationSettings",
    "SlidingDesign",
    "SlidingSettings",
    "UncertaintySettings",
    "check_design",
    "design_adaptive_gains",
    "design_sliding_gains",
    "draw_true_plant",
    "estimates_from_gain",
    "held_disturbance",
    "ideal_gain",
    "is_hurwitz",
    "load_scenario",
    "matching_gain",
    "parameters_from_gain",
    "place_gain",
    "plant_matrices",
    "plant_state_space",
    "rho_bound",
    "scenario_from_dict",
    "scenario_to_toml",
    "solve_lyapunov",
    "__version__",
]

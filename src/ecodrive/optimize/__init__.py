"""Eco-Cruise by distance-based dynamic programming (the paper's section 3.1) and the SpeedProfile it
returns."""

from ecodrive.defaults import DEFAULT_TIME_WEIGHT_G_PER_S
from ecodrive.optimize.config import DPConfig
from ecodrive.optimize.dp import DPProblem, DPSolution, solve_dp
from ecodrive.optimize.eco_cruise import EcoCruiseProblem, build_problem, solve_eco_cruise
from ecodrive.optimize.evaluate import drive_at_limit_reference, evaluate_profile
from ecodrive.optimize.profile import SpeedProfile

__all__ = [
    "DEFAULT_TIME_WEIGHT_G_PER_S",
    "DPConfig",
    "DPProblem",
    "DPSolution",
    "EcoCruiseProblem",
    "SpeedProfile",
    "build_problem",
    "drive_at_limit_reference",
    "evaluate_profile",
    "solve_dp",
    "solve_eco_cruise",
]

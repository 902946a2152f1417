"""Assembly sequencing over an abstract pick-and-place cost: problem, planners, registry.

Planning never imports the simulator; a cost comes in as a `CostFn` callable.
"""

from assemblyrl.planning.certified import Certificate, CertifiedPlanner, certify
from assemblyrl.planning.exact import ExactPlanner, ExactSolution, optimal_cost, optimal_plan, solve
from assemblyrl.planning.heuristics import FixedPlanner, GreedyPlanner, RandomPlanner
from assemblyrl.planning.policy import PolicyPlanner
from assemblyrl.planning.problem import (
    HOME,
    CostFn,
    Plan,
    PlanningError,
    SequencingProblem,
    State,
    plan_cost,
    plan_from_actions,
)
from assemblyrl.planning.qlearning import QLearningPlanner, QLearningResult, TrainingLog
from assemblyrl.planning.qtable import QTable
from assemblyrl.planning.registry import PLANNERS, Planner, PlannerFactory, make_planner

__all__ = [
    "HOME",
    "PLANNERS",
    "Certificate",
    "CertifiedPlanner",
    "CostFn",
    "ExactPlanner",
    "ExactSolution",
    "FixedPlanner",
    "GreedyPlanner",
    "Plan",
    "Planner",
    "PlannerFactory",
    "PlanningError",
    "PolicyPlanner",
    "QLearningPlanner",
    "QLearningResult",
    "QTable",
    "RandomPlanner",
    "SequencingProblem",
    "State",
    "TrainingLog",
    "certify",
    "make_planner",
    "optimal_cost",
    "optimal_plan",
    "plan_cost",
    "plan_from_actions",
    "solve",
]

"""The numeric planning domain of folding: a unified-planning Problem built from an
OperatorModel, its PDDL (written and read back by UP), and ENHSP to solve it."""

from .enhsp import PlannerUnavailable, SolveResult, check_enhsp, solve  # noqa: F401
from .garment import GarmentFacts  # noqa: F401
from .pddl import read_pddl, write_pddl  # noqa: F401
from .problem import FoldingProblem, GoalBox, build_problem, goal_box  # noqa: F401

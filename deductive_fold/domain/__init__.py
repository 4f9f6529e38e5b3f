"""The numeric planning domain of folding: a unified-planning Problem built from an
OperatorModel, its PDDL (written and read back by UP), and ENHSP to solve it."""

from ..lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    ".garment": ["GarmentFacts"],
    ".enhsp": ["PlannerUnavailable", "SolveResult", "check_enhsp", "solve"],
    ".pddl": ["read_pddl", "write_pddl"],
    ".problem": ["FoldingProblem", "GoalBox", "build_problem", "goal_box"],
})

"""The deductive planner (paper sections 4.1-4.2): goal states ranked by the learned
utility, beam search with dynamic programming over operator sequences in fluent space,
the paper's greedy baseline, unified-planning engines, and the Plan artifact.

    from deductive_fold.planner import make_plan, load_plan
    plan = make_plan(utility, operators, table.state("31:0"), "31:0",
                     demonstrations=(table, utility.train_videos_), forbid=["sleeve"])
    plan.save("plan.json")

The UP engines (``deductive-fold-beam``, ``deductive-fold-greedy``) are registered by
``deductive_fold.planner.engine.register_engines()``.
"""

from .baseline import greedy_plan, member_examples  # noqa: F401
from .errors import (  # noqa: F401
    EngineParameterError,
    GoalUnreachable,
    NoOperatorsError,
    NotApplicableError,
)
from .goals import identify_goal  # noqa: F401
from .plan import Plan, PlannerSettings, load_plan, make_plan  # noqa: F401
from .search import SearchResult, search_plans  # noqa: F401
from .select import select_operators  # noqa: F401
from .space import FluentSpace  # noqa: F401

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

from ..lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    ".baseline": ["greedy_plan", "member_examples"],
    ".errors": ["EngineParameterError", "GoalUnreachable", "NoOperatorsError",
                "NotApplicableError"],
    ".goals": ["identify_goal"],
    ".plan": ["Plan", "PlannerSettings", "load_plan", "make_plan"],
    ".search": ["SearchResult", "search_plans"],
    ".select": ["select_operators"],
    ".space": ["FluentSpace"],
})

"""The planners as unified-planning engines: call the beam search by name on the domain's
numeric Problem, then swap in ENHSP and the paper's greedy planner on the same Problem.

    python examples/plan_with_up_engines.py        (ENHSP needs Java 17)
"""

from unified_planning.shortcuts import OneshotPlanner, get_environment

from deductive_fold.datasets import load_table, paper_split
from deductive_fold.domain import build_problem, goal_box
from deductive_fold.domain.bundled import bundled_models
from deductive_fold.domain.enhsp import ENHSP_PARAMS  # ENHSP without its AIBR preprocessing
from deductive_fold.planner.engine import register_engines

get_environment().credits_stream = None
register_engines()                          # "deductive-fold-beam", "deductive-fold-greedy"
table = load_table()
_, test = paper_split(table)
utility, operators = bundled_models()
rows = table.rows_of(test[0])
task = build_problem(operators, table.values[rows[0]],            # the domain's Problem:
                     goal_box(operators, table.values[rows[-1]]))  # reach the video's box

engines = [("deductive-fold-beam", {"utility": utility}),
           ("deductive-fold-greedy", {"operators": operators}),
           ("enhsp", {"params": ENHSP_PARAMS["enhsp"]})]
for name, params in engines:
    try:
        with OneshotPlanner(name=name, params=params) as planner:
            result = planner.solve(task.problem, timeout=30)
    except Exception as exc:                # e.g. ENHSP without Java
        print(f"{name}: unavailable ({exc})")
        continue
    plan = [a.action.name for a in result.plan.actions] if result.plan else []
    final = task.simulate([task.operator_name(a) for a in plan])[-1]
    u = utility.utility([float(final[n]) for n in utility.fluent_names_])
    print(f"{name:<22} {result.status.name:<24} utility {u:6.3f}  {' > '.join(plan)}")

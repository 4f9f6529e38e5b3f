"""Plan the folds of highest utility for a test shirt, then explain the plan: why each
step (utility gains and the fluents behind them), how (preconditions and effects), and why
not another fold at step 2.

    python examples/plan_and_explain.py
"""

from deductive_fold.datasets import load_table, paper_split
from deductive_fold.domain.bundled import bundled_models
from deductive_fold.narrator import how, why, why_not
from deductive_fold.planner import make_plan

table = load_table()
train, test = paper_split(table)
utility, operators = bundled_models()       # learned on videos 1-30, as `make demo` does

start = f"{test[0]}:0"
plan = make_plan(utility, operators, table.state(start), start,
                 demonstrations=(table, train))    # their final states are goal candidates
print(f"plan from {start}: {' > '.join(plan.operators)}  "
      f"(utility {plan.totals['utility_initial']:.2f} -> {plan.totals['utility_final']:.2f}, "
      f"UP validator: {plan.validation['status']})\n")
print(why(plan).text, "\n")
print(how(plan).text, "\n")
other = next(n for n in operators.names if n != plan.steps[1]["operator"])
print(why_not(plan, 2, other).text)

"""Different available actions: the same shirt planned with every operator, with "no
sleeve folds" and with "only half folds"; when the best demonstrated state is out of reach
the plan says so and gives the best reachable one.

    python examples/no_sleeve_folds.py
"""

from deductive_fold.datasets import load_table, paper_split
from deductive_fold.domain.bundled import bundled_models
from deductive_fold.narrator import why
from deductive_fold.planner import NotApplicableError, make_plan

table = load_table()
train, _ = paper_split(table)
utility, operators = bundled_models()

for start in ("36:0", "31:0"):
    for options in ({}, {"forbid": ["sleeve"]}, {"allow": ["half"]}):
        label = ", ".join(f"{k} {' '.join(v)}" for k, v in options.items()) or "all operators"
        try:
            plan = make_plan(utility, operators, table.state(start), start,
                             demonstrations=(table, train), **options)
        except NotApplicableError as exc:
            print(f"{start}, {label}: {exc}\n")
            continue
        print(f"{start}, {label}: {' > '.join(plan.operators)}")
        print("  " + "\n  ".join(why(plan).text.split("\n")[:2]) + "\n")

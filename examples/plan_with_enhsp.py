"""Fold a test shirt with ENHSP: operators -> unified-planning Problem -> PDDL -> plan, and
the plan's predicted fluents next to what the person in the video did.

    python examples/plan_with_enhsp.py        (needs Java 17 for ENHSP)
"""

import tempfile

from deductive_fold.datasets import load_table, paper_split
from deductive_fold.domain import build_problem, goal_box, solve, write_pddl
from deductive_fold.domain.bundled import bundled_models

table = load_table()
train, test = paper_split(table)
_, model = bundled_models()                   # the default operators, learned on videos 1-30

video = test[0]
rows = table.rows_of(video)
start, final = table.values[rows[0]], table.values[rows[-1]]
goal = goal_box(model, final)     # the fluents final states agree on, +-2 std (the default)
task = build_problem(model, start, goal)
with tempfile.TemporaryDirectory() as tmp:
    domain, problem = write_pddl(task.problem, tmp)     # written by UP, read back, checked
    print(f"PDDL: {len(domain.read_text())} + {len(problem.read_text())} characters")

result = solve(task, timeout=30)
print(f"ENHSP: {result.status} in {result.seconds:.2f} s")
for step, state in zip(["(start)"] + result.plan, result.states):
    print(f"  {step:<14} width {float(state['width']):.3f}  height {float(state['height']):.3f}")
print("goal: " + ", ".join(f"{n} in [{float(lo):.3f}, {float(hi):.3f}]"
                            for n, (lo, hi) in task.goal.bounds.items()))
print(f"the demonstration took {len(rows) - 1} folds to width {final[1]:.3f}, "
      f"height {final[2]:.3f}")

"""Learn operators from the fluent changes of the bundled demonstrations (no labels), and
ask them what they would do with one state.

    python examples/learn_operators.py
"""

from deductive_fold.datasets import load_segments, load_table, paper_split
from deductive_fold.domain import GarmentFacts
from deductive_fold.operators import OperatorLearner

table = load_table()
train, test = paper_split(table)
# the segments only name the operators (by majority mirror-merged label)
model = OperatorLearner().fit(table, train, load_segments()).model_
print(f"{len(model)} operators, k chosen by {model.selection['criterion']}")
for op in model:
    print(f"  {op.name:<14} {op.n_members:>2} members  W = {', '.join(op.relevant_fluents)}")
    print(f"  {'':<14} effect: {op.describe_effect()}")

state = table.state(f"{test[0]}:0")          # a flat shirt the operators never saw
# width and height are measured against the garment's flat extents: this shirt lies flat
shirt = GarmentFacts.from_state(dict(zip(table.fluent_names, state)), kind="t-shirt")
print(f"\nat {test[0]}:0 (width {state[1]:.3f} m, height {state[2]:.3f} m):")
for op in model:
    nxt = op.apply(state, shirt)
    print(f"  {op.name:<14} cost {op.precondition_cost(state, shirt):5.2f}  "
          f"P(X=pg|u) {op.precondition_probability(state, shirt):.3f}  "
          f"{'applicable' if op.in_region(state, flat=shirt) else 'not applicable':<14}  -> width "
          f"{nxt[1]:.3f}, height {nxt[2]:.3f}")

"""Learn the human utility from the bundled demonstrations and ask it about a few states.

    python examples/learn_utility.py
"""

from deductive_fold.datasets import load_table, paper_split
from deductive_fold.utility import UtilityModel

table = load_table()
train, test = paper_split(table)
model = UtilityModel().fit(table, train)    # defaults: dense ranking, every fluent, smoothness 10
print("fluents with a lambda:", ", ".join(model.selected_))
pursued = UtilityModel(pursuit=True).fit(table, train)
print("fluents ranking pursuit would choose:", ", ".join(pursued.selected_))

video = test[0]
rows = table.rows_of(video)
for r in rows:
    ref = f"{video}:{table.frames[r]}"
    contrib = model.contributions(table.values[r])
    top = sorted((p for p in zip(model.fluent_names_, contrib) if p[0] in model.selected_),
                 key=lambda p: -abs(p[1]))[:2]
    print(f"U({ref}) = {model.utility(table.values[r]):7.3f}   "
          + ", ".join(f"{n} {c:+.2f}" for n, c in top))
p = model.gibbs(table.values[rows])
print("Gibbs p(state) over this video's key frames:", " ".join(f"{x:.3f}" for x in p))

"""The bundled task whose PDDL lives in ``domains/cloth_folding/``.

Operators learned with the OperatorLearner's defaults on the paper's 30 training videos of
the bundled data (the labels of ``actions.txt`` only name them); the problem folds the shirt
of the first test video (video 31) from its initial state to the default goal box around
its final state. ``deductive-fold domain --out domains/cloth_folding`` regenerates it, and a
test checks the files are in sync with this function.
"""

from ..datasets import load_segments, load_table, paper_split
from ..operators import OperatorLearner
from .problem import build_problem, goal_box

DEFAULT_TOLERANCE = 2.0


def bundled_operators(table=None, seed=0):
    table = table or load_table()
    train, _ = paper_split(table)
    return OperatorLearner(seed=seed).fit(table, train, load_segments()).model_


def bundled_task(model=None, table=None):
    """The FoldingProblem of ``domains/cloth_folding/``."""
    table = table or load_table()
    model = model or bundled_operators(table)
    _, test = paper_split(table)
    rows = table.rows_of(test[0])
    return build_problem(model, table.values[rows[0]],
                         goal_box(model, table.values[rows[-1]], DEFAULT_TOLERANCE))

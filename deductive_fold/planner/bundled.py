"""The models a plan uses when none are given: learned on the bundled data's paper split
with the defaults of ``deductive-fold learn`` (dense ranking, ranking pursuit) and
``deductive-fold operators learn`` (labels only name the operators), as ``make demo`` does.
Learning takes about a second; the result is kept for the process."""

import functools

from ..datasets import load_segments, load_table, paper_split


def learn_models(table, train, segments=None, seed=0):
    """(UtilityModel, OperatorModel) fitted on ``train`` videos of ``table``."""
    from ..operators import OperatorLearner
    from ..utility import UtilityModel

    utility = UtilityModel(ranking="dense", pursuit=True, seed=seed).fit(table, train)
    operators = OperatorLearner(seed=seed).fit(table, train, segments).model_
    return utility, operators


@functools.lru_cache(maxsize=4)
def bundled_models(seed=0):
    """The default models on the bundled data (cached): (utility, operators)."""
    table = load_table()
    train, _ = paper_split(table)
    return learn_models(table, train, load_segments(), seed)

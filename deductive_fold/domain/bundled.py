"""The bundled defaults, in one place: the models learned on the bundled data and the task
whose PDDL lives in ``domains/cloth_folding/``.

The default models are the estimators' own defaults (``UtilityModel()``: dense ranking,
every fluent, smoothness 10, as chosen by ``benchmarks/utility_selection.py``;
``OperatorLearner()``: k by silhouette, labels of ``actions.txt`` only to
name the operators) fitted on the paper's 30 training videos. ``make demo``, the CLI
verbs that learn when no model file is given, the examples, the benchmarks and the tests
all read them from here. They take a fraction of a second to learn and are kept for the
process (one per seed); treat them as read-only.

    utility, operators = bundled_models()
    models = learn_models(table, train, segments)   # the cached ones for the bundled split
    fp = bundled_task()                             # domains/cloth_folding/

The bundled task folds the shirt of the first test video (video 31) from its initial state
to the default goal box (``problem.GOAL_TOLERANCE``) around its final state. ``deductive-fold
domain --operators bundled --out-dir domains/cloth_folding`` (``make domains``)
regenerates it, and a test checks the files are in
sync with ``bundled_task``.
"""

import functools
from typing import NamedTuple

import numpy as np

from ..datasets import load_segments, load_table, paper_split
from ..operators import OperatorLearner
from ..utility import UtilityModel
from .problem import GOAL_TOLERANCE, build_problem, goal_box


class Models(NamedTuple):
    """A utility and operator model, and a phrase saying where they come from."""
    utility: object
    operators: object
    source: str


@functools.lru_cache(maxsize=1)
def _bundled_inputs():
    table = load_table()
    return table, paper_split(table)[0], load_segments()


def _is_bundled_split(table, train):
    ref_table, ref_train, _ = _bundled_inputs()
    return (list(table.fluent_names) == list(ref_table.fluent_names)
            and table.values.shape == ref_table.values.shape
            and np.array_equal(table.values, ref_table.values)
            and np.array_equal(table.videos, ref_table.videos)
            and np.array_equal(table.frames, ref_table.frames)
            and [int(v) for v in train] == list(ref_train))


def is_bundled(table, train, segments):
    """True if ``table``, ``train`` videos and ``segments`` are the bundled data (by
    content, wherever it was read from), its paper split and its ``actions.txt``: then the
    default models are the bundled ones."""
    return (segments is not None and list(segments) == list(_bundled_inputs()[2])
            and _is_bundled_split(table, train))


@functools.lru_cache(maxsize=4)
def _bundled_utility(seed):
    table, train, _ = _bundled_inputs()
    return UtilityModel(seed=seed).fit(table, train)


@functools.lru_cache(maxsize=4)
def _bundled_operators(seed):
    table, train, segments = _bundled_inputs()
    return OperatorLearner(seed=seed).fit(table, train, segments).model_


def default_utility(table, train, seed=0):
    """``UtilityModel(seed=seed)`` fitted on ``train`` videos of ``table`` (the cached
    bundled model when they are the bundled data's paper split)."""
    if _is_bundled_split(table, train):
        return _bundled_utility(seed)
    return UtilityModel(seed=seed).fit(table, train)


def default_operators(table, train, segments=None, seed=0):
    """``OperatorLearner(seed=seed)`` fitted on ``train`` videos of ``table``, ``segments``
    (labels, or None) naming the operators; the cached bundled model for the bundled data,
    its paper split and its labels."""
    if is_bundled(table, train, segments):
        return _bundled_operators(seed)
    return OperatorLearner(seed=seed).fit(table, train, segments).model_


def learn_models(table, train, segments=None, seed=0):
    """The default utility and operators on ``train`` videos of ``table``: a ``Models``
    (utility, operators, source)."""
    if is_bundled(table, train, segments):
        return Models(_bundled_utility(seed), _bundled_operators(seed),
                      "learned on the bundled data's paper split")
    return Models(default_utility(table, train, seed),
                  default_operators(table, train, segments, seed),
                  f"learned on videos {','.join(map(str, train))} of {table.source}")


def bundled_models(seed=0):
    """The default models on the bundled data's paper split (cached): (utility, operators)."""
    return _bundled_utility(seed), _bundled_operators(seed)


def bundled_task(model=None, table=None):
    """The FoldingProblem of ``domains/cloth_folding/``: with ``model`` (default: the
    bundled operators) on ``table`` (default: the bundled data)."""
    table = table or load_table()
    model = model or _bundled_operators(0)
    _, test = paper_split(table)
    rows = table.rows_of(test[0])
    return build_problem(model, table.values[rows[0]],
                         goal_box(model, table.values[rows[-1]], GOAL_TOLERANCE))

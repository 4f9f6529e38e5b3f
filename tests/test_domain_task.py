"""The start and goal of a task from what a person writes (``domain.task``): the library
functions the ``domain`` and ``plan`` verbs call."""

import numpy as np
import pytest

from deductive_fold.domain.problem import GOAL_TOLERANCE, goal_box
from deductive_fold.domain.task import held_out_start, parse_goal, start_state
from deductive_fold.errors import DataError
from deductive_fold.table import parse_fluent_vector, parse_state_ref


def test_start_from_a_state_a_vector_or_the_first_held_out_video(table, operators):
    s = start_state(table, operators, "36:0")
    assert s.label == "36:0" and s.ref == (36, 0)
    np.testing.assert_array_equal(s.fluents, table.state("36:0"))
    named = [f"{n}={float(v)!r}" for n, v in zip(operators.fluent_names, s.fluents)]
    v = start_state(None, operators, fluents=named[::-1])        # any order, no table needed
    assert v.label == "given fluents" and v.ref is None
    np.testing.assert_array_equal(v.fluents, s.fluents)
    first = min(set(table.video_ids()) - set(operators.training["videos"]))
    assert held_out_start(table, operators) == (first, 0) == start_state(table, operators).ref
    with pytest.raises(DataError, match="^give at most one of --from V:F and --fluents"):
        start_state(table, operators, "36:0", named, ("--from", "--fluents"))
    with pytest.raises(DataError, match=r"^--from: 'x' is not a state reference"):
        start_state(table, operators, "x", what=("--from", "--fluents"))
    with pytest.raises(DataError, match="no state 99:0"):
        start_state(table, operators, "99:0")


def test_goal_around_a_state_bounds_and_targets(table, operators):
    box, label = parse_goal(["31:27"], operators, table)
    assert label == "31:27"
    assert box.bounds == goal_box(operators, table.state("31:27"), GOAL_TOLERANCE).bounds
    around, label = parse_goal(None, operators, table, start_ref=(40, 0), tolerance=1.0,
                               fluents="all")
    final = table.rows_of(40)[-1]
    assert label == f"40:{int(table.frames[final])}" and set(around.bounds) == \
        set(operators.fluent_names)
    assert around.bounds == goal_box(operators, table.values[final], 1.0, "all").bounds
    given, label = parse_goal(["width=0.1:0.3", "height=0.2"], operators, table)
    assert label == "given bounds" and given.bounds["width"] == (0.1, 0.3)
    lo, hi = given.bounds["height"]
    assert lo < 0.2 < hi and pytest.approx((lo + hi) / 2) == 0.2
    neg, _ = parse_goal(["x_symmetry=-0.5:-0.1"], operators, table)
    assert neg.bounds == {"x_symmetry": (-0.5, -0.1)}


@pytest.mark.parametrize("tokens, start, words", [
    (None, None, "^--goal is needed when the initial state is a fluent vector"),
    (["wingspan=1:2"], None, "^--goal: unknown fluent 'wingspan'"),
    (["width=0.3:0.1"], None, "^--goal width: lower bound 0.3 exceeds upper bound 0.1"),
    (["width=abc"], None, "^--goal width: 'abc' is not a number"),
    (["width=inf"], None, "^--goal width: 'inf' is not finite"),
    (["width"], None, "^--goal: 'width' is not a state reference"),
    (["width=0.1", "31:0"], None, r"^--goal: '31:0' is not NAME=LO:HI or NAME=VALUE"),
])
def test_goal_errors_name_the_input(table, operators, tokens, start, words):
    with pytest.raises(DataError, match=words):
        parse_goal(tokens, operators, table, start, what="--goal")


def test_goal_needs_the_operators_fluents_in_the_table(table, operators):
    with pytest.raises(DataError, match=r"lacks the operator model's fluents \['hu7'\]"):
        parse_goal(["31:27"], operators, table.select_fluents(table.fluent_names[:11]))


def test_fluent_vectors_and_state_refs():
    names = ["a", "b", "c"]
    np.testing.assert_array_equal(parse_fluent_vector(["1", "2", "3e-1"], names), [1, 2, 0.3])
    np.testing.assert_array_equal(parse_fluent_vector(["c=3", "a=1", "b=2"], names), [1, 2, 3])
    for tokens, words in [(["1", "2"], "^x: 2 values given, the model has 3"),
                          (["a=1", "b=2"], "^x: missing values for c"),
                          (["a=1", "b=2", "d=4"], "^x: unknown fluent 'd'"),
                          (["1", "nan", "2"], "^x: non-finite value b=nan"),
                          (["1", "two", "3"], "^x: b='two' is not a number"),
                          # a bad value is named even when others are missing
                          (["a=abc"], "^x: a='abc' is not a number"),
                          (["a=1", "a=2", "b=2", "c=3"], "^x: a is given twice")]:
        with pytest.raises(DataError, match=words):
            parse_fluent_vector(tokens, names, "x")
    assert parse_state_ref(" 3:12 ") == (3, 12)
    with pytest.raises(DataError, match=r"^--state: '3-12' is not a state reference"):
        parse_state_ref("3-12", "--state")

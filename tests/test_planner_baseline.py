"""The paper's greedy baseline on a small hand-made space whose greedy answer is known.

Two fluents (a, b), goal vector (2, 1), distances in units of 1. ``push`` was demonstrated
twice: from (0, 0) it moved a by +1, from (2, 0) it moved b by +1; ``lift`` once: from
(0, 0) it moved b by +2. Best-first by distance to the goal, each operator taking the change
of its member nearest to the state:

    expansion 1 (0, 0): push -> (1, 0) d 1.41, lift -> (0, 2) d 2.24
    expansion 2 (1, 0): push (members at distance 1 and 1: the first) -> (2, 0) d 1,
                        lift -> (1, 2) d 1.41
    expansion 3 (2, 0): push (nearest member: the one from (2, 0)) -> (2, 1) d 0

so the plan is push, push, push, and its last push changes b, not a.
"""

from fractions import Fraction

import numpy as np
import pytest

from deductive_fold.errors import ModelError
from deductive_fold.planner.baseline import Examples, greedy_plan
from deductive_fold.planner.space import NO_HI, NO_LO, FluentSpace

GOAL = np.array([2.0, 1.0])


def _full(value):
    a = np.empty((2, 2), dtype=object)
    a.fill(value)
    return a


def _space(push_a_max=None):
    """Exact states; push adds 1 to a, lift 2 to b; ``push_a_max``: push's precondition
    region a <= that."""
    hi = _full(NO_HI)
    if push_a_max is not None:
        hi[0, 0] = Fraction(push_a_max).limit_denominator(10)
    offset = np.array([[Fraction(1), Fraction(0)], [Fraction(0), Fraction(2)]], dtype=object)
    return FluentSpace(fluent_names=["a", "b"], operator_names=["push", "lift"], scale=10,
                       initial=np.array([Fraction(0), Fraction(0)], dtype=object),
                       factor=_full(Fraction(1)), offset=offset, region_lo=_full(NO_LO),
                       region_hi=hi, bound_lo=_full(NO_LO), bound_hi=_full(NO_HI))


EXAMPLES = Examples(operator_names=["push", "lift"],
                    starts=[np.array([[0.0, 0.0], [2.0, 0.0]]), np.array([[0.0, 0.0]])],
                    deltas=[np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([[0.0, 2.0]])],
                    relevant=np.ones((2, 2), bool), scale=np.ones(2))


def test_greedy_finds_the_known_plan():
    res = greedy_plan(_space(), EXAMPLES, GOAL, max_expansions=50)
    assert res.plan == ["push", "push", "push"]
    assert np.allclose(res.states, [[0, 0], [1, 0], [2, 0], [2, 1]])
    assert res.distance == 0.0 and not res.reached_box
    assert res.expansions == 50          # no goal box: it searches on, finds nothing nearer


def test_greedy_stops_in_the_goal_box_and_at_the_expansion_limit():
    box = {"a": (1.5, 2.5), "b": (0.5, 1.5)}
    res = greedy_plan(_space(), EXAMPLES, GOAL, goal_box=box)
    assert res.plan == ["push", "push", "push"] and res.reached_box and res.expansions == 3
    short = greedy_plan(_space(), EXAMPLES, GOAL, max_expansions=2)
    assert short.plan == ["push", "push"] and short.distance == pytest.approx(1.0)
    assert not short.reached_box


def test_greedy_respects_the_space_when_asked():
    """With push allowed only where a <= 1.5, the third push of the known plan is not
    applicable at (2, 0), lift from there does not come nearer, and no other state with
    a <= 1.5 lets push take the member that moves b: the nearest state stays (2, 0).
    "any" (the paper's planner) ignores the region."""
    space = _space(push_a_max=1.5)
    anywhere = greedy_plan(space, EXAMPLES, GOAL, max_expansions=50, applicability="any")
    assert anywhere.plan == ["push", "push", "push"]
    res = greedy_plan(space, EXAMPLES, GOAL, max_expansions=50, applicability="space")
    assert res.plan == ["push", "push"] and res.distance == pytest.approx(1.0)


def test_greedy_weights_and_restricted_examples():
    # only fluent a counts: (2, 0) after two pushes is at distance 0 (with b: 1)
    res = greedy_plan(_space(), EXAMPLES, GOAL, weights=[1.0, 0.0], max_expansions=2)
    assert res.plan == ["push", "push"] and res.distance == 0.0
    lift_only = _space().restrict(["lift"])
    res = greedy_plan(lift_only, EXAMPLES, GOAL, max_expansions=5)
    assert set(res.plan) <= {"lift"}
    for bad in (dict(applicability="maybe"), dict(max_expansions=0)):
        with pytest.raises(ModelError):
            greedy_plan(_space(), EXAMPLES, GOAL, **bad)

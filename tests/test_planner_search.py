"""The search: beam search with dynamic programming reaches the exhaustive optimum, the
fluent space is exactly the domain's Problem (the utility's fast path: test_utility_evaluator)."""

import numpy as np
import pytest

from deductive_fold.domain.problem import exact
from deductive_fold.errors import ModelError
from deductive_fold.planner.search import BEAM_WIDTH, search_plans
from deductive_fold.planner.space import FluentSpace, physical_bounds


@pytest.fixture(scope="module")
def spaces(models, table, split):
    _, ops = models
    return {v: FluentSpace.from_operators(ops, table.values[table.rows_of(v)[0]])
            for v in split[1]}


@pytest.fixture(scope="module")
def view(models, spaces):
    utility, _ = models
    return utility.evaluator(next(iter(spaces.values())).fluent_names)


@pytest.mark.parametrize("depth", [1, 2, 3, 4, 5])
def test_beam_equals_exhaustive_on_the_15_test_videos(spaces, view, depth):
    for v, space in spaces.items():
        ex = search_plans(space, view, "exhaustive", max_depth=depth)
        beam = search_plans(space, view, "beam", beam_width=BEAM_WIDTH, max_depth=depth)
        assert beam.utility[beam.best] == pytest.approx(ex.utility[ex.best], abs=1e-9), v
        # an unlimited beam is exact dynamic programming: the same plan, tie-breaks included
        dp = search_plans(space, view, "beam", beam_width=10 ** 6, max_depth=depth)
        assert dp.plan(dp.best) == ex.plan(ex.best), v
        assert dp.n_nodes <= ex.n_nodes


@pytest.fixture(scope="module")
def additive_spaces(table, split):
    """Spaces of mean-change operators: their effects commute, so orders merge."""
    from deductive_fold.datasets import load_segments
    from deductive_fold.operators import OperatorLearner

    ops = OperatorLearner(linear_effects=False).fit(table, split[0], load_segments()).model_
    # without the data's limits on repeating a fold, which leave a narrow beam little to miss
    return {v: FluentSpace.from_operators(ops, table.values[table.rows_of(v)[0]],
                                          occurrences=False)
            for v in split[1]}


def test_dynamic_programming_merges_orders(additive_spaces, view):
    merged = 0
    for space in additive_spaces.values():
        ex = search_plans(space, view, "exhaustive", max_depth=5)
        dp = search_plans(space, view, "beam", beam_width=10 ** 6, max_depth=5)
        merged += dp.merged
        # distinct states: DP keeps each once, exhaustive enumerates every order
        assert dp.n_nodes == len({space.key(s) for s in ex.states})
    assert merged > 0


def test_a_narrow_beam_misses_and_the_default_does_not(spaces, view):
    """The beam's width matters: 16 (the old default) loses the best 6-step plan on most
    test videos, the default width finds it on all (in the spaces without the sleeves'
    order, which leaves a narrow beam less to miss)."""
    missed = 0
    for space in spaces.values():
        space = FluentSpace.from_operators(space.cost_model, space.to_float(space.initial),
                                           order=False)
        ex = search_plans(space, view, "exhaustive", max_depth=6)
        narrow = search_plans(space, view, "beam", beam_width=16, max_depth=6)
        wide = search_plans(space, view, "beam", max_depth=6)
        missed += narrow.utility[narrow.best] < ex.utility[ex.best] - 1e-9
        assert wide.plan(wide.best) == ex.plan(ex.best)
    assert missed > 0


def test_best_plan_replays_and_respects_the_physical_bounds(spaces, view, models):
    _, ops = models
    lengths = [n for n in ops.fluent_names if n in physical_bounds(ops.fluent_names)]
    assert lengths == ["thickness", "width", "height"]
    for space in spaces.values():
        res = search_plans(space, view, max_depth=10)
        states, ok = space.replay(res.plan(res.best))
        assert all(ok)
        assert (states[-1] == res.states[res.best]).all()
        for n in lengths:
            assert (space.to_float(res.states)[:, space.fluent_names.index(n)] >= 0).all()
    free = FluentSpace.from_operators(ops, next(iter(spaces.values())).to_float(
        next(iter(spaces.values())).initial), bounds="none")
    res = search_plans(free, view, max_depth=10)
    assert res.n_nodes >= search_plans(next(iter(spaces.values())), view, max_depth=10).n_nodes


def test_step_cost_prefers_shorter_plans(spaces, view):
    space = spaces[31]
    free = search_plans(space, view, max_depth=10)
    costly = search_plans(space, view, max_depth=10, step_cost=2.0)
    assert len(costly.plan(costly.best)) < len(free.plan(free.best))
    assert costly.score(costly.best) >= free.utility[free.best] - 2.0 * free.depth[free.best]


def test_exhaustive_refuses_what_it_cannot_enumerate(spaces, view):
    with pytest.raises(ModelError, match="exhaustive"):
        search_plans(spaces[31], view, "exhaustive", max_depth=8, max_nodes=5)
    for bad in (dict(mode="astar"), dict(beam_width=0), dict(max_depth=-1),
                dict(step_cost=-1.0), dict(step_cost=float("nan"))):
        with pytest.raises(ModelError):
            search_plans(spaces[31], view, **bad)


def test_space_is_the_domain_problem(models, table):
    """from_operators and from_problem(the Problem make_plan validates against) agree."""
    from deductive_fold.domain import goal_box
    from deductive_fold.planner.plan import planning_problem

    _, ops = models
    x0 = table.state("36:0")
    for applicability in ("region", "cost"):
        space = FluentSpace.from_operators(ops, x0, applicability=applicability)
        fp = planning_problem(ops, space, goal_box(ops, x0).bounds)
        back = FluentSpace.from_problem(fp.problem)
        assert back.scale == space.scale and back.operator_names == space.operator_names
        assert back.fluent_names == space.fluent_names      # flat extents are static
        assert (back.factor == space.factor).all() and (back.offset == space.offset).all()
        assert (back.initial == space.initial).all()
        assert (space.factor != 1).any()                   # state-dependent effects
        rng = np.random.default_rng(0)
        dx = space.to_exact(rng.integers(-3000, 3000, (300, space.n_fluents)).ravel()
                            / 10 ** 4).reshape(300, -1)
        # the counters too: sleeves out 0 to 2, each operator used 0 to 3 times
        dc = rng.integers(-2, 2, (300, len(space.counter_names))).astype(object)
        X = space.initial + np.hstack([dx, dc])
        assert back.counter_names == space.counter_names
        assert space.counter_names[0] == "sleeve_out" and space.initial[space.n_fluents] == 2
        assert (back.applicable(X) == space.applicable(X)).all()
        assert space.applicable(X).any() and not space.applicable(X).all()
        if applicability == "region":
            # the state bounds are preconditions of the Problem's actions: box bounds there
            ok = space.applicable(X)
            assert (ok == back.applicable(X)).all()


def _ops():
    from deductive_fold.domain.bundled import bundled_models
    return bundled_models()[1]


def _x0():
    from deductive_fold.datasets import load_table
    return load_table().state("31:0")


def test_exact_states_round_as_the_domain():
    space = FluentSpace.from_operators(_ops(), _x0())
    rng = np.random.default_rng(1)
    values = list(rng.normal(0, 3, 300)) + [0.00125, -0.00125, 0.00135, 2.5e-5, 0.99995, -7.5e-5]
    for rounding in ("nearest", "down", "up"):
        got = space.to_exact(np.array(values), rounding)
        assert list(got) == [exact(x, 4, rounding) for x in values]



# pants of the cloth world, 1.07 m wide flat, after two half folds: wider than any cloth
# the utility was trained on (its width term is flat above 0.80 m)
WIDE = dict(thickness=0.0322, width=1.0598, height=0.1335, x_symmetry=0.4368,
            y_symmetry=0.473, hu1=3.1854, hu2=9.1046, hu3=12.4852, hu4=15.0274, hu5=-29.9734,
            hu6=-20.0992, hu7=-28.7846)


@pytest.mark.parametrize("mode", ["beam", "exhaustive"])
def test_a_step_that_gains_little_is_taken_when_the_next_makes_up_for_it(models, mode):
    utility, ops = models
    x = ops.as_state(WIDE)
    space = FluentSpace.from_operators(ops, x, flat={"width": 1.0661, "height": 0.5197},
                                       sleeves=0)       # pants
    view = utility.evaluator(space.fluent_names)
    g = 0.5
    res = search_plans(space, view, mode, max_depth=3, min_gain=g)
    path = res.plan(res.best)
    assert path[:2] == ["fold_half_h", "fold_half_h"]
    # the first fold gains less than the minimum (0.31), the two together more than twice it
    U = [float(res.utility[0])]
    node, chain = res.best, []
    while node > 0:
        chain.append(float(res.utility[node]))
        node = int(res.parent[node])
    U += chain[::-1]
    gains = np.diff(U)
    assert 0 <= gains[0] < g and gains[0] + gains[1] >= 2 * g
    # every step of the plan gains the minimum or makes up for the one before
    for k, gk in enumerate(gains):
        assert gk >= g - 1e-9 or (gk >= 0 and k + 1 < len(gains)
                                  and gk + gains[k + 1] >= 2 * g - 1e-9)
    # nodes that owe gain end no plan, and there are some
    assert res.owed.any() and not res.owed[res.best]
    # the short first fold alone is no plan
    one = search_plans(space, view, mode, max_depth=1, min_gain=g)
    assert one.plan(one.best) == []

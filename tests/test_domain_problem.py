import math
import re
from fractions import Fraction

import numpy as np
import pytest

from deductive_fold.domain import build_problem, goal_box, read_pddl, write_pddl
from deductive_fold.domain import pddl as pddl_mod
from deductive_fold.domain.pddl import PDDLRoundTripError, compare, pddl_text
from deductive_fold.domain.problem import GoalBox, exact, pddl_name
from deductive_fold.errors import DataError


@pytest.fixture(scope="module")
def model(operators):
    return operators


@pytest.fixture(scope="module")
def task(model, table):
    return build_problem(model, table.state("31:0"), goal_box(model, table.state("31:27")))


def test_exact_numbers():
    assert exact(0.0151435) == Fraction(151, 10000)
    assert exact(0.01515, rounding="down") == Fraction(151, 10000)
    assert exact(0.01511, rounding="up") == Fraction(152, 10000)
    assert exact(-24.61085) == Fraction(-246108, 10000)       # half to even
    assert exact(Fraction(1, 3), 2) == Fraction(33, 100)
    with pytest.raises(DataError, match="non-finite"):
        exact(float("nan"))


def test_pddl_names():
    assert pddl_name("x-Symmetry") == "x_symmetry"
    assert pddl_name("1st fold") == "f_1st_fold"
    assert pddl_name("and") == "and_"
    assert pddl_name("width", taken={"width"}) == "width_2"


def test_problem_structure(model, task, table):
    p = task.problem
    assert [str(t) for t in p.user_types] == ["garment", "sleeve"]
    assert [o.name for o in p.all_objects] == ["shirt", "left_sleeve", "right_sleeve"]
    counts = [f"folds_{n}" for n in model.names]
    numeric = [f for f in p.fluents if not f.type.is_bool_type()]
    assert [f.name for f in numeric] == model.fluent_names + ["flat_width", "flat_height"] + counts
    assert all(f.type.is_real_type() and [str(s.type) for s in f.signature] == ["garment"]
               for f in numeric)
    out, = [f for f in p.fluents if f.type.is_bool_type()]
    assert out.name == "sleeve_out" and [str(s.type) for s in out.signature] == ["sleeve"]
    assert [a.name for a in p.actions] == model.names
    limits = model.occurrence_limits()
    x = table.state("31:0")
    for op in model:
        a = task.action_of[op.name]
        assert task.operator_name(a.name) == op.name
        sleeve = "sleeve" in op.name
        # the region's bounds, the sleeve it takes (or, for any other fold, that every
        # sleeve is folded: the demonstrations' order), the limit of its uses
        assert [str(q.type) for q in a.parameters] == ["garment"] + ["sleeve"] * sleeve
        assert len(a.preconditions) == 2 * int(op.region_mask.sum()) + 1 + 1
        texts = [str(c) for c in a.preconditions]
        assert f"(folds_{op.name}(g) <= {limits[op.name] - 1})" in texts
        assert ("sleeve_out(s)" in texts) == sleeve
        assert ("Forall (sleeve s) (not sleeve_out(s))" in texts) == (not sleeve)
        assert any(str(e) == "sleeve_out(s) := false" for e in a.effects) == sleeve
        lo, hi = op.region()
        for j in np.flatnonzero(op.region_mask):
            n = model.fluent_names[j]
            if n in ("width", "height"):          # relative to the flat extent
                assert f"(({exact(lo[j], 4, 'down')} * flat_{n}(g)) <= {n}(g))" in texts
            else:
                assert f"({exact(lo[j], 4, 'down')} <= {n}(g))" in texts
                assert f"({n}(g) <= {exact(hi[j], 4, 'up')})" in texts
        eo = task.effects[op.name]
        for e in a.effects:
            if e.fluent.fluent().name not in model.fluent_names:
                continue
            j = model.fluent_names.index(e.fluent.fluent().name)
            if op.effect_slope[j]:
                assert e.is_assignment() and eo.factor[j] == exact(1 + op.effect_slope[j])
            elif model.fluent_names[j] not in ("width", "height"):
                d = exact(op.effect_intercept[j])
                assert (e.is_increase() and e.value.constant_value() == d) or \
                       (e.is_decrease() and -e.value.constant_value() == d)
    for n, v in zip(model.fluent_names, x):
        assert task.initial[n] == exact(v)
        assert p.initial_value(task.fluent_of[n](task.garment)).constant_value() == exact(v)


def test_every_number_is_an_exact_four_place_decimal(task):
    values = [v.constant_value() for v in task.problem.initial_values.values()]
    def constants(e):
        return [e.constant_value()] if e.is_constant() else [
            v for x in e.args for v in constants(x)]

    for a in task.problem.actions:
        values += [v for e in a.effects for v in constants(e.value)
                   if not e.value.is_bool_constant()]
        for c in a.preconditions:
            values += constants(c)
    values = [v for v in values if not isinstance(v, bool)]     # the sleeves' predicate
    assert values and all(isinstance(v, (int, Fraction)) and 10000 % Fraction(v).denominator == 0
                          for v in values)     # the counts are whole numbers


def test_goal_box_defaults_to_agreeing_fluents(model, table):
    target = table.state("31:27")
    box = goal_box(model, target)
    assert box.fluents == model.demonstrations["goal_fluents"] == ["width", "height"]
    j = model.fluent_names.index("width")
    half = 2 * model.demonstrations["final_std"][j]
    assert box.bounds["width"] == pytest.approx((target[j] - half, target[j] + half))
    assert box.contains(target, model.fluent_names)
    assert len(goal_box(model, target, 1.0, "all").bounds) == 12
    assert goal_box(model, target, 0.5, ["thickness"]).fluents == ["thickness"]
    with pytest.raises(DataError, match="unknown fluent"):
        goal_box(model, target, 1.0, ["wingspan"])
    with pytest.raises(DataError, match="bounds"):
        GoalBox({"width": (0.5, 0.1)})


def test_exact_simulation_follows_the_model(model, task, table):
    plan = [model.names[1], model.names[2]]
    states = task.simulate(plan)
    x = table.state("31:0")
    flat = dict(zip(table.fluent_names, x))       # the task starts flat
    for op in plan:
        x = model.operator(op).apply(x, flat)
    assert len(states) == 3
    assert np.allclose([float(states[-1][n]) for n in model.fluent_names], x, atol=1e-3)


def test_pddl_round_trip(task, tmp_path):
    domain, problem = write_pddl(task.problem, tmp_path / "pddl")
    text = domain.read_text() + problem.read_text()
    assert "(:action fold_sleeve" in text and "(increase" in text and "(decrease" in text
    assert "(assign (height ?g)" in text and "(flat_width shirt)" in text
    assert not re.search(r"\d[eE][-+]?\d", text)          # no scientific notation
    back = read_pddl(domain, problem)
    assert compare(task.problem, back) is None
    # written again, the same text (UP's reader names the problem after the file's header)
    (d1, p1), (d2, p2) = pddl_text(task.problem), pddl_text(back)
    # UP's writer and reader swap the two terms of a sum with the flat extent: the same
    # sums, constants and names (compare above says the Problems are equal)
    def tokens(text):
        return sorted(" ".join(text.splitlines()[1:]).replace("(", " ").replace(")", " ")
                      .split())
    assert tokens(d1) == tokens(d2)
    assert p1.splitlines()[2:] == p2.splitlines()[2:]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]   # temp dir gone


def test_compare_sees_a_difference(task, model, table):
    other = build_problem(model, table.state("31:0"),
                          goal_box(model, table.state("31:27"), tolerance=1.0))
    assert "goals differ" in compare(task.problem, other.problem)
    other = build_problem(model, table.state("32:0"), goal_box(model, table.state("31:27")))
    assert "initial values differ" in compare(task.problem, other.problem)


def test_write_keeps_other_files_and_fails_atomically(task, tmp_path, monkeypatch):
    out = tmp_path / "dom"
    out.mkdir()
    (out / "README.md").write_text("kept")
    write_pddl(task.problem, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(before) == {"README.md", "domain.pddl", "problem.pddl"}
    monkeypatch.setattr(pddl_mod, "compare", lambda a, b: "fluents differ: (injected)")
    with pytest.raises(PDDLRoundTripError, match="does not read back") as exc:
        write_pddl(task.problem, out)
    # the message names the output, not the removed temporary copy
    assert str(exc.value).startswith(f"{out}: nothing written; {out / 'problem.pddl'}:")
    with pytest.raises(PDDLRoundTripError):
        write_pddl(task.problem, tmp_path / "fresh")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dom"]      # no fresh, no temp


def test_write_into_a_file_path_is_a_data_error(task, tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(DataError, match="not a directory"):
        write_pddl(task.problem, f)
    with pytest.raises(DataError, match="not found"):
        read_pddl(tmp_path / "d.pddl", tmp_path / "p.pddl")


def test_exact_bounds_by_hand():
    from deductive_fold.domain.problem import exact_bounds

    got = exact_bounds(["thickness", "width", "height"], {"width": (0.00005, math.inf)},
                       {"width": (0.12345, 1.5), "height": (0.1, 0.2)}, digits=4)
    # state bounds round inwards in table units, support bounds inwards in model units
    assert got == {"width": (Fraction(1, 10000), math.inf, Fraction(1235, 10000),
                             Fraction(3, 2)),
                   "height": (-math.inf, math.inf, Fraction(1, 10), Fraction(1, 5))}


def test_the_planners_variant_of_the_problem(model, table):
    """Only the given operators, in the given order; state bounds and the cost condition
    as preconditions; an unknown operator is an error."""
    from deductive_fold.errors import ModelError

    goal = goal_box(model, table.state("31:27"))
    names = [model.names[2], model.names[0]]
    fp = build_problem(model, table.state("31:0"), goal, operators=names,
                       state_bounds={"width": (0.0, math.inf)})
    assert list(fp.action_of) == names == list(fp.effects)
    assert [a.name for a in fp.problem.actions] == [pddl_name(n) for n in names]
    plain = build_problem(model, table.state("31:0"), goal)
    j = model.fluent_names.index("width")
    for n in names:     # a bound on the state an action makes, where it changes width
        extra = len(fp.action_of[n].preconditions) - len(plain.action_of[n].preconditions)
        assert extra == (1 if fp.effects[n].changes[j] else 0)
    cost = build_problem(model, table.state("31:0"), goal, applicability="cost", max_cost=3.0,
                         occurrences=False)
    # the cost condition, and a sleeve fold's sleeve (any other fold's: no sleeve out)
    assert all(len(a.preconditions) == 2 for a in cost.problem.actions)
    with pytest.raises(ModelError, match="no operator 'fold_nope'"):
        build_problem(model, table.state("31:0"), goal, operators=["fold_nope"])
    with pytest.raises(ModelError, match="max_cost"):
        build_problem(model, table.state("31:0"), goal, applicability="cost")

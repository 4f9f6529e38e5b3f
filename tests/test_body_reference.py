"""A garment's body as the reference of the folds after its sleeves, and what its sleeve
folds take (``FluentScales.references``): learned from the demonstrations, carried into the
planner's space and the PDDL alike, and checked against the cloth world."""

from dataclasses import replace
from fractions import Fraction

import numpy as np
import pytest

from deductive_fold.domain import GarmentFacts, build_problem, goal_box
from deductive_fold.errors import SchemaError
from deductive_fold.operators.groups import in_group
from deductive_fold.operators.model import load_operators
from deductive_fold.planner.space import FluentSpace
from deductive_fold.world.folding import Cloth
from deductive_fold.world.garments import make_garment
from deductive_fold.world.measure import cloth_fluents
from deductive_fold.world.primitives import primitive


def sleeve_names(ops):
    return [n for n in ops.names if in_group(n, "sleeve")]


def test_the_body_ratio_is_the_demonstrations_body(operators, table):
    """The median, over the training videos, of the extents (per flat extent) at the end of
    each video's last sleeve fold."""
    ratio = operators.scales.body_ratio
    assert set(ratio) == {"width", "height"}
    ends = []
    members = [m for n in sleeve_names(operators) for m in operators.operator(n).members]
    last = {}
    for m in members:
        v, rest = m.split(":", 1)
        end = int(rest.split(":")[-1])
        last[int(v)] = max(last.get(int(v), -1), end)
    names = list(table.fluent_names)
    for v, f in last.items():
        rows = table.rows_of(v)
        first = table.values[rows[0]]
        at = table.values[[r for r in rows if table.frames[r] == f][0]]
        ends.append([at[names.index(n)] / first[names.index(n)] for n in ("width", "height")])
    assert len(ends) >= 20
    assert [ratio["width"], ratio["height"]] == pytest.approx(np.median(ends, axis=0))
    # a t-shirt's sleeves take about a third of the extent across them, little of the other
    assert 0.55 < ratio["height"] < 0.8 < ratio["width"] < 1.0


def test_the_model_file_keeps_the_body_ratio(operators, tmp_path):
    path = operators.save(tmp_path / "ops.json")
    back = load_operators(path)
    assert back.scales.body_ratio == pytest.approx(operators.scales.body_ratio)
    import json
    doc = json.loads(path.read_text())
    del doc["scales"]["body_ratio"]                        # a file written before it
    (tmp_path / "old.json").write_text(json.dumps(doc))
    old = load_operators(tmp_path / "old.json")
    assert old.scales.body_ratio is None
    facts = GarmentFacts.from_kind("long-sleeve-shirt", seed=1)
    assert old.scales.references(facts) == facts.flat      # then the flat extents alone
    for bad, what in (({"width": 0.0}, "body_ratio.width"), ({"hu1": 0.5}, "body_ratio"),
                      ([0.9], "body_ratio")):
        doc["scales"]["body_ratio"] = bad
        (tmp_path / "bad.json").write_text(json.dumps(doc))
        with pytest.raises(SchemaError, match=what):
            load_operators(tmp_path / "bad.json")


def test_references_of_a_garment(operators):
    r = operators.scales.body_ratio
    facts = GarmentFacts.from_kind("long-sleeve-shirt", seed=1)
    ref = operators.scales.references(facts)
    sleeves = [operators.operator(n) for n in sleeve_names(operators)]
    for n in ("width", "height"):
        assert ref[n] == facts.flat[n]
        assert ref[f"body_ref_{n}"] == pytest.approx(facts.body[n] / r[n])
        # the model's two sleeve folds, each with the extra, take the flat extent to the body
        j = operators.fluent_names.index(n)
        z, eps = 1.0, ref[f"sleeve_extra_{n}"] / facts.flat[n]
        for op in sleeves:
            z = z + op.effect_intercept[j] + op.effect_slope[j] * z + eps
        assert z * facts.flat[n] == pytest.approx(facts.body[n])
    # the arms: each sleeve fold takes a fifth of the flat width besides the learned change
    assert ref["sleeve_extra_width"] < -0.15 * facts.flat_width
    # without the operators' response, the extra is the body ratio's share per sleeve
    bare = replace(operators.scales, sleeve_response=None).references(facts)
    assert bare["sleeve_extra_width"] == pytest.approx(
        (facts.body_width - r["width"] * facts.flat_width) / 2)
    towel = operators.scales.references(GarmentFacts.from_kind("towel", seed=1))
    assert "sleeve_extra_width" not in towel and "body_ref_width" in towel
    seen = GarmentFacts.from_state({"width": 0.8, "height": 0.7})     # no body known
    assert operators.scales.references(seen) == seen.flat
    assert operators.scales.references(ref) == ref          # a plan's dict as it is


def test_sleeve_folds_measure_the_flat_garment_the_others_its_body(operators):
    facts = GarmentFacts.from_kind("long-sleeve-shirt", seed=1)
    ref = operators.scales.references(facts)
    j = operators.fluent_names.index("width")
    for op in operators:
        div, extra = op.divisor(facts), op.extra(facts)
        if in_group(op.name, "sleeve"):
            assert div[j] == ref["width"] and extra[j] == ref["sleeve_extra_width"]
        else:
            assert div[j] == pytest.approx(ref["body_ref_width"]) and not extra.any()
    x = np.array(operators.demonstrations["final_mean"], float)
    name = sleeve_names(operators)[0]
    op = operators.operator(name)
    a, b = op.law(x, facts)
    z = x / op.divisor(facts)
    assert op.delta(x, facts) == pytest.approx((a + b * z) * op.divisor(facts)
                                               + op.extra(facts))


def sleeves_and_body(operators, kind, seed, body=True):
    """(the space's width and height after both sleeve folds, the cloth world's); without
    ``body``, for the garment known by its flat extents alone."""
    g = make_garment(kind, seed=seed)
    cloth = Cloth.lay_flat(g)
    x0 = cloth_fluents(cloth)
    for side in ("left", "right"):
        cloth = primitive(f"fold_{side}_sleeve").plan(cloth).apply(cloth)
    actual = cloth_fluents(cloth)
    facts = GarmentFacts.from_garment(g)
    if not body:
        facts = GarmentFacts.from_state(facts.flat, facts.sleeves, kind)
    space = FluentSpace.from_operators(operators, x0, flat=facts, order=False,
                                       bounds="none")
    x = space.initial
    for n in sleeve_names(operators):
        x = space.step(x, n)
    got = dict(zip(space.fluent_names, space.to_float(x)))
    return ([got["width"], got["height"]],
            sorted([actual["width"], actual["height"]], reverse=True))


@pytest.mark.parametrize("kind, seed", [("long-sleeve-shirt", 1), ("long-sleeve-shirt", 3),
                                        ("t-shirt", 2)])
def test_the_sleeve_folds_are_predicted_to_leave_the_body(operators, kind, seed):
    """What the planner predicts both sleeve folds leave is the garment's body within 10%
    of each extent (the learned changes alone leave a long-sleeve shirt 40% too wide)."""
    predicted, actual = sleeves_and_body(operators, kind, seed)
    assert predicted == pytest.approx(actual, rel=0.1)
    if kind == "long-sleeve-shirt":
        unaware, _ = sleeves_and_body(operators, kind, seed, body=False)
        assert unaware[0] > 1.3 * actual[0]


def test_the_space_and_the_problem_hold_the_same_numbers(operators):
    """A garment with a body: the Problem has the body references and sleeve extras as
    static fluents, its actions say what the space does (from_problem reads the same
    factors and offsets), and UP's simulation of a plan reaches the space's states."""
    facts = GarmentFacts.from_kind("long-sleeve-shirt", seed=1)
    x0 = np.array(operators.demonstrations["final_mean"], float)
    x0[operators.fluent_names.index("width")] = facts.flat_width
    x0[operators.fluent_names.index("height")] = facts.flat_height
    goal = goal_box(operators, x0)
    fp = build_problem(operators, x0, goal, flat=facts, order=False, occurrences=False)
    statics = {f.name for f in fp.problem.fluents}
    assert {"body_ref_width", "body_ref_height", "sleeve_extra_width",
            "sleeve_extra_height", "flat_width"} <= statics
    space = FluentSpace.from_operators(operators, x0, flat=facts, order=False,
                                       occurrences=False, bounds="none")
    back = FluentSpace.from_problem(fp.problem)
    for name in operators.names:
        i, k = space.index(name), back.operator_names.index(name)
        m = len(space.fluent_names)
        assert list(back.factor[k][:m]) == list(space.factor[i][:m])
        assert list(back.offset[k][:m]) == list(space.offset[i][:m])
    plan = sleeve_names(operators) + ["fold_half_h"]
    states = fp.simulate(plan)
    x = space.initial
    for name in plan:
        x = space.step(x, name)
    assert [states[-1][n] for n in space.fluent_names] == list(x[:len(space.fluent_names)])
    assert all(isinstance(v, Fraction) for v in states[-1].values())


def test_a_garment_known_by_its_flat_state_plans_as_before(operators):
    """No body known (a real video's first key frame): no body reference, no extras, and
    the Problem has the flat extents only."""
    x0 = np.array(operators.demonstrations["final_mean"], float)
    facts = GarmentFacts.from_state(dict(zip(operators.fluent_names, x0)))
    fp = build_problem(operators, x0, goal_box(operators, x0), flat=facts)
    names = {f.name for f in fp.problem.fluents}
    assert not any(n.startswith(("body_ref_", "sleeve_extra_")) for n in names)
    for op in operators:
        assert list(op.divisor(facts)) == list(operators.scales.divisor(facts))
        assert not op.extra(facts).any()


def test_a_garment_with_sleeves_has_two():
    from deductive_fold.domain.problem import SLEEVE_OBJECTS
    from deductive_fold.operators.model import SLEEVES

    assert SLEEVES == len(SLEEVE_OBJECTS)


def test_the_extra_is_the_garments_whichever_sleeve_is_left(operators):
    """Planning again with one sleeve out (the loop's re-plans) gives the sleeve fold left
    the same extra as the first plan gave each; with none out there is none."""
    facts = GarmentFacts.from_kind("long-sleeve-shirt", seed=1)
    op = operators.operator(sleeve_names(operators)[-1])
    assert list(op.extra(replace(facts, sleeves=1))) == list(op.extra(facts))
    assert not op.extra(replace(facts, sleeves=0)).any()


def test_a_plan_with_a_bad_body_reference_is_a_one_line_error(run_cli, tmp_path):
    import json

    path = tmp_path / "plan.json"
    assert run_cli("plan", "--garment", "towel", "--seed", "1", "--no-validate",
                   "-o", path)[0] == 0
    doc = json.loads(path.read_text())
    assert doc["settings"]["flat"]["body_ref_width"] > doc["settings"]["flat"]["width"]
    doc["settings"]["flat"]["body_ref_width"] = -0.5
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    rc, _, err = run_cli("how", bad)
    assert rc == 2
    assert "body reference of width (body_ref_width) must be a length > 0, got -0.5" in err
    assert len(err.strip().splitlines()) == 1


def test_the_plans_line_on_the_body_says_what_the_plan_holds():
    from deductive_fold.cli.plan import body_line

    towel = {"width": 0.687, "body_ref_width": 0.758, "height": 0.449,
             "body_ref_height": 0.673}
    line = body_line(towel, 0)
    assert line.startswith("the garment's body is known: its folds measure width against "
                           "0.758 m and height against 0.673 m")
    assert "sleeve fold" not in line and "0.687 m and 0.449 m" in line
    shirt = {**towel, "sleeve_extra_width": -0.254, "sleeve_extra_height": -0.006}
    assert "the folds after the sleeves" in body_line(shirt, 2)
    assert "changes width by -0.254 m and height by -0.006 m" in body_line(shirt, 2)
    assert body_line({"width": 0.7, "height": 0.6}, 2) == ""       # no body known

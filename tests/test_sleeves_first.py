"""The demonstrations' order of folds as a rule of the domain: every sleeve is folded before
any other fold (all 30 training videos do so), stated in the PDDL, kept by the planner's
fluent space exactly as by UP's validator, and lifted for a plan only when no plan that
keeps it folds every sleeve."""

from fractions import Fraction

import numpy as np
import pytest

from deductive_fold.domain import GarmentFacts, build_problem, goal_box
from deductive_fold.domain.problem import SLEEVE_PREDICATE
from deductive_fold.operators import OperatorModel
from deductive_fold.planner.plan import load_plan, make_plan
from deductive_fold.planner.space import FluentSpace

NO_SLEEVE_OUT = "Forall (sleeve s) (not sleeve_out(s))"


def _reordered(ops, name):
    """The model with every member of operator ``name`` moved to the start of its video
    (frame 0), so that it comes before the video's sleeve folds."""
    d = ops.to_dict()
    for op in d["operators"]:
        if op["name"] == name:
            op["members"] = [f"{m.split(':')[0]}:0-{m.split('-', 1)[1]}" for m in op["members"]]
    return OperatorModel.from_dict(d)


def test_the_rule_is_learned_from_the_demonstrations_order(operators):
    assert operators.sleeves_first() == {"videos": 30, "agree": 30, "holds": True}
    moved = _reordered(operators, "fold_half_h")
    got = moved.sleeves_first()
    # fold_half_h is in every training video, so now none folds its sleeves first
    assert got["videos"] == 30 and got["agree"] == 0 and got["holds"] is False
    # a model whose data do not support the rule gets no such precondition
    fp = build_problem(moved, np.ones(len(moved.fluent_names)) * 0.5,
                       goal_box(moved, np.ones(len(moved.fluent_names)) * 0.4))
    assert not any(NO_SLEEVE_OUT in str(c) for a in fp.problem.actions for c in a.preconditions)


def test_the_domain_states_it_for_the_other_folds(operators, table):
    x, goal = table.state("31:0"), goal_box(operators, table.state("31:27"))
    fp = build_problem(operators, x, goal)
    for n, a in fp.action_of.items():
        texts = [str(c) for c in a.preconditions]
        assert (NO_SLEEVE_OUT in texts) == ("sleeve" not in n)
    lifted = build_problem(operators, x, goal, order=False)
    bare = build_problem(operators, x, goal, sleeves=0)       # nothing to wait for
    for p in (lifted, bare):
        assert not any(NO_SLEEVE_OUT in str(c) for a in p.problem.actions
                       for c in a.preconditions)


def test_the_fluent_space_and_the_validator_agree(operators, table):
    """The space of the operators and the space parsed from the Problem bound the sleeve
    count alike; a half fold with a sleeve out is rejected by both, and by UP's
    SequentialPlanValidator; with both sleeves folded first, all three accept it."""
    from unified_planning.engines import SequentialPlanValidator
    from unified_planning.plans import SequentialPlan

    x, goal = table.state("31:0"), goal_box(operators, table.state("31:27"))
    space = FluentSpace.from_operators(operators, x)
    fp = build_problem(operators, x, goal)
    parsed = FluentSpace.from_problem(fp.problem)
    j = space.counter_names.index(SLEEVE_PREDICATE) + space.n_fluents
    jp = parsed.counter_names.index(SLEEVE_PREDICATE) + parsed.n_fluents
    for n in operators.names:        # 0 sleeves out before any other fold; no bound else
        want = np.inf if "sleeve" in n else Fraction(0)
        assert space.region_hi[space.index(n), j] == parsed.region_hi[parsed.index(n), jp] \
            == want
    assert space.settings["sleeves_first"] and not FluentSpace.from_operators(
        operators, x, order=False).settings["sleeves_first"]

    early = ["fold_sleeve", "fold_half_v"]
    states, ok = space.replay(early)
    assert ok == [True, False]
    assert {"kind": "order", "counter": SLEEVE_PREDICATE, "value": 1} in space.violations(
        states[1], "fold_half_v")
    assert parsed.replay(early)[1] == [True, False]
    first = ["fold_sleeve", "fold_sleeve_2", "fold_half_v"]
    assert space.replay(first)[1] == parsed.replay(first)[1] == [True, True, True]
    validator = SequentialPlanValidator()
    for names, valid in ((early, False), (first, True)):
        box = goal_box(operators, space.to_float(space.replay(names)[0][-1]))
        p = build_problem(operators, x, box)
        res = validator.validate(p.problem, SequentialPlan(p.action_instances(names)))
        assert (res.status.name == "VALID") == valid, names


def test_plans_fold_the_sleeves_first(models, table, split):
    utility, ops = models
    plan = make_plan(utility, ops, table.state("36:0"), "36:0", demonstrations=(table, split[0]))
    assert plan.settings["sleeves_first_kept"] is True and plan.goal["order_relaxed"] is None
    kinds = ["sleeve" in n for n in plan.operators]
    assert kinds[:2] == [True, True] and not any(kinds[2:])
    assert plan.validation["valid"] and plan.validation["states_match"]
    assert plan.settings["sleeves_first_support"]["holds"] is True
    # what the order cost: the plan the planner would make without it, by the same rule
    cost = plan.goal["order_limited"]
    free = make_plan(utility, ops, table.state("36:0"), "36:0",
                     demonstrations=(table, split[0]), sleeves_first=False, validate_plan=False)
    if free.totals["utility_final"] > plan.totals["utility_final"] + 1e-9:
        assert cost["plan_without_order"] == free.operators
        assert cost["utility_without_order"] == pytest.approx(free.totals["utility_final"])
        assert cost["utility_with_order"] == pytest.approx(plan.totals["utility_final"])
    else:
        assert cost is None


def test_the_order_is_lifted_only_as_far_as_no_plan_keeps_it(models, table, split, tmp_path):
    """Without fold_sleeve, the other sleeve fold may be used once (the data's limit), so a
    shirt's second sleeve cannot be folded: the other folds then wait for one sleeve only
    (``(exists (?s - sleeve) (not (sleeve_out ?s)))``); the plan says so, with the best plan
    that kept the whole order, and validates (and replays) in the space it was made in."""
    utility, ops = models
    x = table.state("36:0")
    plan = make_plan(utility, ops, x, "36:0", demonstrations=(table, split[0]),
                     forbid=["fold_sleeve"])
    why = plan.goal["order_relaxed"]
    assert why is not None and why["sleeves_left"] == 1 and why["sleeves_out_allowed"] == 1
    assert why["plan_with_order"] == ["fold_sleeve_2"]
    # the user's setting stays (a re-plan asks for the order again); the plan kept its part
    assert plan.settings["sleeves_first"] is True and plan.settings["sleeves_first_kept"] is True
    assert plan.settings["sleeves_first_out"] == 1
    assert plan.operators[0] == "fold_sleeve_2" and any("half" in n for n in plan.operators)
    assert plan.validation["valid"] and plan.validation["states_match"]
    fp = plan.validation_problem()
    one_folded = "Exists (sleeve s) (not sleeve_out(s))"
    assert all((one_folded in [str(c) for c in a.preconditions]) == ("sleeve" not in n)
               for n, a in fp.action_of.items())
    parsed = FluentSpace.from_problem(fp.problem)
    j = parsed.n_fluents + parsed.counter_names.index(SLEEVE_PREDICATE)
    assert parsed.region_hi[parsed.index("fold_half_v"), j] == 1
    again = load_plan(plan.save(tmp_path / "plan.json"))
    assert again.space().replay(again.operators)[1] == [True] * len(again)
    assert again.space().settings["order_out"] == 1
    # a half fold before any sleeve is still out of the question
    sp = again.space()
    assert not sp.applicable(sp.initial[None])[0, sp.index("fold_half_v")]
    assert {"kind": "order", "counter": SLEEVE_PREDICATE, "value": 2} in sp.violations(
        sp.initial, "fold_half_v")
    # a garment with one sleeve has nothing left out after it: the order holds
    one = GarmentFacts.from_state(dict(zip(ops.fluent_names, x)), sleeves=1)
    kept = make_plan(utility, ops, x, "36:0", demonstrations=(table, split[0]),
                     forbid=["fold_sleeve"], garment=one)
    assert kept.goal["order_relaxed"] is None and kept.settings["sleeves_first_kept"] is True
    assert kept.settings["sleeves_first_out"] == 0 and kept.operators[0] == "fold_sleeve_2"


def test_the_order_is_lifted_when_no_sleeve_can_be_folded(models, table, split):
    """A cloth already folded in half, said to have both sleeves out: no sleeve fold applies,
    so under the order nothing could start; the plan lifts the order and says so."""
    utility, ops = models
    flat = GarmentFacts.from_state(dict(zip(ops.fluent_names, table.state("36:0"))))
    space = FluentSpace.from_operators(ops, table.state("36:0"), flat=flat)
    x = None
    for f in table.frames[table.rows_of(36)]:
        y = table.state(f"36:{int(f)}")
        ok = FluentSpace.from_operators(ops, y, flat=flat, order=False).applicable(
            FluentSpace.from_operators(ops, y, flat=flat, order=False).initial[None])[0]
        sleeves = [space.index(n) for n in ops.names if "sleeve" in n]
        if ok.any() and not ok[sleeves].any():
            x = y
            break
    assert x is not None
    plan = make_plan(utility, ops, x, "folded", demonstrations=(table, split[0]), garment=flat)
    why = plan.goal["order_relaxed"]
    assert why == {"plan_with_order": [], "sleeves_left": 2, "utility_with_order": None,
                   "sleeves_out_allowed": None, "rule": why["rule"]}
    assert plan.settings["sleeves_first_kept"] is False and plan.steps
    assert plan.validation["valid"]


def test_the_user_may_lift_it(models, table, split):
    utility, ops = models
    plan = make_plan(utility, ops, table.state("36:0"), "36:0",
                     demonstrations=(table, split[0]), sleeves_first=False)
    assert plan.settings["sleeves_first"] is False and plan.goal["order_relaxed"] is None
    assert plan.settings["sleeves_first_kept"] is False
    assert plan.space().region_hi[plan.space().index("fold_half_v"), -len(
        plan.space().counter_names)] == np.inf
    with pytest.raises(Exception, match="sleeves_first must be true or false"):
        make_plan(utility, ops, table.state("36:0"), sleeves_first="yes")


def test_a_plan_file_with_a_bad_order_setting_is_named(models, table, split, tmp_path):
    import json

    from deductive_fold.errors import SchemaError

    utility, ops = models
    plan = make_plan(utility, ops, table.state("36:0"), "36:0", validate_plan=False)
    path = plan.save(tmp_path / "plan.json")
    doc = json.loads(path.read_text())
    doc["settings"]["sleeves_first"] = "yes"
    path.write_text(json.dumps(doc))
    with pytest.raises(SchemaError, match="settings.*sleeves_first must be true or false"):
        load_plan(path)
    doc["settings"]["sleeves_first"] = True
    for bad in (5, "1", True, -1):
        doc["settings"]["sleeves_first_out"] = bad
        path.write_text(json.dumps(doc))
        with pytest.raises(SchemaError, match="settings.sleeves_first_out"):
            load_plan(path)

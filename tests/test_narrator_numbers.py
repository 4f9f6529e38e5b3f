"""Every number in a narration equals the model's number at the printed precision.

Each sentence records the numbers it printed and what each one is (``ref``). The test
(1) parses every decimal number out of the sentence text and checks it is exactly the set
of recorded ones, and (2) recomputes each recorded quantity here, from the models and the
table, not from the narrator: utilities with the UtilityModel, precondition costs and
regions with the OperatorModel, effects with the domain Problem's numbers, an alternative's
future by exhaustive search."""

import copy
import re
from collections import Counter

import numpy as np
import pytest

from deductive_fold.narrator import how, why, why_not
from deductive_fold.planner import make_plan
from deductive_fold.planner.search import search_plans

NUMBER = re.compile(r"[-+]?\d+\.\d+")


@pytest.fixture(scope="module")
def plans(models, table, split, half_fold_experience, coupled_fold_experience):
    from deductive_fold.operators.refine import refine_effects
    from deductive_fold.utility import UtilityModel

    utility, ops = models
    train = split[0]
    # a utility that rewards only narrowing: every other change a fold makes lowers it, and
    # the goal box (narrow) forces folds, so the narration of a lowering step is checked
    doc = copy.deepcopy(utility.to_dict())
    for lam in doc["lambdas"]:
        if lam["fluent"] != "width":
            lam["values"] = [-v for v in lam["values"]]
    longer = UtilityModel.from_dict(doc)
    # a utility that rewards a large cloth: every fold lowers it, the best plan is empty
    for lam in doc["lambdas"]:
        lam["values"] = [-v for v in utility.to_dict()["lambdas"][
            utility.fluent_names_.index(lam["fluent"])]["values"]]
    larger = UtilityModel.from_dict(doc)
    mk = lambda u, ref, **kw: make_plan(u, ops, table.state(ref), ref,  # noqa: E731
                                        demonstrations=(table, train), **kw)
    # operators whose fold_half_h reads the height in its law of width (a paired law)
    paired = refine_effects(ops, half_fold_experience(
        ops, 120, lambda rng, fw, fh: (fw * rng.uniform(0.3, 1.0, len(fw)),
                                       fh * rng.uniform(0.3, 1.0, len(fh))),
        lambda w, h, fw, fh: (-w + 0.5 * h, -0.3 * h)), partners=True)
    assert paired.operator("fold_half_h").effect_partner.any()
    # operators whose fold_half_h reads a third fluent in its law of width (every fluent)
    coupled = refine_effects(ops, coupled_fold_experience(ops)[0], partners=True, dense=True)
    assert coupled.operator("fold_half_h").effect_coupling.any()
    return {"default": mk(utility, "31:0"), "no sleeves": mk(utility, "36:0", forbid=["sleeve"]),
            # the shortest plan within the tolerance of the highest reachable utility
            "shorter": mk(utility, "31:0", forbid=["sleeve"], applicability="cost", max_cost=5.0),
            "paired": make_plan(utility, paired, table.state("36:0"), "36:0",
                                demonstrations=(table, train)),
            "all fluents": make_plan(utility, coupled, table.state("36:0"), "36:0",
                                     demonstrations=(table, train)),
            "unreached": mk(utility, "34:0", max_depth=1),
            # kept from the best demonstrated state by the support and the sleeves' order
            "limited": mk(utility, "40:0"),
            "cost": mk(utility, "31:0", applicability="cost", max_cost=3.0),
            "lowering": mk(longer, "31:0", goal={"width": (0.0, 0.3), "height": (0.0, 0.2)}),
            "empty": mk(larger, "31:0")}


def _expected(ref, plan, table, ctx):
    """The quantity ``ref`` names, computed from the models (not from the narrator)."""
    utility, ops = plan.utility_model(), plan.operator_model()
    U = lambda x: float(utility.utility(np.asarray(x, float)))  # noqa: E731
    space = plan.space()
    names = plan.fluent_names

    def state(i, when):
        """Fluents before/after step i, replayed in the Problem's exact numbers."""
        states, ok = space.replay(plan.operators)
        assert all(ok)
        return space.to_float(states[i - 1 if when == "before" else i])

    m = re.fullmatch(r"steps\[(\d+)\]\.(.+)", ref)
    if m:
        i, what = int(m.group(1)), m.group(2)
        b, a = state(i, "before"), state(i, "after")
        op = ops.operator(plan.steps[i - 1]["operator"])
        simple = {"utility_before": U(b), "utility_after": U(a), "gain": U(a) - U(b),
                  "loss": U(b) - U(a), "abs_gain": abs(U(a) - U(b)),
                  "precondition.cost": float(op.precondition_cost(b, plan.flat)),
                  "precondition.probability": float(op.precondition_probability(b, plan.flat))}
        if what in simple:
            return simple[what]
        kind, _, n = what.partition(".")
        j = names.index(n)
        if kind == "contributions":
            k = utility.fluent_names_.index(n)
            return float(utility.contributions(a)[k] - utility.contributions(b)[k])
        if kind == "delta":     # the operator's effect in the Problem (build_problem)
            x = plan.exact_state(i)
            return abs(float(space.step(x, op.name)[j] - x[j]))
        if kind == "fluents_before":
            return b[j]
        if kind == "fluents_after":
            return a[j]
    m = re.fullmatch(r"operators\.(\w+)\.effect\.coupling\.(\w+)\.(\w+)", ref)
    if m:         # a law in every fluent: its coefficient of another fluent
        op = ops.operator(m.group(1))
        return float(op.effect_coupling[names.index(m.group(2)), names.index(m.group(3))])
    m = re.fullmatch(r"operators\.(\w+)\.effect\.(slope|partner)\.(\w+)", ref)
    if m:         # a law's coefficient, as the operator model holds it
        op = ops.operator(m.group(1))
        law = op.effect_slope if m.group(2) == "slope" else op.effect_partner
        return float(law[names.index(m.group(3))])
    if ref == "totals.utility_initial":
        return U(state(1, "before")) if plan.steps else U(plan.state(1))
    if ref == "totals.utility_final":
        return U(state(len(plan), "after")) if plan.steps else U(plan.state(1))
    if ref == "totals.gain":
        return U(state(len(plan), "after")) - U(state(1, "before"))
    if ref == "goal.best_demonstrated.utility":
        return U(table.state(plan.goal["best_demonstrated"]["ref"]))
    if ref == "settings.max_cost":
        return plan.settings["max_cost"]
    if ref == "search.min_gain":     # the tie tolerance: from the demonstrations' steps
        from deductive_fold.planner.support import min_step_gain
        return min_step_gain(utility.evaluator(names), table, utility.train_videos_)
    m = re.fullmatch(r"goal\.(support|order)_limited\.utility_without_(support|order)", ref)
    if m:         # the plan without that limit, replayed in the Problem's numbers
        held = plan.goal[f"{m.group(1)}_limited"]
        states, _ = space.replay(held[f"plan_without_{m.group(2)}"])
        return U(space.to_float(states[-1]))
    m = re.fullmatch(r"goal\.ranked\[(\d+)\]\.utility", ref)
    if m:         # a reachable candidate: its plan replayed in the Problem's numbers
        states, ok = space.replay(plan.goal["ranked"][int(m.group(1))]["plan"])
        assert all(ok)
        return U(space.to_float(states[-1]))
    m = re.fullmatch(r"goal\.box\.(\w+)\.(lo|hi)", ref)
    if m:
        return plan.goal["box"][m.group(1)][0 if m.group(2) == "lo" else 1]
    m = re.fullmatch(r"region\.(\w+)\.(\w+)\.(lo|hi)", ref)
    if m:
        k, j = space.index(m.group(1)), names.index(m.group(2))   # in table units
        return float((space.region_lo if m.group(3) == "lo" else space.region_hi)[k, j])
    m = re.fullmatch(r"settings\.state_bounds\.(\w+)", ref)
    if m:         # the bound the alternative's state crosses: physical (0) or the support's
        i, alt = ctx
        k, j = space.index(alt), names.index(m.group(1))
        after = space.step(plan.exact_state(i), k)[j]
        lo, hi = space.bound_lo[k, j], space.bound_hi[k, j]
        return float(lo if after < lo else hi)
    if ref.startswith("alternative."):
        i, alt = ctx
        b = state(i, "before")
        k = space.index(alt)
        a = space.to_float(space.step(plan.exact_state(i), k))
        what = ref[len("alternative."):]
        if what == "utility_after":
            return U(a)
        if what == "abs_gain":
            return abs(U(a) - U(b))
        if what == "cost":
            return float(ops.operator(alt).precondition_cost(b, plan.flat))
        if what.startswith("fluents_after."):
            return a[names.index(what.split(".")[1])]
        if what == "replan_utility":       # exhaustive search: independent of the beam
            box = plan.goal["box"] if plan.goal["kind"] == "box" else None
            res = search_plans(space.with_goal(box).with_initial(
                                   space.step(plan.exact_state(i), k)),
                               utility.evaluator(names),
                               "exhaustive", max_depth=plan.settings["max_depth"] - i,
                               min_gain=plan.search["min_gain"])     # the plan's minimum gain
            if box is not None:          # the best that ends in the plan's goal box
                return float(res.utility[res.in_goal].max())
            return float(res.utility[res.best])
    raise AssertionError(f"the test does not know the quantity {ref!r}")


def _check(narration, plan, table, ctx=None):
    pb_precision = {"utility": 2, "gain": 2, "contribution": 2, "fluent": 3, "delta": 3,
                    "bound": 3, "cost": 2, "probability": 2, "ratio": 3}
    checked = 0
    for s in narration.sentences:
        printed = NUMBER.findall(s.text)
        assert Counter(printed) == Counter(n["text"] for n in s.numbers), s.text
        for n in s.numbers:
            want = _expected(n["ref"], plan, table, ctx)
            half = 0.5 * 10 ** -pb_precision[n["kind"]]
            assert abs(float(n["text"]) - want) <= half + 1e-9, (n, want, s.text)
            checked += 1
    return checked


def test_why_numbers_are_the_models(plans, table):
    total = 0
    for plan in plans.values():
        total += _check(why(plan), plan, table)
        for i in range(1, len(plan) + 1):
            total += _check(why(plan, step=i), plan, table)
    assert total > 100
    text = why(plans["lowering"]).text
    assert "lowers utility" in text and ("It is worth it" in text
                                         or "The plan accepts it" in text)
    assert len(plans["empty"]) == 0 and why(plans["empty"]).text.startswith("The plan is empty")
    assert how(plans["empty"]).text.startswith("The plan has no steps")


def test_how_numbers_are_the_models(plans, table):
    for name, plan in plans.items():
        n = how(plan)
        assert _check(n, plan, table) >= 5 * len(plan), name
    assert "within the threshold 3.00" in how(plans["cost"]).text
    assert "reads the height (short axis) too" in how(plans["paired"]).text
    assert "other fluent" in how(plans["all fluents"]).text


def test_why_not_numbers_are_the_models(plans, table):
    outcomes = Counter()
    for plan in plans.values():
        for i in range(1, len(plan) + 1):
            for alt in plan.operator_model().names:
                if alt == plan.steps[i - 1]["operator"]:
                    continue
                n = why_not(plan, i, alt)
                outcomes[n.data["outcome"]] += 1
                _check(n, plan, table, (i, alt))
    assert set(outcomes) == {"applicable", "not applicable", "not available"}


def test_narration_says_the_issue_example(plans):
    text = why(plans["default"]).text
    # fold_half_h shortens the long axis (width): the fold and the fluent say the same
    assert re.search(r"Folding in half end to end raises utility by \d\.\d\d \(from "
                     r"-?\d\.\d\d to -?\d\.\d\d\), mostly because the cloth becomes shorter "
                     r"\(\+\d\.\d\d\)", text)
    limited = why(plans["limited"]).text
    assert "by a plan that keeps to the limits below" in limited
    assert "The limits on where plans go" in limited and "without that order" in limited
    unreached = why(plans["unreached"]).text
    assert "cannot be reached" in unreached
    assert "best reachable plan" in unreached or "the best plan that does" in unreached


def test_the_goal_sentences_say_where_the_plan_ends(plans):
    """A reached goal is within the tolerance of the best demonstrated state, not always
    at or above it, and the plan may be the shortest within the tolerance of the highest
    reachable utility: the narration says which, and the claims hold on the numbers."""
    from deductive_fold.planner.goals import standing

    seen = set()
    for name, plan in plans.items():
        g = plan.goal
        if g["kind"] != "max-utility" or not g["reached"]:
            continue
        text, tol = why(plan).text, plan.search["min_gain"]
        st, score = standing(g), g["target"]["score"]
        bd = g["best_demonstrated"]["score"]
        if st["above_demonstrated"]:
            assert score >= bd - 1e-9 and "at or above every demonstrated" in text, name
            assert "counts as reaching it" not in text, name
            seen.add("above")
        else:
            assert bd - tol <= score < bd, name
            assert "counts as reaching it" in text, name
            assert "at or above every demonstrated" not in text, name
            seen.add("within the tolerance")
        if st["highest"]:
            assert "That is the highest utility reachable" in text, name
        else:
            assert st["top"]["score"] - tol <= score < st["top"]["score"], name
            assert st["top"]["steps"] > g["target"]["steps"], name
            assert "That is the shortest plan" in text, name
            seen.add("shorter")
    assert {"above", "within the tolerance", "shorter"} <= seen, seen


def test_each_step_names_the_fold_its_effect_makes_there(plans):
    """The fold a step names is the mapping's (``execute.mapping``): its kind is the
    operator's group, its axis the principal extent the operator's effect at that state
    shortens most, in proportion -- recomputed here from the operator model."""
    from deductive_fold.narrator import Phrasebook

    pb = Phrasebook()
    words = {"width": "end to end", "height": ("side to side", "from the side")}
    for name, plan in plans.items():
        ops = plan.operator_model()
        j, k = plan.fluent_names.index("width"), plan.fluent_names.index("height")
        text = why(plan).text
        for i, step in enumerate(plan.steps, 1):
            x = plan.state(i)
            d = ops.apply(x, step["operator"], plan.flat) - x
            axis = "width" if d[j] / x[j] <= d[k] / x[k] else "height"
            kind = next(g for g in ("sleeve", "half", "third") if g in step["operator"])
            doing = pb.doing(step["operator"], f"{kind}:{axis}")
            assert re.search(rf"^Step {i}: {re.escape(doing)} ", text, re.M), (name, i)
            if kind != "sleeve":
                assert any(w in doing for w in np.atleast_1d(words[axis])), doing
            # a step that shortens the long axis never says the cloth became narrower
            # (the short axis' word) as its first reason, and the other way round
            line = next(t for t in text.splitlines() if t.startswith(f"Step {i}: "))
            first = re.search(r"because the cloth (becomes \w+)", line)
            if first and kind != "sleeve" and abs(d[j] / x[j] - d[k] / x[k]) > 0.1:
                assert first.group(1) != {"width": "becomes narrower",
                                          "height": "becomes shorter"}[axis], line


def _alternatives(plan):
    """(step, operator, why_not) for every other operator the plan allows, step by step."""
    for i in range(1, len(plan) + 1):
        for alt in plan.operators_allowed:
            if alt != plan.steps[i - 1]["operator"]:
                yield i, alt, why_not(plan, i, alt)


def test_why_not_weighs_alternatives_inside_the_plans_goal_box(models, table, split):
    # the box keeps the cloth wide, against the utility (which rewards narrowing): a
    # continuation that leaves the box must not count as a better plan
    utility, ops = models
    plan = make_plan(utility, ops, table.state("31:0"), "31:0", goal={"width": (0.5, 1.0)},
                     demonstrations=(table, split[0]))
    assert plan.goal["reached"] and len(plan) > 0
    space = plan.space()
    j = space.fluent_names.index("width")
    cases = 0
    for i, alt, n in _alternatives(plan):
        if n.data.get("verdict") is None:
            continue
        cases += 1
        if n.data["replan"] is None:
            assert "ends in the goal box" in n.text and n.data["verdict"] == "worse"
            continue
        y = space.step(plan.exact_state(i), alt)
        for op in n.data["replan"]:
            y = space.step(y, op)
        width = space.to_float(y[None])[0, j]
        assert width >= 0.5 - 1e-9, (i, alt, n.data["replan"])
    assert cases > 0   # some alternative was applicable and weighed


def test_why_not_says_when_the_tie_rule_not_the_beam_kept_a_better_plan(models, table, split):
    """A continuation better by less than the planner's tolerance and longer than the plan
    lost to the rule that the shorter plan wins, not to the beam: why-not says so, and the
    numbers bear it out (from 31:0 under the cost preconditions, step 4's fold_half_v)."""
    utility, ops = models
    plan = make_plan(utility, ops, table.state("31:0"), "31:0", applicability="cost",
                     max_cost=5.0, demonstrations=(table, split[0]))
    tol = plan.search["min_gain"]
    seen = 0
    for i, _alt, n in _alternatives(plan):
        if n.data.get("verdict") not in ("tied", "better"):
            continue
        u, k = n.data["replan_utility"], i + len(n.data["replan"])
        if n.data["verdict"] == "tied":
            seen += 1
            assert plan.totals["utility_final"] < u <= plan.totals["utility_final"] + tol
            assert k > len(plan) and "the shorter plan wins" in n.text
            assert "beam search cut it off" not in n.text
        else:
            assert u > plan.totals["utility_final"] + tol or k <= len(plan)
    assert seen > 0


def test_a_timed_out_plan_is_said_to_be_the_best_found_so_far(models, table, split):
    """A search stopped by its time limit proves nothing about what cannot be reached."""
    utility, ops = models
    plan = make_plan(utility, ops, table.state("31:0"), "31:0", timeout=1e-4,
                     demonstrations=(table, split[0]))
    assert plan.search["timed_out"]
    text = why(plan).text
    assert "stopped at its time limit" in text and "a better plan may exist" in text
    assert "cannot be reached" not in text and "no sequence" not in text
    assert _check(why(plan), plan, table) > 0

"""Plans: the 15 test videos' table, goal identification, allowed/forbidden operators, the
plan.json artifact, checked with unified-planning."""

import json

import numpy as np
import pytest

from deductive_fold.errors import DataError, ModelError, SchemaError
from deductive_fold.planner import (
    NoOperatorsError,
    NotApplicableError,
    PlannerSettings,
    load_plan,
    make_plan,
    select_operators,
)

EPS = 1e-3   # the initial state is rounded to the Problem's 4 decimal places


@pytest.fixture(scope="module")
def plans(models, table, split):
    """One plan per test video, without the UP check (checked in the tests below)."""
    utility, ops = models
    train, test = split
    out = {}
    for v in test:
        rows = table.rows_of(v)
        out[v] = make_plan(utility, ops, table.values[rows[0]], f"{v}:0",
                           demonstrations=(table, train), validate_plan=False)
    return out


def test_every_test_video_plan_beats_its_demonstration(plans, models, table):
    utility, _ = models
    beyond = []
    for v, plan in plans.items():
        demo = float(utility.utility(table.values[table.rows_of(v)[-1]]))
        u = plan.totals["utility_final"]
        limited, tied = plan.goal["support_limited"], plan.goal["shorter_tied"]
        tolerance = plan.settings["min_gain_value"] + 1e-9
        best_reachable = plan.goal["best_reachable"]["utility"]
        # at or above the demonstration, or the plan says why not: the support kept it
        # from getting there (video 37: the floor on the height forbids its last fold, 1.01
        # against 1.23 without and 1.08 demonstrated), or a longer plan that does is within
        # the minimum step gain of it, so the shorter one wins
        ok = u >= demo - EPS or (
            limited and limited["utility_without_support"] >= demo - EPS) or (
            tied and tied["utility_best"] >= demo - EPS
            and tied["utility_best"] - u <= tied["tolerance"])
        if not ok:
            # a demonstration above every state the operators reach, within the support or
            # not, and above every training demonstration (video 39 under the every-fluent
            # utility: 1.49, against 1.13 reachable without the support, 0.87 within it
            # and 0.98 demonstrated): the plan, or the one without the support, beats every
            # training demonstration, and the plan is within the tolerance of both it and
            # the best reachable state
            best_demo = plan.goal["best_demonstrated"]["utility"]
            free = limited["utility_without_support"] if limited else best_reachable
            assert demo > max(best_reachable, free) + EPS and demo > best_demo, v
            assert plan.goal["reached"] and max(u, free) >= best_demo, v
            # and where the support costs more than the tolerance, the plan says so (video
            # 39 with the sleeves first: 0.75 within it, 1.30 without, the data's floor on
            # the width keeping out the sixth fold)
            if free - u > tolerance:
                assert limited["beyond_tolerance"] is True, v
            beyond.append(v)
        # the recorded utilities are the model's
        assert u == pytest.approx(float(utility.utility(plan.state(len(plan) + 1))),
                                  abs=1e-12)
        assert 0 < len(plan) <= 10
    assert len(beyond) <= 1, beyond


def test_goal_ranking(plans, models, table, split):
    utility, ops = models
    # without half folds, the demonstrations' final states outrank every reachable state
    plans = {**plans, "34:0 without half folds": make_plan(
        utility, ops, table.state("34:0"), "34:0", demonstrations=(table, split[0]),
        validate_plan=False, forbid=["half"])}
    reached = [v for v, p in plans.items() if p.goal["reached"]]
    unreached = [v for v, p in plans.items() if not p.goal["reached"]]
    assert reached
    for v in reached:       # not below the best demonstration by more than the tolerance
        g, tol = plans[v].goal, plans[v].settings["min_gain_value"]
        assert g["target"]["source"] == "reachable"
        assert g["target"]["score"] >= g["best_demonstrated"]["score"] - tol - 1e-9
    for v in unreached:     # a demonstration outranks every reachable state: said, with the
        g = plans[v].goal   # best reachable plan and its utility
        assert g["target"]["source"] == "demonstrated"
        assert g["best_reachable"]["utility"] == plans[v].totals["utility_final"]
        assert g["best_reachable"]["utility"] < g["best_demonstrated"]["utility"]
    for p in plans.values():
        scores = [c["score"] for c in p.goal["ranked"]]
        tol = p.settings["min_gain_value"]    # within it, the shorter plan heads the list
        assert all(s <= scores[0] + tol + 1e-9 for s in scores)
        assert p.goal["ranked"][0]["source"] == p.goal["target"]["source"]


def test_plan_is_validated_by_unified_planning(models, table, split, tmp_path):
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import SequentialSimulator

    from deductive_fold.planner.plan import planning_problem
    from deductive_fold.planner.space import FluentSpace

    utility, ops = models
    plan = make_plan(utility, ops, table.state("36:0"), "36:0", demonstrations=(table, split[0]))
    v = plan.validation
    assert v["status"] == "VALID" and v["states_match"] and not v["mismatches"]
    # the PDDL plan text reads back (UP's reader) to the same actions
    space = FluentSpace.from_operators(ops, plan.state(1))
    fp = planning_problem(ops, space, {n: tuple(b) for n, b in v["goal"].items()})
    back = PDDLReader().parse_plan_string(fp.problem, plan.pddl)
    assert [a.action.name for a in back.actions] == plan.operators
    with SequentialSimulator(problem=fp.problem, name="sequential_simulator") as sim:
        state = sim.get_initial_state()
        for ai in back.actions:
            state = sim.apply(state, ai)
        width = float(state.get_value(fp.fluent_of["width"](fp.garment)).constant_value())
    assert width == plan.steps[-1]["fluents_after"]["width"]
    # save / load round trip
    path = plan.save(tmp_path / "plan.json")
    again = load_plan(path)
    assert again.to_dict() | {"sources": {}} == plan.to_dict() | {"sources": {}}


def test_no_sleeve_folds_and_only_half_folds(models, table, split):
    utility, ops = models
    for opts in (dict(forbid=["sleeve"]), dict(allow=["half"])):
        # the regions bound the sizes: a half fold applies to a flat shirt, sleeves out
        for extra in ({}, dict(applicability="cost", max_cost=5.0)):
            plan = make_plan(utility, ops, table.state("36:0"), "36:0",
                             demonstrations=(table, split[0]), **opts, **extra)
            assert plan.steps and not any("sleeve" in s["operator"] for s in plan.steps)
            assert plan.validation["valid"] and plan.validation["states_match"]
            assert plan.totals["utility_final"] > plan.totals["utility_initial"]


def test_a_garment_without_sleeves_has_none_to_fold(models, table, split):
    """The same flat state as a garment without sleeves: no sleeve fold applies, and a plan
    that may use every operator uses none of them; with two sleeves each is folded once."""
    from deductive_fold.domain import GarmentFacts

    utility, ops = models
    x = table.state("36:0")
    bare = GarmentFacts.from_state(dict(zip(ops.fluent_names, x)), sleeves=0, kind="towel")
    with pytest.raises(NotApplicableError, match="no sleeve is left to fold"):
        make_plan(utility, ops, x, "36:0", allow=["sleeve"], garment=bare)
    plan = make_plan(utility, ops, x, "36:0", demonstrations=(table, split[0]), garment=bare)
    assert plan.steps and not any("sleeve" in op for op in plan.operators)
    assert plan.settings["sleeves"] == 0 and plan.space().sleeve_objects == []
    both = make_plan(utility, ops, x, "36:0", allow=["sleeve"], validate_plan=True)
    assert sorted(both.operators) == ["fold_sleeve", "fold_sleeve_2"]     # once each
    assert [s["action"] for s in both.steps] == [
        f"{both.operators[0]}(shirt, left_sleeve)", f"{both.operators[1]}(shirt, right_sleeve)"]
    assert both.validation["valid"] and both.validation["states_match"]


def test_empty_and_impossible_operator_sets(models, table):
    utility, ops = models
    with pytest.raises(NoOperatorsError, match="no operators left"):
        make_plan(utility, ops, table.state("31:0"), allow=["third"])
    with pytest.raises(NoOperatorsError):
        make_plan(utility, ops, table.state("31:0"), forbid=["sleeve", "half"])
    with pytest.raises(NotApplicableError, match="none of the available operators"):
        make_plan(utility, ops, table.state("31:0"), allow=["fold_half_h_2"])
    # the message names the state it is about (an execution's: observed after step N)
    with pytest.raises(NotApplicableError, match=r"the initial state \(observed after step 4\);"):
        make_plan(utility, ops, table.state("31:0"), "observed after step 4",
                  allow=["fold_half_h_2"])


def test_explicit_goal_box(models, table, split):
    from deductive_fold.domain import goal_box

    utility, ops = models
    box = goal_box(ops, table.values[table.rows_of(36)[-1]]).bounds   # +-2 std, width, height
    plan = make_plan(utility, ops, table.state("36:0"), goal=box,
                     demonstrations=(table, split[0]))
    x = plan.state(len(plan) + 1)
    assert plan.goal["reached"] and plan.goal["kind"] == "box"
    assert box["width"][0] <= x[1] <= box["width"][1]
    assert box["height"][0] <= x[2] <= box["height"][1]
    # the best in the box, not the best overall (which lies outside it)
    free = make_plan(utility, ops, table.state("36:0"), validate_plan=False)
    assert plan.totals["utility_final"] <= free.totals["utility_final"]
    assert plan.validation["valid"] and plan.validation["goal_kind"] == "given box"
    far = make_plan(utility, ops, table.state("36:0"), goal={"width": (2.0, 3.0)})
    assert not far.goal["reached"] and far.goal["target"] is None
    assert far.totals["utility_final"] == far.goal["best_reachable"]["utility"]


def test_cost_applicability(models, table):
    utility, ops = models
    plan = make_plan(utility, ops, table.state("31:0"), applicability="cost", max_cost=3.0)
    assert plan.steps and plan.validation["valid"] and plan.validation["states_match"]
    assert all(s["precondition"]["cost"] <= 3.0 for s in plan.steps)


def test_plans_keep_above_the_narrowest_demonstrated_cloth(models, table, split, tmp_path):
    """The support's floor: a small garment (video 31's shirt at half its size) folds no
    narrower than any training key frame shows, in metres, in the search and in the
    Problem UP checks; plan.json states the floor; without the support limit it does fold
    narrower."""
    utility, ops = models
    names = list(ops.fluent_names)
    x = np.array(ops.as_state(table.state("31:0")), float)
    for n in ("width", "height"):
        x[names.index(n)] *= 0.5
    lowest = {n: float(table.values[np.isin(table.videos, split[0])][:, names.index(n)].min())
              for n in ("width", "height")}

    def narrowest(plan):
        return {n: min(plan.state(i)[names.index(n)] for i in range(1, len(plan) + 2))
                for n in lowest}

    plan = make_plan(utility, ops, x, demonstrations=(table, split[0]))
    assert plan.validation["valid"] and plan.validation["states_match"]
    floor = plan.settings["support_floor"]["bounds"]
    assert floor == pytest.approx(lowest, abs=1e-9)
    assert all(narrowest(plan)[n] >= lowest[n] - 1e-4 for n in lowest)
    assert plan.settings["state_bounds"]["width"][0] == pytest.approx(lowest["width"])
    plan.save(tmp_path / "plan.json")
    again = load_plan(tmp_path / "plan.json")
    space = again.space()                                # rebuilt with the floor
    assert space.settings["state_bounds"]["height"][0] == pytest.approx(lowest["height"])
    assert all(space.replay(again.operators)[1])
    free = make_plan(utility, ops, x, demonstrations=(table, split[0]), validate_plan=False,
                     support_margin=None)
    assert free.settings["support_floor"]["bounds"] == {}
    assert any(narrowest(free)[n] < lowest[n] - 0.01 for n in lowest)
    limited = plan.goal["support_limited"]       # and the plan says what the floor cost
    assert limited["utility_without_support"] == pytest.approx(free.totals["utility_final"])
    assert limited["utility_with_support"] < limited["utility_without_support"]


def test_uses_already_made_count_against_the_limits(models, table, split):
    """occurrences={operator: uses made}: a task that continues a folding starts each
    count there, in the search and in the Problem UP checks."""
    utility, ops = models
    limits = ops.occurrence_limits()
    used = {"fold_half_h": limits["fold_half_h"], "fold_sleeve": 1}
    plan = make_plan(utility, ops, table.state("31:0"), demonstrations=(table, split[0]),
                     occurrences=used)
    assert plan.validation["valid"] and plan.validation["states_match"]
    assert plan.settings["occurrences"] == used
    assert "fold_half_h" not in plan.operators and "fold_sleeve" not in plan.operators
    assert "fold_half_h" in make_plan(utility, ops, table.state("31:0"),
                                      validate_plan=False).operators
    for bad in ({"fold_half_h": -1}, {"fold_half_h": 1.5}, "twice"):
        with pytest.raises(ModelError, match="occurrences"):
            PlannerSettings(occurrences=bad).check()


def test_select_operators():
    names = ["fold_sleeve", "fold_sleeve_2", "fold_half_v", "fold_half_h"]
    assert select_operators(names, forbid=["sleeve"]) == ["fold_half_v", "fold_half_h"]
    assert select_operators(names, allow=["half"]) == ["fold_half_v", "fold_half_h"]
    assert select_operators(names, allow=["fold_sleeve*"]) == ["fold_sleeve", "fold_sleeve_2"]
    assert select_operators(names, allow="fold_half_v,fold_sleeve") == ["fold_sleeve",
                                                                        "fold_half_v"]
    assert select_operators(names, forbid=["third"]) == names
    for bad in (dict(allow=["nope"]), dict(forbid=["fold_x*"]), dict(allow=[" "])):
        with pytest.raises(DataError):
            select_operators(names, **bad)
    with pytest.raises(NoOperatorsError):
        select_operators(names, allow=["third"])


def test_settings_are_checked():
    from deductive_fold.errors import ModelError
    for bad in (dict(mode="x"), dict(beam_width=0), dict(max_depth=-2), dict(step_cost=-1),
                dict(applicability="maybe"), dict(epsilon=float("nan")), dict(timeout=0)):
        with pytest.raises(ModelError):
            PlannerSettings(**bad).check()


@pytest.fixture(scope="module")
def saved(plans, tmp_path_factory):
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    plans[31].save(path)
    return path


@pytest.mark.parametrize("edit, words", [
    (lambda d: d.pop("steps"), "steps: missing"),
    (lambda d: d["steps"][1].update(operator="fold_nope"), "steps[1].operator"),
    (lambda d: d["steps"][0]["fluents_after"].update(width="wide"), "steps[0].fluents_after"),
    (lambda d: d["steps"][2].update(index=7), "steps[2].index"),
    (lambda d: d["steps"][2]["fluents_before"].update(width=0.9), "does not continue"),
    (lambda d: d["totals"].update(length=3), "totals.length"),
    (lambda d: d["models"]["operators"].pop("operators"), "models.operators.operators: missing"),
    (lambda d: d["settings"].update(mode="astar"), "settings"),
    (lambda d: d["settings"].pop("max_depth"), "settings: missing ['max_depth']"),
    (lambda d: d["steps"][0]["precondition"].pop("relevant_fluents"),
     "steps[0].precondition.relevant_fluents"),
    (lambda d: d["steps"][0]["precondition"].update(example=3), "steps[0].precondition.example"),
    (lambda d: d["settings"]["state_bounds"].update(width=[0.1]), "settings.state_bounds.width"),
    (lambda d: d["settings"].update(support="wide"), "settings.support"),
    (lambda d: d.update(schema="deductive-fold/utility-model"), "expected schema"),
])
def test_malformed_plan_files(saved, tmp_path, edit, words):
    doc = json.loads(saved.read_text())
    edit(doc)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(SchemaError, match=words.replace("[", r"\[").replace("]", r"\]")):
        load_plan(bad)


def test_truncated_plan_file(saved, tmp_path):
    bad = tmp_path / "cut.json"
    bad.write_text(saved.read_text()[:500])
    with pytest.raises(SchemaError, match="not valid JSON"):
        load_plan(bad)


def test_plan_contributions_sum_to_the_gain(plans, models):
    utility, _ = models
    view = utility.evaluator()
    for p in plans.values():
        for s in p.steps:
            assert sum(s["contributions"].values()) == pytest.approx(s["gain"], abs=1e-9)
            xb = np.array([s["fluents_before"][n] for n in p.fluent_names])
            assert s["utility_before"] == pytest.approx(float(view(xb[None])[0]), abs=1e-12)

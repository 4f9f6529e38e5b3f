"""The execute loop end to end in the cloth world, re-planning after a rejected fold, and
the execution.json reader."""

import json

import pytest

from deductive_fold.domain.garment import GarmentFacts
from deductive_fold.errors import ModelError, SchemaError
from deductive_fold.execute import (
    ClothWorldActuator,
    ExecuteSettings,
    execute,
    lay_out,
    load_execution,
)
from deductive_fold.planner import make_plan
from deductive_fold.world.folding import FoldError


@pytest.fixture(scope="module")
def towel_run(models, table):
    """A closed-loop execution on a towel, planned from what the camera sees."""
    utility, ops = models
    cloth, garment = lay_out("towel", seed=0)
    return execute(utility, ops, cloth, demonstrations=(table, utility.train_videos_),
                   garment=garment, settings=ExecuteSettings(validate=False))


def test_a_closed_loop_execution_records_prediction_and_observation(towel_run, models):
    utility, ops = models
    ex = towel_run
    assert ex.mode == "closed" and ex.garment["kind"] == "towel"
    facts = ex.initial["garment_facts"]
    assert facts["kind"] == "towel" and facts["sleeves"] == 0
    seen = ex.initial["fluents"]
    assert (facts["flat_width"], facts["flat_height"]) == (seen["width"], seen["height"])
    assert ex.plans[0]["reason"] == "planned from the observed flat state"
    assert ex.plans[0]["operators"] and ex.totals["done"] >= 1
    names = list(ops.fluent_names)
    view = utility.evaluator(names)
    prev = ex.initial["fluents"]
    # every prediction is made for the garment as first seen, flat, with no sleeves
    facts = GarmentFacts.from_dict(ex.initial["garment_facts"])
    assert facts.sleeves == 0 and facts.flat == pytest.approx(
        {n: ex.initial["fluents"][n] for n in ("width", "height")})
    for s in ex.done:
        obs = s["observed"]
        # each step starts where the camera last saw the cloth, and its utilities and gain
        # are the utility model's of the observed fluents
        assert obs["fluents_before"] == prev
        u0, u1 = (float(view([[obs[k][n] for n in names]])[0])
                  for k in ("fluents_before", "fluents_after"))
        assert obs["utility_before"] == pytest.approx(u0)
        assert obs["gain"] == pytest.approx(u1 - u0)
        # the plan's prediction is the plan's, the one-step one the operator's at the state;
        # closed loop, the step's prediction is the one made from the state seen before it
        plan = ex.plans[s["plan"]]
        assert s["plan_prediction"]["gain"] == pytest.approx(
            plan["predicted_gains"][s["plan_step"] - 1])
        assert s["plan_prediction"]["made_from"] == "plan"
        one = ops.apply([obs["fluents_before"][n] for n in names], s["operator"], facts)
        assert [s["one_step"]["fluents_after"][n] for n in names] == pytest.approx(list(one))
        assert s["predicted"]["made_from"] == "observed"
        assert s["predicted"]["fluents_before"] == obs["fluents_before"]
        assert [s["predicted"]["fluents_after"][n] for n in names] == pytest.approx(list(one))
        assert s["predicted"]["gain"] == pytest.approx(s["one_step"]["gain"])
        assert s["primitive"]["operator"] == s["operator"]
        assert s["primitive"]["primitive"].startswith("fold_half_")     # a towel: no sleeves
        assert isinstance(s["region"]["inside"], bool)
        # the region's deviation is in spreads of metres: the width's spread (relative to
        # the flat width in the model) times what the fold measures the width in, for a
        # towel's half fold its body reference (its flat width over the body ratio)
        w = names.index("width")
        ref = facts.flat["width"] / ops.scales.body_ratio["width"]
        assert ops.operator(s["operator"]).divisor(facts)[w] == pytest.approx(ref)
        spread = max(0.25 * ops.scales.nonzero("delta_std")[w],
                     ops.operator(s["operator"]).spread[w]) * ref
        assert s["region"]["deviation"]["width"] == pytest.approx(
            (obs["fluents_after"]["width"] - s["plan_prediction"]["fluents_after"]["width"])
            / spread, abs=1e-3)
        prev = obs["fluents_after"]
    # a re-plan happens exactly after the steps whose observation left the region
    replanned = [s["index"] for s in ex.done if not s["region"]["inside"]]
    assert [p["at_step"] for p in ex.plans[1:]] == replanned[:len(ex.plans) - 1]
    assert ex.totals["utility_final"] == pytest.approx(ex.done[-1]["observed"]["utility_after"])


def test_the_same_seed_gives_the_same_execution(towel_run, models, table):
    utility, ops = models
    cloth, garment = lay_out("towel", seed=0)
    again = execute(utility, ops, cloth, demonstrations=(table, utility.train_videos_),
                    garment=garment, settings=ExecuteSettings(validate=False))
    assert again.to_dict() == towel_run.to_dict()


class _RejectsFirst(ClothWorldActuator):
    """The cloth world, except that the first fold it is asked for fails."""

    def act(self, cloth, choice, index=0):
        if index == 1:
            raise FoldError(f"the gripper slipped on {choice.label}")
        return super().act(cloth, choice, index)


def test_a_rejected_fold_is_reported_and_the_loop_replans(models, table):
    utility, ops = models
    cloth, garment = lay_out("t-shirt", seed=2)
    ex = execute(utility, ops, cloth, demonstrations=(table, utility.train_videos_),
                 garment=garment, actuator=_RejectsFirst(),
                 settings=ExecuteSettings(validate=False, max_steps=3))
    first = ex.steps[0]
    assert first["status"] == "rejected" and "gripper slipped" in first["fault"]
    assert ex.faults == [{"step": 1, "operator": first["operator"], "fault": first["fault"]}]
    again = ex.plans[1]
    assert again["at_step"] == 0 and again["reason"].startswith(f"{first['operator']} was "
                                                                "rejected")
    assert first["operator"] in again["forbid"]
    assert ex.steps[1]["status"] == "done" and ex.steps[1]["plan"] == 1
    assert ex.steps[1]["operator"] != first["operator"]
    assert ex.totals["rejected"] == 1 and ex.totals["done"] <= 3


def test_the_world_rejects_a_sleeve_fold_on_a_towel_without_a_crash(models, table):
    """A plan for a t-shirt carried out open loop on a towel: its sleeve folds are
    rejected and reported, the rest is made."""
    utility, ops = models
    plan = make_plan(utility, ops, table.state("31:0"), "31:0", validate_plan=False,
                     allow=["sleeve", "fold_half_v"])
    assert any(op.startswith("fold_sleeve") for op in plan.operators)
    cloth, garment = lay_out("towel", seed=1)
    ex = execute(utility, ops, cloth, plan=plan, garment=garment,
                 settings=ExecuteSettings(closed_loop=False, validate=False))
    assert ex.mode == "open" and len(ex.plans) == 1
    status = {s["operator"]: s["status"] for s in ex.steps}
    assert {op for op, st in status.items() if st == "rejected"} == {
        op for op in plan.operators if op.startswith("fold_sleeve")}
    assert all("no sleeve fold" in f["fault"] for f in ex.faults)
    assert [s["operator"] for s in ex.steps] == plan.operators


def test_a_replan_never_folds_a_sleeve_already_folded_nor_exceeds_the_limits(models, table):
    """Closed loop on a t-shirt, re-planning after every fold (a tolerance no observation
    meets): each re-plan is made for the garment as it is then, with the sleeves still
    out, so it plans no more sleeve folds than those, and the world rejects none."""
    utility, ops = models
    cloth, garment = lay_out("t-shirt", seed=1)
    ex = execute(utility, ops, cloth, demonstrations=(table, utility.train_videos_),
                 garment=garment, settings=ExecuteSettings(validate=False, tolerance=1e-9))
    sleeve = [op for op in ops.names if op.startswith("fold_sleeve")]
    assert len(ex.plans) > 2
    assert sum(s["operator"] in sleeve for s in ex.steps if s["status"] == "done") >= 1
    for p in ex.plans:
        folded = sum(s["operator"] in sleeve for s in ex.steps
                     if s["status"] == "done" and s["index"] <= p["at_step"])
        assert p["sleeves"] == 2 - folded, p
        made = [s["operator"] for s in ex.steps if s["status"] == "done"
                and s["index"] <= p["at_step"]]
        if made:    # the folds made count against the data's limit on each operator's uses
            assert p["occurrences"] == {o: made.count(o) for o in set(made)}, p
        for o in ops.names:
            assert made.count(o) + p["operators"].count(o) <= ops.occurrence_limits()[o], p
        assert sum(op in sleeve for op in p["operators"]) <= 2 - folded, p
    assert not any("sleeve" in f["fault"] for f in ex.faults)


def test_a_both_sleeves_fold_leaves_no_sleeve_out_for_the_next_plan(models, table):
    """A flat long-sleeve shirt's fold_sleeve_2 predicts a change the size of both sleeves',
    and the mapping makes it as the both-sleeves fold (seed 1): the plans after it count
    no sleeve as out, so none folds a sleeve the world has already folded in."""
    utility, ops = models
    cloth, garment = lay_out("long-sleeve-shirt", seed=1)
    ex = execute(utility, ops, cloth, demonstrations=(table, utility.train_videos_),
                 garment=garment, settings=ExecuteSettings(validate=False, tolerance=1e-9))
    first = ex.steps[0]
    assert first["status"] == "done" and first["primitive"]["primitive"] == "fold_sleeves"
    later = [p for p in ex.plans if p["at_step"] >= 1]
    assert later and all(p["sleeves"] == 0 for p in later), [p["sleeves"] for p in ex.plans]
    assert not any(op.startswith("fold_sleeve") for p in later for op in p["operators"])
    assert not ex.faults


def test_no_plan_is_an_end_not_a_crash(models, table):
    # a towel has no sleeves, and only the sleeve folds are allowed: nothing applies
    from deductive_fold.planner.plan import PlannerSettings

    utility, ops = models
    sleeves = [n for n in ops.names if "sleeve" in n]
    assert sleeves
    cloth, garment = lay_out("towel", seed=0)
    ex = execute(utility, ops, cloth, demonstrations=(table, utility.train_videos_),
                 garment=garment, planner=PlannerSettings(allow=sleeves),
                 settings=ExecuteSettings(validate=False))
    assert ex.end["reason"] == "no plan"
    assert ex.steps == [] and ex.plans == [] and "applies" in ex.end["detail"]


# -- execution.json -------------------------------------------------------------------------
def test_execution_json_round_trips(towel_run, tmp_path):
    path = towel_run.save(tmp_path / "execution.json")
    doc = json.loads(path.read_text())
    assert doc["schema"] == "deductive-fold/execution" and doc["version"] == 1
    back = load_execution(path)
    assert back.to_dict() == json.loads(json.dumps(towel_run.to_dict()))


def _broken(tmp_path, towel_run, edit):
    doc = json.loads(json.dumps({"schema": "deductive-fold/execution", "version": 1,
                                 **towel_run.to_dict()}))
    edit(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.update(schema="deductive-fold/plan"), "expected schema"),
    (lambda d: d.update(version=7), "version 7 is not supported"),
    (lambda d: d.pop("steps"), "steps: missing"),
    (lambda d: d.update(mode="sideways"), "mode: expected one of"),
    (lambda d: d["initial"]["fluents"].pop("width"),
     r"initial.fluents: missing fluents \['width'\]"),
    (lambda d: d["steps"][0].update(index=5), r"steps\[0\].index: expected 1"),
    (lambda d: d["steps"][0].update(plan=99), r"steps\[0\].plan: expected the index"),
    (lambda d: d["steps"][0]["observed"].update(gain="big"),
     r"steps\[0\].observed.gain: expected a finite number"),
    (lambda d: d["steps"][0].update(status="rejected", fault=None),
     r"steps\[0\].fault: a rejected fold needs its message"),
    (lambda d: d["faults"].append({"step": 1}), "faults: lists 1 faults"),
    (lambda d: d["totals"].update(steps=0), "totals.steps: says 0"),
    (lambda d: d["end"].pop("reason"), "end.reason: expected a sentence"),
])
def test_the_reader_names_the_bad_field(towel_run, tmp_path, edit, message):
    path = _broken(tmp_path, towel_run, edit)
    with pytest.raises(SchemaError, match=message) as exc:
        load_execution(path)
    assert str(path) in str(exc.value)


def test_the_reader_rejects_what_is_not_json(tmp_path):
    bad = tmp_path / "x.json"
    bad.write_text("{ nope")
    with pytest.raises(SchemaError, match="not valid JSON"):
        load_execution(bad)
    with pytest.raises(SchemaError, match="not found"):
        load_execution(tmp_path / "missing.json")


def test_model_predictive_control_predicts_every_step_from_the_state_seen_before_it(
        models, table):
    """replan="every": after each fold the loop plans again from what it saw, so each step
    is made by a plan made from the observation just before it and its prediction is the
    operator's effect from that observation (the one-step one, to the plan's 4 places);
    each plan says when it was made and why."""
    utility, ops = models
    cloth, garment = lay_out("t-shirt", seed=1, jitter=True)
    ex = execute(utility, ops, cloth, demonstrations=(table, utility.train_videos_),
                 garment=garment, settings=ExecuteSettings(validate=False, replan="every"),
                 actuator=ClothWorldActuator(jitter=True, seed=1))
    assert ex.totals["done"] >= 3
    for s in ex.done:
        plan = ex.plans[s["plan"]]
        assert plan["at_step"] == s["index"] - 1 and s["plan_step"] == 1
        assert s["predicted"]["fluents_before"] == pytest.approx(
            s["observed"]["fluents_before"], abs=1e-4)
        assert s["predicted"]["gain"] == pytest.approx(s["one_step"]["gain"], abs=2e-3)
    assert all(p["reason"] for p in ex.plans)
    assert any("every observation" in p["reason"] for p in ex.plans[1:]) or all(
        not s["region"]["inside"] for s in ex.done[:-1])
    # ... and the plan's own prediction is then the one from that observation too
    for s in ex.done:
        assert s["plan_prediction"]["gain"] == pytest.approx(s["one_step"]["gain"], abs=2e-3)


def test_open_loop_steps_are_predicted_by_the_plan_and_closed_loop_ones_can_be(models, table):
    """Open loop, a step's prediction stays the first plan's; closed loop with
    predict="plan", the plan's made at the last re-plan."""
    utility, ops = models
    for settings in (ExecuteSettings(closed_loop=False, validate=False),
                     ExecuteSettings(predict="plan", validate=False)):
        cloth, garment = lay_out("towel", seed=0)
        ex = execute(utility, ops, cloth, demonstrations=(table, utility.train_videos_),
                     garment=garment, settings=settings)
        assert ex.done
        for s in ex.done:
            plan = ex.plans[s["plan"]]
            assert s["predicted"] == s["plan_prediction"]
            assert s["predicted"]["made_from"] == "plan"
            assert s["predicted"]["gain"] == pytest.approx(
                plan["predicted_gains"][s["plan_step"] - 1])
    with pytest.raises(ModelError, match="predict must be one of observed, plan"):
        ExecuteSettings(predict="guess").check()


def test_the_loop_settings_reject_an_unknown_replan_mode():
    with pytest.raises(ModelError, match="replan must be one of region, every"):
        ExecuteSettings(replan="sometimes").check()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_camera_sees_a_single_thin_ply_whole(seed):
    """A 2 mm single ply lies below the 3 mm height threshold of a frame: seen by height
    alone it came out in patches (0.59 m by 0.35 m for 0.70 by 0.51); the loop's camera
    segments such a garment by colour too and measures its extents to a centimetre."""
    from shapely.geometry import Polygon

    from deductive_fold.execute.sensing import CameraObserver
    from deductive_fold.world.garments import Garment
    from deductive_fold.world.measure import cloth_fluents

    sheet = Garment(kind="sheet", outline=Polygon([(-0.35, -0.25), (0.35, -0.25), (0.35, 0.25),
                                                   (-0.35, 0.25)]), plies=1, ply_thickness=0.002)
    cloth, _ = lay_out(sheet, seed, jitter=True)
    true, seen = cloth_fluents(cloth), CameraObserver(seed=seed).observe(cloth, 0).fluents
    for name in ("width", "height"):
        assert seen[name] == pytest.approx(true[name], abs=0.015), name


def test_the_built_in_kinds_are_seen_by_height_alone():
    """Colour segmentation is for garments too thin to be seen by height; every built-in
    kind is measured as the real data was, by height alone."""
    from deductive_fold.robot.observe import seen_by_height
    from deductive_fold.world.garments import garment_kinds, make_garment

    assert all(seen_by_height(make_garment(k, seed=s)) for k in garment_kinds()
               for s in range(3))


def test_the_next_operator_is_judged_with_what_the_folds_used_up(models, table):
    """Whether the plan's next operator applies is asked with the counters after the steps
    made (no sleeve out after both sleeve folds), so a body fold that waits for the sleeves
    is not said not to apply, and a re-plan never starts with an operator the loop had
    just said does not apply (t-shirt seed 3: step 2 folds the second sleeve)."""
    utility, ops = models
    for seed in (1, 3):
        cloth, garment = lay_out("t-shirt", seed=seed)
        ex = execute(utility, ops, cloth, demonstrations=(table, utility.train_videos_),
                     garment=garment, settings=ExecuteSettings(validate=False))
        done = [s for s in ex.steps if s["status"] == "done"]
        for s in done:
            r = s["region"]
            if r["next_applies"] is False and s.get("replanned"):
                after = next(p for p in ex.plans if p["at_step"] == s["index"])
                assert after["operators"][:1] != [r["next_operator"]], (seed, s["index"])
        if seed == 3:
            second = done[1]
            assert second["operator"] == "fold_sleeve_2" and second["region"]["next_applies"]

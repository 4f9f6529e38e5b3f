"""The robot as the loop's actuator: a closed-loop execution grounded and executed on the
two-arm robot, an injected fault detected from the gain shortfall and planned again from,
a step the robot cannot ground rejected, Figure 5, ``what`` (its numbers recomputed from
the file) and a plan grounded step by step into grounded.json."""

import copy
import re

import numpy as np
import pytest

from deductive_fold.errors import DataError
from deductive_fold.execute import ExecuteSettings, execute, lay_out, load_execution
from deductive_fold.execute.figures import agreement, gain_figure, step_gains
from deductive_fold.execute.robot import RobotActuator, ground_plan
from deductive_fold.narrator import what
from deductive_fold.planner import make_plan
from deductive_fold.robot import RobotScene, read_grounded_plan, write_grounded_plan
from deductive_fold.robot.faults import FaultInjector

SETTINGS = dict(validate=False, max_steps=2)


@pytest.fixture(scope="module")
def scene():
    with RobotScene() as s:
        yield s


@pytest.fixture(scope="module")
def clean_run(scene, models, tmp_path_factory):
    utility, ops = models
    cloth, garment = lay_out("t-shirt", seed=0)
    robot = RobotActuator(scene=scene)
    ex = execute(utility, ops, cloth, garment=garment, actuator=robot,
                 settings=ExecuteSettings(**SETTINGS))
    path = ex.save(tmp_path_factory.mktemp("robot") / "execution.json")
    grounded = robot.write_grounded(path.parent / "grounded.json")
    return ex, load_execution(path), read_grounded_plan(grounded)


@pytest.fixture(scope="module")
def slip_run(scene, models):
    """A towel whose every fold slips (a half fold that slips makes far less of it; a
    sleeve that slips may fall where the utility likes it better)."""
    utility, ops = models
    cloth, garment = lay_out("towel", seed=0)
    robot = RobotActuator(scene=scene, faults=FaultInjector(rate=1.0, kinds=("slip",), seed=0))
    return execute(utility, ops, cloth, garment=garment, actuator=robot,
                   settings=ExecuteSettings(**SETTINGS))


def _recomputed(view, frames):
    """Per fluent the median over frames of lambda(expected) - lambda(made): their sum
    (the shortfall) and the sum of their magnitudes (the deviation)."""
    ce = view.contributions(np.array([f["expected"] for f in frames]))
    cm = view.contributions(np.array([f["made"] for f in frames]))
    med = np.median(ce - cm, axis=0)
    return float(med.sum()), float(np.abs(med).sum())


def test_the_robot_makes_the_loops_folds_and_its_gain_meets_the_expected(clean_run, models):
    ex, back, grounded = clean_run
    assert ex.actuator["kind"] == "robot" and ex.totals["done"] == 2
    utility, ops = models
    view = utility.evaluator(list(ops.fluent_names))
    for s in ex.done:
        info = s["actuator"]
        assert info["kind"] == "robot" and info["completed"] and info["fault_injected"] is None
        # every hand pinched and let go within a few mm of its plan
        for m in info["moves"]:
            for h in m["hands"]:
                assert h["pinched"] and h["event"] is None
                assert h["grasp_error_m"] < 0.005 and h["place_error_m"] < 0.005
        # the executed FoldAction is the robot's: its grasps are where the hands were
        made = s["executed"]
        assert made["params"]["executed_by"] == "robot" and made["folds"]
        # the expected cloth is seen with the actual one's noise: a fault-free step meets it
        e = s["expected"]
        u = float(view([[e["fluents_after"][n] for n in ops.fluent_names]])[0])
        assert e["utility_after"] == pytest.approx(u)
        det = s["detection"]
        # the test is on three camera frames of both clothes (five when the first three
        # are in doubt), the first the loop's own observation; per fluent the median
        # shortfall over the frames, recomputed here from the recorded frames' fluents
        frames = e["shortfall_frames"]
        assert len(frames) == det["frames"] == len(e["frames"])
        assert det["frames"] in (3, 5) and (det["frames"] == 3) == (
            _recomputed(view, e["frames"][:3])[1] <= det["threshold"])
        assert frames[0] == pytest.approx(e["gain"] - s["observed"]["gain"])
        assert e["frames"][0]["made"] == pytest.approx(
            [s["observed"]["fluents_after"][n] for n in ops.fluent_names], abs=1e-6)
        short, dev = _recomputed(view, e["frames"])
        assert det["shortfall"] == pytest.approx(short, abs=1e-5)
        assert det["deviation"] == pytest.approx(dev, abs=1e-5) and dev >= abs(short)
        assert e["doubt_deviation"] <= det["deviation"] + 1e-12
        assert det["sensed"] is None            # nothing the grippers or the arms felt
        assert det["flagged"] == (det["deviation"] > det["threshold"])
    # the first fold meets what it should have made (a later one may be seen off it
    # although the hands were within a few mm: the two clothes differ by a 1e-5 rad turn
    # of the line, and the camera can measure them 6 mm apart)
    assert not ex.done[0]["detection"]["flagged"]
    assert ex.totals["flagged"] == sum(s["detection"]["flagged"] for s in ex.done)
    # execution.json reads back with the robot's record; grounded.json holds every step
    assert back.steps == ex.to_dict()["steps"]
    assert len(grounded["steps"]) == 2
    assert all(st["execution"]["completed"] for st in grounded["steps"])


def test_a_slip_is_flagged_and_the_loop_plans_again(slip_run):
    ex = slip_run
    first = ex.steps[0]
    assert first["actuator"]["fault_injected"]["kind"] == "slip"
    assert any(h["event"] == "slip" for m in first["actuator"]["moves"] for h in m["hands"])
    det = first["detection"]
    # seen by the camera (the fold fell short) and felt by the gripper that lost the cloth
    assert det["flagged"] and det["shortfall"] > det["threshold"]
    assert "gripper lost the cloth before its place" in det["sensed"]
    assert first.get("replanned") is True
    replan = ex.plans[1]
    assert replan["at_step"] == 1 and "a fault is suspected" in replan["reason"]
    assert "the actuator sensed a fault: the " in replan["reason"]
    assert ex.totals["flagged"] >= 1


def test_a_step_the_robot_cannot_ground_is_a_rejected_fold(scene, models):
    utility, ops = models
    cloth, garment = lay_out("towel", seed=0)
    robot = RobotActuator(scene=scene, max_seconds=0.0)      # every grounding times out
    ex = execute(utility, ops, cloth, garment=garment, actuator=robot,
                 settings=ExecuteSettings(validate=False, max_steps=1, max_faults=1))
    assert ex.steps[0]["status"] == "rejected"
    assert ex.steps[0]["fault"].startswith("the robot cannot make it: time-out")
    assert ex.end["reason"] == "faults" and ex.totals["done"] == 0


def test_figure_5_from_executions(clean_run, slip_run, tmp_path):
    ex = clean_run[0]
    gains = step_gains([ex, slip_run])
    assert len(gains) == len(ex.done) + len(slip_run.done)
    assert [g.predicted for g in gains[:2]] == [s["predicted"]["gain"] for s in ex.done]
    assert any(g.flagged and g.fault == "slip" for g in gains)
    expected = step_gains([ex], "expected")
    assert [g.predicted for g in expected] == [s["expected"]["gain"] for s in ex.done]
    own = step_gains([ex], "plan-own")     # the plan's own prediction, not the step's
    assert [g.predicted for g in own] == [s["plan_prediction"]["gain"] for s in ex.done]
    st = agreement(expected)
    assert st["n"] == 2 and st["mae"] == pytest.approx(np.mean(
        [abs(s["expected"]["gain"] - s["observed"]["gain"]) for s in ex.done]))
    path = gain_figure(gains, tmp_path / "figure5.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(DataError, match="--against"):
        step_gains([ex], "psychic")


def test_figure_5_names_a_users_outline_as_one(monkeypatch, tmp_path):
    import matplotlib.axes

    from deductive_fold.execute.figures import StepGain, kind_label

    assert kind_label("t-shirt") == "t-shirt"
    assert kind_label("apron") == "apron (user outline)"
    labels = []
    scatter = matplotlib.axes.Axes.scatter
    monkeypatch.setattr(matplotlib.axes.Axes, "scatter", lambda self, *a, **k: (
        labels.append(k.get("label")), scatter(self, *a, **k))[1])
    gains = [StepGain(kind, f"{kind} seed 0", i, "op", 0.5 * i, 0.4 * i + 0.1, False)
             for kind in ("t-shirt", "apron") for i in (1, 2, 3)]
    gain_figure(gains, tmp_path / "f.png")
    assert [lb.split(" (")[0] + (" (user outline)" if "user outline" in lb else "")
            for lb in labels] == ["t-shirt", "apron (user outline)"]


def _resolve(doc, ref):
    """The value at a narration number's ``ref``: a path (``a.b[2].c``), ``x - y`` or
    ``|x|``."""
    if ref.startswith("|") and ref.endswith("|"):
        return abs(_resolve(doc, ref[1:-1]))
    if " - " in ref:
        a, b = ref.split(" - ")
        return _resolve(doc, a) - _resolve(doc, b)
    v = doc
    for part in re.findall(r"[^.\[\]]+|\[\d+\]", ref):
        v = v[int(part[1:-1])] if part.startswith("[") else v[part]
    return float(v)


def _check_numbers(narration, doc, pb_precision):
    n = 0
    for s in narration.sentences:
        for num in s.numbers:
            value = _resolve(doc, num["ref"]) * num.get("scale", 1.0)
            p = pb_precision[num["kind"]]
            assert abs(float(num["text"]) - value) <= 0.5 * 10 ** -p + 1e-12, num
            assert num["text"] in s.text
            n += 1
    return n


def test_what_narrates_the_motion_and_its_numbers_are_the_files(clean_run, slip_run):
    from deductive_fold.narrator import packaged_phrasebook

    prec = packaged_phrasebook().precision
    ex, back, grounded = clean_run
    story = what(back)
    assert "The left arm" in story.text or "The right arm" in story.text
    assert "pinches the cloth at" in story.text and "The camera then saw" in story.text
    assert _check_numbers(story, back.to_dict(), prec) > 20
    one = what(back, step=2)
    assert one.text.startswith("Step 2:") and "Step 1:" not in one.text
    slipped = what(slip_run, step=1)
    assert "slipped" in slipped.text and "a fault is suspected" in slipped.text
    assert "The robot felt a fault itself: the " in slipped.text
    assert _check_numbers(slipped, slip_run.to_dict(), prec) > 5
    # felt but not seen: the narration does not call the shortfall above the threshold
    felt = copy.deepcopy(slip_run)
    felt.steps[0]["detection"].update(shortfall=0.0, deviation=0.0)
    told = what(felt, step=1).text
    assert "The robot felt a fault itself" in told and "yet a fault is suspected" in told
    assert "short of what the fold should have made" not in told
    # seen fluent by fluent although the gains and losses cancel (a place off)
    traded = copy.deepcopy(slip_run)
    det = traded.steps[0]["detection"]
    det.update(shortfall=0.5 * det["threshold"], deviation=3.0 * det["threshold"], sensed=None)
    told = what(traded, step=1)
    assert "Fluent by fluent its utility is" in told.text and "short of" not in told.text
    assert "felt a fault" not in told.text
    assert _check_numbers(told, traded.to_dict(), prec) > 5
    g = what(grounded)
    assert g.text.startswith("2 steps grounded on the two-arm robot")
    assert _check_numbers(g, grounded, prec) > 20
    with pytest.raises(DataError, match="out of range"):
        what(back, step=9)


def test_what_needs_a_robot_execution(models):
    from deductive_fold.execute import ClothWorldActuator

    utility, ops = models
    cloth, garment = lay_out("towel", seed=0)
    ex = execute(utility, ops, cloth, garment=garment, actuator=ClothWorldActuator(),
                 settings=ExecuteSettings(validate=False, max_steps=1))
    with pytest.raises(DataError, match="not made by the robot"):
        what(ex)


def test_a_plan_grounded_step_by_step(scene, models, clean_run, tmp_path):
    utility, ops = models
    seen = clean_run[0].initial["fluents"]          # the t-shirt as the camera saw it
    plan = make_plan(utility, ops, [seen[n] for n in ops.fluent_names], "seen",
                     validate_plan=False)
    cloth, _ = lay_out("t-shirt", seed=0)
    records, skipped, layout = ground_plan(plan, cloth, scene=scene)
    assert sorted([r["index"] for r in records] + [s["index"] for s in skipped]) == \
        list(range(1, len(plan.steps) + 1))
    assert records
    for r in records:
        st = plan.steps[r["index"] - 1]
        assert r["operator"] == st["operator"] and r["predicted"]["gain"] == st["gain"]
        assert r["execution"] is None and r["mapping"]["operator"] == st["operator"]
        assert all(m["poses"] and m["legs"] for m in r["moves"])
    for sk in skipped:                  # a fold the cloth world cannot make there
        assert "no " in sk["reason"] and sk["operator"] == plan.steps[sk["index"] - 1]["operator"]
    doc = read_grounded_plan(write_grounded_plan(tmp_path / "g.json", records, layout,
                                                 skipped=skipped))
    assert doc["statistics"]["steps"] == len(records) and doc["skipped"] == skipped
    text = what(doc).text
    assert text.count("Step ") == len(plan.steps)
    assert text.count("is not grounded") == len(skipped)
    # the cloth each step was grounded on is the one the previous ideal folds left
    if len(records) > 1:
        assert records[1]["cloth_before"]["max_layers"] > records[0]["cloth_before"]["max_layers"]
    assert np.isfinite(doc["statistics"]["motion_seconds"])


@pytest.mark.parametrize("frames", [0, 17, 2.5, True])
def test_the_fault_checks_frames_are_a_small_whole_number(frames):
    from deductive_fold.errors import ModelError

    with pytest.raises(ModelError, match="detection_frames must be an integer from 1 to 16"):
        ExecuteSettings(detection_frames=frames).check()
    assert ExecuteSettings(detection_frames=16, detection_frames_max=16).check() \
        .detection_frames == 16


@pytest.mark.parametrize("most", [2, 17, 4.0, None])
def test_the_fault_checks_second_look_is_no_fewer_frames_than_its_first(most):
    from deductive_fold.errors import ModelError

    with pytest.raises(ModelError, match=r"detection_frames_max must be an integer from "
                                         r"detection_frames \(3\) to 16"):
        ExecuteSettings(detection_frames_max=most).check()

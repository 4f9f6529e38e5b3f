"""The robot's verbs: ``execute --robot`` (with injected faults), ``what`` on an execution,
a grounded plan and a plan, ``ground``, ``gains`` (Figure 5); exit codes and one-line
errors."""

import json

import pytest

from deductive_fold.errors import EXIT_NO_PLAN, EXIT_TIMEOUT, GroundingError
from deductive_fold.execute import load_execution
from deductive_fold.robot import read_grounded_plan


@pytest.fixture(scope="module")
def robot_run(tmp_path_factory):
    """A towel folded by the robot whose every fold slips: execution and grounded plan."""
    from deductive_fold.cli.main import main

    d = tmp_path_factory.mktemp("robot_cli")
    rc = main(["execute", "--garment", "towel", "--robot", "--faults", "1", "--fault-kinds",
               "slip", "--max-steps", "2", "--no-validate", "--grounded",
               str(d / "grounded.json"), "-o", str(d / "execution.json"), "--json"])
    assert rc == 0
    return d


def test_execute_robot_writes_the_execution_and_the_grounded_steps(robot_run):
    ex = load_execution(robot_run / "execution.json")
    assert ex.actuator["kind"] == "robot"
    assert ex.actuator["faults"] == {"rate": 1.0, "kinds": ["slip"], "seed": 0}
    assert [f["kind"] for f in ex.actuator["injected"]] == ["slip"] * len(ex.steps)
    assert ex.done and all(s["detection"]["flagged"] for s in ex.done)
    doc = read_grounded_plan(robot_run / "grounded.json")
    assert len(doc["steps"]) == len(ex.done)
    assert all(s["execution"]["moves"] for s in doc["steps"])


def test_execute_robot_json_lists_the_flagged_steps(run_cli, tmp_path):
    rc, text, err = run_cli("execute", "--garment", "towel", "--robot", "--max-steps", "1",
                            "--no-validate", "-o", tmp_path / "ex.json", "--json")
    assert rc == 0, err
    data = json.loads(text)
    assert data["flagged"] == [] and data["grounded"] is None
    assert data["steps"][0]["status"] == "done"


def test_what_narrates_an_execution_and_a_grounded_plan(run_cli, robot_run):
    rc, text, _ = run_cli("what", robot_run / "execution.json")
    assert rc == 0
    assert text.startswith("The robot made") and "slipped" in text
    assert "a fault is suspected" in text
    rc, text, _ = run_cli("what", robot_run / "grounded.json", "--step", "1", "--json")
    assert rc == 0
    data = json.loads(text)
    assert data["kind"] == "what" and data["step"] == 1
    assert data["text"].startswith("Step 1:") and data["sentences"][0]["step"] == 1


def test_ground_a_plan_and_narrate_it(run_cli, tmp_path):
    plan = tmp_path / "plan.json"
    assert run_cli("plan", "--from", "36:0", "--forbid", "sleeve", "--max-depth", "2",
                   "--no-validate", "-o", plan)[0] == 0
    out = tmp_path / "grounded.json"
    rc, text, err = run_cli("ground", plan, "-o", out, "--json")
    assert rc == 0, err
    data = json.loads(text)
    doc = read_grounded_plan(out)
    assert data["statistics"] == doc["statistics"]
    ops = [s["operator"] for s in json.loads(plan.read_text())["steps"]]
    assert [s["operator"] for s in data["steps"]] + [s["operator"] for s in data["skipped"]] \
        == ops[:len(data["steps"]) + len(data["skipped"])]
    assert all(s["statistics"]["ik_solves"] > 0 for s in data["steps"])
    rc, text, _ = run_cli("what", plan)             # a plan: grounded in memory first
    assert rc == 0 and text.startswith(f"{len(data['steps'])} step")


def test_gains_draws_figure_5(run_cli, robot_run, tmp_path):
    out = tmp_path / "fig5.png"
    rc, text, err = run_cli("gains", robot_run / "execution.json", "--against", "expected",
                            "-o", out, "--json")
    assert rc == 0, err
    data = json.loads(text)
    ex = load_execution(robot_run / "execution.json")
    assert [s["predicted"] for s in data["steps"]] == pytest.approx(
        [s["expected"]["gain"] for s in ex.done], abs=1e-6)
    assert data["agreement"]["all"]["n"] == len(ex.done)
    assert out.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("argv, message", [
    (["execute", "--garment", "towel", "--faults", "0.5"], "need --robot"),
    (["execute", "--garment", "towel", "--robot", "--fault-kinds", "gremlin"],
     "unknown fault 'gremlin'"),
    (["execute", "--garment", "towel", "--robot", "--faults", "2"], "--faults"),
    (["ground", "nothing.json"], "not found"),
    (["what", "nothing.json"], "not found"),
    (["gains", "nothing.json"], "not found"),
])
def test_bad_input_is_one_line_and_exit_2(run_cli, argv, message, tmp_path):
    rc, _, err = run_cli(*argv, *(["-o", tmp_path / "x.json"] if argv[0] != "what" else []))
    assert rc == 2
    errors = [line for line in err.splitlines() if ": error: " in line]
    assert len(errors) == 1 and message in errors[0], err


def test_what_and_gains_say_what_they_cannot_read(run_cli, robot_run, tmp_path):
    ex = json.loads((robot_run / "execution.json").read_text())
    ex["actuator"] = {"kind": "cloth world"}
    for s in ex["steps"]:
        s.pop("expected", None)
    other = tmp_path / "cloth.json"
    other.write_text(json.dumps(ex))
    rc, _, err = run_cli("what", other)
    assert rc == 2 and "not made by the robot" in err
    rc, _, err = run_cli("gains", other, "--against", "expected", "-o", tmp_path / "f.png")
    assert rc == 2 and "only a robot execution" in err
    rc, _, err = run_cli("what", robot_run / "execution.json", "--step", "7")
    assert rc == 2 and "out of range" in err
    (tmp_path / "bad.json").write_text("{ nope")
    rc, _, err = run_cli("what", tmp_path / "bad.json")
    assert rc == 2 and "not valid JSON" in err
    (tmp_path / "table.json").write_text(json.dumps({"schema": "deductive-fold/utility-model"}))
    rc, _, err = run_cli("what", tmp_path / "table.json")
    assert rc == 2 and "what reads a plan, an execution or a grounded plan" in err


def test_a_step_that_cannot_be_grounded_exits_3_or_4():
    assert GroundingError("IK failure", "x").exit_code == EXIT_NO_PLAN
    assert GroundingError("no collision-free path", "x").exit_code == EXIT_NO_PLAN
    assert GroundingError("time-out", "x").exit_code == EXIT_TIMEOUT

"""``deductive-fold execute``: the verb writes execution.json, says what happened, exits 3
when no plan exists and 2, with one line, on bad input."""

import json

import pytest

from deductive_fold.errors import EXIT_NO_PLAN
from deductive_fold.execute import load_execution


def test_execute_a_garment_closed_loop(run_cli, tmp_path):
    out = tmp_path / "ex.json"
    rc, text, err = run_cli("execute", "--garment", "towel", "--seed", "0", "--no-validate",
                            "-o", out)
    assert rc == 0, err
    ex = load_execution(out)
    assert ex.mode == "closed" and ex.garment["kind"] == "towel" and ex.done
    assert text.startswith(f"towel (seed 0), closed loop: {ex.totals['done']} fold(s) made")
    rows = [line.split() for line in text.splitlines()[3:3 + len(ex.steps)]]
    assert [r[1:3] for r in rows] == [[s["operator"], s["primitive"]["primitive"]]
                                      for s in ex.steps]
    assert f"ended: {ex.end['reason']}" in text and str(out) in text


def test_execute_a_plan_open_loop_as_json(run_cli, tmp_path):
    plan = tmp_path / "plan.json"
    assert run_cli("plan", "--from", "36:0", "--forbid", "sleeve", "--no-validate",
                   "-o", plan)[0] == 0
    out = tmp_path / "open.json"
    rc, text, _ = run_cli("execute", "--plan", plan, "--garment", "t-shirt", "--seed", "2",
                          "--jitter", "--open-loop", "-o", out, "--json")
    assert rc == 0
    data = json.loads(text)
    ex = load_execution(out)
    assert data["mode"] == ex.mode == "open" and ex.plans[0]["reason"] == "given"
    planned = [s["operator"] for s in json.loads(plan.read_text())["steps"]]
    assert [s["operator"] for s in data["steps"]] == [s["operator"] for s in ex.steps] \
        == planned
    assert len(ex.plans) == 1
    assert ex.garment["jitter"] is True and ex.actuator["jitter"] is True


def _without_notes(err):
    """stderr less the one-line notes (e.g. which default models were used)."""
    return "".join(line + "\n" for line in err.splitlines() if ": note: " not in line)


def test_no_plan_exits_with_its_own_code(run_cli, models, tmp_path):
    # a towel has no sleeves, and only the sleeve folds are allowed: nothing applies
    sleeves = [n for n in models[1].names if "sleeve" in n]
    assert sleeves
    out = tmp_path / "towel.json"
    rc, text, err = run_cli("execute", "--garment", "towel", "--allow", *sleeves,
                            "--no-validate", "-o", out)
    assert rc == EXIT_NO_PLAN == 3
    err = _without_notes(err)
    assert err.startswith("deductive-fold execute: no plan: ") and err.count("\n") == 1
    assert load_execution(out).end["reason"] == "no plan"


@pytest.mark.parametrize("argv, message", [
    ([], "give --plan PLAN.json or --garment"),
    (["--garment", "kimono"], "unknown garment kind 'kimono'"),
    (["--plan", "missing.json"], "missing.json: file not found"),
    (["--garment", "towel", "--tolerance", "0"],
     "argument --tolerance: value must be a finite number > 0, got 0"),
    (["--garment", "towel", "--max-steps", "-1"],
     "argument --max-steps: value must be an integer in [1, 100], got -1"),
])
def test_bad_input_is_one_line_and_exit_2(run_cli, tmp_path, argv, message):
    rc, _, err = run_cli("execute", *argv, "-o", tmp_path / "x.json")
    assert rc == 2
    err = _without_notes(err)
    assert err.startswith("deductive-fold execute: error: ") and message in err
    lines = err.strip().splitlines()          # a usage error adds a hint
    assert lines[1:] in ([], ["hint: deductive-fold execute --help"])
    assert not (tmp_path / "x.json").exists()


def test_a_plan_carries_its_models(run_cli, tmp_path):
    plan = tmp_path / "plan.json"
    assert run_cli("plan", "--from", "31:0", "--no-validate", "-o", plan)[0] == 0
    rc, _, err = run_cli("execute", "--plan", plan, "--utility", "u.json", "-o",
                         tmp_path / "x.json")
    assert rc == 2 and "--plan carries its own models" in err


def test_plan_for_a_garment_is_the_execution_first_plan(run_cli, tmp_path):
    """``plan --garment K --seed S`` and ``execute --garment K --seed S`` plan for the same
    garment from the same view: the same flat extents (the camera's, not the outline's),
    the same first plan, the same predicted gains."""
    plan, out = tmp_path / "plan.json", tmp_path / "ex.json"
    rc, said, _ = run_cli("plan", "--garment", "long-sleeve-shirt", "--seed", "1",
                          "--no-validate", "-o", plan)
    assert rc == 0
    rc, _, err = run_cli("execute", "--garment", "long-sleeve-shirt", "--seed", "1",
                         "--no-validate", "--max-steps", "1", "-o", out)
    assert rc == 0, err
    doc, ex = json.loads(plan.read_text()), load_execution(out)
    # both measure the folds after the sleeves against the same body reference, which the
    # plan's output states with the plan's numbers
    flat = doc["settings"]["flat"]
    assert ex.initial["garment_facts"]["body_width"] == pytest.approx(
        doc["settings"]["garment"]["body_width"], abs=1e-4)
    assert (f"measure width against {flat['body_ref_width']:.3f} m and height against "
            f"{flat['body_ref_height']:.3f} m" in said)
    assert f"each sleeve fold changes width by {flat['sleeve_extra_width']:+.3f} m" in said
    assert "the folds after the sleeves measure" in said
    first = ex.plans[0]
    assert doc["settings"]["garment"]["source"] == "observed flat state"
    seen = first["initial"]
    assert doc["settings"]["flat"]["width"] == pytest.approx(seen["width"], abs=1e-4)
    assert doc["settings"]["flat"]["height"] == pytest.approx(seen["height"], abs=1e-4)
    ops = [s["operator"] for s in doc["steps"]]
    assert ops[:1] == first["operators"]
    assert doc["steps"][0]["gain"] == pytest.approx(first["predicted_gains"][0], abs=1e-6)

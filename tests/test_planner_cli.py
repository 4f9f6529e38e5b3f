"""``deductive-fold plan``: plans, the operator options, and one-line errors (exit 2) that
write nothing."""

import json

import pytest


@pytest.fixture(scope="module")
def model_files(tmp_path_factory, models):
    d = tmp_path_factory.mktemp("models")
    utility, ops = models
    return utility.save(d / "utility.json"), ops.save(d / "operators.json")


def test_plan_default_and_from_files(run_cli, tmp_path, model_files):
    out = tmp_path / "plan.json"
    rc, stdout, stderr = run_cli("plan", "--from", "31:0", "-o", out, "--json")
    assert rc == 0, stderr
    # no model files in the working directory: the fallback says so in one line
    assert stderr.count("\n") == 1 and "note: using the default utility and operators" in stderr
    res = json.loads(stdout)
    doc = json.loads(out.read_text())
    assert doc["schema"] == "deductive-fold/plan" and doc["version"] == 1
    assert res["operators"] == [s["operator"] for s in doc["steps"]] and res["operators"]
    assert res["validation"]["status"] == "VALID" and res["goal"]["reached"]
    pddl = tmp_path / "plan_pddl"
    assert sorted(p.name for p in pddl.iterdir()) == ["domain.pddl", "plan.pddl", "problem.pddl"]
    assert res["written"] == [str(out)] + [str(pddl / n) for n in
                                           ("domain.pddl", "problem.pddl", "plan.pddl")]
    assert (pddl / "plan.pddl").read_text() == doc["pddl"]
    # the garment object, and a sleeve fold's sleeve: the step's action, in PDDL
    first = doc["steps"][0]
    name, args = first["action"].rstrip(")").split("(")
    assert doc["pddl"].splitlines()[0] == f"({' '.join([name, *args.split(', ')])})"
    assert args.split(", ")[0] == "shirt"
    assert ("sleeve" in name) == (args.split(", ")[1:] == ["left_sleeve"])
    u, o = model_files
    rc, stdout2, _ = run_cli("plan", "--from", "31:0", "--utility", u, "--operators", o,
                             "-o", tmp_path / "files.json", "--json")
    assert rc == 0 and json.loads(stdout2)["operators"] == res["operators"]
    assert json.loads(stdout2)["sources"] == {"utility": str(u), "operators": str(o)}


def test_models_flow_through_the_default_files(run_cli, tmp_path, model_files):
    """plan reads outputs/utility.json and outputs/operators.json when they exist (what
    learn and operators learn write), and never replaces a default output it was not
    told to."""
    import os
    import shutil

    u, o = model_files
    os.makedirs("outputs")
    shutil.copy(u, "outputs/utility.json")
    shutil.copy(o, "outputs/operators.json")
    rc, stdout, stderr = run_cli("plan", "--from", "31:0", "--json")
    assert rc == 0 and "note:" not in stderr, stderr
    assert json.loads(stdout)["sources"] == {"utility": "outputs/utility.json",
                                             "operators": "outputs/operators.json"}
    before = os.path.getmtime("outputs/plan.json")
    rc, _, stderr = run_cli("plan", "--from", "36:0")
    assert rc == 2 and "outputs/plan.json exists from an earlier run" in stderr
    assert os.path.getmtime("outputs/plan.json") == before
    rc, _, stderr = run_cli("learn", "--kfold", 2)
    assert rc == 2 and "outputs/utility.json exists" in stderr
    rc, _, stderr = run_cli("plan", "--from", "36:0", "-o", "outputs/plan.json")
    assert rc == 0, stderr


def test_plan_text_and_no_sleeve_folds(run_cli, tmp_path):
    rc, stdout, _ = run_cli("plan", "--from", "36:0", "--forbid", "sleeve", "-o",
                            tmp_path / "p.json")
    assert rc == 0
    assert "fold_half_h" in stdout and "fold_sleeve " not in stdout
    assert "VALID" in stdout
    rc, stdout, _ = run_cli("why", tmp_path / "p.json")
    assert rc == 0 and "Folding in half end to end raises utility" in stdout


def test_plan_for_a_named_garment(run_cli, tmp_path, table):
    """--garment: the garment's facts go into the plan (pants have no sleeves to fold) and,
    without --from, the plan starts from it lying flat as the camera sees it; a V:F start
    takes its video's first key frame as the flat garment, not the folded state it is."""
    out = tmp_path / "pants.json"
    rc, stdout, stderr = run_cli("plan", "--garment", "pants", "--seed", "2", "-o", out,
                                 "--json")
    assert rc == 0, stderr
    doc = json.loads(out.read_text())
    assert doc["settings"]["garment"]["kind"] == "pants" and doc["settings"]["sleeves"] == 0
    assert doc["steps"] and not any("sleeve" in s["operator"] for s in doc["steps"])
    assert doc["initial"]["label"] == "flat pants (seed 2) as the camera sees it"
    assert doc["validation"]["valid"] and doc["validation"]["states_match"]
    flat = doc["settings"]["flat"]
    assert flat["width"] >= flat["height"] > 0.3     # the flat garment's, not a fold's
    out = tmp_path / "mid.json"
    rc, _, stderr = run_cli("plan", "--from", "31:14", "-o", out)
    assert rc == 0, stderr
    s = json.loads(out.read_text())["settings"]
    first = table.state("31:0")
    names = list(table.fluent_names)
    assert s["flat_source"] == "first key frame of video 31"
    assert s["flat"]["width"] == pytest.approx(first[names.index("width")], abs=1e-4)
    assert s["flat"]["height"] == pytest.approx(first[names.index("height")], abs=1e-4)


def test_plan_exhaustive_cost_and_goal(run_cli, tmp_path):
    rc, stdout, _ = run_cli("plan", "--from", "36:0", "--allow", "half", "--exhaustive",
                            "--max-depth", 5, "-o", tmp_path / "e.json", "--json")
    assert rc == 0 and json.loads(stdout)["search"]["mode"] == "exhaustive"
    rc, stdout, _ = run_cli("plan", "--from", "31:0", "--applicability", "cost",
                            "--max-cost", 3, "-o", tmp_path / "c.json", "--json")
    assert rc == 0 and json.loads(stdout)["validation"]["valid"]
    rc, stdout, _ = run_cli("plan", "--from", "36:0", "--goal", "width=0.05:0.3",
                            "height=0.05:0.25", "-o", tmp_path / "g.json", "--json")
    res = json.loads(stdout)
    assert rc == 0 and res["goal"]["kind"] == "box" and res["goal"]["reached"]


def test_unreachable_goal_says_so_and_keeps_the_best_plan(run_cli, tmp_path):
    out = tmp_path / "far.json"
    rc, stdout, stderr = run_cli("plan", "--from", "36:0", "--goal", "width=2:3", "-o", out)
    assert rc == 3           # errors.EXIT_NO_PLAN
    line = stderr.strip().splitlines()[-1]
    assert "\n" not in line and "cannot be reached" in line and "best reachable plan" in line
    assert str(out) in line and out.exists()
    assert json.loads(out.read_text())["goal"]["reached"] is False


@pytest.mark.parametrize("argv, words", [
    (["--allow", "third"], "no operators left"),
    (["--forbid", "sleeve", "half"], "no operators left"),
    (["--from", "31:0", "--allow", "fold_half_h_2"], "none of the available operators"),
])
def test_no_plan_is_exit_3_in_one_line(run_cli, tmp_path, argv, words):
    out = tmp_path / "out" / "plan.json"
    rc, stdout, stderr = run_cli("plan", *argv, "-o", out)
    assert rc == 3, stderr                       # errors.EXIT_NO_PLAN, not a usage error
    lines = [x for x in stderr.strip().splitlines() if ": note: " not in x]
    assert len(lines) == 1 and lines[0].startswith("deductive-fold plan: error:"), stderr
    assert words in lines[0] and not out.exists()


@pytest.mark.parametrize("argv, words", [
    (["--allow", "fold_nope"], "unknown operator 'fold_nope'"),
    (["--forbid", "fold_x*"], "matches no operator"),
    (["--from", "99:0"], "no state 99:0"),
    (["--from", "abc"], "is not a state reference"),
    (["--fluents", *["0.1"] * 11, "nan"], "non-finite"),
    (["--fluents", "0.1", "0.2"], "2 values given"),
    (["--from", "31:0", "--fluents", *["0.1"] * 12], "at most one of"),
    (["--utility", "{tmp}/missing.json"], "file not found"),
    (["--utility", "{tmp}/bad.json"], "not valid JSON"),
    (["--operators", "{tmp}/wrong.json"], "expected schema"),
    (["--beam-width", "0"], "--beam-width"),
    (["--max-depth", "-1"], "--max-depth"),
    (["--step-cost", "nan"], "--step-cost"),
    (["--goal", "width=0.3:0.1"], "exceeds"),
    (["--goal", "wings=0.1:0.3"], "unknown fluent"),
    (["--garment", "poncho"], "unknown garment kind 'poncho'"),
    (["--garment", "{tmp}/bad.json"], "bad.json"),
])
def test_bad_input_is_one_line_and_writes_nothing(run_cli, tmp_path, argv, words):
    (tmp_path / "bad.json").write_text("{ not json")
    (tmp_path / "wrong.json").write_text(json.dumps({"schema": "deductive-fold/plan",
                                                    "version": 1}))
    out = tmp_path / "out" / "plan.json"
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    rc, stdout, stderr = run_cli("plan", *argv, "-o", out)
    assert rc == 2, stderr
    lines = [x for x in stderr.strip().splitlines() if ": note: " not in x]
    assert lines[0].startswith("deductive-fold plan: error:"), stderr
    assert lines[1:] in ([], ["hint: deductive-fold plan --help"]), stderr
    assert words in lines[0]
    assert not out.exists() and not (tmp_path / "out").exists()


def test_the_plan_summary_says_where_a_reached_goal_stands():
    """'goal reached' says when the plan is only within the tolerance of the best
    demonstrated state, or the shortest plan within it of the highest reachable one."""
    from deductive_fold.cli.plan import reached_phrase

    def goal(score, demo, ranked):
        return {"target": {"score": score}, "best_demonstrated": {"score": demo},
                "ranked": [{"source": s, "score": v, "utility": v, "steps": n}
                           for s, v, n in ranked]}

    top = goal(1.0, 0.9, [("reachable", 1.0, 5), ("demonstrated", 0.9, 6)])
    assert reached_phrase(top, 0.5) == "goal reached: the highest utility reachable"
    tied = goal(0.7, 0.9, [("reachable", 0.7, 5), ("demonstrated", 0.9, 6)])
    assert reached_phrase(tied, 0.5).endswith(
        "below the best demonstrated final state by less than the tolerance (0.500)")
    short = goal(1.0, 0.9, [("reachable", 1.0, 4), ("reachable", 1.2, 5)])
    text = reached_phrase(short, 0.5)
    assert "the shortest plan within the tolerance (0.500)" in text
    assert "(1.200 in 5 steps)" in text and "below the best demonstrated" not in text

"""``deductive-fold why | how | why-not``: sentences, JSON, and one-line errors."""

import json

import pytest


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory):
    from deductive_fold.cli.main import main

    path = tmp_path_factory.mktemp("plan") / "plan.json"
    assert main(["plan", "--from", "31:0", "-o", str(path)]) == 0
    return path


def test_why_how_why_not(run_cli, plan_file):
    doc = json.loads(plan_file.read_text())
    ops = [s["operator"] for s in doc["steps"]]
    rc, out, _ = run_cli("why", plan_file)
    assert rc == 0
    assert out.count("Step ") == len(ops) and "raises utility by" in out
    rc, out, _ = run_cli("why", plan_file, "--step", 2)
    assert rc == 0 and out.startswith("Step 2:") and "contribution" in out
    rc, out, _ = run_cli("how", plan_file)
    assert rc == 0 and "precondition cost" in out and "Its effect:" in out
    other = "fold_half_h" if ops[1] != "fold_half_h" else "fold_half_v"
    rc, out, _ = run_cli("why-not", plan_file, "--step", 2, "--instead", other)
    assert rc == 0 and out.startswith("Step 2:") and ops[1] in out


def test_json_output(run_cli, plan_file):
    for argv in (["why", plan_file], ["why", plan_file, "--step", 1], ["how", plan_file],
                 ["why-not", plan_file, "--step", 1, "--instead", "fold_half_h_2"]):
        rc, out, _ = run_cli(*argv, "--json")
        assert rc == 0
        doc = json.loads(out)
        assert doc["text"] and doc["sentences"]
        assert all({"text", "numbers"} <= set(s) for s in doc["sentences"])


@pytest.mark.parametrize("argv, words", [
    (["why", "{tmp}/missing.json"], "file not found"),
    (["why", "{tmp}/bad.json"], "not valid JSON"),
    (["how", "{tmp}/other.json"], "expected schema 'deductive-fold/plan'"),
    (["why", "{plan}", "--step", "0"], "out of range"),
    (["why", "{plan}", "--step", "99"], "out of range"),
    (["why", "{plan}", "--step", "two"], "not a step number"),
    (["why-not", "{plan}", "--step", "1", "--instead", "fold_nope"], "unknown operator"),
    (["why-not", "{plan}", "--step", "7", "--instead", "fold_half_v"], "out of range"),
    (["why-not", "{plan}", "--step", "1", "--instead", "{first}"], "already uses"),
    (["how", "{tmp}/cut.json"], "steps[1].operator"),
])
def test_errors_are_one_line(run_cli, plan_file, tmp_path, argv, words):
    doc = json.loads(plan_file.read_text())
    (tmp_path / "bad.json").write_text("[1, 2")
    (tmp_path / "other.json").write_text(json.dumps({"schema": "deductive-fold/utility-model",
                                                    "version": 1}))
    doc["steps"][1]["operator"] = "fold_imaginary"
    (tmp_path / "cut.json").write_text(json.dumps(doc))
    first = json.loads(plan_file.read_text())["steps"][0]["operator"]
    argv = [a.replace("{tmp}", str(tmp_path)).replace("{plan}", str(plan_file))
            .replace("{first}", first) for a in argv]
    rc, out, err = run_cli(*argv)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and ": error: " in lines[0] and words in lines[0], err
    assert out == ""


def test_why_not_says_what_is_used_up_in_words(run_cli, plan_file, tmp_path):
    """A sleeve fold on a garment without sleeves, and a fold made as often as people make
    it, are said in words, not by the Problem's counter names (sleeve_out, folds_...)."""
    pants = tmp_path / "pants.json"
    rc, _, err = run_cli("plan", "--garment", "pants", "--seed", 2, "-o", pants)
    assert rc == 0, err
    rc, out, _ = run_cli("why-not", pants, "--step", 1, "--instead", "fold_sleeve")
    assert rc == 0 and "the garment has no sleeve to fold" in out, out
    assert "sleeve_out" not in out
    rc, out, _ = run_cli("why-not", plan_file, "--step", 3, "--instead", "fold_sleeve")
    assert rc == 0 and "every sleeve is folded already" in out, out
    assert "as often as people make it in one demonstration (once at most)" in out, out
    assert "folds_fold_sleeve" not in out

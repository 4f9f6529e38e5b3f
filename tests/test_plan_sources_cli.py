"""``plan --from`` takes what a user has: V:F, TABLE.dat:V:F, a recording directory, a
point cloud; ``--fluents`` the fluents the models read. Bad input: exit 2, one line."""

import json

import pytest

from deductive_fold.datasets import bundled_path

DAT = bundled_path("fluents.dat")


def _plan(run_cli, tmp_path, *argv):
    out = tmp_path / "p.json"
    # the bundled models by name: no note of a fallback, and argv may name others
    rc, text, err = run_cli("plan", "--utility", "bundled", "--operators", "bundled", *argv,
                            "--no-validate", "-o", out)
    return rc, text, err, (json.loads(out.read_text()) if out.exists() else None)


def test_plan_from_each_source(run_cli, tmp_path):
    _, _, _, here = _plan(run_cli, tmp_path, "--from", "31:0")
    rc, _, _, there = _plan(run_cli, tmp_path, "--from", f"{DAT}:31:0")
    assert rc == 0 and there["initial"]["fluents"] == here["initial"]["fluents"]
    assert [s["operator"] for s in there["steps"]] == [s["operator"] for s in here["steps"]]
    rc, text, _, cloud = _plan(run_cli, tmp_path, "--from", bundled_path("kinect_cloth.pcd"))
    assert rc == 0 and text.startswith("plan from kinect_cloth.pcd (utility ")
    assert cloud["initial"]["label"] == "kinect_cloth.pcd"
    rec = tmp_path / "rec"
    assert run_cli("simulate", "--garment", "towel", "--folds", "fold_half_h_from_bottom",
                   "--still-frames", "1", "--motion-frames", "0", "--out-dir", rec)[0] == 0
    rc, text, _, doc = _plan(run_cli, tmp_path, "--from", rec)
    assert rc == 0 and doc["initial"]["label"] == "rec frame 0"


def test_plan_from_the_fluents_the_models_read(run_cli, tmp_path, operators):
    doc = json.loads(json.dumps({"schema": "deductive-fold/operator-model", "version": 1,
                                 **operators.to_dict()}))
    for op in doc["operators"]:
        op["relevant_fluents"] = [n for n in op["relevant_fluents"] if n in ("width", "height")]
        # and effects that depend on width and height alone (the mean change elsewhere)
        keep = [n in ("width", "height") for n in doc["fluent_names"]]
        e = op["effect"]
        e["slope"] = [s if k else 0.0 for s, k in zip(e["slope"], keep)]
        e["intercept"] = [c if k else m for c, m, k in zip(e["intercept"], e["mean"], keep)]
    narrow = tmp_path / "ops.json"
    narrow.write_text(json.dumps(doc))
    # a utility of width and height only (the default one has a lambda for every fluent)
    assert run_cli("learn", "--pursuit", "-o", tmp_path / "u.json")[0] == 0
    rc, _, err, plan = _plan(run_cli, tmp_path, "--operators", narrow, "--utility",
                             tmp_path / "u.json", "--fluents", "width=0.70", "height=0.66")
    assert rc == 0, err
    assert plan["initial"]["fluents"]["width"] == 0.7 and plan["steps"]
    rc, _, err, _ = _plan(run_cli, tmp_path, "--fluents", "width=0.70", "height=0.66")
    assert rc == 2 and "missing thickness" in err and err.count("\n") == 1


@pytest.mark.parametrize("argv, message", [
    (["--from", "nope"], "'nope' is not a state reference V:F (video:frame), TABLE.dat:V:F"),
    (["--from", str(DAT)], "is neither a recording directory nor a point cloud"),
    (["--from", "x.dat:3:0"], "x.dat: fluent table file not found"),
    (["--from", f"{DAT}:99:0"], "no state 99:0"),
    (["--from", "missing.pcd"], "missing.pcd: file not found"),
    (["--fluents", "width=0.6", "..."], "'...' is not NAME=VALUE"),
    (["--fluents", "width=0.6", "size=2"], "unknown fluent 'size'"),
])
def test_a_bad_start_is_one_line_and_exit_2(run_cli, tmp_path, argv, message):
    rc, _, err, plan = _plan(run_cli, tmp_path, *argv)
    assert rc == 2 and plan is None
    assert err.startswith("deductive-fold plan: error: ") and message in err
    assert err.count("\n") == 1

"""The demo's PLAN stage writes a checked plan per test video, narrates one, and plans
without sleeve folds."""

import json

from deductive_fold.demo.plan import stage as demo_stage


def test_demo_stage(table, split, tmp_path, models):
    from deductive_fold.datasets import load_segments

    utility, operators = models
    ctx = {"table": table, "segments": load_segments(), "train": split[0], "test": split[1],
           "out": tmp_path, "seed": 0, "utility": utility, "operators": operators}
    lines, data = demo_stage(ctx)
    assert lines[0].startswith("PLAN")
    assert data["beats_demonstration"] + data["support_limited"] + data["order_limited"] + \
        data["shorter_tied"] == 15
    # videos 33, 37, 39 and 45 fall short under the support's floor on the width, and say
    # so: with both sleeves folded first (the demonstrations' order) a sixth fold would
    # make the cloth narrower than any training key frame
    assert data["beats_demonstration"] >= 11 and all(p["valid"] for p in data["plans"])
    for p in data["plans"]:
        doc = json.loads(open(p["plan"]).read())
        assert doc["schema"] == "deductive-fold/plan" and doc["validation"]["valid"]
    ns = data["no_sleeve_folds"]
    assert ns and ns["operators"] and not any("sleeve" in o for o in ns["operators"])
    assert (tmp_path / "plans" / f"plan_{split[1][0]}_why.txt").read_text().startswith("The plan")
    json.dumps(data)     # the summary is JSON

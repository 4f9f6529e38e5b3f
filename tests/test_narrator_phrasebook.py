"""The narrator's words come from the phrasebook; fluents and operators it does not list
fall back to the fluent registry and a generic verb."""

import json
import shutil
from importlib import resources
from pathlib import Path

import pytest

from deductive_fold.errors import SchemaError
from deductive_fold.narrator import Phrasebook, how, why, why_not
from deductive_fold.planner import make_plan


@pytest.fixture(scope="module")
def plan(table, split, models):
    utility, ops = models
    return make_plan(utility, ops, table.state("31:0"), "31:0",
                     demonstrations=(table, split[0]), validate_plan=False)


def _copy_phrasebook(tmp_path):
    src = Path(str(resources.files("deductive_fold.explain")))
    for name in ("fluents.json", "operators.json", "sentences.json"):
        shutil.copy(src / name, tmp_path / name)
    return tmp_path


def test_every_sentence_comes_from_the_phrasebook(plan, tmp_path):
    d = _copy_phrasebook(tmp_path)
    doc = json.loads((d / "sentences.json").read_text())
    doc["sentences"] = {k: "§ " + v for k, v in doc["sentences"].items()}
    (d / "sentences.json").write_text(json.dumps(doc))
    pb = Phrasebook(d)
    narrations = [why(plan, pb=pb), why(plan, 2, pb=pb), how(plan, pb=pb)]
    narrations += [why_not(plan, 1, alt, pb=pb) for alt in plan.operator_model().names
                   if alt != plan.steps[0]["operator"]]
    for n in narrations:
        for s in n.sentences:
            assert s.text.startswith("§ "), s.text


def test_unlisted_fluent_and_operator_fall_back(plan, tmp_path):
    from deductive_fold.fluents import fluent_spec

    d = _copy_phrasebook(tmp_path)
    doc = json.loads((d / "fluents.json").read_text())
    del doc["fluents"]["width"]
    (d / "fluents.json").write_text(json.dumps(doc))
    ops = json.loads((d / "operators.json").read_text())
    del ops["verbs"]["fold_half_h"]
    del ops["folds"]["half:width"]       # the words of the fold fold_half_h makes there
    (d / "operators.json").write_text(json.dumps(ops))
    pb = Phrasebook(d)
    desc = fluent_spec("width").description
    assert pb.change("width", "down") == f"gets a smaller width ({desc})"
    assert pb.doing("fold_half_h_2") == "Applying operator fold_half_h_2"
    text = why(plan, pb=pb).text
    assert f"gets a smaller width ({desc})" in text
    assert "Applying operator fold_half_h raises utility" in text
    # a fluent nobody registered still gets words
    assert pb.fluent_name("area_ratio") == "area ratio"
    assert "area ratio" in pb.change("area_ratio", "up")


def test_operator_words_follow_the_learned_names():
    pb = Phrasebook()
    assert pb.doing("fold_sleeve_2") == pb.doing("fold_sleeve") == "Folding a sleeve in"
    assert pb.noun("fold_half_v_from_left") == pb.noun("fold_half_v")
    assert pb.join(["a", "b", "c"]) == "a, b and c"


def test_broken_phrasebook_is_one_clear_error(tmp_path):
    d = _copy_phrasebook(tmp_path)
    (d / "sentences.json").write_text("{ nope")
    with pytest.raises(SchemaError, match="sentences.json.*not valid JSON"):
        Phrasebook(d)
    (d / "sentences.json").write_text(json.dumps({"precision": {}}))
    with pytest.raises(SchemaError, match="malformed phrasebook"):
        Phrasebook(d)

"""The --allow/--forbid groups belong to the operators: rewording or translating the
narrator's phrasebook changes what the narrator says, never which operators a plan uses."""

import json
import shutil
from importlib import resources
from pathlib import Path

import pytest

import deductive_fold
from deductive_fold.narrator import phrasebook as phrasebook_module
from deductive_fold.narrator import why
from deductive_fold.operators.groups import GROUPS, group_members, in_group
from deductive_fold.planner import make_plan, select_operators

NAMES = ["fold_sleeve", "fold_sleeve_2", "fold_half_v", "fold_half_h", "fold_third_h",
         "height_down_width_down", "fold_sleeves"]


def test_groups_come_from_the_operators_labels():
    assert list(GROUPS) == ["sleeve", "half", "third"]
    assert group_members("sleeve", NAMES) == ["fold_sleeve", "fold_sleeve_2", "fold_sleeves"]
    assert group_members("half", NAMES) == ["fold_half_v", "fold_half_h"]
    assert group_members("third", NAMES) == ["fold_third_h"]
    # an operator named by its fluent changes (learned without labels) is in no group
    assert not any(in_group("height_down_width_down", g) for g in GROUPS)
    with pytest.raises(KeyError, match="no operator group 'quarter'"):
        in_group("fold_half_v", "quarter")


@pytest.fixture
def translated(tmp_path, monkeypatch):
    """The packaged phrasebook replaced by a German one whose operator words, and a stray
    'groups' section in the old format, say nothing about sleeves or halves."""
    src = Path(str(resources.files("deductive_fold.explain")))
    for name in ("fluents.json", "operators.json", "sentences.json"):
        shutil.copy(src / name, tmp_path / name)
    doc = json.loads((tmp_path / "operators.json").read_text())
    doc["verbs"] = {"fold_sleeve": {"doing": "Ärmel einschlagen", "noun": "ein Ärmelfalz"},
                    "fold_half_v": {"doing": "Seitlich halbieren", "noun": "ein Halbfalz"},
                    "fold_half_h": {"doing": "Von unten halbieren", "noun": "ein Halbfalz"}}
    doc["folds"] = {"sleeve:height": {"doing": "Ärmel einschlagen", "noun": "ein Ärmelfalz"},
                    "half:height": {"doing": "Seitlich halbieren", "noun": "ein Halbfalz"},
                    "half:width": {"doing": "Von unten halbieren", "noun": "ein Halbfalz"}}
    doc["groups"] = {"ärmel": {"patterns": ["*half*"], "description": "Ärmel"}}
    (tmp_path / "operators.json").write_text(json.dumps(doc, ensure_ascii=False))
    real_files = resources.files

    def files(package):
        return tmp_path if package == "deductive_fold.explain" else real_files(package)

    monkeypatch.setattr(phrasebook_module.resources, "files", files)
    phrasebook_module.packaged_phrasebook.cache_clear()
    yield phrasebook_module.packaged_phrasebook()
    phrasebook_module.packaged_phrasebook.cache_clear()


def test_the_phrasebook_does_not_change_selection(models, table, translated):
    utility, ops = models
    sleeves = [n for n in ops.names if n.startswith("fold_sleeve")]
    halves = [n for n in ops.names if n.startswith("fold_half")]
    assert sleeves and halves and sorted(sleeves + halves) == sorted(ops.names)
    plans = {opt: make_plan(utility, ops, table.state("36:0"), validate_plan=False,
                            **{opt: ["sleeve"]}) for opt in ("allow", "forbid")}
    assert translated.doing("fold_sleeve_2") == "Ärmel einschlagen"   # the patch took effect
    assert "Von unten halbieren" in why(plans["forbid"]).text
    assert select_operators(ops.names, allow=["sleeve"]) == sleeves
    assert select_operators(ops.names, forbid=["sleeve"]) == halves
    assert select_operators(ops.names, allow=["half"]) == halves
    assert plans["allow"].operators_allowed == sleeves
    assert plans["forbid"].operators_allowed == halves
    with pytest.raises(deductive_fold.errors.DataError, match="unknown operator 'ärmel'"):
        select_operators(ops.names, forbid=["ärmel"])


"""A start state from what a user has (``domain.sources``, ``domain.task``): a key frame of
the table or of another table, a recording, a point cloud, or the fluents the models read;
bad input is one DataError naming it."""

import json

import numpy as np
import pytest

from deductive_fold.datasets import bundled_path
from deductive_fold.domain.task import given_fluents, model_fluents, start_state
from deductive_fold.errors import DataError
from deductive_fold.operators import OperatorModel
from deductive_fold.perception import FluentExtractor
from deductive_fold.world.camera import VirtualCamera, write_recording
from deductive_fold.world.folding import Cloth
from deductive_fold.world.garments import make_garment
from deductive_fold.world.primitives import primitive

WHAT = ("--from", "--fluents")


def test_a_key_frame_here_or_of_another_table(table, operators):
    here = start_state(table, operators, "31:0", what=WHAT)
    path = bundled_path("fluents.dat")
    there = start_state(None, operators, f"{path}:31:0", what=WHAT)
    np.testing.assert_array_equal(here.fluents, there.fluents)
    assert there.ref == (31, 0) and there.table.source == str(path)
    assert there.label == f"{path}:31:0"
    with pytest.raises(DataError, match="no state 99:0"):
        start_state(None, operators, f"{path}:99:0", what=WHAT)
    with pytest.raises(DataError, match="missing.dat: fluent table file not found"):
        start_state(None, operators, "missing.dat:3:0", what=WHAT)


def test_a_point_cloud_is_measured_by_perception(operators):
    cloud = bundled_path("kinect_cloth.pcd")
    s = start_state(None, operators, str(cloud), what=WHAT)
    measured = FluentExtractor().measure_path(cloud).fluents
    assert s.label == "kinect_cloth.pcd" and s.ref is None
    np.testing.assert_allclose(s.fluents, [measured[n] for n in operators.fluent_names])


def test_a_recording_is_its_first_frame(operators, tmp_path):
    flat = Cloth.lay_flat(make_garment("towel", seed=0))
    folded = primitive("fold_half_h_from_bottom").plan(flat).apply(flat)
    rec = write_recording(tmp_path / "rec", [flat, folded], VirtualCamera(), seed=1)
    s = start_state(None, operators, str(rec), what=WHAT)
    first = FluentExtractor().measure_path(rec / "frame_000000_depth.png").fluents
    assert s.label == "rec frame 0"
    np.testing.assert_allclose(s.fluents, [first[n] for n in operators.fluent_names])
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataError, match=r"empty: no frame_NNNNNN_\{color,depth\}.png"):
        start_state(None, operators, str(tmp_path / "empty"), what=WHAT)


@pytest.mark.parametrize("text, message", [
    ("abc", r"^--from: 'abc' is not a state reference V:F \(video:frame\), TABLE.dat:V:F, a "
            r"recording directory or a point cloud file"),
    ("README.md", "is neither a recording directory nor a point cloud"),
    ("nothing.ply", "nothing.ply: file not found"),
    ("3:x", "is not a state reference"),
])
def test_a_bad_source_is_one_error(operators, tmp_path, monkeypatch, text, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "README.md").write_text("not a cloud")
    with pytest.raises(DataError, match=message):
        start_state(None, operators, text, what=WHAT)


@pytest.fixture(scope="module")
def narrow_operators(operators):
    """The default operators with preconditions on width and height only (as a user's
    model may have): the other fluents are read by no model."""
    doc = json.loads(json.dumps(operators.to_dict()))
    for op in doc["operators"]:
        op["relevant_fluents"] = [n for n in op["relevant_fluents"] if n in ("width", "height")]
        # and effects that depend on width and height alone (the mean change elsewhere)
        keep = [n in ("width", "height") for n in doc["fluent_names"]]
        e = op["effect"]
        e["slope"] = [s if k else 0.0 for s, k in zip(e["slope"], keep)]
        e["intercept"] = [c if k else m for c, m, k in zip(e["intercept"], e["mean"], keep)]
    return OperatorModel.from_dict(doc)


@pytest.fixture(scope="module")
def narrow_utility(table, split):
    """A utility of width and height only (ranking pursuit's choice; the default utility
    has a lambda for every fluent)."""
    from deductive_fold.utility import UtilityModel

    u = UtilityModel(pursuit=True).fit(table, split[0])
    assert sorted(u.selected_) == ["height", "width"]
    return u


def test_the_fluents_the_models_read(models, narrow_operators, narrow_utility):
    utility, ops = models
    assert model_fluents(ops, utility) == list(ops.fluent_names)      # W of fold_sleeve_2
    assert model_fluents(narrow_operators, utility) == list(ops.fluent_names)   # every lambda
    assert model_fluents(narrow_operators, narrow_utility) == ["width", "height"]
    assert set(model_fluents(ops)) == {n for op in ops for n in op.relevant_fluents}


def test_fluents_no_model_reads_may_be_left_out(models, narrow_operators, narrow_utility):
    ops, utility = models[1], narrow_utility
    x = given_fluents(["height=0.5", "width=0.6"], narrow_operators, utility, "--fluents")
    names = list(narrow_operators.fluent_names)
    mean = narrow_operators.features["start_mean"]
    assert x[names.index("width")] == 0.6 and x[names.index("height")] == 0.5
    others = [j for j, n in enumerate(names) if n not in ("width", "height")]
    np.testing.assert_array_equal(x[others], mean[others])
    s = start_state(None, narrow_operators, fluents=["width=0.6", "height=0.5"], what=WHAT,
                    utility=utility)
    assert s.label == "given fluents"
    np.testing.assert_array_equal(s.fluents, x)
    with pytest.raises(DataError, match=r"^--fluents: missing height \(read by the utility, "
                                        r"fold_sleeve, .*\); the fluents no model reads may be "
                                        "left out"):
        given_fluents(["width=0.6"], narrow_operators, utility, "--fluents")
    with pytest.raises(DataError, match="^--fluents: missing thickness, x_symmetry"):
        given_fluents(["width=0.6", "height=0.5"], ops, utility, "--fluents")
    with pytest.raises(DataError, match="unknown fluent 'colour'"):
        given_fluents(["width=0.6", "colour=3"], narrow_operators, utility, "--fluents")
    with pytest.raises(DataError, match=r"'\.\.\.' is not NAME=VALUE"):
        given_fluents(["width=0.6", "..."], narrow_operators, utility, "--fluents")
    with pytest.raises(DataError, match="non-finite"):
        given_fluents(["width=nan", "height=0.5"], narrow_operators, utility, "--fluents")

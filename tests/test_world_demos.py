import json

import cv2
import numpy as np
import pytest

from deductive_fold.recording import frame_paths
from deductive_fold.world.demos import (
    SLEEVE_LABELS,
    RecipeModel,
    demonstrate,
    random_demonstration,
    random_demonstrations,
)
from deductive_fold.world.primitives import ACTION_LABELS


@pytest.fixture(scope="module")
def model():
    return RecipeModel.bundled()


def test_recipe_model_is_counted_from_actions_txt(model):
    assert sum(model.openings.values()) == 45          # every real video opens with sleeves
    assert model.openings[("fold_sleeves",)] == 6
    assert len(model.skeletons) == 42                  # those that fold both ways
    assert model.sides[("third", "h")] == {"bottom": 16, "top": 1}


@pytest.mark.parametrize("method", ["skeleton", "markov"])
def test_random_recipes_fold_sleeves_first_then_the_body_both_ways(method):
    m = RecipeModel.bundled(method)
    rng = np.random.default_rng(0)
    recipes = [m.sample(rng) for _ in range(300)]
    openings = []
    for r in recipes:
        assert set(r) <= set(ACTION_LABELS)
        n = next(i for i, label in enumerate(r) if label not in SLEEVE_LABELS)
        assert all(label not in SLEEVE_LABELS for label in r[n:])      # sleeves first
        assert set(r[:n]) in ({"fold_sleeves"}, {"fold_left_sleeve", "fold_right_sleeve"})
        assert {label.split("_")[2] for label in r[n:]} == {"h", "v"}
        assert 2 <= len(r) - n <= 4
        openings.append(r[0] == "fold_sleeves")
    assert 0.05 < np.mean(openings) < 0.25             # 6 of 44 in the data
    assert len({tuple(r) for r in recipes}) > 30          # varied
    assert m.sample(np.random.default_rng(5)) == m.sample(np.random.default_rng(5))
    assert "sleeve" not in " ".join(m.sample(rng, sleeves=False))


def test_random_demonstrations_are_reproducible():
    a, b = random_demonstration("t-shirt", seed=3), random_demonstration("t-shirt", seed=3)
    assert a.labels == b.labels and a.slides == b.slides
    assert a.states[-1].outline.equals_exact(b.states[-1].outline, 0.0)
    many = random_demonstrations(6, seed=1)
    assert [d.labels for d in many] == [d.labels for d in random_demonstrations(6, seed=1)]
    assert len({round(d.garment.extent[0], 4) for d in many}) == 6   # six garments


def test_a_demonstration_folds_smaller_and_keeps_the_cloth_in_view():
    for d in random_demonstrations(8, seed=2):
        first, last = d.states[0], d.states[-1]
        assert last.outline.area < 0.35 * first.outline.area
        assert last.max_height > 3 * first.max_height
        x0, y0, x1, y1 = last.outline.bounds
        home = np.asarray(d.placement["position"])
        assert np.hypot((x0 + x1) / 2 - home[0], (y0 + y1) / 2 - home[1]) < 0.2
        assert len(d.states) == len(d.actions) + 1 == len(d.slides) + 1


def test_garments_without_sleeves_get_body_folds_only():
    for kind in ("towel", "pants", "skirt", "shorts"):
        d = random_demonstration(kind, seed=4)
        assert not any("sleeve" in label for label in d.labels)


def test_explicit_folds_are_exact_and_centred():
    d = demonstrate("towel", ["fold_half_v_from_left", "fold_half_h_from_top"], seed=0)
    assert d.placement == {"position": [0.0, 0.0], "angle_deg": 0.0}
    assert d.slides == [(0.0, 0.0), (0.0, 0.0)]
    assert d.states[-1].max_layers == 4


def test_simulate_cli_writes_a_recording_and_its_pictures(tmp_path, run_cli):
    out, pics = tmp_path / "rec", tmp_path / "pics"
    rc, stdout, stderr = run_cli("simulate", "--garment", "t-shirt", "--folds",
                                 "fold_sleeves,fold_half_v_from_left", "fold_half_h_from_bottom",
                                 "--out-dir", out, "--still-frames", 2, "--motion-frames", 1,
                                 "--pictures-dir", pics, "--seed", 2, "--json")
    assert rc == 0, stderr
    doc = json.loads(stdout)
    assert doc["frames"] == 4 * 2 + 4 * 1          # fold_sleeves is two folds in motion
    assert doc["keyframes"] == [0, 4, 7, 10]
    assert doc["demonstration"]["recipe"] == ["fold_sleeves", "fold_half_v_from_left",
                                              "fold_half_h_from_bottom"]
    assert len(frame_paths(out)) == doc["frames"]
    sim = json.loads((out / "simulation.json").read_text())
    assert [s["frames"] for s in sim["states"]] == [[0, 1], [4, 5], [7, 8], [10, 11]]
    assert sorted(p.name for p in pics.iterdir()) == [
        "fold_01_fold_sleeves.png", "fold_02_fold_half_v_from_left.png",
        "fold_03_fold_half_h_from_bottom.png", "overview.png"]
    img = cv2.imread(str(pics / "overview.png"))
    assert img is not None and img.shape[1] > 500
    # the same command again gives the same frames
    rc, _, _ = run_cli("simulate", "--garment", "t-shirt", "--folds",
                       "fold_sleeves,fold_half_v_from_left", "fold_half_h_from_bottom",
                       "--out-dir", tmp_path / "again", "--still-frames", 2, "--motion-frames", 1,
                       "--seed", 2)
    assert rc == 0
    for i in (0, 5, 11):
        name = f"frame_{i:06d}_depth.png"
        assert (out / name).read_bytes() == (tmp_path / "again" / name).read_bytes()


def test_simulate_cli_random_recipe_text_output(tmp_path, run_cli):
    rc, stdout, _ = run_cli("simulate", "--random-recipe", "--seed", 1, "--out-dir", tmp_path / "r",
                            "--still-frames", 1, "--motion-frames", 0, "--noise", "none")
    assert rc == 0 and "t-shirt:" in stdout and "(laid flat)" in stdout
    assert len(frame_paths(tmp_path / "r")) == len(stdout.strip().splitlines()) - 3


@pytest.mark.parametrize("argv, message", [
    (["--still-frames", "0"], "argument --still-frames: value must be an integer in [1, 2000]"),
    (["--camera-tilt", "89"], "argument --camera-tilt: value must be a finite number in [0, 75]"),
    (["--folds", "fold_half_h_from_bottom", "fold_left_sleeve"], "already folded"),
])
def test_simulate_cli_bad_options_exit_2(tmp_path, run_cli, argv, message):
    base = ["simulate", "--out-dir", tmp_path / "rec"]
    if "--folds" not in argv:
        base += ["--folds", "fold_half_h_from_bottom"]
    if "already folded" in message:
        argv = ["--folds", "fold_left_sleeve", "fold_left_sleeve"]
    rc, stdout, stderr = run_cli(*base, *argv)
    assert rc == 2 and stdout == "" and message in stderr
    lines = stderr.strip().splitlines()       # a usage error adds a hint
    assert lines[1:] in ([], ["hint: deductive-fold simulate --help"])
    assert not (tmp_path / "rec").exists()


def test_first_random_recipe_is_the_one_a_demonstration_makes():
    # a cluster starts the longest demonstrations of a batch first by this estimate
    from deductive_fold.world.batch import DemoJob, batch_seeds, demo_cost, demonstration_for
    from deductive_fold.world.demos import first_random_recipe

    for seed in batch_seeds(3, seed=5):
        demo = demonstration_for("t-shirt", None, seed)
        garment = demo.garment
        assert first_random_recipe(garment, seed=seed) == demo.labels
        assert demo_cost(DemoJob(1, seed, "unused")) == len(demo.labels) + 1

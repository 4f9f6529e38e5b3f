import numpy as np
import pytest

from deductive_fold.errors import DataError
from deductive_fold.world.demos import demonstrate, random_demonstration
from deductive_fold.world.folding import Cloth, Fold, FoldError, stack_height
from deductive_fold.world.garments import garment_kinds, make_garment
from deductive_fold.world.primitives import ACTION_LABELS, EdgeFold, SleeveFold, primitive


def towel(width=0.6, height=0.4):
    return Cloth.lay_flat(make_garment("towel", width=width, height=height,
                                       corner_radius=0.001))


def tshirt(seed=None, **kw):
    return Cloth.lay_flat(make_garment("t-shirt", seed=seed), **kw)


@pytest.mark.parametrize("kind", garment_kinds())
def test_cloth_area_is_conserved_by_every_fold(kind):
    for seed in range(3):
        demo = random_demonstration(kind, seed=seed)
        area0 = demo.garment.cloth_area
        assert demo.states[0].outline.area == pytest.approx(demo.garment.area, rel=1e-6)
        for state in demo.states:
            assert state.area == pytest.approx(area0, rel=1e-6)
            # the footprint never grows, and layers cover it as often as the stack says
            assert state.outline.area <= demo.garment.area * (1 + 1e-6)
            assert sum(p.area * c for p, c, _ in state.regions()) == pytest.approx(area0,
                                                                                 rel=1e-5)


def test_fold_then_unfold_restores_the_outline():
    cloths = [tshirt(seed=1, angle_deg=7.0), towel(), Cloth.lay_flat(make_garment("pants"))]
    folds = [Fold.vertical(0.05, "right"), Fold.horizontal(-0.1, "below"),
             Fold.through((-0.2, -0.3), (0.25, 0.2), "left"), Fold((0.01, 0.02), (0.3, -1.0))]
    for cloth in cloths:
        for f in folds:
            back = cloth.fold(f).unfold()
            assert back.n_layers == cloth.n_layers
            # equal up to the 0.1 micron coordinate grid of the layer polygons
            assert back.outline.hausdorff_distance(cloth.outline) < 1e-6
            assert back.outline.symmetric_difference(cloth.outline).area < 1e-6 * cloth.area
            for a, b in zip(back.layers, cloth.layers):
                assert a.shape.hausdorff_distance(b.shape) < 1e-6
                assert a.face_up == b.face_up
            for k, p in cloth.landmarks.items():
                assert back.landmarks[k] == pytest.approx(p, abs=1e-12)


def test_a_whole_demonstration_unfolds_back_to_the_flat_garment():
    demo = demonstrate("t-shirt", ["fold_left_sleeve", "fold_right_sleeve",
                                   "fold_half_v_from_right", "fold_third_h_from_bottom",
                                   "fold_half_h_from_top"], seed=11)
    cloth = demo.states[-1]
    for expected in reversed(demo.states[:-1]):
        cloth = cloth.unfold()
        assert cloth.outline.hausdorff_distance(expected.outline) < 1e-6
        assert cloth.outline.symmetric_difference(expected.outline).area < 1e-6 * cloth.area
        for a, b in zip(cloth.layers, expected.layers):
            assert a.shape.geom_type == b.shape.geom_type
            assert a.shape.hausdorff_distance(b.shape) < 1e-6
    assert cloth.n_layers == 2 and not cloth.history      # back and front of the shirt
    with pytest.raises(FoldError, match="nothing to unfold"):
        cloth.unfold()


@pytest.mark.parametrize("kind", garment_kinds())
def test_every_kind_unfolds_back_through_its_whole_recipe(kind):
    for seed in range(3):
        demo = random_demonstration(kind, seed=seed)
        cloth = demo.states[-1]
        for action, (dx, dy), expected in zip(reversed(demo.actions), reversed(demo.slides),
                                              reversed(demo.states[:-1])):
            cloth = cloth.slide(-dx, -dy)   # the person pulled it back after the fold
            for _ in action.folds:          # fold_sleeves is two folds
                cloth = cloth.unfold()
            assert cloth.n_layers == expected.n_layers
            # exact up to cut dust below 1 mm^2 (dropped where a line grazes a corner)
            assert cloth.outline.hausdorff_distance(expected.outline) < 2e-3
            for a, b in zip(cloth.layers, expected.layers):
                assert a.shape.symmetric_difference(b.shape).area < 1e-4 * b.area + 1e-8


def test_layer_counts_and_heights_of_half_and_third_folds():
    c = towel()
    t = c.layers[0].thickness
    half = c.fold(Fold.vertical(0.0, "right"))
    assert half.n_layers == 2 and half.max_layers == 2
    assert {n for _, n, _ in half.regions()} == {2}
    assert half.max_height == pytest.approx(stack_height([t, t], c.garment.compressed,
                                                         c.garment.compression_depth))
    assert half.outline.area == pytest.approx(c.area / 2, rel=1e-3)
    quarter = half.fold(Fold.horizontal(0.0, "above"))
    assert quarter.n_layers == 4 and {n for _, n, _ in quarter.regions()} == {4}
    g = c.garment
    four = stack_height([t] * 4, g.compressed, g.compression_depth)
    assert quarter.height_at((-0.15, -0.1)) == pytest.approx(four)
    assert quarter.loose_height_at((-0.15, -0.1)) == pytest.approx(4 * t)
    assert 2 * t < four < 4 * t          # the lower plies are pressed by the upper ones
    assert quarter.height_at((0.15, -0.1)) == 0.0
    # a third fold: the folded third is two layers, the middle third one
    third = c.fold(Fold.vertical(0.1, "right"))
    counts = {n: p.area for p, n, _ in third.regions()}
    assert set(counts) == {1, 2}
    assert counts[2] == pytest.approx(0.2 * 0.4, rel=2e-3)
    assert counts[1] == pytest.approx(0.2 * 0.4, rel=2e-3)
    assert third.layers_at(np.array([[0.0, 0.0], [-0.2, 0.0], [0.2, 0.0]])).tolist() == [2, 1, 0]


def test_the_flap_turns_over_and_lands_on_top_in_reverse_order():
    c = towel().fold(Fold.vertical(0.0, "right")).fold(Fold.vertical(-0.15, "left"))
    # after the second fold the stack is: 2 staying layers, then 2 turned-over flap layers
    assert [layer.face_up for layer in c.layers] == [True, False, True, False]
    rec = c.history[-1]
    assert rec.stay_from == (0, 1) and rec.moved_from == (1, 0)


def test_sliding_moves_everything_and_keeps_the_history_usable():
    c = tshirt().fold(Fold.vertical(-0.15, "left"))
    moved = c.slide(0.1, -0.05)
    assert moved.area == pytest.approx(c.area)
    assert moved.outline.centroid.x == pytest.approx(c.outline.centroid.x + 0.1)
    assert moved.landmarks["hem_left"] == pytest.approx(
        (c.landmarks["hem_left"][0] + 0.1, c.landmarks["hem_left"][1] - 0.05))
    flat = moved.unfold()
    assert flat.outline.hausdorff_distance(
        tshirt().slide(0.1, -0.05).outline) < 1e-6


def test_landmarks_follow_the_cloth():
    c = tshirt()
    tip = c.landmarks["sleeve_left_top"]
    folded = c.fold(Fold.vertical(-0.2, "left"))
    assert folded.landmarks["sleeve_left_top"] == pytest.approx((-0.4 - tip[0], tip[1]))
    assert folded.landmarks["sleeve_right_top"] == c.landmarks["sleeve_right_top"]


@pytest.mark.parametrize("fold", [Fold.vertical(1.0, "right"), Fold.vertical(1.0, "left"),
                                  Fold.horizontal(-0.5, "below"),
                                  Fold.through((2, 0), (2, 1), "left")])
def test_a_fold_line_that_misses_the_cloth_is_rejected(fold):
    with pytest.raises(FoldError, match="misses the cloth") as err:
        towel().fold(fold)
    assert isinstance(err.value, DataError) and "spans x" in str(err.value)


@pytest.mark.parametrize("label", ["line:2,0,2,1,left", "line:2,0,2,1,right"])
def test_a_line_fold_that_lifts_all_or_none_of_the_cloth_is_not_planned(label):
    with pytest.raises(FoldError, match="misses the cloth"):
        primitive(label).plan(towel())


def test_degenerate_fold_lines_are_rejected():
    with pytest.raises(FoldError, match="two distinct points"):
        Fold.through((0, 0), (0, 0))
    with pytest.raises(FoldError, match="non-zero normal"):
        Fold((0, 0), (0, 0))
    with pytest.raises(FoldError, match="'left' or 'right'"):
        Fold.through((0, 0), (1, 0), "up")


def test_every_real_label_is_a_primitive_that_folds_a_tshirt():
    for label in ACTION_LABELS:
        c = tshirt(seed=2)
        if "sleeve" not in label:
            c = primitive("fold_sleeves").plan(c).apply(c)
        action = primitive(label).plan(c)
        assert action.label == label
        after = action.apply(c)
        assert after.area == pytest.approx(c.area, rel=1e-6)
        assert after.outline.area < c.outline.area
        assert len(action.grasps) == (2 if action.two_hands else 1)


def test_grasp_and_place_points_are_mirror_images_across_the_fold_line():
    c = tshirt(seed=4, angle_deg=-6.0)
    for label in ("fold_left_sleeve", "fold_half_v_from_right", "fold_third_h_from_top"):
        action = primitive(label).plan(c)
        for f in action.folds[:1]:
            for g in action.grasps:
                assert f.signed_distance(g.point) > 0.005          # on the side that moves
                assert np.asarray(g.place) == pytest.approx(f.reflect(g.point), abs=1e-9)
                assert f.signed_distance(g.place) == pytest.approx(-f.signed_distance(g.point))
                assert c.layers_at(g.point) >= 1 and g.height > 0
        c = action.apply(c)


def test_hands_needed():
    c = tshirt()
    both = primitive("fold_sleeves").plan(c)
    assert both.two_hands and [g.hand for g in both.grasps] == ["left", "right"]
    assert len(both.folds) == 2
    c = both.apply(c)
    half = primitive("fold_half_h_from_bottom").plan(c)     # 0.44 m wide edge: two hands
    assert half.two_hands and half.grasps[0].point[0] < half.grasps[1].point[0]
    narrow = primitive("fold_half_v_from_left").plan(half.apply(c))
    third = primitive("fold_third_h_from_bottom").plan(narrow.apply(half.apply(c)))
    assert not third.two_hands and len(third.grasps) == 1    # a 0.2 m edge: one hand


def test_primitive_labels_and_parameters():
    assert primitive("fold_third_v_from_left") == EdgeFold("v", "left", 1 / 3, kind="third")
    assert primitive("fold_right_sleeve", inset=0.01) == SleeveFold("right", inset=0.01)
    assert EdgeFold("h", "top", 0.3).label == "fold_third_h_from_top"
    with pytest.raises(FoldError, match="unknown fold 'fold_quarter'"):
        primitive("fold_quarter")
    with pytest.raises(FoldError, match="line:x0,y0,x1,y1"):
        primitive("line:1,2,3")
    with pytest.raises(FoldError, match="from one of"):
        EdgeFold("h", "left")


def test_sleeve_folds_need_sleeves_and_only_fold_once():
    with pytest.raises(FoldError, match="no left sleeve"):
        primitive("fold_left_sleeve").plan(towel())
    c = primitive("fold_left_sleeve").plan(tshirt()).apply(tshirt())
    with pytest.raises(FoldError, match="already folded"):
        primitive("fold_left_sleeve").plan(c)


def test_line_fold_through_the_cli_misses_the_cloth(tmp_path, run_cli):
    out = tmp_path / "rec"
    rc, stdout, stderr = run_cli("simulate", "--garment", "towel", "--folds",
                                 "line:2,0,2,1", "--out-dir", out)
    assert rc == 2 and "misses the cloth" in stderr and len(stderr.strip().splitlines()) == 1
    assert not out.exists() and list(tmp_path.iterdir()) == []
    rc, _, stderr = run_cli("simulate", "--garment", "towel", "--folds", "fold_left_sleeve",
                            "--out-dir", out)
    assert rc == 2 and "no left sleeve" in stderr

import json

import cv2
import numpy as np
import pytest
import shapely

from deductive_fold.errors import DataError
from deductive_fold.recording import Intrinsics, frame_paths
from deductive_fold.world.camera import (
    CameraPose,
    FrameSpec,
    HeightField,
    NoiseModel,
    VirtualCamera,
    read_simulation,
    state_frames,
    write_recording,
)
from deductive_fold.world.folding import Cloth, Fold
from deductive_fold.world.garments import make_garment

EXACT = VirtualCamera(noise=NoiseModel.none())


def table_points(camera, frame, mask):
    """Back-project the pixels ``mask`` of a frame into the table frame."""
    return camera.pose.C + frame.depth[mask][:, None] * camera.rays()[mask]


@pytest.fixture(scope="module")
def folded_towel():
    c = Cloth.lay_flat(make_garment("towel", seed=1))
    return c.fold(Fold.vertical(0.05, "right")).fold(Fold.horizontal(0.0, "above"))


def test_kinect_pose_matches_the_real_cloud():
    pose = CameraPose.kinect_over_table()
    R, C = pose.R, pose.C
    assert np.linalg.norm(C) == pytest.approx(1.04)
    # optical axis 63 degrees off the table normal, as in kinect_cloth.pcd
    assert np.degrees(np.arccos(-R[:, 2] @ [0, 0, 1])) == pytest.approx(63.0)
    assert np.allclose(R.T @ R, np.eye(3))
    u, v, z = pose.project([[0.0, 0.0, 0.0]], Intrinsics.kinect_v2_depth())
    assert (u[0], v[0], z[0]) == pytest.approx((256.0, 212.0, 1.04))


def test_exact_render_puts_table_at_zero_and_cloth_at_its_stack_height(folded_towel):
    frame = EXACT.render(folded_towel, seed=0)
    table = (frame.depth > 0) & ~frame.cloth_mask
    p = table_points(EXACT, frame, table)
    on_top = np.abs(p[:, 2]) < 1e-5            # float32 depth
    assert on_top.mean() > 0.5             # table top; the rest is the floor below it
    assert np.allclose(p[~on_top, 2], -EXACT.scene.table_height, atol=1e-4)
    q = table_points(EXACT, frame, frame.cloth_mask)
    assert q[:, 2].max() <= folded_towel.max_height + 1e-3
    assert q[:, 2].min() > -1e-3
    # away from the edges of the stacking regions (where the oblique camera sees the side
    # of a fold), the top surface is at the stack height to a fraction of a millimetre
    inner = shapely.union_all([p.buffer(-0.006) for p, _, _ in folded_towel.regions()])
    flat = shapely.contains_xy(inner, q[:, 0], q[:, 1])
    assert flat.sum() > 0.5 * len(q)
    err = np.abs(q[flat, 2] - folded_towel.height_at(q[flat, :2]))
    assert np.percentile(err, 99) < 5e-4


def test_cloth_pixels_are_the_projected_footprint():
    cloth = Cloth.lay_flat(make_garment("t-shirt", seed=3), angle_deg=10)
    frame = EXACT.render(cloth, seed=0)
    k = EXACT.intrinsics
    ring = np.asarray(cloth.outline.exterior.coords)
    u, v, _ = EXACT.pose.project(np.column_stack([ring, np.zeros(len(ring))]), k)
    expect = np.zeros((k.height, k.width), np.uint8)
    cv2.fillPoly(expect, [np.round(np.column_stack([u, v]) * 16).astype(np.int32)], 1,
                 cv2.LINE_8, 4)
    expect = expect.astype(bool)
    iou = (expect & frame.cloth_mask).sum() / (expect | frame.cloth_mask).sum()
    assert iou > 0.95


def test_noise_is_seeded_and_has_the_configured_size(folded_towel):
    cam = VirtualCamera()
    a, b, c = cam.render(folded_towel, 5), cam.render(folded_towel, 5), cam.render(folded_towel, 6)
    assert np.array_equal(a.depth, b.depth) and np.array_equal(a.color, b.color)
    assert not np.array_equal(a.depth, c.depth)
    scene = cam.render_scene(folded_towel, 5)
    noisy = cam.sense(scene, 1)
    valid = (noisy.depth > 0) & (scene.depth > 0) & ~scene.cloth_mask
    rel = (noisy.depth[valid] - scene.depth[valid]) / (cam.noise.depth_sigma_m
                                                       * scene.depth[valid])
    assert abs(np.mean(rel)) < 0.05 and np.std(rel) == pytest.approx(1.0, abs=0.1)
    lost = (noisy.depth == 0) & (scene.depth > 0) & (scene.depth < cam.noise.max_range_m)
    assert np.mean(lost) == pytest.approx(cam.noise.dropout, abs=0.002)
    assert noisy.color.dtype == np.uint8 and noisy.color.shape[2] == 3


def test_a_fold_in_motion_lifts_its_flap():
    towel = Cloth.lay_flat(make_garment("towel", width=0.6, height=0.4, corner_radius=0.001))
    fold = Fold.vertical(0.0, "right")
    flat = HeightField.of(towel)
    for angle in (45.0, 135.0):
        hf = HeightField.of(towel, lift=(fold, angle))
        # the far edge, 0.3 m from the line, rises to 0.3 sin(angle)
        assert hf.height.max() == pytest.approx(0.3 * np.sin(np.radians(angle)), abs=0.01)
        assert hf.height.max() > 20 * flat.height.max()
    shown = HeightField.of(towel, lift=(fold, 135.0))
    assert not shown.face_up[shown.height > 0.1].any()    # past upright: the underside shows


def test_state_frames_hold_states_and_show_folds_in_motion(folded_towel):
    flat = Cloth.lay_flat(make_garment("towel", seed=1))
    f1, f2 = Fold.vertical(0.05, "right"), Fold.horizontal(0.0, "above")
    mid = flat.fold(f1)
    specs = state_frames([flat, mid, mid.fold(f2)], still_frames=3, folds=[[f1], [f2]],
                         motion_frames=2)
    assert len(specs) == 3 * 3 + 2 * 2
    assert [s.state for s in specs] == [0, 0, 0, None, None, 1, 1, 1, None, None, 2, 2, 2]
    assert [s.lift[1] for s in specs if s.lift] == [60.0, 120.0] * 2
    with pytest.raises(DataError, match="at least 1 still frame"):
        state_frames([flat], still_frames=0)


def test_write_recording_is_the_recording_format(tmp_path, folded_towel):
    flat = Cloth.lay_flat(make_garment("towel", seed=1))
    out = write_recording(tmp_path / "rec", [flat, folded_towel], seed=3,
                          metadata={"note": "test"})
    frames = frame_paths(out)
    assert list(frames) == [0, 1] and set(frames[0]) == {"depth", "color"}
    intr = Intrinsics.load(out / "intrinsics.json")
    assert intr == Intrinsics.kinect_v2_depth()
    depth = cv2.imread(str(frames[1]["depth"]), cv2.IMREAD_UNCHANGED)
    assert depth.dtype == np.uint16 and depth.shape == (intr.height, intr.width)
    doc = json.loads((out / "simulation.json").read_text())
    assert doc["schema"] == "deductive-fold/simulated-recording" and doc["note"] == "test"
    assert [s["keyframe"] for s in doc["states"]] == [0, 1]
    assert read_simulation(out) == doc
    assert doc["states"][1]["max_layers"] == 4
    # the same inputs give the same files
    again = write_recording(tmp_path / "rec2", [flat, folded_towel], seed=3)
    for name in ("frame_000001_depth.png", "frame_000001_color.png"):
        assert (out / name).read_bytes() == (again / name).read_bytes()


def test_write_recording_never_leaves_half_a_recording(tmp_path, folded_towel):
    flat = Cloth.lay_flat(make_garment("towel", seed=1))
    write_recording(tmp_path / "rec", [flat], seed=0)
    with pytest.raises(DataError, match="not empty"):
        write_recording(tmp_path / "rec", [folded_towel], seed=0)
    before = (tmp_path / "rec" / "frame_000000_depth.png").read_bytes()

    def crash(i):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_recording(tmp_path / "rec", [folded_towel, flat], seed=0, overwrite=True,
                        progress=crash)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec"]       # no temp left
    assert (tmp_path / "rec" / "frame_000000_depth.png").read_bytes() == before
    write_recording(tmp_path / "rec", [folded_towel, flat], seed=0, overwrite=True)
    assert list(frame_paths(tmp_path / "rec")) == [0, 1]
    with pytest.raises(DataError, match="at least one frame"):
        write_recording(tmp_path / "empty", [], seed=0)
    assert isinstance(state_frames([flat])[0], FrameSpec)


@pytest.mark.parametrize("distance, tilt", [(0.2, 63.0), (4.5, 63.0), (1.0, -1.0),
                                            (1.0, 80.0), (float("nan"), 63.0)])
def test_the_kinect_pose_refuses_distances_and_tilts_out_of_range(distance, tilt):
    with pytest.raises(DataError, match=f"camera distance {distance} m / tilt {tilt} deg out "
                                        r"of range \(0.3-4 m, 0-75 deg\)"):
        CameraPose.kinect_over_table(distance, tilt)
    assert CameraPose.kinect_over_table(4.0, 75.0).position   # the ends are allowed


def test_read_simulation_checks_the_schema(tmp_path):
    from deductive_fold.errors import SchemaError

    with pytest.raises(SchemaError, match="not found"):
        read_simulation(tmp_path)
    (tmp_path / "simulation.json").write_text(json.dumps({"schema": "x", "version": 1}))
    with pytest.raises(SchemaError, match="expected schema"):
        read_simulation(tmp_path)

"""Bad input to `deductive-fold extract`: one line on stderr naming the file, exit 2, and
nothing written."""

import json

import numpy as np
import open3d as o3d
import pytest

from deductive_fold.perception.synthetic import SyntheticScene, rectangle
from deductive_fold.recording import Intrinsics, write_rgbd_frame

INTR = Intrinsics.kinect_v2_depth()


def write_pcd(path, points):
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, float)))
    assert o3d.io.write_point_cloud(str(path), pc, write_ascii=True)
    return path


def frame_dir(tmp_path, depth, intrinsics=INTR, name="rec"):
    d = tmp_path / name
    d.mkdir()
    if intrinsics is not None:
        intrinsics.save(d / "intrinsics.json")
    write_rgbd_frame(d, 0, depth)
    return d


def check_error(run_cli, tmp_path, inputs, named, says, extra=()):
    out = tmp_path / "out.dat"
    out.write_text("previous table\n")
    rc, stdout, stderr = run_cli("extract", *inputs, "-o", out, "--no-progress", *extra)
    assert rc == 2, stdout + stderr
    lines = stderr.strip().splitlines()       # usage errors add a hint
    assert lines[1:] in ([], ["hint: deductive-fold extract --help"]), stderr
    assert lines[0].startswith("deductive-fold extract: error: ")
    assert str(named) in lines[0]
    assert says in lines[0]
    assert out.read_text() == "previous table\n"      # nothing half-written


def test_empty_cloud(run_cli, tmp_path):
    p = tmp_path / "empty.pcd"
    p.write_text("# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                 "WIDTH 0\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA ascii\n")
    check_error(run_cli, tmp_path, [p], p, "empty point cloud")


def test_empty_ply(run_cli, tmp_path):
    p = tmp_path / "empty.ply"
    p.write_text("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                 "property float y\nproperty float z\nend_header\n")
    check_error(run_cli, tmp_path, [p], p, "empty point cloud")


def test_all_nan_cloud(run_cli, tmp_path):
    p = tmp_path / "nan.pcd"
    p.write_text("# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                 "WIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n"
                 "nan nan nan\nnan nan nan\nnan nan nan\n")
    check_error(run_cli, tmp_path, [p], p, "NaN")


def test_all_nan_depth(run_cli, tmp_path):
    d = frame_dir(tmp_path, np.full((INTR.height, INTR.width), np.nan))
    depth = d / "frame_000000_depth.png"
    check_error(run_cli, tmp_path, [depth], depth, "no valid reading")
    # the same frame inside a recording: every frame failed, so the recording fails
    check_error(run_cli, tmp_path, [d], depth, "no valid reading")


def test_no_plane_found(run_cli, tmp_path):
    rng = np.random.default_rng(0)
    p = write_pcd(tmp_path / "blob.pcd", rng.uniform(-0.5, 0.5, (3000, 3)) + [0, 0, 1.5])
    check_error(run_cli, tmp_path, [p], p, "no plane found")


def test_no_cloth_above_the_plane(run_cli, tmp_path):
    g = np.linspace(-0.7, 0.7, 120)
    x, y = np.meshgrid(g, g)
    rng = np.random.default_rng(0)
    table = np.column_stack([x.ravel(), y.ravel(), 1.2 + rng.normal(0, 0.0005, x.size)])
    p = write_pcd(tmp_path / "table.pcd", table)
    # a 1.4 m plane is no garment: taken as a scene, and nothing lies on it
    check_error(run_cli, tmp_path, [p], p, "no cloth above the table plane")
    check_error(run_cli, tmp_path, [p], p, "no cloth above the table plane", ["--scene"])


def test_no_cloth_in_an_empty_depth_frame(run_cli, tmp_path):
    sc = SyntheticScene(rectangle(0.01, 0.01), cloth_height=0.001, noise=0.0005)
    depth, _, _ = sc.render(INTR)
    d = frame_dir(tmp_path, depth)
    check_error(run_cli, tmp_path, [d / "frame_000000_depth.png"],
                d / "frame_000000_depth.png", "no cloth above the table plane")


@pytest.mark.parametrize("name, content, says", [
    ("garbage.pcd", b"this is not a point cloud\n", "unreadable point cloud"),
    ("garbage.ply", b"ply\nformat nonsense\n", "unreadable point cloud"),
    ("empty.ply", b"", "unreadable point cloud: the file is empty"),
    ("notply.ply", b"hello\n1 2 3\n", "a PLY file starts with the line 'ply'"),
    ("frame_000000_depth.png", b"\x89PNG but not really", "unreadable image"),
    ("notes.txt", b"hello", "unknown input type"),
])
def test_unreadable_files(run_cli, tmp_path, name, content, says):
    p = tmp_path / name
    p.write_bytes(content)
    INTR.save(tmp_path / "intrinsics.json")
    check_error(run_cli, tmp_path, [p], p, says)


def test_missing_file_and_empty_recording(run_cli, tmp_path):
    check_error(run_cli, tmp_path, [tmp_path / "nope.pcd"], tmp_path / "nope.pcd",
                "file not found")
    empty = tmp_path / "empty_rec"
    empty.mkdir()
    check_error(run_cli, tmp_path, [empty], empty, "no frame_")


def test_eight_bit_depth_png(run_cli, tmp_path):
    import cv2

    d = tmp_path / "rec8"
    d.mkdir()
    INTR.save(d / "intrinsics.json")
    cv2.imwrite(str(d / "frame_000000_depth.png"), np.zeros((INTR.height, INTR.width),
                                                            np.uint8))
    check_error(run_cli, tmp_path, [d], d / "frame_000000_depth.png", "16-bit")


def test_wrong_intrinsics(run_cli, tmp_path):
    depth = np.full((INTR.height, INTR.width), 1.0)
    # implausible values
    d = frame_dir(tmp_path, depth, intrinsics=None, name="bad_values")
    (d / "intrinsics.json").write_text(json.dumps({
        "schema": "deductive-fold/camera-intrinsics", "version": 1, "width": 512,
        "height": 424, "fx": -365.0, "fy": 365.0, "cx": 256.0, "cy": 212.0}))
    check_error(run_cli, tmp_path, [d], d / "intrinsics.json", "implausible camera intrinsics")
    # for another image size
    d = frame_dir(tmp_path, depth, intrinsics=Intrinsics(640, 480, 525.0, 525.0, 320.0, 240.0),
                  name="bad_size")
    check_error(run_cli, tmp_path, [d], d / "frame_000000_depth.png",
                "depth image is 512x424 but the intrinsics are for 640x480")
    # not JSON, and missing altogether
    d = frame_dir(tmp_path, depth, intrinsics=None, name="not_json")
    (d / "intrinsics.json").write_text("{fx: 1")
    check_error(run_cli, tmp_path, [d], d / "intrinsics.json", "not valid JSON")
    d = frame_dir(tmp_path, depth, intrinsics=None, name="none")
    check_error(run_cli, tmp_path, [d], d, "no intrinsics.json")
    check_error(run_cli, tmp_path, [d / "frame_000000_depth.png"],
                d / "frame_000000_depth.png", "no camera intrinsics")


def test_a_bad_input_among_good_ones_writes_nothing(run_cli, tmp_path):
    from deductive_fold.datasets import bundled_path

    bad = tmp_path / "bad.pcd"
    bad.write_bytes(b"nonsense")
    check_error(run_cli, tmp_path, [bundled_path("kinect_cloth.pcd"), bad], bad,
                "unreadable point cloud")
    assert not list(tmp_path.glob(".out.dat.*"))          # no temporary file left


def test_bad_options(run_cli, tmp_path):
    from deductive_fold.datasets import bundled_path

    check_error(run_cli, tmp_path, [bundled_path("kinect_cloth.pcd")], "--height-threshold",
                "value must be a finite number in (0, 1], got 0", ["--height-threshold", "0"])
    check_error(run_cli, tmp_path, [bundled_path("kinect_cloth.pcd")], "--keyframes every",
                "needs --every", ["--keyframes", "every"])


def test_fractional_image_size_and_duplicate_frame_files(run_cli, tmp_path):
    depth = np.full((INTR.height, INTR.width), 1.0)
    d = frame_dir(tmp_path, depth, intrinsics=None, name="half_pixels")
    (d / "intrinsics.json").write_text(json.dumps({
        "schema": "deductive-fold/camera-intrinsics", "version": 1, "width": 512.5,
        "height": 424, "fx": 365.0, "fy": 365.0, "cx": 256.0, "cy": 212.0}))
    check_error(run_cli, tmp_path, [d], d / "intrinsics.json", "not whole pixels")
    d = frame_dir(tmp_path, depth, name="twice")
    (d / "frame_0_depth.png").write_bytes((d / "frame_000000_depth.png").read_bytes())
    check_error(run_cli, tmp_path, [d], d, "two depth files for frame 0")

"""Recordings -> FluentTable: key frames, every N-th, given indices, videos, output format."""

import json

import numpy as np
import pytest

from deductive_fold.fluents import PAPER_FLUENT_NAMES, fluent_spec
from deductive_fold.perception import ALL_FLUENT_NAMES
from deductive_fold.perception.io import backproject
from deductive_fold.perception.synthetic import SyntheticScene, rectangle
from deductive_fold.recording import Intrinsics, write_cloud_frame, write_rgbd_frame
from deductive_fold.table import FluentTable

INTR = Intrinsics.kinect_v2_depth()
STILL = 8
# (shape, cloth top) of the three settled states and of the two moves between them
STATES = [(rectangle(0.50, 0.40), 0.008), (rectangle(0.25, 0.40), 0.016),
          (rectangle(0.25, 0.20), 0.032)]
MOVES = [(rectangle(0.38, 0.42), 0.030), (rectangle(0.25, 0.30), 0.045)]


def schedule():
    """Frame list: STILL frames of each state, two moving frames in between."""
    frames, ranges = [], []
    for i, st in enumerate(STATES):
        ranges.append((len(frames), len(frames) + STILL - 1))
        frames += [st] * STILL
        if i < len(MOVES):
            frames += [MOVES[i]] * 2
    return frames, ranges


def render(shape, top, seed):
    sc = SyntheticScene(shape, cloth_height=top, rotation=0.3, noise=0.001, seed=seed)
    return sc.render(INTR)


@pytest.fixture(scope="module")
def dense(tmp_path_factory):
    d = tmp_path_factory.mktemp("dense")
    INTR.save(d / "intrinsics.json")
    frames, ranges = schedule()
    for i, (shape, top) in enumerate(frames):
        depth, color, _ = render(shape, top, seed=100 + i)
        write_rgbd_frame(d, i, depth, color)
    return d, ranges, len(frames)


def extract(run_cli, *args):
    rc, out, err = run_cli("extract", *args, "--no-progress")
    assert rc == 0, err
    return out


def test_settled_key_frames_of_a_dense_recording(run_cli, dense, tmp_path):
    d, ranges, n = dense
    out = tmp_path / "t.dat"
    printed = extract(run_cli, d, "-o", out)
    table = FluentTable.read(out)
    assert table.fluent_names == PAPER_FLUENT_NAMES
    header = next(line for line in printed.splitlines() if line.startswith("video"))
    assert header.split()[3:] == PAPER_FLUENT_NAMES     # every fluent it wrote is printed
    assert list(table.videos) == [1, 1, 1]
    for frame, (a, b) in zip(table.frames, ranges):
        assert a <= frame <= b
    # the states read back as measured: the cloth halves, then halves again
    w = table.values[:, table.fluent_index("width")]
    h = table.values[:, table.fluent_index("height")]
    assert sorted([w[0], h[0]]) == pytest.approx([0.40, 0.50], abs=0.015)
    assert sorted([w[1], h[1]]) == pytest.approx([0.25, 0.40], abs=0.015)
    assert sorted([w[2], h[2]]) == pytest.approx([0.20, 0.25], abs=0.015)
    assert table.check_rankable() is table


def test_table_reads_back_unchanged(run_cli, dense, tmp_path):
    d, _, _ = dense
    out = tmp_path / "t.dat"
    data = json.loads(extract(run_cli, d, "-o", out, "--fluent-set", "all", "--json"))
    table = FluentTable.read(out)
    assert table.fluent_names == ALL_FLUENT_NAMES == data["fluent_names"]
    assert len(ALL_FLUENT_NAMES) >= 20
    assert table.units == [fluent_spec(n).unit for n in ALL_FLUENT_NAMES]
    rows = np.array([[r["fluents"][k] for k in ALL_FLUENT_NAMES] for r in data["rows"]])
    np.testing.assert_array_equal(table.values, rows)      # repr round trip: exact
    assert [r["frame"] for r in data["rows"]] == list(table.frames)
    assert data["videos"][0]["mode"] == "settled" and len(data["videos"][0]["runs"]) == 3


def test_every_nth_and_given_indices(run_cli, dense, tmp_path):
    d, _, n = dense
    out = tmp_path / "t.dat"
    extract(run_cli, d, "-o", out, "--every", "5")
    assert list(FluentTable.read(out).frames) == list(range(0, n, 5))
    extract(run_cli, d, "-o", out, "--indices", "21,0,10")
    assert list(FluentTable.read(out).frames) == [0, 10, 21]
    extract(run_cli, d, "-o", out, "--keyframes", "all")
    assert list(FluentTable.read(out).frames) == list(range(n))
    rc, _, err = run_cli("extract", d, "-o", out, "--indices", "0,99", "--no-progress")
    assert rc == 2 and "frame(s) [99] are not in the recording" in err and str(d) in err


def test_each_recording_is_one_video(run_cli, dense, tmp_path):
    d, _, _ = dense
    out = tmp_path / "t.dat"
    extract(run_cli, d, d, "-o", out, "--every", "7", "--first-video", "7")
    t = FluentTable.read(out)
    assert t.video_ids() == [7, 8]
    np.testing.assert_array_equal(t.values[t.videos == 7], t.values[t.videos == 8])


def test_failed_frames_count_as_moving(run_cli, dense, tmp_path):
    """Arms hiding the cloth (here: a frame with no depth) do not stop the recording."""
    src, ranges, n = dense
    d = tmp_path / "gappy"
    d.mkdir()
    for p in src.iterdir():
        (d / p.name).write_bytes(p.read_bytes())
    bad = ranges[1][0] + 2
    write_rgbd_frame(d, bad, np.full((INTR.height, INTR.width), np.nan))
    out = tmp_path / "t.dat"
    data = json.loads(extract(run_cli, d, "-o", out, "--json", "--settle-frames", "2"))
    assert len(data["videos"][0]["skipped"]) == 1
    assert "no valid reading" in data["videos"][0]["skipped"][0]
    frames = FluentTable.read(out).frames
    assert bad not in frames
    assert all(any(a <= f <= b for a, b in ranges) for f in frames)
    assert len(frames) == 3


def test_debug_pictures(run_cli, dense, tmp_path):
    d, _, _ = dense
    dbg = tmp_path / "dbg"
    extract(run_cli, d, "-o", tmp_path / "t.dat", "--indices", "0,10", "--debug-dir", dbg)
    names = sorted(p.name for p in dbg.iterdir())
    assert names == [f"v001_f{f:06d}_{k}.png" for f in (0, 10)
                     for k in ("axes", "cloth", "mask")]
    assert all((dbg / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in names)


def test_learned_mask_fluents(run_cli, dense, tmp_path):
    d, _, _ = dense
    model = tmp_path / "pca.json"
    out1, out2 = tmp_path / "a.dat", tmp_path / "b.dat"
    extract(run_cli, d, "-o", out1, "--every", "2", "--fit-mask-pca", model,
            "--mask-pca-components", "3")
    doc = json.loads(model.read_text())
    assert doc["schema"] == "deductive-fold/mask-pca" and doc["version"] == 1
    t1 = FluentTable.read(out1)
    assert t1.fluent_names[-3:] == ["mask_pc1", "mask_pc2", "mask_pc3"]
    extract(run_cli, d, "-o", out2, "--every", "2", "--mask-pca", model)
    t2 = FluentTable.read(out2)
    np.testing.assert_allclose(t2.values, t1.values, atol=1e-9)


def test_recording_of_clouds_and_loose_files(run_cli, tmp_path):
    d = tmp_path / "clouds"
    d.mkdir()
    for i, (shape, top) in enumerate(STATES[:2]):
        depth, _, _ = render(shape, top, seed=i)
        idx = np.flatnonzero(np.isfinite(depth).ravel())
        write_cloud_frame(d, 10 * i, backproject(depth.astype(np.float32), INTR, idx))
    assert sorted(p.name for p in d.iterdir()) == ["frame_000000.pcd", "frame_000010.pcd"]
    out = tmp_path / "t.dat"
    extract(run_cli, d, "-o", out, "--keyframes", "all")
    t = FluentTable.read(out)
    assert list(t.frames) == [0, 10] and t.video_ids() == [1]
    # loose files given together are one video; frame numbers from their names
    extract(run_cli, d / "frame_000000.pcd", d / "frame_000010.pcd", "-o", out)
    t2 = FluentTable.read(out)
    assert list(t2.frames) == [0, 10] and t2.video_ids() == [1]
    np.testing.assert_allclose(t2.values, t.values)
    # in another order they keep their order, numbered by position
    extract(run_cli, d / "frame_000010.pcd", d / "frame_000000.pcd", "-o", out)
    assert list(FluentTable.read(out).frames) == [0, 1]

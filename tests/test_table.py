import numpy as np
import pytest

from deductive_fold.datasets import bundled_path, kfold_videos, paper_split, parse_video_list
from deductive_fold.errors import DataError
from deductive_fold.fluents import PAPER_FLUENT_NAMES
from deductive_fold.table import FluentTable, parse_state_ref

GOOD = "0 qid:1 1:0.1 2:0.2\n5 qid:1 1:0.3 2:0.1\n0 qid:2 1:0.4 2:0.5\n3 qid:2 1:0.2 2:0.2\n"


def test_bundled_table_shape_and_names(table):
    assert len(table) == 270
    assert len(table.video_ids()) == 45
    assert table.fluent_names == PAPER_FLUENT_NAMES
    assert table.units[:3] == ["m", "m", "m"]
    assert table.state("1:0")[1] == pytest.approx(0.749493)
    assert list(table.frames[table.rows_of(1)]) == [0, 9, 13, 23, 34, 45]


def test_roundtrip_keeps_names_units_and_values(table, tmp_path):
    path = table.write(tmp_path / "t.dat")
    back = FluentTable.read(path)
    assert back.fluent_names == table.fluent_names
    assert back.units == table.units
    np.testing.assert_array_equal(back.values, table.values)
    np.testing.assert_array_equal(back.videos, table.videos)
    np.testing.assert_array_equal(back.frames, table.frames)


def test_custom_names_header_roundtrip(tmp_path):
    t = FluentTable.parse(GOOD, fluent_names=["area", "wrinkle"])
    t.units = ["m2", ""]
    t.write(tmp_path / "c.dat")
    back = FluentTable.read(tmp_path / "c.dat")
    assert back.fluent_names == ["area", "wrinkle"] and back.units == ["m2", ""]


@pytest.mark.parametrize("text, line, words", [
    ("0 qid:1 1:0.1 2:0.2\n5 1:0.3 2:0.1\n", 2, "missing qid"),
    ("0 qid:1 1:0.1 2:abc\n", 1, "not a number"),
    ("0 qid:1 1:0.1 2:0.2\n5 qid:1 1:0.3\n", 2, "expected 2"),
    ("0 qid:1 1:0.1 2:nan\n", 1, "must be finite"),
    ("0 qid:1 1:inf 2:0.1\n", 1, "must be finite"),
    ("0 qid:1 1:0.1 3:0.2\n", 1, "fluent index"),
    ("x qid:1 1:0.1\n", 1, "not an integer"),
    ("0 qid:1 1:0.1\n0 qid:2 1:0.1\n3 qid:1 1:0.1\n", 3, "appears again"),
    ("5 qid:1 1:0.1\n3 qid:1 1:0.1\n", 2, "time order"),
])
def test_malformed_lines_name_file_and_line(tmp_path, text, line, words):
    p = tmp_path / "bad.dat"
    p.write_text(text)
    with pytest.raises(DataError) as exc:
        FluentTable.read(p)
    assert f"bad.dat:{line}:" in str(exc.value)
    assert words in str(exc.value)


def test_empty_and_missing_files(tmp_path):
    (tmp_path / "e.dat").write_text("# only a comment\n")
    with pytest.raises(DataError, match="no key frames"):
        FluentTable.read(tmp_path / "e.dat")
    with pytest.raises(DataError, match="not found"):
        FluentTable.read(tmp_path / "nope.dat")


def test_one_frame_video_is_rejected_for_ranking(tmp_path):
    p = tmp_path / "one.dat"
    p.write_text("0 qid:1 1:0.1\n4 qid:1 1:0.2\n0 qid:2 1:0.3\n")
    t = FluentTable.read(p)
    with pytest.raises(DataError, match=r"one.dat:3: video 2 has 1 key frame"):
        t.check_rankable()


def test_state_refs_and_splits(table):
    assert parse_state_ref(" 3:12 ") == (3, 12)
    with pytest.raises(ValueError):
        parse_state_ref("3-12")
    with pytest.raises(DataError, match="no state 1:1"):
        table.state("1:1")
    train, test = paper_split(table)
    assert train == list(range(1, 31)) and test == list(range(31, 46))
    assert parse_video_list("1-3,7", table) == [1, 2, 3, 7]
    folds = kfold_videos(table.video_ids(), 5, seed=3)
    assert sorted(v for _, te in folds for v in te) == table.video_ids()
    assert all(set(tr).isdisjoint(te) for tr, te in folds)
    assert folds == kfold_videos(table.video_ids(), 5, seed=3)


def test_bundled_files_ship_with_license():
    for name in ("fluents.dat", "actions.txt", "kinect_cloth.pcd", "LICENSE", "README.md"):
        assert bundled_path(name).stat().st_size > 0
    assert "Shukla" in bundled_path("LICENSE").read_text()


@pytest.mark.parametrize("second, words", [
    ("5 1:0.3 2:0.1", "missing qid"),
    ("5 qid:1 1:0.3 2:x", "not a number"),
    ("5 qid:1 1:0.3", "expected 2"),
    ("5 qid:1 1:nan 2:0.1", "must be finite"),
    ("5 qid:1 1:0.3 2:-inf", "must be finite"),
])
def test_cli_reports_malformed_table_in_one_line(tmp_path, run_cli, second, words):
    p = tmp_path / "bad.dat"
    p.write_text("0 qid:1 1:0.1 2:0.2\n" + second + "\n")
    out = tmp_path / "m.json"
    rc, _, err = run_cli("learn", "--data", p, "-o", out)
    assert rc == 2
    assert err.count("\n") == 1 and "bad.dat:2:" in err and words in err
    assert not out.exists()


def test_cli_reports_one_frame_video(tmp_path, run_cli):
    p = tmp_path / "one.dat"
    p.write_text("0 qid:1 1:0.1\n4 qid:1 1:0.2\n0 qid:2 1:0.3\n3 qid:2 1:0.4\n0 qid:3 1:0.5\n")
    rc, _, err = run_cli("learn", "--data", p, "--train-videos", "2-3", "--test-videos", "1",
                         "-o", tmp_path / "m.json")
    assert rc == 2 and "one.dat:5: video 3 has 1 key frame" in err

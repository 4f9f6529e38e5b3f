import pytest

from deductive_fold.datasets import load_segments
from deductive_fold.errors import DataError
from deductive_fold.segments import join_segments, read_segments


def test_bundled_segments_join_consecutive_key_frames(table):
    segs = load_segments()
    assert len(segs) == 221
    assert len({s.label for s in segs}) == 11
    pairs = join_segments(segs, table)
    for s, (i, j) in zip(segs, pairs):
        assert (table.videos[i], table.frames[i]) == (s.video, s.start_frame)
        assert (table.videos[j], table.frames[j]) == (s.video, s.end_frame)


@pytest.mark.parametrize("text, words", [
    ("fold_left_sleeve 1:0-1:9\n", "expected <label>"),
    ("fold_left_sleeve,1:0-2:9\n", "two videos"),
    ("fold_left_sleeve,1:9-1:0\n", "not after its start"),
])
def test_malformed_segments(tmp_path, text, words):
    p = tmp_path / "a.txt"
    p.write_text(text)
    with pytest.raises(DataError, match=words) as exc:
        read_segments(p)
    assert "a.txt:1:" in str(exc.value)


def test_segment_must_span_consecutive_frames(tmp_path, table):
    p = tmp_path / "a.txt"
    p.write_text("\nfold_left_sleeve,1:0-1:13\n")
    with pytest.raises(DataError, match="a.txt:2: segment 1:0-1:13 does not span consecutive"):
        join_segments(read_segments(p), table, source=p)

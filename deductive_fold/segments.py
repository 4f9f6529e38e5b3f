"""Labelled action segments (``<label>,<V>:<F>-<V>:<F>``), joined to a FluentTable.

Labels are ground truth for judging learned operators; no learner needs them.
"""

import re
from dataclasses import dataclass
from pathlib import Path

from .artifacts import read_text
from .errors import DataError

_SEG = re.compile(r"^\s*([A-Za-z_][\w\-]*)\s*,"
                  r"\s*(-?\d+)\s*:\s*(-?\d+)\s*-\s*(-?\d+)\s*:\s*(-?\d+)\s*$")


@dataclass(frozen=True)
class ActionSegment:
    label: str
    video: int
    start_frame: int
    end_frame: int
    line: int = None

    @property
    def ref(self):
        return f"{self.video}:{self.start_frame}-{self.video}:{self.end_frame}"


def read_segments(path):
    path = Path(path)
    text = read_text(path, "action segments file")
    segments = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        m = _SEG.match(raw)
        if not m:
            raise DataError(f"expected <label>,<V>:<F>-<V>:<F>, got {raw.strip()!r}", path, lineno)
        label, v0, f0, v1, f1 = m.group(1), *map(int, m.groups()[1:])
        if v0 != v1:
            raise DataError(f"segment spans two videos ({v0} and {v1})", path, lineno)
        if f1 <= f0:
            raise DataError(f"segment ends at frame {f1}, not after its start {f0}", path, lineno)
        segments.append(ActionSegment(label, v0, f0, f1, lineno))
    if not segments:
        raise DataError("no action segments in the file", path)
    return segments


def join_segments(segments, table, source=None):
    """Rows (start, end) of each segment in ``table``; each must span consecutive key frames."""
    pairs = []
    for s in segments:
        where = dict(path=source, line=s.line)
        try:
            i, j = table.index(s.video, s.start_frame), table.index(s.video, s.end_frame)
        except DataError as exc:
            raise DataError(f"segment {s.ref}: {exc}", **where) from None
        rows = list(table.rows_of(s.video))
        if rows.index(j) != rows.index(i) + 1:
            raise DataError(f"segment {s.ref} does not span consecutive key frames", **where)
        pairs.append((i, j))
    return pairs

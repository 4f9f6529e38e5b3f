"""Transitions between consecutive key frames: (F_start, dF, F_end), paper section 4.

``Transitions.from_table(table, videos, segments)``: every demonstration of k key frames
gives k - 1 transitions. Labels from ``actions.txt`` may be attached for judging; nothing
that learns reads them.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import DataError
from ..segments import join_segments


@dataclass(frozen=True)
class Transitions:
    start: np.ndarray          # (n, m) fluents at the earlier key frame, F_start
    end: np.ndarray            # (n, m) fluents at the later key frame, F_end
    videos: np.ndarray         # (n,) video of each transition
    start_frames: np.ndarray   # (n,) frame index of F_start
    end_frames: np.ndarray     # (n,) frame index of F_end
    fluent_names: list
    labels: tuple = None       # (n,) label of the segment, or None where unlabelled

    @property
    def delta(self):
        """dF = F_end - F_start, (n, m)."""
        return self.end - self.start

    def __len__(self):
        return self.start.shape[0]

    @property
    def refs(self):
        """``"V:F-V:F"`` of each transition, as in ``actions.txt``."""
        return [f"{v}:{a}-{v}:{b}" for v, a, b in
                zip(self.videos.tolist(), self.start_frames.tolist(), self.end_frames.tolist())]

    def take(self, index):
        index = np.asarray(index, dtype=int)
        labels = None if self.labels is None else tuple(self.labels[i] for i in index)
        return Transitions(self.start[index], self.end[index], self.videos[index],
                           self.start_frames[index], self.end_frames[index],
                           list(self.fluent_names), labels)

    def of_video(self, video):
        return self.take(np.flatnonzero(self.videos == int(video)))

    @classmethod
    def from_table(cls, table, videos=None, segments=None):
        """All transitions between consecutive key frames of ``videos`` (default: every video),
        in video order. With ``segments`` each transition carries its segment's label (None
        where ``actions.txt`` has no segment for it)."""
        videos = table.video_ids() if videos is None else [int(v) for v in videos]
        a, b = [], []
        for v in videos:
            rows = table.rows_of(v)
            a.extend(rows[:-1])
            b.extend(rows[1:])
        a, b = np.array(a, dtype=int), np.array(b, dtype=int)
        labels = None
        if segments is not None:
            wanted = set(videos)
            by_rows = {}
            picked = [s for s in segments if s.video in wanted]
            for seg, rows in zip(picked, join_segments(picked, table)):
                if rows in by_rows and by_rows[rows] != seg.label:
                    raise DataError(f"segment {seg.ref} is labelled both {by_rows[rows]!r} and "
                                    f"{seg.label!r}", line=seg.line)
                by_rows[rows] = seg.label
            labels = tuple(by_rows.get((int(i), int(j))) for i, j in zip(a, b))
        return cls(table.values[a].copy(), table.values[b].copy(), table.videos[a].copy(),
                   table.frames[a].copy(), table.frames[b].copy(), list(table.fluent_names),
                   labels)

"""Ranking pairs from demonstrations: a later key frame is preferred to an earlier one.

Sparse ranking uses (first, last) of each video; dense uses every ordered pair within a
video, as in the paper. At most ``MAX_RANKING_PAIRS`` pairs are made: ranking pursuit fits
one ranking SVM per candidate fluent and step, and beyond this it runs for many minutes.
"""

import numpy as np

from ..errors import DataError
from .params import RANKINGS

MAX_RANKING_PAIRS = 250_000   # pursuit on 10^5 dense pairs takes about 35 s on 2 cores


def count_pairs(table, videos=None, ranking="dense"):
    """How many pairs ``ranking_pairs`` makes, without making them."""
    videos = table.video_ids() if videos is None else videos
    n = np.array([len(table.rows_of(v)) for v in videos], dtype=np.int64)
    n = n[n >= 2]
    return int(len(n) if ranking == "sparse" else np.sum(n * (n - 1) // 2))


def ranking_pairs(table, videos=None, ranking="dense"):
    """(n_pairs, 2) row indices (earlier, later) into ``table``."""
    if ranking not in RANKINGS:
        raise ValueError(f"ranking must be one of {RANKINGS}, got {ranking!r}")
    videos = table.video_ids() if videos is None else videos
    count = count_pairs(table, videos, ranking)
    if count > MAX_RANKING_PAIRS:
        raise DataError(f"{count} {ranking} ranking pairs exceed the limit of "
                        f"{MAX_RANKING_PAIRS} (fewer key frames per video, fewer videos, or "
                        "sparse ranking)", table.source)
    out = []
    for v in videos:
        rows = table.rows_of(v)
        if len(rows) < 2:
            continue
        if ranking == "sparse":
            out.append((rows[0], rows[-1]))
        else:
            i, j = np.triu_indices(len(rows), k=1)
            out.extend(zip(rows[i], rows[j]))
    return np.array(out, dtype=int).reshape(-1, 2)

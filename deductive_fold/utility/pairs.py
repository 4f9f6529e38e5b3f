"""Ranking pairs from demonstrations: a later key frame is preferred to an earlier one.

Sparse ranking uses (first, last) of each video; dense uses every ordered pair within a
video, as in the paper.
"""

import numpy as np

RANKINGS = ("sparse", "dense")


def ranking_pairs(table, videos=None, ranking="dense"):
    """(n_pairs, 2) row indices (earlier, later) into ``table``."""
    if ranking not in RANKINGS:
        raise ValueError(f"ranking must be one of {RANKINGS}, got {ranking!r}")
    videos = table.video_ids() if videos is None else videos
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

"""The bundled real data (45 Kinect demonstrations of t-shirt folding) and video splits."""

import re
from importlib import resources
from pathlib import Path

import numpy as np

from .errors import DataError
from .segments import read_segments
from .table import FluentTable

PAPER_TRAIN_VIDEOS = 30   # the paper: first 30 videos train, last 15 test


def bundled_path(name="fluents.dat") -> Path:
    """Path of a file of the bundled ``cloth_folding`` data set, inside the package."""
    p = Path(str(resources.files("deductive_fold") / "data" / "cloth_folding" / name))
    if not p.exists():
        raise DataError("bundled data file is missing from the installed package", p)
    return p


def load_table(path=None) -> FluentTable:
    return FluentTable.read(path or bundled_path("fluents.dat"))


def load_segments(path=None):
    return read_segments(path or bundled_path("actions.txt"))


def paper_split(table, n_train=PAPER_TRAIN_VIDEOS):
    """First ``n_train`` videos (in file order) train; the rest test."""
    vids = table.video_ids()
    if not 0 < n_train < len(vids):
        raise DataError(f"cannot train on {n_train} of {len(vids)} videos and keep some to "
                        "test", table.source)
    return vids[:n_train], vids[n_train:]


def parse_video_list(text, table):
    """``"1-30,35,40-45"`` -> list of video ids, each checked against the table (a range
    runs upwards; no video twice)."""
    known = set(table.video_ids())
    out = []
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        m = re.fullmatch(r"([0-9]{1,10})(?:\s*-\s*([0-9]{1,10}))?", part)
        if not m:
            raise DataError(f"video list {text!r}: {part!r} is not a number or range A-B")
        a = int(m.group(1))
        b = a if m.group(2) is None else int(m.group(2))
        if b < a:
            raise DataError(f"video list {text!r}: range {part!r} runs backwards (write "
                            f"{b}-{a})")
        inside = sorted(v for v in known if a <= v <= b)
        if len(inside) != b - a + 1:       # name the first missing ones, never all of them
            gaps, v = [], a
            while len(gaps) < 3 and v <= b:
                if v not in known:
                    gaps.append(v)
                v += 1
            more = " ..." if b - a + 1 - len(inside) > len(gaps) else ""
            raise DataError(f"video(s) {gaps}{more} are not in the table", table.source)
        out.extend(inside)
    if not out:
        raise DataError(f"video list {text!r} names no video")
    twice = sorted({v for v in out if out.count(v) > 1})
    if twice:
        raise DataError(f"video list {text!r} names video(s) {twice[:5]} twice")
    return out


def kfold_videos(videos, k=5, seed=0):
    """k folds over whole videos: list of (train_videos, test_videos)."""
    videos = list(videos)
    if not 2 <= k <= len(videos):
        raise DataError(f"k-fold needs 2 <= k <= {len(videos)} videos, got k={k}")
    order = np.random.default_rng(seed).permutation(len(videos))
    folds = np.array_split(order, k)
    out = []
    for f in folds:
        test = sorted(videos[i] for i in f)
        train = [v for v in videos if v not in test]
        out.append((train, test))
    return out

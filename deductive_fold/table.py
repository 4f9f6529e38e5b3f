"""FluentTable: videos x key frames x named fluents, read and written in SVMrank format.

One key frame a line: ``<frame> qid:<video> 1:<f1> 2:<f2> ...``. Lines of one video are
in time order, so a later frame is preferred (closer to the goal). Fluent names and units
go in header comments that this module writes and reads::

    # deductive-fold FluentTable v1
    # fluent 1 thickness m largest distance of a cloth point above the table plane

A table without that header and with 12 columns gets the paper's 12 fluent names.

Limits (each a one-line DataError naming the file and line): a table file of at most
``MAX_TABLE_BYTES``, fluent values of magnitude at most ``MAX_FLUENT_MAGNITUDE`` (a fluent
is a measurement; anything larger overflows the normalisation and the fits), video and
frame numbers 0 ... ``MAX_INDEX``.
"""

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .artifacts import atomic_write_text, read_text
from .errors import DataError
from .fluents import PAPER_FLUENT_NAMES, fluent_spec

HEADER = "# deductive-fold FluentTable v1"
MAX_TABLE_BYTES = 32 * 2 ** 20     # largest table file read (the bundled one is 36 kB)
MAX_FLUENT_MAGNITUDE = 1e9         # largest |fluent value| (metres, moments, counts ...)
MAX_INDEX = 2 ** 31 - 1            # largest video or frame number
# at most 10 digits, so that int() never meets a number too long to convert (4300 digits)
_FLUENT_LINE = re.compile(r"^#\s*fluent\s+(\d{1,10})\s+(\S+)\s+(\S+)(?:\s+(.*))?$")
_REF = re.compile(r"^\s*(-?\d{1,10})\s*:\s*(-?\d{1,10})\s*$")


def parse_state_ref(text, what=None):
    """``"V:F"`` -> (video, frame) as ints; a DataError (a ValueError) on anything else,
    its message starting with ``what`` (where the text came from) if given."""
    m = _REF.match(str(text))
    if not m:
        raise DataError(f"{what + ': ' if what else ''}{text!r} is not a state reference V:F "
                        "(video:frame)")
    return int(m.group(1)), int(m.group(2))


def parse_fluent_vector(tokens, names, what="fluent vector"):
    """A fluent vector in the order of ``names`` from text ``tokens``: one value per
    fluent in that order, or ``NAME=VALUE`` for every fluent in any order. Every value
    must be a finite number; a DataError starting with ``what`` says what is wrong."""
    tokens = [str(t) for t in tokens]
    names = list(names)

    def number(name, t):
        try:
            return float(t)
        except ValueError:
            raise DataError(f"{what}: {name}={t!r} is not a number") from None

    if tokens and all("=" in t for t in tokens):
        given = {}
        for t in tokens:
            k, _, v = t.partition("=")
            if k not in names:
                raise DataError(f"{what}: unknown fluent {k!r} (the model has "
                                f"{', '.join(names)})")
            if k in given:
                raise DataError(f"{what}: {k} is given twice ({k}={given[k]} and {t})")
            number(k, v)
            given[k] = v
        missing = [n for n in names if n not in given]
        if missing:
            raise DataError(f"{what}: missing values for {', '.join(missing)}")
        tokens = [given[n] for n in names]
    if len(tokens) != len(names):
        raise DataError(f"{what}: {len(tokens)} values given, the model has {len(names)} "
                        f"fluents ({', '.join(names)})")
    x = np.array([number(n, t) for n, t in zip(names, tokens)])
    bad = [f"{n}={t}" for n, t, v in zip(names, tokens, x) if not np.isfinite(v)]
    if bad:
        raise DataError(f"{what}: non-finite value {', '.join(bad)}")
    big = [f"{n}={t}" for n, t, v in zip(names, tokens, x) if abs(v) > MAX_FLUENT_MAGNITUDE]
    if big:
        raise DataError(f"{what}: {', '.join(big)} is beyond the largest fluent magnitude "
                        f"{MAX_FLUENT_MAGNITUDE:g}")
    return x


def _index(token, what, source, lineno):
    if not re.fullmatch(r"[0-9]{1,10}", token) or int(token) > MAX_INDEX:
        raise DataError(f"{what} {token[:20]!r} is not an integer 0 ... {MAX_INDEX}", source,
                        lineno)
    return int(token)


@dataclass
class FluentTable:
    values: np.ndarray            # (n_frames, n_fluents), finite floats
    videos: np.ndarray            # (n_frames,) video id of each key frame
    frames: np.ndarray            # (n_frames,) frame index of each key frame
    fluent_names: list
    units: list = None
    source: str = None
    line_numbers: np.ndarray = None   # source line of each row, for error messages
    _index: dict = field(default=None, repr=False, compare=False)
    _groups: dict = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        self.values = np.asarray(self.values, dtype=float)
        if self.values.ndim != 2:
            raise DataError(f"fluent values must be 2-D, got shape {self.values.shape}",
                            self.source)
        n, m = self.values.shape
        for key in ("videos", "frames"):
            ids = np.asarray(getattr(self, key)).reshape(-1)
            integral = ids.dtype.kind in "iu" or (ids.dtype.kind == "f"
                                                  and np.all(np.isfinite(ids))
                                                  and np.all(ids == np.round(ids)))
            if ids.size != n or (ids.size and not integral):
                raise DataError(f"{key} must be {n} integers", self.source)
            if ids.size and (ids.min() < 0 or ids.max() > MAX_INDEX):
                raise DataError(f"{key} must be numbers 0 ... {MAX_INDEX}", self.source)
            setattr(self, key, ids.astype(int))
        self.fluent_names = [str(s) for s in self.fluent_names]
        if len(self.fluent_names) != m:
            raise DataError(f"{len(self.fluent_names)} fluent names for {m} columns", self.source)
        if len(set(self.fluent_names)) != m:
            raise DataError("fluent names are not unique", self.source)
        if self.units is None:
            self.units = [fluent_spec(s).unit for s in self.fluent_names]
        self.units = [str(u) for u in self.units]
        if self.line_numbers is None:
            self.line_numbers = np.arange(1, n + 1)
        bad = np.argwhere(~(np.abs(self.values) <= MAX_FLUENT_MAGNITUDE))
        if len(bad):
            r, c = bad[0]
            v = self.values[r, c]
            why = (f"is {v}" if not np.isfinite(v) else
                   f"is {v:g}, beyond the largest fluent magnitude {MAX_FLUENT_MAGNITUDE:g}")
            raise DataError(f"fluent {c + 1} ({self.fluent_names[c]}) of video "
                            f"{self.videos[r]} frame {self.frames[r]} {why}",
                            self.source, int(self.line_numbers[r]) if self.source else None)
        self._index = {(int(v), int(f)): i
                       for i, (v, f) in enumerate(zip(self.videos, self.frames))}
        if len(self._index) != n:
            raise DataError("a (video, frame) pair appears twice", self.source)
        order = np.lexsort((self.frames, self.videos))
        cuts = np.flatnonzero(np.diff(self.videos[order])) + 1
        self._groups = {int(self.videos[g[0]]): g for g in np.split(order, cuts) if len(g)}

    # -- shape and lookup -------------------------------------------------------------
    @property
    def n_fluents(self):
        return self.values.shape[1]

    def __len__(self):
        return self.values.shape[0]

    def video_ids(self):
        """Video ids in order of first appearance."""
        _, first = np.unique(self.videos, return_index=True)
        return [int(self.videos[i]) for i in sorted(first)]

    def rows_of(self, video):
        try:
            return self._groups[int(video)]
        except KeyError:
            raise DataError(f"no video {video} in the table", self.source) from None

    def index(self, video, frame):
        try:
            return self._index[(int(video), int(frame))]
        except KeyError:
            raise DataError(f"no state {video}:{frame} (video:frame) in the table",
                            self.source) from None

    def state(self, ref):
        """Fluent vector of a state given as ``"V:F"`` or ``(V, F)``."""
        v, f = parse_state_ref(ref) if isinstance(ref, str) else ref
        return self.values[self.index(v, f)].copy()

    def subset(self, videos):
        videos = list(videos)
        rows = np.concatenate([self.rows_of(v) for v in videos]) if videos else np.array([], int)
        return FluentTable(self.values[rows], self.videos[rows], self.frames[rows],
                           list(self.fluent_names), list(self.units), self.source,
                           self.line_numbers[rows])

    def select_fluents(self, names):
        cols = [self.fluent_index(n) for n in names]
        return FluentTable(self.values[:, cols], self.videos, self.frames, list(names),
                           [self.units[c] for c in cols], self.source, self.line_numbers)

    def fluent_index(self, name):
        try:
            return self.fluent_names.index(name)
        except ValueError:
            raise DataError(f"unknown fluent {name!r} (known: {', '.join(self.fluent_names)})",
                            self.source) from None

    def initial_rows(self):
        return np.array([self.rows_of(v)[0] for v in self.video_ids()], dtype=int)

    def final_rows(self):
        return np.array([self.rows_of(v)[-1] for v in self.video_ids()], dtype=int)

    def check_rankable(self, min_frames=2):
        """Every video needs two key frames to say which state is preferred."""
        for v in self.video_ids():
            rows = self.rows_of(v)
            if len(rows) < min_frames:
                raise DataError(f"video {v} has {len(rows)} key frame(s); ranking needs at "
                                f"least {min_frames}", self.source,
                                int(self.line_numbers[rows[0]]) if self.source else None)
        return self

    # -- SVMrank I/O ------------------------------------------------------------------
    @classmethod
    def read(cls, path, fluent_names=None):
        text = read_text(path, "fluent table file", max_bytes=MAX_TABLE_BYTES)
        return cls.parse(text, source=str(Path(path)), fluent_names=fluent_names)

    @classmethod
    def parse(cls, text, source="<string>", fluent_names=None):
        header = {}
        rows, videos, frames, lines = [], [], [], []
        n_expected, first_line = None, None
        seen_videos = set()
        for lineno, raw in enumerate(text.splitlines(), start=1):
            stripped = raw.strip()
            if not stripped:
                continue
            if stripped.startswith("#"):
                m = _FLUENT_LINE.match(stripped)
                if m:
                    unit = "" if m.group(3) == "-" else m.group(3)
                    header[int(m.group(1))] = (m.group(2), unit)
                continue
            body = stripped.split("#", 1)[0].split()
            frame = _index(body[0], "frame index", source, lineno)
            if len(body) < 2 or not body[1].startswith("qid:"):
                raise DataError("missing qid:<video> after the frame index", source, lineno)
            video = _index(body[1][4:], "video id in qid", source, lineno)
            vals = []
            for k, tok in enumerate(body[2:], start=1):
                idx, sep, val = tok.partition(":")
                if not sep:
                    raise DataError(f"token {tok!r} is not <index>:<value>", source, lineno)
                if idx != str(k):
                    raise DataError(f"fluent index {idx!r} where {k} was expected "
                                    "(indices must run 1, 2, 3 ...)", source, lineno)
                try:
                    x = float(val)
                except ValueError:
                    raise DataError(f"value {val!r} of fluent {k} is not a number", source,
                                    lineno) from None
                if not math.isfinite(x):
                    raise DataError(f"value of fluent {k} is {val} (must be finite)", source,
                                    lineno)
                if abs(x) > MAX_FLUENT_MAGNITUDE:
                    raise DataError(f"value of fluent {k} is {val}, beyond the largest fluent "
                                    f"magnitude {MAX_FLUENT_MAGNITUDE:g}", source, lineno)
                vals.append(x)
            if not vals:
                raise DataError("no fluent values on the line", source, lineno)
            if n_expected is None:
                n_expected, first_line = len(vals), lineno
            elif len(vals) != n_expected:
                raise DataError(f"{len(vals)} fluent values, expected {n_expected} as on line "
                                f"{first_line}", source, lineno)
            if videos and video != videos[-1]:
                if video in seen_videos:
                    raise DataError(f"video {video} appears again after other videos; keep "
                                    "each video's lines together", source, lineno)
            elif videos and frame <= frames[-1]:
                raise DataError(f"frame {frame} of video {video} does not come after frame "
                                f"{frames[-1]}; lines of a video must be in time order",
                                source, lineno)
            seen_videos.add(video)
            rows.append(vals)
            videos.append(video)
            frames.append(frame)
            lines.append(lineno)
        if not rows:
            raise DataError("no key frames in the file", source)
        names, units = cls._names_for(n_expected, header, fluent_names, source)
        return cls(np.array(rows), np.array(videos), np.array(frames), names, units, source,
                   np.array(lines))

    @staticmethod
    def _names_for(n, header, fluent_names, source):
        if fluent_names is not None:
            if len(fluent_names) != n:
                raise DataError(f"{len(fluent_names)} fluent names given for {n} columns", source)
            return list(fluent_names), None
        if header:
            if sorted(header) != list(range(1, n + 1)):
                raise DataError(f"header names fluents {sorted(header)}, but lines have {n}",
                                source)
            return [header[i][0] for i in range(1, n + 1)], [header[i][1] for i in range(1, n + 1)]
        if n == len(PAPER_FLUENT_NAMES):
            return list(PAPER_FLUENT_NAMES), None
        return [f"f{i}" for i in range(1, n + 1)], None

    def to_svmrank(self):
        out = [HEADER]
        for i, (name, unit) in enumerate(zip(self.fluent_names, self.units), start=1):
            desc = fluent_spec(name).description
            out.append(f"# fluent {i} {name} {unit or '-'} {desc}".rstrip())
        for row, v, f in zip(self.values, self.videos, self.frames):
            feats = " ".join(f"{k}:{float(x)!r}" for k, x in enumerate(row, start=1))
            out.append(f"{int(f)} qid:{int(v)} {feats}")
        return "\n".join(out) + "\n"

    def write(self, path):
        """Write atomically in SVMrank format with the names header."""
        return atomic_write_text(path, self.to_svmrank())

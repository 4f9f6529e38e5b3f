"""Where a start state comes from: what a user has, named by one piece of text.

    V:F                 a key frame of the table in use (the bundled data by default)
    TABLE.dat:V:F       a key frame of another fluent table (SVMrank, with its header)
    RECORDING_DIR/      a recording (``frame_NNNNNN_*`` files, see ``recording.py``): its
                        first frame, measured by the perception pipeline
    CLOUD.pcd|.ply      one point cloud of the cloth, measured by the perception pipeline

``state_source(text, table, operators)`` gives the fluent vector (in the operators' fluent
order), a label and, for a key frame, the table and (video, frame) it is. Anything else is
a DataError naming the text and what is accepted.
"""

import re
from pathlib import Path
from typing import NamedTuple

from ..errors import DataError
from ..table import parse_state_ref
from .problem import state_of_video

_REF = re.compile(r"^\d+:\d+$")
ACCEPTED = ("a state reference V:F (video:frame), TABLE.dat:V:F, a recording directory or a "
            "point cloud file (.pcd, .ply)")


class Source(NamedTuple):
    """A start state read from a source: fluents (operators' order), label, and for a key
    frame its (video, frame) and the table it belongs to."""
    fluents: object
    label: str
    ref: tuple = None
    table: object = None


def _measured(observation, operators, what):
    """The fluents the perception pipeline measures on an observation (a cloud or an RGB-D
    frame), in the operators' order."""
    from ..perception.extract import FluentExtractor

    state = FluentExtractor().measure(observation)
    missing = [n for n in operators.fluent_names if n not in state.fluents]
    if missing:
        raise DataError(f"{what}: the extractor does not measure the model's fluents "
                        f"{missing}", observation.source)
    return operators.as_state({n: state.fluents[n] for n in operators.fluent_names})


def state_source(text, table, operators, what="--from"):
    """The Source named by ``text`` (see the module docstring); ``table``: the table a
    plain V:F refers to."""
    from ..perception.extract import recording_frames
    from ..perception.io import CLOUD_SUFFIXES, read_cloud

    text = str(text).strip()
    if _REF.match(text):
        if table is None:
            raise DataError(f"{what}: {text} names a key frame, but no table is given")
        at = parse_state_ref(text, what)
        return Source(state_of_video(table, at, operators), text, at, table)
    head, _, tail = text.rpartition(":")
    path, _, video = head.rpartition(":")
    if path and _REF.match(f"{video}:{tail}") and path.lower().endswith(".dat"):
        from ..datasets import load_table

        other = load_table(path)
        at = parse_state_ref(f"{video}:{tail}", what)
        return Source(state_of_video(other, at, operators), text, at, other)
    p = Path(text)
    if p.is_dir():
        first = recording_frames(p)[0]       # a DataError names a directory without frames
        return Source(_measured(first.read(), operators, what), f"{p.name} frame {first.frame}")
    if p.suffix.lower() in CLOUD_SUFFIXES:
        return Source(_measured(read_cloud(p), operators, what), p.name)
    if p.exists():
        raise DataError(f"{what}: {text!r} is neither a recording directory nor a point "
                        f"cloud; give {ACCEPTED}")
    raise DataError(f"{what}: {text!r} is not {ACCEPTED}")

"""The perception pipeline, and recordings -> FluentTable.

``FluentExtractor.measure(observation)`` runs segment -> align -> mask -> fluents on one
cloud or RGB-D frame. ``extract_table(inputs, ...)`` turns recordings into the
FluentTable the utility and operator learners read:

* each recording directory is one video (``qid``), its rows the key frames chosen by
  ``keyframes`` ("settled": detected, "every": every N-th frame, "indices": given frame
  numbers, "all"); a row's frame number is the frame's file-name index;
* loose files (clouds or depth PNGs) given together form one more video, one row each,
  in the order given (frame numbers from ``frame_N`` names when they increase,
  otherwise positions 0, 1, 2, ...).
"""

import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from sklearn.base import BaseEstimator, clone

from ..errors import DataError
from ..fluents import PAPER_FLUENT_NAMES
from ..recording import Intrinsics, frame_paths
from ..table import FluentTable
from .align import Alignment, align_to_plane
from .dictionary import ALL_FLUENT_NAMES, ENTROPY_BIN, LAYER_THICKNESS, dictionary_fluents
from .io import (
    CLOUD_SUFFIXES,
    Observation,
    color_path_for,
    read_cloud,
    read_observation,
    read_rgbd_frame,
)
from .keyframes import DETECTION_FLUENTS, KeyframeDetector, every_nth, given_indices
from .mask import MASK_SIZE, ClothMask, cloth_mask
from .paper_fluents import paper_fluents
from .segment import ClothSegmenter, Segmentation

FLUENT_SETS = {"paper": PAPER_FLUENT_NAMES, "all": ALL_FLUENT_NAMES}
KEYFRAME_MODES = ("settled", "every", "indices", "all")
_FRAME_NUMBER = re.compile(r"^frame_(\d+)")


@dataclass
class ClothState:
    """Everything measured on one observation."""

    source: str
    fluents: dict
    segmentation: Segmentation
    alignment: Alignment
    mask: ClothMask
    timings: dict = field(default_factory=dict)   # milliseconds per step
    observation: Observation = None

    def vector(self, names):
        return np.array([self.fluents[n] for n in names], float)


class FluentExtractor(BaseEstimator):
    """Fluents of the cloth in a cloud or RGB-D frame (scikit-learn style parameters).

    ``fluent_set``: "paper" (the 12 columns of the real data) or "all" (those plus the
    dictionary of ``dictionary.py``). ``segmenter``: a :class:`ClothSegmenter` (default
    settings if None). ``stretch``: stretch the 100x100 mask to the cloth's box, as the
    real data does (see ``mask.py``). ``mask_pca``: a fitted :class:`MaskPCA` whose
    scores are appended as learned fluents.
    """

    def __init__(self, fluent_set="paper", segmenter=None, mask_size=MASK_SIZE, stretch=True,
                 layer_thickness=LAYER_THICKNESS, entropy_bin=ENTROPY_BIN, mask_pca=None):
        self.fluent_set = fluent_set
        self.segmenter = segmenter
        self.mask_size = mask_size
        self.stretch = stretch
        self.layer_thickness = layer_thickness
        self.entropy_bin = entropy_bin
        self.mask_pca = mask_pca

    @property
    def fluent_names(self):
        if self.fluent_set not in FLUENT_SETS:
            raise ValueError(f"fluent_set must be one of {sorted(FLUENT_SETS)}, not "
                             f"{self.fluent_set!r}")
        names = list(FLUENT_SETS[self.fluent_set])
        if self.mask_pca is not None:
            names += list(self.mask_pca.get_feature_names_out())
        return names

    def measure(self, obs: Observation) -> ClothState:
        _ = self.fluent_names      # checks fluent_set
        seg = self.segmenter if self.segmenter is not None else ClothSegmenter()
        t0 = time.perf_counter()
        s = seg.segment(obs)
        t1 = time.perf_counter()
        al = align_to_plane(s.points, s.plane, obs.source)
        t2 = time.perf_counter()
        cm = cloth_mask(al.x, al.y, self.mask_size, self.stretch, al.spacing)
        if not cm.point_kept.all():      # stray points off the silhouette: drop, measure again
            s = s.subset(cm.point_kept)
            s.info["stray_points"] = int((~cm.point_kept).sum())
            al = align_to_plane(s.points, s.plane, obs.source)
            cm = cloth_mask(al.x, al.y, self.mask_size, self.stretch, al.spacing)
        t3 = time.perf_counter()
        fl = paper_fluents(s.heights, al, cm)
        if self.fluent_set == "all":
            fl.update(dictionary_fluents(s.heights, al, cm, s.segmented,
                                         self.layer_thickness, self.entropy_bin))
        if self.mask_pca is not None:
            scores = self.mask_pca.transform([cm.mask])[0]
            fl.update(zip(self.mask_pca.get_feature_names_out(), map(float, scores)))
        t4 = time.perf_counter()
        bad = [k for k, v in fl.items() if not np.isfinite(v)]
        if bad:
            raise DataError(f"fluent(s) {', '.join(bad)} came out non-finite", obs.source)
        timings = {"segment": t1 - t0, "align": t2 - t1, "mask": t3 - t2, "fluents": t4 - t3}
        return ClothState(obs.source, fl, s, al, cm, {k: v * 1e3 for k, v in timings.items()},
                          obs)

    def measure_path(self, path, intrinsics=None) -> ClothState:
        return self.measure(read_observation(path, intrinsics))


# --- inputs -------------------------------------------------------------------------------

@dataclass
class FrameRef:
    """One frame of a video: its number and how to read it."""

    frame: int
    path: Path                      # the cloud, or the depth PNG
    color: Path = None
    intrinsics: object = None       # Intrinsics or a path to them (RGB-D only)

    def read(self):
        if self.path.suffix.lower() in CLOUD_SUFFIXES:
            return read_cloud(self.path)
        return read_rgbd_frame(self.path, self.color, self.intrinsics)


@dataclass
class VideoInput:
    video: int
    source: str                     # the directory, or "files"
    frames: list                    # FrameRef in time order
    is_recording: bool


def recording_frames(directory, intrinsics=None):
    """FrameRefs of a recording directory (see ``deductive_fold.recording``)."""
    directory = Path(directory)
    frames = frame_paths(directory)
    refs = []
    intr = intrinsics
    for idx, kinds in frames.items():
        if "depth" in kinds and "cloud" in kinds:
            raise DataError(f"frame {idx} has both a point cloud and a depth image",
                            kinds["depth"])
        if "cloud" in kinds:
            refs.append(FrameRef(idx, kinds["cloud"]))
            continue
        if "depth" not in kinds:
            raise DataError(f"frame {idx} has a colour image but no depth image",
                            kinds["color"])
        if intr is None:
            ipath = directory / "intrinsics.json"
            if not ipath.exists():
                raise DataError("recording of RGB-D frames has no intrinsics.json", directory)
            intr = Intrinsics.load(ipath)
        refs.append(FrameRef(idx, kinds["depth"], kinds.get("color"), intr))
    return refs


def _file_ref(path, frame, intrinsics):
    p = Path(path)
    if p.suffix.lower() == ".png":
        if p.name.endswith("_color.png"):
            raise DataError("give the depth image of a frame (..._depth.png), not its "
                            "colour image", p)
        return FrameRef(frame, p, color_path_for(p), intrinsics)
    if p.suffix.lower() in CLOUD_SUFFIXES:
        return FrameRef(frame, p)
    raise DataError("unknown input type (expected a .pcd/.ply cloud, a depth .png or a "
                    "recording directory)", p)


def group_inputs(paths, first_video=1):
    """Group CLI inputs into videos without reading them: each directory one video, loose
    files together one more (at the place of the first). A list of ``(video, source,
    paths, is_recording)``; a worker turns each into a :class:`VideoInput`."""
    if not paths:
        raise DataError("no input given (clouds, depth PNGs or recording directories)")
    groups, loose, loose_at = [], [], None
    for p in map(Path, paths):
        if p.is_dir():
            groups.append((str(p), [p], True))
        else:
            if loose_at is None:
                loose_at = len(groups)
                groups.append(None)
            loose.append(p)
    if loose:
        groups[loose_at] = ("files", loose, False)
    return [(first_video + i, source, ps, rec) for i, (source, ps, rec) in enumerate(groups)]


def video_input(video, source, paths, is_recording, intrinsics=None):
    """The :class:`VideoInput` of one group of ``group_inputs`` (reads the directory
    listing and the intrinsics, not the frames)."""
    if isinstance(intrinsics, (str, Path)):
        intrinsics = Intrinsics.load(intrinsics)
    if is_recording:
        return VideoInput(video, source, recording_frames(paths[0], intrinsics), True)
    for p in paths:
        if not p.exists():
            raise DataError("file not found", p)
    numbers = [_FRAME_NUMBER.match(p.name) for p in paths]
    if all(numbers) and all(int(b.group(1)) > int(a.group(1))
                            for a, b in zip(numbers, numbers[1:])):
        frames = [int(m.group(1)) for m in numbers]
    else:
        frames = list(range(len(paths)))
    return VideoInput(video, source, [_file_ref(p, f, intrinsics)
                                      for p, f in zip(paths, frames)], False)


def plan_inputs(paths, intrinsics=None, first_video=1):
    """Group CLI inputs into videos: each directory one video, loose files one more."""
    if isinstance(intrinsics, (str, Path)):
        intrinsics = Intrinsics.load(intrinsics)
    return [video_input(*g, intrinsics) for g in group_inputs(paths, first_video)]


# --- recordings -> table --------------------------------------------------------------------

@dataclass
class Row:
    """One table row: video, frame, the file it was measured on, its fluents."""

    video: int
    frame: int
    source: str
    values: np.ndarray = None


def _measure_all(extractor, refs, desc, progress, tolerate):
    """Fluent vectors of all ``refs`` (NaN rows where a tolerated frame failed)."""
    from tqdm.auto import tqdm

    names = extractor.fluent_names
    values = np.full((len(refs), len(names)), np.nan)
    masks = [None] * len(refs)
    errors = []
    quiet = None if progress else True      # None: tqdm shows bars on a terminal only
    for i, ref in enumerate(tqdm(refs, desc=desc, unit="frame", disable=quiet, leave=False)):
        try:
            st = extractor.measure(ref.read())
        except DataError as exc:
            if not tolerate:
                raise
            errors.append(exc)
            continue
        values[i] = st.vector(names)
        masks[i] = np.packbits(st.mask.binary)
    return values, masks, errors


@dataclass
class VideoJob:
    """One video to extract, as a unit of work: paths and settings, never frames (the
    worker that runs it reads the recording itself)."""

    video: int
    source: str
    paths: list
    is_recording: bool
    extractor: FluentExtractor
    keyframes: str = "settled"
    every: int = None
    indices: list = None
    detector: KeyframeDetector = None
    intrinsics: object = None
    debug_dir: str = None
    progress: bool = False


@dataclass
class VideoResult:
    """What a worker sends back for one video: its report entry, rows (numbers only),
    the rows' masks packed to bits, and the debug PNGs it wrote."""

    entry: dict
    rows: list
    packed_masks: list
    debug_files: list


def extract_video(job: VideoJob) -> VideoResult:
    """Measure one video (the unit of ``extract_table``; runs on a worker)."""
    extractor = job.extractor
    names = extractor.fluent_names
    vid = video_input(job.video, job.source, job.paths, job.is_recording, job.intrinsics)
    refs = vid.frames
    mode = job.keyframes if vid.is_recording else "all"
    entry = {"video": vid.video, "source": vid.source, "frames": len(refs), "mode": mode,
             "skipped": []}
    rows, packed, debug_files = [], [], []

    def debug(frame, state):
        if job.debug_dir is not None:
            from .debug import write_debug
            debug_files.extend(str(p) for p in write_debug(
                state, job.debug_dir, f"v{vid.video:03d}_f{frame:06d}"))

    if mode == "settled":
        values, masks, errors = _measure_all(extractor, refs, f"video {vid.video}",
                                             job.progress, tolerate=True)
        entry["skipped"] = [str(e) for e in errors]
        if len(errors) == len(refs):
            raise errors[0]
        # detect on the same, well-behaved fluents whatever the set extracted
        cols = [names.index(n) for n in DETECTION_FLUENTS]
        det = clone(job.detector or KeyframeDetector())
        det.fit(values[:, cols], source=vid.source)
        chosen = det.keyframes_
        entry["runs"] = [[refs[a].frame, refs[b - 1].frame] for a, b in det.runs_]
        for pos in chosen:
            rows.append(Row(vid.video, refs[pos].frame, str(refs[pos].path),
                            values=values[pos]))
            packed.append(masks[pos])
        if job.debug_dir is not None:
            for pos in chosen:
                debug(refs[pos].frame, extractor.measure(refs[pos].read()))
    else:
        if mode == "every":
            chosen = every_nth(len(refs), job.every if job.every is not None else 1)
        elif mode == "indices":
            chosen = given_indices([r.frame for r in refs], job.indices or [], vid.source)
        else:
            chosen = np.arange(len(refs))
        from tqdm.auto import tqdm

        quiet = None if job.progress and len(chosen) > 1 else True
        for pos in tqdm(chosen, desc=f"video {vid.video}", unit="frame", disable=quiet,
                        leave=False):
            st = extractor.measure(refs[pos].read())
            # keep the numbers, not the state: a frame's state holds its depth image
            rows.append(Row(vid.video, refs[pos].frame, str(refs[pos].path),
                            values=st.vector(names)))
            packed.append(np.packbits(st.mask.binary))
            debug(refs[pos].frame, st)
    entry["keyframes"] = [int(refs[p].frame) for p in chosen]
    return VideoResult(entry, rows, packed, debug_files)


def video_jobs(inputs, extractor=None, keyframes="settled", every=None, indices=None,
               detector=None, intrinsics=None, first_video=1, progress=False, debug_dir=None):
    """The :class:`VideoJob` of each video of ``inputs`` (the units of ``extract_table``),
    checking the settings first; nothing is read but the intrinsics."""
    extractor = extractor or FluentExtractor()
    if keyframes not in KEYFRAME_MODES:
        raise DataError(f"keyframes must be one of {KEYFRAME_MODES}, not {keyframes!r}")
    _ = extractor.fluent_names      # checks the fluent set before any work
    if isinstance(intrinsics, (str, Path)):
        intrinsics = Intrinsics.load(intrinsics)
    return [VideoJob(v, source, paths, rec, extractor, keyframes, every, indices, detector,
                     intrinsics, None if debug_dir is None else str(debug_dir), progress)
            for v, source, paths, rec in group_inputs(inputs, first_video)]


def assemble_table(jobs, done):
    """``(table, report, rows, masks)`` from the jobs and their
    :class:`deductive_fold.parallel.UnitResults` (see ``extract_table``)."""
    if not done.succeeded:
        if len(jobs) == 1:
            raise done.failures[0].exception
        more = len(done.failures) - 1
        raise DataError(f"no video could be extracted: {done.failures[0]}"
                        + (f" (and {more} more)" if more else ""))
    failed = {f.index: f for f in done.failures}
    rows, row_masks, report = [], [], []
    extractor = jobs[0].extractor
    size = extractor.mask_size
    for i, job in enumerate(jobs):
        if i in failed:
            report.append({"video": job.video, "source": job.source,
                           "failed": failed[i].error, "error_kind": failed[i].kind})
            continue
        res = done.results[i]
        report.append({**res.entry, "debug_files": res.debug_files})
        rows.extend(res.rows)
        row_masks.extend(np.unpackbits(m)[: size * size].reshape(size, size) * np.uint8(255)
                         for m in res.packed_masks)
    if not rows:
        raise DataError("no key frames chosen (empty --indices?)", jobs[0].source)
    table = FluentTable(np.array([r.values for r in rows]), [r.video for r in rows],
                        [r.frame for r in rows], extractor.fluent_names)
    return table, report, rows, row_masks


def job_cost(job):
    """How much work a :class:`VideoJob` is, roughly: the files of its recording (or its
    loose files), counted without reading them; 0 for a folder that cannot be listed (the
    worker reports it). A cluster starts the largest first (``Runner.map``'s ``cost``)."""
    if not job.is_recording:
        return len(job.paths)
    try:
        with os.scandir(job.paths[0]) as entries:
            return sum(1 for _ in entries)
    except OSError:
        return 0


def extract_table(inputs, extractor=None, keyframes="settled", every=None, indices=None,
                  detector=None, intrinsics=None, first_video=1, progress=True,
                  debug_dir=None, runner=None, strict=True):
    """Measure inputs (paths) and build a FluentTable, one video per unit of ``runner``
    (a :class:`deductive_fold.parallel.Runner`; None: in this process).

    Returns ``(table, report, rows, masks)``: ``report`` has one dict per video (source,
    frames read, key frames, settled runs, frames skipped, debug PNGs written; a video
    that failed has ``failed``, the one-line reason, and no rows), ``rows`` one
    :class:`Row` per table row (with its source file), ``masks`` the aligned 100x100 mask
    of each row (for fitting learned fluents). With ``strict`` the first failed video
    raises its error; otherwise the others still finish and only a run in which every
    video failed raises. ``debug_dir``: write PNGs of each key frame's segmentation, mask
    and axes there.
    """
    from ..parallel import Runner

    runner = runner or Runner()
    jobs = video_jobs(inputs, extractor, keyframes, every, indices, detector, intrinsics,
                      first_video, progress and not runner.distributed, debug_dir)
    # the listing only matters to a cluster (which unit to start first)
    cost = [job_cost(j) for j in jobs] if runner.distributed else None
    done = runner.map(extract_video, jobs, names=[j.source for j in jobs], desc="extract",
                      unit="video", progress=progress, strict=strict, cost=cost)
    return assemble_table(jobs, done)


__all__ = ["FluentExtractor", "ClothState", "extract_table", "extract_video", "job_cost",
           "plan_inputs",
           "group_inputs", "video_input", "video_jobs", "assemble_table", "VideoJob",
           "VideoResult",
           "recording_frames", "FLUENT_SETS", "KEYFRAME_MODES"]

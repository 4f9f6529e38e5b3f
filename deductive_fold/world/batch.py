"""Many seeded demonstrations at once: a corpus folder of recordings and their table.

``simulate_batch(n, out_dir, ...)`` makes demonstration i (i = 1..n) from its own seed
``seeds[i - 1]`` (drawn from ``seed`` by a SeedSequence; the same demonstration as
``deductive-fold simulate --seed S`` with that seed and the same settings), writes its
recording as ``out_dir/demo_NNNN/`` and measures the recording's key frames with the
perception extractor on the worker that wrote it, so frames never travel. The table of
all demonstrations (video i = demonstration i, one row per state) is ``out_dir/fluents.dat``
and ``out_dir/batch.json`` lists the seeds, the recordings and the demonstrations that
failed (a recipe the garment could not take), by name.

Each demonstration is a unit of a :class:`deductive_fold.parallel.Runner`, in this process
or on a Dask cluster; the folder is built in a temporary folder beside ``out_dir`` and
renamed into place at the end, so nothing is half-written (a cluster's workers must see
that folder: a shared file system).
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..artifacts import atomic_directory, check_output_dir, write_json
from ..errors import DataError
from ..table import FluentTable

BATCH_SCHEMA = "deductive-fold/simulation-batch"
MAX_BATCH = 100_000          # demonstrations of one batch (each is a folder of frames)
TABLE_NAME = "fluents.dat"
BATCH_NAME = "batch.json"


def demo_name(i):
    """The folder of demonstration ``i`` (1-based) in a batch."""
    return f"demo_{i:04d}"


def batch_seeds(n, seed=0):
    """The seed of each of ``n`` demonstrations (a prefix does not depend on ``n``)."""
    return [int(s) for s in np.random.SeedSequence(seed).generate_state(n)]


@dataclass
class DemoJob:
    """One demonstration to simulate and measure (a unit of work: settings and a path)."""

    video: int
    seed: int
    directory: str
    garment: str = "t-shirt"
    folds: list = None             # None: a random recipe
    jitter: bool = False
    camera: object = None          # VirtualCamera (default: the Kinect of the real data)
    still_frames: int = 8
    motion_frames: int = 2
    extractor: object = None       # FluentExtractor (default: the paper's fluents)


def demonstration_for(garment, folds, seed, jitter=False):
    """The demonstration ``simulate`` makes of ``garment`` with ``folds`` (None: a random
    recipe) from ``seed``."""
    from .demos import demonstrate, random_demonstration
    from .garments import garment_from_spec

    g = garment_from_spec(garment, seed=seed)
    if folds is None:
        return random_demonstration(g, seed=seed)
    return demonstrate(g, folds, seed=seed, jitter=jitter)


def demo_cost(job: DemoJob):
    """How long demonstration ``job`` is, roughly: the states of its recipe (the one its
    seed draws first), known in milliseconds without making it. A cluster starts the
    longest first (``Runner.map``'s ``cost``)."""
    if job.folds is not None:
        return len(job.folds) + 1
    from .demos import first_random_recipe
    from .garments import garment_from_spec

    return len(first_random_recipe(garment_from_spec(job.garment, seed=job.seed),
                                   seed=job.seed)) + 1


def simulate_demo(job: DemoJob):
    """Render one demonstration to ``job.directory`` and measure its states' key frames;
    ``(values, frames, summary)`` (runs on a worker)."""
    from ..perception.extract import FluentExtractor, VideoJob, extract_video
    from .camera import VirtualCamera, read_simulation, write_recording

    demo = demonstration_for(job.garment, job.folds, job.seed, job.jitter)
    frames = demo.frames(job.still_frames, job.motion_frames)
    out = write_recording(job.directory, frames, job.camera or VirtualCamera(), seed=job.seed,
                          metadata={"demonstration": demo.to_dict()}, overwrite=True)
    keyframes = [st["keyframe"] for st in read_simulation(out)["states"]]
    res = extract_video(VideoJob(job.video, str(out), [out], True,
                                 job.extractor or FluentExtractor(), keyframes="indices",
                                 indices=keyframes))
    summary = {"video": job.video, "seed": job.seed, "recording": Path(out).name,
               "garment": demo.garment.kind, "recipe": demo.labels, "frames": len(frames),
               "keyframes": keyframes}
    return (np.array([r.values for r in res.rows]), [r.frame for r in res.rows],
            summary)


@dataclass
class BatchResult:
    table: FluentTable
    demonstrations: list        # summaries of those that succeeded, in order
    failures: list              # parallel.Failure, by demonstration name
    directory: Path


def simulate_batch(n, out_dir, garment="t-shirt", folds=None, seed=0, jitter=False,
                   camera=None, still_frames=8, motion_frames=2, extractor=None,
                   overwrite=False, runner=None, strict=False, progress=True):
    """Simulate ``n`` demonstrations into ``out_dir`` (see the module docstring); a
    :class:`BatchResult`. With ``strict`` a failed demonstration raises and nothing is
    written; otherwise the others are kept and the failures listed in ``batch.json``.
    A batch in which every demonstration failed raises."""
    from ..parallel import Runner

    if not 1 <= int(n) <= MAX_BATCH:
        raise DataError(f"--batch must be 1 to {MAX_BATCH}, not {n}")
    from ..perception.extract import FluentExtractor

    extractor = extractor or FluentExtractor()
    out_dir = check_output_dir(out_dir, replace=True)
    if out_dir.is_dir() and any(out_dir.iterdir()) and not overwrite:
        raise DataError("output directory exists and is not empty (choose another, or "
                        "overwrite it: --overwrite)", out_dir)
    runner = runner or Runner()
    seeds = batch_seeds(n, seed)
    names = [demo_name(i + 1) for i in range(n)]
    with atomic_directory(out_dir) as tmp:
        jobs = [DemoJob(i + 1, s, str(tmp / name), str(garment), folds, jitter, camera,
                        still_frames, motion_frames, extractor)
                for i, (s, name) in enumerate(zip(seeds, names))]
        # only a cluster needs to know which demonstrations are long (to start them first)
        cost = ([demo_cost(j) for j in jobs] if runner.distributed and folds is None
                else None)
        done = runner.map(simulate_demo, jobs, names=names, desc="simulate", unit="demo",
                          progress=progress, strict=strict, cost=cost)
        if not done.succeeded:
            raise done.failures[0].exception if n == 1 else DataError(
                f"no demonstration could be made: {done.failures[0]}"
                + (f" (and {len(done.failures) - 1} more)" if len(done.failures) > 1 else ""))
        ok = [done.results[i] for i in done.succeeded]
        values = np.vstack([v for v, _, _ in ok])
        videos = [s["video"] for v, _, s in ok for _ in range(len(v))]
        frames = [f for _, fr, _ in ok for f in fr]
        table = FluentTable(values, videos, frames, extractor.fluent_names)
        table.write(tmp / TABLE_NAME)
        summaries = [s for _, _, s in ok]
        write_json(tmp / BATCH_NAME, {
            "n": int(n), "seed": int(seed), "garment": str(garment), "folds": folds,
            "jitter": bool(jitter), "still_frames": int(still_frames),
            "motion_frames": int(motion_frames), "table": TABLE_NAME,
            "fluent_names": list(extractor.fluent_names), "seeds": seeds,
            "demonstrations": summaries,
            "failures": [f.to_dict() for f in done.failures]}, BATCH_SCHEMA, 1)
    return BatchResult(table, summaries, done.failures, out_dir)


__all__ = ["simulate_batch", "simulate_demo", "demo_cost", "DemoJob", "BatchResult", "batch_seeds",
           "demonstration_for", "demo_name", "BATCH_SCHEMA", "TABLE_NAME", "BATCH_NAME",
           "MAX_BATCH"]

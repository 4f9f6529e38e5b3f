"""Perception verb: extract — fluents of clouds, RGB-D frames and recordings -> FluentTable."""

import argparse
from pathlib import Path

from ..errors import EXIT_PARTIAL, DataError
from ..table import MAX_INDEX
from ..text import format_table
from .common import add_cluster_flags, add_json_flag, add_verb, emit, progress, runner
from .options import integer, number, output_dir, output_file, seed


def _indices(text):
    parts = [t for t in str(text).replace(" ", "").split(",") if t]
    if not parts or not all(t.isdigit() and t.isascii() for t in parts):
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of frame "
                                         "numbers")
    return [integer(0, MAX_INDEX)(t) for t in parts]


_positive_int = integer(1)


def _keyframe_mode(args):
    implied = "every" if args.every else "indices" if args.indices is not None else None
    if args.every and args.indices is not None:
        raise DataError("give --every or --indices, not both")
    mode = args.keyframes or implied or "settled"
    if implied and mode != implied:
        raise DataError(f"--{implied} does not go with --keyframes {mode}")
    if mode == "every" and not args.every:
        raise DataError("--keyframes every needs --every N")
    if mode == "indices" and args.indices is None:
        raise DataError("--keyframes indices needs --indices LIST")
    return mode


def kept_line(entry, args):
    """Which frames of a video became rows, and why (no frame is dropped unsaid)."""
    n, kept, mode = entry["frames"], len(entry["keyframes"]), entry["mode"]
    head = f"video {entry['video']} ({Path(entry['source']).name}): kept {kept} of {n} frame(s)"
    if mode == "settled":
        why = (f"the frame where the cloth had been still for {args.settle_frames} frames, "
               f"once after each change ({len(entry.get('runs', []))} still run(s))")
        if kept <= 1 < n:
            why += (f"; it never stood still for {args.settle_frames} frames elsewhere, as in "
                    "a recording of one frame per state: --keyframes all keeps every frame")
        return f"{head}: {why}"
    return head + {"all": ": every frame (--keyframes all, or a single cloud or frame)",
                   "every": f": every {args.every}th frame",
                   "indices": ": the frames of --indices"}[mode]


def register(sub):
    p = add_verb(
        sub, "extract",
        "Segment the cloth (table plane by RANSAC, points above it, largest cluster), align "
        "it to its principal axes, and measure the fluents of the real data (thickness, "
        "width, height, symmetries, Hu moments) or the larger dictionary. Each "
        "RECORDING_DIR is one video; loose files given together form one more video. The "
        "output says which frames of each recording became key frames, and why. Many "
        "recordings run on a Dask cluster with --workers or --scheduler; a recording that "
        "fails is named and the others are kept (exit 5), or nothing is written (--strict).",
        ["deductive-fold extract deductive_fold/data/cloth_folding/kinect_cloth.pcd "
         "-o outputs/kinect.dat",
         "deductive-fold extract outputs/sim/tshirt -o outputs/sim/tshirt.dat "
         "--debug-dir outputs/debug",
         "deductive-fold extract outputs/sim/tshirt -o outputs/t.dat --keyframes every "
         "--every 10",
         "deductive-fold extract outputs/corpus/demo_* -o outputs/corpus.dat --workers 2"])
    p.add_argument("inputs", nargs="+", metavar="CLOUD|FRAME|RECORDING_DIR",
                   help=".pcd/.ply cloud, a frame's depth .png (colour and intrinsics.json "
                        "beside it), or a recording directory")
    p.add_argument("-o", "--out", required=True, metavar="TABLE.dat", type=output_file,
                   help="FluentTable to write (SVMrank with fluent names), atomically")
    p.add_argument("--debug-dir", metavar="DIR", type=output_dir,
                   help="write PNGs of the segmented cloth, aligned mask and axes per key "
                        "frame")
    p.add_argument("--fluent-set", choices=["paper", "all"], default="paper",
                   help="paper: the 12 columns of the real data (default); all: plus the "
                        "dictionary (area, solidity, layer count, ...)")
    p.add_argument("--intrinsics", metavar="JSON",
                   help="camera intrinsics for depth PNGs (default: intrinsics.json beside "
                        "them)")
    seg = p.add_mutually_exclusive_group()
    seg.add_argument("--segmented", dest="segmented", action="store_const", const=True,
                     default="auto", help="input is cloth only (no table): fit the plane "
                     "to the cloth's lowest points. Default: decide per input (a scene when "
                     "the plane is larger than any garment or surrounds the cloth)")
    seg.add_argument("--scene", dest="segmented", action="store_const", const=False,
                     help="input shows the table: the cloth is what stands above it")
    p.add_argument("--colour", action="store_true",
                   help="also segment by colour (differs from the table's), where colour "
                        "exists")
    p.add_argument("--height-threshold", type=number(0, 1, lo_open=True), default=None,
                   metavar="M",
                   help="cloth is higher than this above the table (default 0.003 m on a "
                        "frame's median-filtered heights, 0.005 m on a cloud's)")
    p.add_argument("--plane-threshold", type=number(0, 1, lo_open=True), default=0.005,
                   metavar="M",
                   help="RANSAC inlier distance (default 0.005 m)")
    p.add_argument("--cluster", choices=["auto", "dbscan", "grid"], default="auto",
                   help="auto: DBSCAN (open3d) for clouds, pixel-grid components for "
                        "frames; grid: connected voxels for clouds (faster)")
    p.add_argument("--cluster-eps", type=number(0, 1, lo_open=True), default=0.02,
                   metavar="M",
                   help="cluster neighbourhood radius (default 0.02 m)")
    p.add_argument("--keyframes", choices=["settled", "all", "every", "indices"],
                   default=None,
                   help="which frames of a recording become rows: settled (detected key "
                        "frames, the default), all, every (--every N), indices (--indices)")
    p.add_argument("--every", type=_positive_int, metavar="N",
                   help="every N-th frame of each recording (implies --keyframes every)")
    p.add_argument("--indices", type=_indices, metavar="LIST",
                   help="these frame numbers of each recording, e.g. 0,40,95 (implies "
                        "--keyframes indices)")
    p.add_argument("--settle-frames", type=_positive_int, default=5, metavar="K",
                   help="key frames: a state is settled after K still frames (default 5)")
    p.add_argument("--change-threshold", type=number(0, lo_open=True), default=5.0,
                   metavar="T",
                   help="key frames: a frame moves when its fluents change by more than T "
                        "noise levels (RMS; default 5)")
    pca = p.add_mutually_exclusive_group()
    pca.add_argument("--mask-pca", metavar="MODEL.json",
                     help="append learned fluents: scores on a fitted mask PCA")
    pca.add_argument("--fit-mask-pca", metavar="MODEL.json", type=output_file,
                     help="fit a mask PCA on the extracted key frames, save it, and append "
                          "its scores")
    p.add_argument("--mask-pca-components", type=_positive_int, default=8, metavar="K",
                   help="components of --fit-mask-pca (default 8)")
    p.add_argument("--first-video", type=integer(0, MAX_INDEX), default=1, metavar="N",
                   help="video id (qid) of the first video (default 1)")
    p.add_argument("--seed", type=seed, default=0, help="seed of RANSAC and sampling")
    add_cluster_flags(p, "recordings", strict="write nothing if any recording fails (default: "
                      "the table of the others, the failures named, exit 5)")
    add_json_flag(p)
    p.set_defaults(func=cmd_extract)


def cmd_extract(args):
    from ..perception import ClothSegmenter, FluentExtractor, KeyframeDetector, extract_table
    from ..perception.learned import MaskPCA

    segmenter = ClothSegmenter(segmented=args.segmented, plane_threshold=args.plane_threshold,
                               height_threshold=args.height_threshold, cluster=args.cluster,
                               cluster_eps=args.cluster_eps, colour=args.colour,
                               seed=args.seed)
    mask_pca = MaskPCA.load(args.mask_pca) if args.mask_pca else None
    extractor = FluentExtractor(args.fluent_set, segmenter, mask_pca=mask_pca)
    mode = _keyframe_mode(args)
    detector = KeyframeDetector(threshold=args.change_threshold, min_still=args.settle_frames)

    with runner(args) as run:
        table, report, rows, masks = extract_table(
            args.inputs, extractor, keyframes=mode, every=args.every, indices=args.indices,
            detector=detector, intrinsics=args.intrinsics, first_video=args.first_video,
            progress=progress(args), debug_dir=args.debug_dir, runner=run,
            strict=args.strict)
    failures = [e for e in report if "failed" in e]
    debug_files = [f for entry in report for f in entry.get("debug_files", [])]
    if args.fit_mask_pca:
        model = MaskPCA(n_components=args.mask_pca_components, random_state=args.seed)
        table = model.fit(masks).append_scores(table, masks)
        model.save(args.fit_mask_pca)
    table.write(args.out)

    lines = [f"wrote {args.out}: {len(table)} key frame(s) of {len(report) - len(failures)} "
             f"video(s) x {table.n_fluents} fluents"]
    lines.append(format_table(["video", "frame", "source"] + list(table.fluent_names),
                              [[int(v), int(f), Path(r.source).name, *map(float, vals)]
                               for v, f, r, vals in zip(table.videos, table.frames, rows,
                                                        table.values)], floatfmt="{:.4g}"))
    for entry in report:
        if "failed" in entry:
            continue
        lines.append(kept_line(entry, args))
        if entry["skipped"]:
            lines.append(f"video {entry['video']}: {len(entry['skipped'])} of "
                         f"{entry['frames']} frame(s) could not be measured (treated as "
                         f"moving); first: {entry['skipped'][0]}")
    if args.fit_mask_pca:
        lines.append(f"wrote {args.fit_mask_pca}: mask PCA with {args.mask_pca_components} "
                     "components")
    if debug_files:
        lines.append(f"wrote {len(debug_files)} debug PNGs to {args.debug_dir}")
    if failures:
        lines.append(f"{len(failures)} of {len(report)} video(s) failed and are not in the "
                     "table (--strict: write nothing then):")
        lines += [f"  video {e['video']} ({e['source']}): {e['failed']}" for e in failures]
    data = {
        "output": args.out,
        "fluent_names": table.fluent_names,
        "videos": report,
        "rows": [{"video": int(v), "frame": int(f), "source": r.source,
                  "fluents": dict(zip(table.fluent_names, map(float, vals)))}
                 for v, f, r, vals in zip(table.videos, table.frames, rows, table.values)],
        "mask_pca": args.fit_mask_pca or args.mask_pca,
        "debug_files": debug_files,
        "failures": [{"video": e["video"], "source": e["source"], "error": e["failed"]}
                     for e in failures],
        "where": run.describe(),
    }
    emit(args, "\n".join(lines), data)
    return EXIT_PARTIAL if failures else 0

"""Cloth-world verbs: simulate (render a fold sequence as a recording), garments."""

from ..errors import EXIT_PARTIAL, DataError
from ..recording import MAX_RECORDING_FRAMES
from ..text import format_table
from ..world.batch import BATCH_NAME, MAX_BATCH, TABLE_NAME
from ..world.camera import (
    KINECT_DISTANCE_M,
    KINECT_DISTANCE_RANGE_M,
    KINECT_TILT_DEG,
    KINECT_TILT_RANGE_DEG,
    RECORDING_MOTION_FRAMES,
    RECORDING_STILL_FRAMES,
)
from .common import add_cluster_flags, add_json_flag, add_verb, emit, progress, runner
from .options import integer, number, output_dir, replaced_dir, seed


def register(sub):
    p = add_verb(
        sub, "simulate",
        "Lay a garment flat on a virtual table, fold it by a recipe of fold primitives and "
        "write what a Kinect-like camera sees, each state at rest for --still-frames "
        "frames, in the recording format that `deductive-fold extract` reads.",
        ["deductive-fold simulate --garment t-shirt --folds fold_sleeves "
         "fold_half_h_from_bottom --out-dir outputs/sim/tshirt",
         "deductive-fold simulate --random-recipe --seed 3 --out-dir outputs/sim/random",
         "deductive-fold simulate --garment examples/apron.json "
         "--folds line:-0.3,0.1,0.3,0.1 --out-dir outputs/sim/apron",
         "deductive-fold simulate --random-recipe --batch 40 --workers 2 "
         "--out-dir outputs/corpus  # 40 recordings and fluents.dat"])
    p.add_argument("--garment", default="t-shirt", metavar="KIND|OUTLINE.json",
                   help="a garment kind (see `deductive-fold garments`) or a JSON outline "
                        "(default t-shirt)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--folds", nargs="+", metavar="FOLD",
                     help="fold labels in order (comma or space separated), e.g. "
                          "fold_left_sleeve fold_right_sleeve fold_half_h_from_bottom; or "
                          "line:x0,y0,x1,y1[,left|right] to fold along any line (metres)")
    src.add_argument("--random-recipe", action="store_true",
                     help="a random recipe modelled on the real actions.txt, with human "
                          "imprecision and placement")
    (dlo, dhi), (tlo, thi) = KINECT_DISTANCE_RANGE_M, KINECT_TILT_RANGE_DEG
    p.add_argument("--out-dir", required=True, metavar="RECORDING_DIR", type=replaced_dir,
                   help="recording directory to write (frames + intrinsics.json)")
    p.add_argument("--seed", type=seed, default=0,
                   help="seed of garment variation, recipe, imprecision and sensor noise "
                        "(default 0)")
    p.add_argument("--jitter", action="store_true",
                   help="with --folds: fold with human imprecision and a random placement")
    p.add_argument("--noise", choices=["kinect", "none"], default="kinect",
                   help="sensor noise and cloth wrinkles (default kinect); none: exact")
    p.add_argument("--camera-distance", type=number(dlo, dhi), default=KINECT_DISTANCE_M,
                   metavar="M",
                   help="camera to table centre, metres (default %(default)g, as the real "
                        f"data; {dlo:g}-{dhi:g} m)")
    p.add_argument("--camera-tilt", type=number(tlo, thi), default=KINECT_TILT_DEG,
                   metavar="DEG",
                   help="camera tilt from looking straight down (default %(default)g, as the "
                        f"real data; {tlo:g}-{thi:g} deg)")
    p.add_argument("--still-frames", type=integer(1, MAX_RECORDING_FRAMES),
                   default=RECORDING_STILL_FRAMES, metavar="N",
                   help="frames of each state at rest (default %(default)s, so that `extract` "
                        "finds the settled states; 1: frame i is state i, extract with "
                        "--keyframes all)")
    p.add_argument("--motion-frames", type=integer(0, MAX_RECORDING_FRAMES),
                   default=RECORDING_MOTION_FRAMES, metavar="N",
                   help="frames of each fold in motion, its flap turned up part way "
                        "(default %(default)s; 0 for none)")
    p.add_argument("--pictures-dir", metavar="DIR", type=output_dir,
                   help="also write PNGs of the garment before and after each fold")
    p.add_argument("--overwrite", action="store_true",
                   help="replace RECORDING_DIR if it exists and is not empty")
    p.add_argument("--batch", type=integer(1, MAX_BATCH), metavar="N",
                   help="N demonstrations, each from its own seed drawn from --seed: "
                        "RECORDING_DIR becomes a corpus of recordings demo_0001 ... and "
                        f"{TABLE_NAME}, the fluents of every state measured from them "
                        f"(video i = demo i), and {BATCH_NAME} (seeds, recipes, failures)")
    add_cluster_flags(p, "demonstrations of --batch",
                      strict="with --batch: write nothing if any demonstration fails "
                             "(default: the others, the failures named, exit 5)")
    add_json_flag(p)
    p.set_defaults(func=cmd_simulate)

    p = add_verb(sub, "garments",
                 "The garment kinds of the cloth world (sizes, area, sleeves) and the fold "
                 "primitives `simulate --folds` takes; with a kind, its nominal sizes, their "
                 "seeded variation and its landmarks. Your own garment is a JSON outline "
                 "(see examples/apron.json and the README).",
                 ["deductive-fold garments", "deductive-fold garments t-shirt"])
    p.add_argument("kind", nargs="?", help="show one kind's sizes and landmarks")
    add_json_flag(p)
    p.set_defaults(func=cmd_garments)


def _fold_list(items):
    out = []
    for item in items:
        if item.strip().startswith("line:"):
            out.append(item.strip())
        else:
            out.extend(s.strip() for s in item.split(",") if s.strip())
    if not out:
        raise DataError("--folds needs at least one fold label")
    return out


def _camera(args):
    from ..world.camera import CameraPose, NoiseModel, VirtualCamera

    noise = NoiseModel() if args.noise == "kinect" else NoiseModel.none()
    pose = CameraPose.kinect_over_table(args.camera_distance, args.camera_tilt)
    return VirtualCamera(pose=pose, noise=noise)


def cmd_batch(args):
    from ..world.batch import simulate_batch

    if args.pictures_dir:
        raise DataError("--pictures-dir draws one demonstration; it does not go with --batch")
    folds = None if args.random_recipe else _fold_list(args.folds)
    with runner(args) as run:
        res = simulate_batch(args.batch, args.out_dir, args.garment, folds, args.seed,
                             args.jitter, _camera(args), args.still_frames, args.motion_frames,
                             overwrite=args.overwrite, runner=run, strict=args.strict,
                             progress=progress(args))
    rows = [[d["video"], d["recording"], d["seed"], d["garment"], len(d["keyframes"]),
             " ".join(d["recipe"])] for d in res.demonstrations]
    lines = [f"{len(res.demonstrations)} of {args.batch} demonstration(s) -> {res.directory} "
             f"({TABLE_NAME}: {len(res.table)} states x {res.table.n_fluents} fluents; "
             f"{BATCH_NAME}; {run.describe()})",
             format_table(["video", "recording", "seed", "garment", "states", "recipe"], rows)]
    if res.failures:
        lines.append(f"{len(res.failures)} demonstration(s) failed (not written; --strict: "
                     "write nothing then):")
        lines += [f"  {f}" for f in res.failures]
    emit(args, "\n".join(lines), {
        "directory": str(res.directory), "table": str(res.directory / TABLE_NAME),
        "batch": str(res.directory / BATCH_NAME), "demonstrations": res.demonstrations,
        "failures": [f.to_dict() for f in res.failures], "where": run.describe()})
    return EXIT_PARTIAL if res.failures else 0


def cmd_simulate(args):
    from ..world.camera import read_simulation, write_recording

    if args.batch:
        return cmd_batch(args)
    if args.workers or args.scheduler or args.strict:
        raise DataError("--workers, --scheduler and --strict go with --batch N (one "
                        "demonstration is a single unit of work)")
    from ..world.batch import demonstration_for

    demo = demonstration_for(args.garment, None if args.random_recipe else
                             _fold_list(args.folds), args.seed, args.jitter)
    camera = _camera(args)
    frames = demo.frames(args.still_frames, args.motion_frames)
    from ..progress import progress as progress_bar

    with progress_bar(total=len(frames), desc="render", unit="frame",
                      enabled=progress(args) and len(frames) >= 10) as bar:
        out = write_recording(args.out_dir, frames, camera, seed=args.seed,
                              metadata={"demonstration": demo.to_dict()},
                              overwrite=args.overwrite, progress=lambda i: bar.update(1))
    pictures = []
    if args.pictures_dir:
        from ..world.plots import plot_demonstration
        pictures = [str(p) for p in plot_demonstration(demo, args.pictures_dir)]
    rows = []
    for i, st in enumerate(demo.states):
        s = st.summary()
        act = demo.actions[i - 1] if i else None
        rows.append([i, act.label if act else "(laid flat)",
                     ("2" if act.two_hands else "1") if act else "-",
                     f"{s['extent_m'][0]:.3f} x {s['extent_m'][1]:.3f}", s["max_layers"],
                     1000 * s["max_height_m"]])
    keyframes = [st["keyframe"] for st in read_simulation(out)["states"]]
    text = (f"{demo.garment.kind}: {len(demo.actions)} folds -> {out} "
            f"({len(frames)} frames; states at frames {', '.join(map(str, keyframes))})\n"
            + format_table(["state", "after", "hands", "extent (m)", "layers", "height (mm)"],
                           rows, "{:.1f}"))
    if pictures:
        text += f"\npictures: {len(pictures)} PNG in {args.pictures_dir}"
    emit(args, text, {"recording": str(out), "frames": len(frames),
                      "keyframes": keyframes, "demonstration": demo.to_dict(),
                      "pictures": pictures})
    return 0


def cmd_garments(args):
    from ..world.garments import KINDS, garment_kind, make_garment
    from ..world.primitives import ACTION_LABELS

    kinds = [garment_kind(args.kind)] if args.kind else list(KINDS.values())
    data = []
    rows = []
    for k in kinds:
        g = make_garment(k.name)
        w, h = g.extent
        data.append({"kind": k.name, "description": k.description, "aliases": list(k.aliases),
                     "nominal_extent_m": [round(w, 4), round(h, 4)],
                     "area_m2": round(g.area, 4), "plies": k.plies,
                     "ply_thickness_m": k.ply_thickness, "has_sleeves": k.has_sleeves,
                     "sizes": k.defaults, "variation": k.variation,
                     "landmarks": sorted(g.landmarks)})
        rows.append([k.name, f"{w:.2f} x {h:.2f}", f"{g.area:.3f}",
                     "yes" if k.has_sleeves else "no", k.description])
    text = format_table(["kind", "extent (m)", "area (m2)", "sleeves", "description"], rows)
    if args.kind:
        k, d = kinds[0], data[0]
        text += "\n\nsizes (nominal; relative spread of the seeded variation):\n" + "\n".join(
            f"  {n:18s} {v:8.3f}  ±{k.variation.get(n, 0):.2f}"
            + (" deg" if n.endswith("_deg") else "") for n, v in k.defaults.items())
        text += "\nlandmarks: " + ", ".join(d["landmarks"])
    text += "\n\nfold primitives: " + ", ".join(ACTION_LABELS) \
        + ", line:x0,y0,x1,y1[,left|right]"
    emit(args, text, {"garments": data, "folds": list(ACTION_LABELS)})
    return 0

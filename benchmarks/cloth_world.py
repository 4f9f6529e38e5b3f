"""Time the cloth world: building garments, folding (by primitive and by garment kind),
unfolding, and rendering frames with the virtual Kinect (exact scene, sensor noise, a
fold in motion, a whole frame written as PNGs). Prints tables.

    python benchmarks/cloth_world.py [--repeat 5]
"""

import argparse
import statistics
import tempfile
import time

from deductive_fold.recording import write_rgbd_frame
from deductive_fold.text import format_table
from deductive_fold.world.camera import HeightField, VirtualCamera
from deductive_fold.world.demos import demonstrate, random_demonstrations
from deductive_fold.world.folding import Cloth
from deductive_fold.world.garments import garment_kinds, make_garment
from deductive_fold.world.primitives import primitive

RECIPE = ["fold_left_sleeve", "fold_right_sleeve", "fold_half_v_from_right",
          "fold_third_h_from_bottom", "fold_half_h_from_top"]


def timed(fn, repeat):
    """(median seconds, result) over ``repeat`` runs."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def ms(t):
    return f"{1000 * t:.2f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    r = args.repeat

    # Folding, primitive by primitive, on a t-shirt (plan = line + grasps; apply = shapely).
    rows = []
    cloth = Cloth.lay_flat(make_garment("t-shirt", seed=0))
    for label in RECIPE:
        prim = primitive(label)
        t_plan, action = timed(lambda p=prim, c=cloth: p.plan(c), r)
        t_fold, after = timed(lambda a=action, c=cloth: a.apply(c), r)
        t_unfold, _ = timed(lambda c=after: c.unfold(), r)
        t_regions, _ = timed(lambda c=after: c.regions(), r)
        rows.append([label, cloth.n_layers, after.n_layers, ms(t_plan), ms(t_fold),
                     ms(t_unfold), ms(t_regions)])
        cloth = after
    print("t-shirt, one fold at a time (median of", r, "runs, ms)")
    print(format_table(["fold", "layers before", "after", "plan", "fold", "unfold",
                        "stack regions"], rows))

    # A whole random demonstration per garment kind.
    rows = []
    for kind in garment_kinds():
        t_make, g = timed(lambda k=kind: make_garment(k, seed=1), r)
        demos = random_demonstrations(3, kind, seed=1)
        n_folds = sum(len(a.folds) for d in demos for a in d.actions)
        t_demo, _ = timed(lambda k=kind: random_demonstrations(3, k, seed=1), r)
        rows.append([kind, ms(t_make), n_folds, ms(t_demo / n_folds)])
    print("\nrandom demonstrations (3 per kind; fold = plan + apply + placement)")
    print(format_table(["garment", "build (ms)", "folds", "per fold (ms)"], rows))

    # Rendering.
    camera = VirtualCamera()
    demo = demonstrate("t-shirt", RECIPE, seed=0)
    flat, folded = demo.states[0], demo.states[-1]
    camera.render(flat)                      # the background, once per camera
    rows = []
    for name, c, lift in [("flat t-shirt", flat, None), ("folded (5 folds)", folded, None),
                          ("fold in motion (45 deg)", demo.states[2],
                           (demo.actions[2].folds[0], 45.0))]:
        t_hf, hf = timed(lambda c=c, lift=lift: HeightField.of(c, lift=lift), r)
        t_scene, scene = timed(lambda c=c, lift=lift: camera.render_scene(c, 0, lift), r)
        t_sense, frame = timed(lambda s=scene: camera.sense(s, 1), r)
        with tempfile.TemporaryDirectory() as tmp:
            t_write, _ = timed(lambda f=frame: write_rgbd_frame(tmp, 0, f.depth, f.color), r)
        rows.append([name, f"{hf.height.shape[1]}x{hf.height.shape[0]}",
                     int(scene.cloth_mask.sum()), ms(t_hf), ms(t_scene), ms(t_sense),
                     ms(t_write), ms(t_scene + t_sense + t_write)])
    k = camera.intrinsics
    print(f"\nrendered frames, {k.width}x{k.height} Kinect v2 depth + colour (ms)")
    print(format_table(["scene", "height field", "cloth px", "height field", "scene",
                        "sensor noise", "write PNGs", "frame total"], rows))
    print("\n(frames of a state at rest share the scene: each further frame costs only "
          "sensor noise + PNGs)")


if __name__ == "__main__":
    main()

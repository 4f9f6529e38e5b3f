"""The fold primitives as a robot would use them: for each fold of a t-shirt recipe, the
fold line, the grasp points of one or two hands, where each grasp point is put down (its
mirror image across the line), and the cloth after the fold.

    python examples/fold_primitives.py [--pictures DIR]
"""

import argparse

from deductive_fold.world.demos import demonstrate
from deductive_fold.world.plots import plot_demonstration

RECIPE = ["fold_sleeves", "fold_half_v_from_left", "fold_third_h_from_bottom",
          "fold_half_h_from_top"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pictures", help="write before/after PNGs of each fold here")
    args = ap.parse_args()

    demo = demonstrate("t-shirt", RECIPE, seed=0)
    for action, after in zip(demo.actions, demo.states[1:]):
        hands = "two hands" if action.two_hands else "one hand"
        print(f"{action.label} ({hands})")
        for f in action.folds:
            (px, py), (nx, ny) = f.point, f.normal
            print(f"  line through ({px:+.3f}, {py:+.3f}), the side towards "
                  f"({nx:+.2f}, {ny:+.2f}) moves")
        for g in action.grasps:
            print(f"  {g.hand:5s} hand: grasp ({g.point[0]:+.3f}, {g.point[1]:+.3f}) at "
                  f"{1000 * g.height:.0f} mm -> place ({g.place[0]:+.3f}, {g.place[1]:+.3f})")
        s = after.summary()
        print(f"  after: {s['extent_m'][0]:.2f} x {s['extent_m'][1]:.2f} m, "
              f"{s['max_layers']} layers, {1000 * s['max_height_m']:.0f} mm high")
    if args.pictures:
        for p in plot_demonstration(demo, args.pictures):
            print("wrote", p)


if __name__ == "__main__":
    main()

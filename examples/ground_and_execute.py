"""A t-shirt folded by the two-arm robot: each fold of the recipe grounded (arms, rails,
IK, OMPL legs) and executed in pybullet; the cloth world folds where the grippers went.

    python examples/ground_and_execute.py [--out grounded.json] [--pictures DIR]
"""

import argparse

import numpy as np

from deductive_fold.robot import Executor, Grounder, RobotScene, step_record, write_grounded_plan
from deductive_fold.robot.pictures import StepPictures
from deductive_fold.world.folding import Cloth
from deductive_fold.world.garments import make_garment
from deductive_fold.world.primitives import primitive

RECIPE = ["fold_sleeves", "fold_half_v_from_left", "fold_third_h_from_bottom",
          "fold_half_h_from_top"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", help="write the grounded and executed steps here (JSON)")
    ap.add_argument("--pictures", help="write a PNG at each grasp and place here")
    args = ap.parse_args()

    cloth = Cloth.lay_flat(make_garment("t-shirt", seed=0))
    records = []
    with RobotScene() as scene:
        grounder, executor = Grounder(scene), Executor(scene)
        for i, label in enumerate(RECIPE):
            action = primitive(label).plan(cloth)     # on the cloth as the robot left it
            step = grounder.ground(cloth, action)
            hook = StepPictures(args.pictures, f"step{i}_", f"step {i}: {action.label}") \
                if args.pictures else None
            done = executor.execute(step, cloth, on_event=hook)
            st = step.statistics()
            print(f"{action.label}: {len(step.moves)} move(s), {st['ik_solves']} IK solves "
                  f"(median {st['ik_median_ms']:.2f} ms), {st['ompl_legs']} OMPL legs, "
                  f"{st['motion_seconds']:.1f} s of motion, grounded in "
                  f"{st['grounding_seconds']:.2f} s")
            for move, ex in zip(step.moves, done.moves):
                rails = ", ".join(f"{a} carriage y {move.rails[a]:+.2f}" for a in move.arms)
                print(f"  {' and '.join(move.arms)} arm ({rails})")
                ideal = action.folds[move.fold_index]
                turn = np.degrees(np.arccos(np.clip(np.dot(ideal.normal, ex.fold.normal),
                                                    -1, 1)))
                shift = abs(ex.fold.signed_distance(ideal.point))
                errs = "; ".join(f"{h.arm}: pinched {1e3 * h.grasp_error_m:.1f} mm and put "
                                 f"down {1e3 * h.place_error_m:.1f} mm from plan"
                                 for h in ex.hands)
                print(f"    {errs}; fold line {1e3 * shift:.2f} mm and {turn:.2f} deg off")
            print(f"  cloth: {done.after.n_layers} layers, "
                  f"{done.after.summary()['extent_m'][0]:.3f} x "
                  f"{done.after.summary()['extent_m'][1]:.3f} m")
            records.append(step_record(i, step, cloth, done))
            cloth = done.after
        if args.out:
            write_grounded_plan(args.out, records, scene.layout, {"recipe": RECIPE},
                                source="examples/ground_and_execute.py")
            print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

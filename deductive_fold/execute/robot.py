"""The two-arm robot as the loop's actuator, and a plan grounded step by step.

    from deductive_fold.execute import execute, lay_out
    from deductive_fold.execute.robot import RobotActuator
    with RobotActuator(faults=FaultInjector(rate=0.3, seed=1)) as robot:
        ex = execute(utility, operators, cloth, actuator=robot)   # closed loop on the robot
        robot.write_grounded("grounded.json")                      # every step it grounded

``RobotActuator.act(cloth, choice, index)`` grounds the mapping's FoldAction on the robot
(``robot.grounding.Grounder``: arms, rails, IK, OMPL legs), executes it in pybullet
(``robot.execution.Executor``: the cloth world folds where the grippers actually pinched
and let go) and hands the loop the cloth it left, the FoldAction it actually made (its
fold lines from the hands, its grasps the actual pinch and release points) and, as
``expected``, the cloth the fold should have made (the FoldAction applied as planned): the
loop observes both with the same camera noise and flags the step when the actual utility
is off the expected one, fluent by fluent, by more than ``shortfall_threshold``
(``robot.faults.SHORTFALL_THRESHOLD``, calibrated on fault-free runs by
``benchmarks/grounding.py``), or when the robot felt a fault itself (``sensed_faults``: a
gripper closed on nothing or lost the cloth, a protective stop). A step the robot cannot
ground raises ``NotGroundable`` (a ``FoldError``: the loop records a rejected fold and
plans again without that operator).

``faults`` (a ``robot.faults.FaultInjector``) injects faults drawn from its seed and the
step's number: a grasp that misses, a slip, a place off, a blocked path, a lost hand.

``ground_plan(plan, cloth)`` grounds the steps of a plan open loop: each step's operator is
mapped on the cloth as the plan's previous folds would leave it (the ideal folds), for
``deductive-fold ground``.
"""

import numpy as np

from ..errors import GroundingError
from ..robot.artifact import step_record, write_grounded_plan
from ..robot.faults import SHORTFALL_THRESHOLD, hands_per_move
from ..world.folding import FoldError
from ..world.primitives import FoldAction, Grasp
from .actuator import ActResult
from .mapping import choose_fold


class NotGroundable(FoldError):
    """The robot cannot ground this fold on this cloth (``kind``: the GroundingError's)."""

    def __init__(self, error):
        self.kind = error.kind
        super().__init__(f"the robot cannot make it: {error}")


def executed_action(done, label):
    """The FoldAction the robot actually made in ``done`` (an ``ExecutedStep``): the fold
    lines its hands made, and per hand that held cloth where it took and let go of it."""
    folds, grasps = [], []
    for em in done.moves:
        if em.fold is not None:
            folds.append(em.fold)
        for h in em.hands:
            if h.pinched and h.released_at is not None and h.cloth_point is not None:
                z = float(em.before.height_at(h.cloth_point))
                grasps.append(Grasp(h.hand, tuple(map(float, h.cloth_point)), z,
                                    tuple(map(float, h.released_at))))
    two = any(len(em.hands) == 2 for em in done.moves)
    return FoldAction(label, tuple(folds), tuple(grasps), two,
                      {"executed_by": "robot", "completed": done.completed})


SENSED = {"miss": "the {arm} gripper closed on nothing at its grasp",
          "slip": "the {arm} gripper lost the cloth before its place"}


def sensed_faults(done):
    """What the robot felt go wrong in ``done`` (an ``ExecutedStep``) without the camera,
    in one sentence, or None: a gripper that closed on nothing (its fingers shut), one
    that lost the cloth on the way (its fingers closed further), a protective stop (a
    contact the arm felt). Where the cloth then lay it cannot feel."""
    said = []
    for em in done.moves:
        if em.stopped:
            said.append(em.stopped)
        said += [SENSED[h.event].format(arm=h.arm) for h in em.hands if h.event in SENSED]
    return "; ".join(dict.fromkeys(said)) or None


def _iou(a, b):
    union = a.union(b).area
    return float(a.intersection(b).area / union) if union > 0 else 1.0


def step_summary(grounded, done):
    """What execution.json keeps of a robot step: per move the arms, their carriages, the
    planned and actual pinch and release points, how far each hand carried the cloth, the
    events, the grounding and motion statistics (the full trajectories and traces go to
    grounded.json)."""
    moves = []
    for gm, em in zip(grounded.moves, done.moves):
        hands = []
        for h in em.hands:
            t = gm.assignment[h.arm]
            d = h.to_dict()
            d["travel_m"] = round(t.travel, 5)
            d["lift_m"] = round(t.lift, 5)
            hands.append(d)
        moves.append({"fold_index": gm.fold_index, "arms": list(gm.arms),
                      "rails": {a: round(float(gm.rails[a]), 4) for a in gm.arms},
                      "handover": None if gm.handover is None else
                      {"from": gm.handover["from"], "to": gm.handover["to"]},
                      "legs": [{"name": leg.name, "kind": leg.kind,
                                "seconds": round(leg.trajectory.duration, 3)}
                               for leg in gm.legs],
                      "hands": hands, "stopped": em.stopped, "rejected": em.rejected,
                      "fold_made": None if em.fold is None else em.fold.to_dict(),
                      "tracking_error_rad": round(em.tracking_error_rad, 5)})
    return {"moves": moves, "moves_planned": len(grounded.moves),
            "completed": done.completed, "statistics": grounded.statistics(),
            "execution_seconds": round(done.seconds, 4),
            "simulated_seconds": round(done.sim_seconds, 3)}


class RobotActuator:
    """Makes the loop's folds with the two-arm robot (see the module docstring).

    ``scene``: a ``RobotScene`` (default: a new one, closed by ``close``); ``faults``: a
    ``FaultInjector`` or None; ``seed``: IK restarts and OMPL; ``pictures``: a folder for a
    PNG at each grasp and place; ``shortfall_threshold``: the loop's fault detection (None:
    none); ``keep_records``: keep every step's full grounded record for ``write_grounded``.
    """

    def __init__(self, scene=None, faults=None, seed=0, pictures=None,
                 shortfall_threshold=SHORTFALL_THRESHOLD, keep_records=True, max_seconds=20.0):
        from ..robot import Executor, Grounder, RobotScene

        self._own = scene is None
        self.scene = scene if scene is not None else RobotScene()
        self.seed = int(seed)
        self.faults = faults
        self.pictures = pictures
        self.shortfall_threshold = shortfall_threshold
        self.grounder = Grounder(self.scene, seed=self.seed, max_seconds=max_seconds)
        self.executor = Executor(self.scene, show=pictures is not None)
        self.keep_records = keep_records
        self.records = []
        self.injected = []

    def act(self, cloth, choice, index=0):
        action = choice.action
        fault = None
        if self.faults is not None:
            fault = self.faults.draw(index, hands_per_move(action))
        try:
            grounded = (fault.ground(self.grounder, cloth, action) if fault is not None
                        else self.grounder.ground(cloth, action))
        except GroundingError as exc:
            if fault is not None:
                self.injected.append({"step": int(index), **fault.to_dict(),
                                      "effect": "not groundable"})
            raise NotGroundable(exc) from None
        hook = None
        if self.pictures is not None:
            from ..robot.pictures import StepPictures

            hook = StepPictures(self.pictures, f"step{index}_", f"step {index}: {action.label}")
        done = self.executor.execute(grounded, cloth, fault, on_event=hook)
        if fault is not None:
            self.injected.append({"step": int(index), **fault.to_dict(), "effect": "executed"})
        if self.keep_records:
            self.records.append(step_record(index, grounded, cloth, done))
        expected = action.apply(cloth)
        info = {"kind": "robot", "fault_injected": None if fault is None else fault.to_dict(),
                **step_summary(grounded, done),
                # the cloth world's own truth, which no camera gives: how far the fold
                # made is from the fold planned (for benchmarks of the fault detection)
                "outline_iou_expected": round(_iou(done.after.outline, expected.outline), 6)}
        if hook is not None:
            info["pictures"] = [str(p) for p in hook.written]
        return ActResult(done.after, executed_action(done, action.label), info,
                         expected=expected, sensed=sensed_faults(done))

    def write_grounded(self, path, source=None):
        """Write every step grounded so far as grounded.json."""
        return write_grounded_plan(path, self.records, self.scene.layout, self.settings(),
                                   source=source)

    def settings(self):
        g = self.grounder
        return {"seed": self.seed, "approach_m": g.approach, "rail_step_m": g.rail_step,
                "rail_candidates": g.rail_candidates, "max_seconds": g.max_seconds,
                "physics_dt_s": self.executor.dt}

    def to_dict(self):
        f = self.faults
        return {"kind": "robot", "layout": self.scene.layout.to_dict(), **self.settings(),
                "shortfall_threshold": self.shortfall_threshold,
                "faults": None if f is None else {"rate": f.rate, "kinds": list(f.kinds),
                                                  "seed": f.seed},
                "injected": list(self.injected)}

    def close(self):
        if self._own:
            self.scene.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def ground_plan(plan, cloth, scene=None, seed=0, execute=False, pictures=None):
    """Ground (and with ``execute`` also execute) every step of ``plan`` on ``cloth``,
    open loop: step k's operator is mapped at the plan's predicted state before it, on the
    cloth as the steps before left it (ideally folded, or as the robot left it when
    executing). A step the cloth world cannot make there (the mapping finds no primitive:
    say a sleeve fold after both sleeves went in at once) is skipped, as an open-loop
    execution skips it, and listed with the reason. A step the robot cannot ground raises
    ``GroundingError`` naming the step; nothing is returned half done.

    Returns (step records for ``write_grounded_plan``, skipped steps, the scene's layout)."""
    from ..robot import Executor, Grounder, RobotScene

    operators = plan.operator_model()
    flat = plan.garment_facts() or plan.flat     # what relative widths and heights are of
    own = scene is None
    scene = scene if scene is not None else RobotScene()
    try:
        grounder = Grounder(scene, seed=seed)
        executor = Executor(scene, show=pictures is not None)
        records, skipped = [], []
        for k, st in enumerate(plan.steps):
            name = st["operator"]
            try:
                choice = choose_fold(operators, name, np.asarray(plan.state(k + 1), float),
                                     cloth, flat)
            except FoldError as exc:
                skipped.append({"index": k + 1, "operator": name,
                                "reason": " ".join(str(exc).split())})
                continue
            try:
                grounded = grounder.ground(cloth, choice.action)
            except GroundingError as exc:
                raise GroundingError(exc.kind, f"step {k + 1} ({name}, {choice.label}): "
                                               f"{exc.detail}") from None
            done = None
            if execute:
                hook = None
                if pictures is not None:
                    from ..robot.pictures import StepPictures

                    hook = StepPictures(pictures, f"step{k + 1}_",
                                        f"step {k + 1}: {choice.label}")
                done = executor.execute(grounded, cloth, on_event=hook)
            rec = step_record(k + 1, grounded, cloth, done)
            rec["operator"] = name
            rec["mapping"] = {key: v for key, v in choice.to_dict().items() if key != "action"}
            rec["predicted"] = {key: st[key] for key in ("utility_before", "utility_after",
                                                         "gain")}
            records.append(rec)
            cloth = done.after if done is not None else choice.action.apply(cloth)
        return records, skipped, scene.layout
    finally:
        if own:
            scene.close()

"""What makes a fold happen. The loop hands an actuator the fold the mapping chose and
gets the cloth back; it never folds the cloth itself, so the same loop can drive the cloth
world directly (``ClothWorldActuator``, here) or a robot that grounds the fold into grasps,
IK and trajectories and then folds the cloth (``deductive_fold.robot``).

An actuator has one method, ``act(cloth, choice, index) -> ActResult``: ``choice`` is the
mapping's ``FoldChoice`` (its primitive, the FoldAction planned on ``cloth``), ``index`` the
step's number (for seeds). It raises ``world.folding.FoldError`` when the fold cannot be
made on that cloth; the loop records that as a rejected fold and re-plans.
"""

from dataclasses import dataclass, field

import numpy as np

from ..world.demos import RECENTRE_M, jittered_primitive
from ..world.primitives import primitive

SEED_STREAM = 1     # the folds' imprecision draws from (seed, 1, step), the camera (seed, 2, .)


@dataclass
class ActResult:
    """The cloth after the fold, the FoldAction actually made, and what the actuator wants
    recorded (a robot's trajectories, timings ...). ``expected``: the cloth the fold should
    have made, if the actuator knows it (a robot: its plan); the loop observes it beside
    the actual cloth and flags a step whose gain is off it (fault detection). ``sensed``:
    what the actuator felt go wrong itself, in words (a robot: a gripper that closed on
    nothing, a hand that let go early, a protective stop), or None; the loop flags it too."""

    cloth: object
    action: object
    info: dict = field(default_factory=dict)
    expected: object = None
    sensed: str = None


class ClothWorldActuator:
    """Folds the cloth of the cloth world as the mapping chose. ``jitter``: with a person's
    imprecision (``world.demos.jittered_primitive``: the line's position and angle, a
    sleeve's inset), drawn from ``seed`` and the step. ``recentre`` (metres): pull the cloth
    back to where it lay when a fold moved its middle further than that, as a person keeps
    it in front of them (0: never)."""

    def __init__(self, jitter=False, seed=0, recentre=RECENTRE_M):
        self.jitter = bool(jitter)
        self.seed = int(seed)
        self.recentre = float(recentre)
        self.home = None

    def act(self, cloth, choice, index=0):
        return self.make(cloth, choice.label, index, choice.action)

    def make(self, cloth, label, index=0, action=None):
        """Fold ``cloth`` by the primitive ``label`` (its FoldAction ``action`` if already
        planned on this cloth); the step ``index`` seeds the jitter."""
        if self.home is None:
            self.home = _middle(cloth)
        if self.jitter:
            seq = np.random.SeedSequence([self.seed, SEED_STREAM, int(index)])
            rng = np.random.default_rng(seq)
            action = jittered_primitive(label, rng).plan(cloth)
        elif action is None:
            action = primitive(label).plan(cloth)
        after = action.apply(cloth)
        off = _middle(after) - self.home
        slide = (0.0, 0.0)
        if self.recentre > 0 and float(np.hypot(*off)) > self.recentre:
            slide = (-float(off[0]), -float(off[1]))
            after = after.slide(*slide)
        return ActResult(after, action, {"slide_m": [round(v, 5) for v in slide]})

    def to_dict(self):
        return {"kind": "cloth world", "jitter": self.jitter, "seed": self.seed,
                "recentre_m": self.recentre}


def _middle(cloth):
    x0, y0, x1, y1 = cloth.outline.bounds
    return np.array([(x0 + x1) / 2, (y0 + y1) / 2])

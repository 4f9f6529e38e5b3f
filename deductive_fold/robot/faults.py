"""Fault injection, and the threshold that tells a faulty fold from a fault-free one.

Five faults, each drawn with a seed:

* ``grasp miss``: one hand closes on air just beyond the cloth's edge (the robot's idea
  of where the edge is is off by a few cm outward); the step is re-grounded for the
  shifted pinch point and executed; the pinch check finds no cloth.
* ``slip``: every hand of a move loses the cloth part way through the carry; the cloth
  point falls where the hand was.
* ``place off``: one hand puts its point down a few cm from where it should (re-grounded
  for the shifted place, e.g. a calibration error).
* ``blocked path``: an obstacle appears on the carry path after grounding; the arm
  touches it, the robot makes a protective stop and lets go.
* ``hand lost``: one hand of a two-hand move loses its grasp part way through the carry.

Detection compares the fold the step should have made (the ideal fold of the primitive,
observed) with the fold it made (the executed fold, observed with the same camera noise):
``fold_trial`` takes the closed loop's test and decision (``execute/detection.py``: per
fluent the median over frames of the utility terms' difference, the magnitudes summed,
more frames while in doubt; flagged beyond the threshold calibrated on fault-free steps,
or when the robot sensed a fault itself).
"""

from dataclasses import dataclass, replace

import numpy as np
import shapely

from ..errors import GroundingError
from .scene import ARMS

FAULT_KINDS = ("grasp miss", "slip", "place off", "blocked path", "hand lost")
# A step of the closed loop is flagged when its utility is off the one its fold should
# have made, fluent by fluent, by more than this (execute/detection.py's deviation): the
# 99% quantile of the deviations of 110 fault-free steps of closed-loop robot executions,
# 10 garment kinds x 3 seeds (benchmarks/grounding.py calibrates it and prints both).
SHORTFALL_THRESHOLD = 0.099
TWO_HAND_ONLY = ("hand lost",)
OBSTACLE_HALF_M = 0.05


@dataclass(frozen=True)
class StepFault:
    """One injected fault: its kind, the move of the step, the hand (index of the move's
    hand tasks), where along the carry (share of its duration), and an offset (m)."""

    kind: str
    move: int = 0
    hand: int = 0
    fraction: float = 0.5
    offset: tuple = (0.0, 0.0)

    def __post_init__(self):
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"unknown fault {self.kind!r} (known: {', '.join(FAULT_KINDS)})")

    # -- before execution: what the robot aims at --------------------------------------------
    def retarget(self, index, fold, cloth, tasks):
        """For ``Grounder.ground``: shifted targets of a grasp miss or a place off."""
        if index != self.move or self.kind not in ("grasp miss", "place off"):
            return tasks
        i = min(self.hand, len(tasks) - 1)
        t = tasks[i]
        if self.kind == "place off":
            moved = replace(t, place=(t.place[0] + self.offset[0], t.place[1] + self.offset[1]))
        else:
            moved = replace(t, point=_beyond_edge(cloth, t.point, fold.normal,
                                                  float(np.hypot(*self.offset))))
        return tasks[:i] + [moved] + tasks[i + 1:]

    def ground(self, grounder, cloth, action):
        """The step grounded as the faulty robot grounds it."""
        return grounder.ground(cloth, action, retarget=self.retarget)

    # -- during execution ------------------------------------------------------------------
    def arms_of(self, move):
        """The arms this fault acts on in ``move`` (a GroundedMove)."""
        tasks = list(move.assignment.items())
        if self.kind == "slip":
            return [a for a, _ in tasks]
        if self.kind == "hand lost":
            return [tasks[min(self.hand, len(tasks) - 1)][0]]
        return []

    def slip_for(self, move_index, move, leg_name):
        """{arm: share of the leg after which it lets go} for this leg."""
        if move_index != self.move or leg_name != "carry":
            return {}
        return {a: self.fraction for a in self.arms_of(move)}

    def place_obstacle(self, scene, grounded):
        """For a blocked path: a box where the first working arm's hand will be part way
        through the carry of the faulty move; its body id (None for other faults)."""
        if self.kind != "blocked path" or self.move >= len(grounded.moves):
            return None
        move = grounded.moves[self.move]
        leg = next(leg for leg in move.legs if leg.name == "carry")
        for arm in ARMS:
            scene.set_rail(arm, move.rails[arm])
            scene.set_joints(arm, move.start[arm])
        q, _ = leg.trajectory.at(self.fraction * leg.trajectory.duration)
        arm = leg.arms[0]
        scene.set_joints(arm, q[:7])
        pos, _ = scene.grasp_frame(arm)
        scene.set_joints(arm, move.start[arm])
        return scene.add_obstacle(pos, (OBSTACLE_HALF_M,) * 3)

    def to_dict(self):
        return {"kind": self.kind, "move": self.move, "hand": self.hand,
                "fraction": round(self.fraction, 4),
                "offset_m": [round(float(v), 4) for v in self.offset]}


def _beyond_edge(cloth, point, normal, margin):
    """From ``point`` along ``normal`` (away from the fold line) to ``margin`` past the
    cloth's edge."""
    outline = cloth.outline
    p, n = np.asarray(point, float), np.asarray(normal, float)
    far = shapely.LineString([p, p + 2.0 * n])
    cut = far.intersection(outline.boundary)
    dists = [float((np.asarray(g.coords[0]) - p) @ n) for g in shapely.get_parts(cut)
             if not g.is_empty]
    edge = max(dists) if dists else 0.0
    q = p + (edge + margin) * n
    return (float(q[0]), float(q[1]))


@dataclass
class FaultInjector:
    """Draws faults for steps: with probability ``rate`` a step gets one, of a kind drawn
    uniformly from ``kinds`` (those that fit the step: "hand lost" needs two hands)."""

    rate: float = 0.2
    kinds: tuple = FAULT_KINDS
    seed: int = 0
    place_offset_m: tuple = (0.03, 0.06)
    miss_margin_m: tuple = (0.02, 0.04)
    carry_share: tuple = (0.3, 0.7)

    def __post_init__(self):
        bad = [k for k in self.kinds if k not in FAULT_KINDS]
        if bad or not 0.0 <= self.rate <= 1.0:
            raise ValueError(f"fault kinds must be among {FAULT_KINDS} and the rate in [0, 1] "
                             f"(got {bad or self.kinds}, {self.rate})")

    def draw(self, step, moves):
        """The fault of step number ``step`` whose moves have ``moves`` hands each (a list
        of 1s and 2s), or None. Reproducible from (seed, step)."""
        rng = np.random.default_rng([int(self.seed), int(step)])
        if rng.random() >= self.rate:
            return None
        two = [i for i, n in enumerate(moves) if n == 2]
        kinds = [k for k in self.kinds if k not in TWO_HAND_ONLY or two]
        if not kinds:
            return None
        kind = kinds[int(rng.integers(len(kinds)))]
        move = int(rng.choice(two)) if kind in TWO_HAND_ONLY else int(rng.integers(len(moves)))
        hand = int(rng.integers(moves[move]))
        fraction = float(rng.uniform(*self.carry_share))
        if kind == "place off":
            r, a = rng.uniform(*self.place_offset_m), rng.uniform(0.0, 2.0 * np.pi)
            offset = (float(r * np.cos(a)), float(r * np.sin(a)))
        elif kind == "grasp miss":
            offset = (float(rng.uniform(*self.miss_margin_m)), 0.0)
        else:
            offset = (0.0, 0.0)
        return StepFault(kind, move, hand, fraction, offset)


def hands_per_move(action):
    """How many hands each move of ``action`` uses (as ``Grounder`` cuts it)."""
    from .grounding import split_moves

    return [len(g) for _, g in split_moves(action)]


# -- detection -----------------------------------------------------------------------------

def calibrate_threshold(statistics, false_alarm=0.05, floor=0.02):
    """The test statistic above which a step is flagged: the ``1 - false_alarm``
    quantile of fault-free steps' statistics (the loop's deviation), and at least
    ``floor``."""
    s = np.asarray(statistics, float)
    if s.size == 0 or not np.all(np.isfinite(s)):
        raise ValueError("calibration needs the finite statistics of fault-free steps")
    return float(max(floor, np.quantile(s, 1.0 - false_alarm, method="higher")))


@dataclass
class FoldTrial:
    """One fold at the FoldAction level: the ideal fold of the primitive and the executed
    one, observed; predicted and actual gain (one frame), the loop's fault test over the
    frames (``execute/detection.py``: ``test``) and what the robot sensed itself."""

    label: str
    fault: str                # fault kind, or "none"
    predicted: float
    actual: float
    completed: bool
    error: str = None         # a GroundingError that kept the step from running
    predicted_fluents: np.ndarray = None
    actual_fluents: np.ndarray = None
    test: dict = None         # sequential_test's result (None: not grounded, not run)
    sensed: str = None        # the fault the robot felt (a sentence), or None
    threshold: float = None   # the threshold the test looked with

    @property
    def shortfall(self):
        return self.predicted - self.actual

    @property
    def doubt(self):
        return None if self.test is None else float(self.test["doubt"])

    def flagged(self, threshold=None, by="either"):
        """The loop's decision (``detection.flagged``) under ``threshold`` (default: the
        one the test looked with; a larger one is exact, a smaller one only if every look
        was made): ``by`` "utility" (the deviation alone), "sensed" (the robot's own
        sensing alone) or "either" (what the loop does). None if the step did not run."""
        from ..execute.detection import flagged

        if self.test is None:
            return None
        t = self.threshold if threshold is None else threshold
        if by == "sensed":
            return self.sensed is not None
        return flagged(self.test["doubt"], t, self.sensed if by == "either" else None)

    def to_dict(self):
        return {"label": self.label, "fault": self.fault, "predicted": round(self.predicted, 5),
                "actual": round(self.actual, 5), "shortfall": round(self.shortfall, 5),
                "completed": self.completed, "error": self.error, "test": self.test,
                "sensed": self.sensed, "threshold": self.threshold}


def fold_trial(grounder, executor, utility, observer, cloth, action, fault=None, seed=0,
               threshold=SHORTFALL_THRESHOLD, frames=None):
    """Ground and execute ``action`` on ``cloth`` (with ``fault``), observe the ideal and
    the executed fold and test the step as the loop does (``execute/detection.py``): in
    ``frames`` = (first, most) camera frames (default: ``ExecuteSettings``'), each frame
    seeing both clothes with the same noise, more while the deviation is beyond
    ``threshold`` (None: all), and what the robot sensed. The gains are of the first
    frame. A step the faulty robot cannot ground makes no fold (actual gain 0), records
    the error and is not tested."""
    from ..execute.detection import sequential_test
    from ..execute.robot import sensed_faults
    from ..execute.settings import ExecuteSettings

    if frames is None:
        st = ExecuteSettings()
        frames = (st.detection_frames, st.detection_frames_max)
    ideal = action.apply(cloth)
    names = utility.fluent_names_
    view = utility.evaluator(names)
    seeds = [int(v) for v in np.random.SeedSequence(seed).generate_state(1 + frames[1])]
    x0 = observer.vector(cloth, names, seed=seeds[0])
    u0 = float(view(x0[None])[0])
    x_ideal = observer.vector(ideal, names, seed=seeds[1])
    predicted = float(view(x_ideal[None])[0]) - u0
    kind = fault.kind if fault is not None else "none"
    try:
        grounded = fault.ground(grounder, cloth, action) if fault is not None else \
            grounder.ground(cloth, action)
    except GroundingError as exc:      # nothing moves: the cloth is as it was
        return FoldTrial(action.label, kind, predicted, 0.0, False, str(exc), x_ideal, x0)
    done = executor.execute(grounded, cloth, fault)
    seen = {}

    def frame(j):
        xe = x_ideal if j == 0 else observer.vector(ideal, names, seed=seeds[1 + j])
        xm = observer.vector(done.after, names, seed=seeds[1 + j])
        seen[j] = xm
        c = view.contributions(np.stack([xe, xm]))
        return c[0], c[1]

    test = sequential_test(frame, threshold, *frames)
    actual = float(view(seen[0][None])[0]) - u0
    return FoldTrial(action.label, kind, predicted, actual, done.completed, None, x_ideal,
                     seen[0], test, sensed_faults(done), threshold)

"""How the execute loop runs (``ExecuteSettings``), in a module of its own that imports no
perception or cloth world: ``execute --help`` shows its defaults without loading them."""

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError

MAX_DETECTION_FRAMES = 16
# when the closed loop plans again: "region" when an observation leaves the predicted
# region (or a fault is flagged); "every" from every observation, as model-predictive
# control does, so each step is predicted from the state seen just before it
REPLAN = ("region", "every")
# what a closed-loop step's ``predicted`` is: "observed", the operator's effect from the
# state the camera saw just before the fold (made before the fold, as model-predictive
# control predicts), or "plan", the prediction of the plan made at the last (re-)plan
PREDICT = ("observed", "plan")


@dataclass
class ExecuteSettings:
    """How the loop runs (see the module docstring)."""

    closed_loop: bool = True
    replan: str = "region"        # closed loop: when to plan again (REPLAN)
    predict: str = "observed"     # closed loop: what a step's prediction is made from
    tolerance: float = 2.0        # half-width of the predicted region, in spreads
    min_spread: float = 0.25      # floor of a spread, in the demonstrations' spread of changes
    max_steps: int = None         # folds attempted at most; None: the planner's max_depth
    max_faults: int = 8           # rejected folds before the loop gives up
    validate: bool = True         # check every plan (and re-plan) with unified-planning
    # a step whose actual gain is off the one its fold should have made (the actuator's
    # ``expected`` cloth), short of it or above, by more than this is flagged as a fault
    # and, closed loop, planned again from; None: the actuator's own calibrated threshold
    fault_threshold: float = None
    # camera frames of the made and of the expected cloth whose deviation (per fluent the
    # median over frames) is tested; while it is beyond the threshold, two more frames at
    # a time up to detection_frames_max, flagged only if it stays beyond (detection.py)
    detection_frames: int = 3
    detection_frames_max: int = 5

    def check(self):
        if self.predict not in PREDICT:
            raise ModelError(f"predict must be one of {', '.join(PREDICT)}, got "
                             f"{self.predict!r}")
        if self.replan not in REPLAN:
            raise ModelError(f"replan must be one of {', '.join(REPLAN)}, got {self.replan!r}")
        if not (isinstance(self.tolerance, (int, float)) and math.isfinite(self.tolerance)
                and self.tolerance > 0):
            raise ModelError(f"tolerance must be a number > 0, got {self.tolerance!r}")
        if not (isinstance(self.min_spread, (int, float)) and math.isfinite(self.min_spread)
                and self.min_spread >= 0):
            raise ModelError(f"min_spread must be a number >= 0, got {self.min_spread!r}")
        t = self.fault_threshold
        if t is not None and not (isinstance(t, (int, float)) and not isinstance(t, bool)
                                  and math.isfinite(t) and t >= 0):
            raise ModelError(f"fault_threshold must be a number >= 0, got {t!r}")
        k = self.detection_frames
        if not (isinstance(k, (int, np.integer)) and not isinstance(k, bool)
                and 1 <= k <= MAX_DETECTION_FRAMES):
            raise ModelError(f"detection_frames must be an integer from 1 to "
                             f"{MAX_DETECTION_FRAMES}, got {k!r}")
        m = self.detection_frames_max
        if not (isinstance(m, (int, np.integer)) and not isinstance(m, bool)
                and k <= m <= MAX_DETECTION_FRAMES):
            raise ModelError(f"detection_frames_max must be an integer from detection_frames "
                             f"({k}) to {MAX_DETECTION_FRAMES}, got {m!r}")
        for name in ("max_steps", "max_faults"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, np.integer)) and v >= 0):
                raise ModelError(f"{name} must be an integer >= 0, got {v!r}")
        return self

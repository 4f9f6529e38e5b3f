"""How many fold steps the robot can ground, per garment kind and for user outlines.

Every step of seeded random demonstrations (the recipe model of ``world/demos.py``, with
human imprecision, placement jitter and re-centring) is grounded in full: rails, IK for
every pose with collision checks, OMPL legs, time law. A step counts as reachable when
``Grounder.ground`` returns; otherwise the GroundingError's kind is counted.
"""

import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from ..artifacts import write_json
from ..errors import GroundingError
from ..world.demos import random_demonstrations
from ..world.garments import OUTLINE_SCHEMA, garment_kinds, load_outline

# Outlines a user might bring (metres, garment frame): none of them is a built-in kind.
USER_OUTLINES = {
    "apron": {"vertices": [[-0.30, -0.40], [0.30, -0.40], [0.30, 0.05], [0.14, 0.20],
                           [0.12, 0.38], [-0.12, 0.38], [-0.14, 0.20], [-0.30, 0.05]],
              "plies": 1, "ply_thickness": 0.002},
    "scarf": {"vertices": [[-0.65, -0.12], [0.65, -0.12], [0.65, 0.12], [-0.65, 0.12]],
              "plies": 1, "ply_thickness": 0.003},
    "pillowcase": {"vertices": [[-0.37, -0.25], [0.37, -0.25], [0.37, 0.25], [-0.37, 0.25]],
                   "plies": 2, "ply_thickness": 0.0015},
    "dress": {"vertices": [[-0.40, -0.50], [0.40, -0.50], [0.20, 0.20], [0.22, 0.45],
                           [0.10, 0.45], [0.0, 0.38], [-0.10, 0.45], [-0.22, 0.45],
                           [-0.20, 0.20]],
              "plies": 2, "ply_thickness": 0.002},
}


def user_garments(directory):
    """The USER_OUTLINES written as outline files in ``directory`` and read back the way a
    user's file is (``load_outline``)."""
    out = []
    for name, doc in USER_OUTLINES.items():
        path = Path(directory) / f"{name}.json"
        write_json(path, {"kind": name, **doc}, OUTLINE_SCHEMA, 1)
        out.append(load_outline(path))
    return out


@dataclass
class ReachRow:
    """Fold steps of one garment kind (or outline) and how many were grounded."""

    kind: str
    steps: int = 0
    grounded: int = 0
    failures: Counter = field(default_factory=Counter)
    labels: Counter = field(default_factory=Counter)       # failed steps per fold label
    seconds: list = field(default_factory=list)

    @property
    def share(self):
        return self.grounded / self.steps if self.steps else 0.0

    def to_dict(self):
        return {"kind": self.kind, "steps": self.steps, "grounded": self.grounded,
                "share": round(self.share, 4), "failures": dict(self.failures),
                "failed_labels": dict(self.labels)}


def reach_study(grounder, kinds=None, n_demos=8, seed=0, outlines=True, progress=None):
    """ReachRows for the built-in ``kinds`` (default: all) and, with ``outlines``, for
    the USER_OUTLINES, over ``n_demos`` random demonstrations each."""
    kinds = list(kinds or garment_kinds())
    rows = []
    with tempfile.TemporaryDirectory(prefix="deductive-fold-outlines-") as tmp:
        garments = [(k, k) for k in kinds]
        if outlines:
            garments += [(f"outline:{g.kind}", g) for g in user_garments(tmp)]
        for name, garment in garments:
            row = ReachRow(name)
            for demo in random_demonstrations(n_demos, garment, seed):
                for action, cloth in zip(demo.actions, demo.states[:-1]):
                    t0 = time.perf_counter()
                    row.steps += 1
                    try:
                        grounder.ground(cloth, action)
                        row.grounded += 1
                    except GroundingError as exc:
                        row.failures[exc.kind] += 1
                        row.labels[action.label] += 1
                    row.seconds.append(time.perf_counter() - t0)
                    if progress is not None:
                        progress(name, row)
            rows.append(row)
    return rows

"""The grounded-plan artifact: every step of a plan as the robot grounded (and executed) it.

Schema ``deductive-fold/grounded-plan``, version 1::

    {"schema": "deductive-fold/grounded-plan", "version": 1,
     "robot": {"urdf", "grasp_frame", "arms", "layout", "actuator_space", "union_space"},
     "settings": {...},                       # IK, motion and grounding parameters
     "skipped": [{"index", "operator", "reason"}],   # plan steps not grounded (optional)
     "steps": [{"index", "primitive",         # the FoldAction (folds, grasps, two_hands)
                "cloth_before",               # summary of the cloth it was planned on
                "moves": [{"fold_index", "fold", "arms": {arm: hand task}, "idle",
                           "rails", "start", "handover": null | {"from", "to", "point"},
                           "poses": [{"phase", "arm", "target", "ik"}],
                           "legs": [{"name", "kind", "arms", "gripper", "stats",
                                     "trajectory": {"times_s", "waypoints", "blocks"}}]}],
                "statistics",
                "execution": null | {"moves", "completed", "fault", "cloth_before",
                                     "cloth_after", "trace": {"times_s", "legs",
                                     "actuator": [16 numbers], "union": [12 numbers]}},
                "fluent_dynamics": null | [one chain per move]}],
     "statistics": {...}}

Written atomically (``artifacts.write_json``); ``read_grounded_plan`` checks the schema
and the shape of every part a reader uses, and names the first thing that is wrong.
"""

import math
from pathlib import Path

from ..artifacts import read_json, write_json
from ..errors import SchemaError
from .grounding import PHASES
from .ik import GRASP_FRAME, PANDA_URDF
from .relay import A_PHASES, B_PHASES
from .scene import ARMS
from .spaces import ACTUATOR_NAMES, UNION_NAMES

SCHEMA = "deductive-fold/grounded-plan"
VERSION = 1


def step_record(index, grounded, cloth, executed=None, dynamics=None):
    """The JSON of one step: grounded (and optionally executed, with Fluent Dynamics)."""
    doc = {"index": int(index), "primitive": grounded.action.to_dict(),
           "cloth_before": cloth.summary(), **grounded.to_dict()}
    doc.pop("action")
    doc["execution"] = None
    if executed is not None:
        doc["execution"] = {**executed.to_dict(), "trace": executed.trace.to_dict()}
    doc["fluent_dynamics"] = None if dynamics is None else [
        None if d is None else d.to_dict() for d in dynamics]
    return doc


def write_grounded_plan(path, steps, layout, settings=None, source=None, skipped=()):
    """Write the records of ``steps`` (from ``step_record``) as one artifact; ``skipped``:
    steps of the plan not grounded, each ``{"index", "operator", "reason"}``."""
    return write_json(path, grounded_payload(steps, layout, settings, source, skipped),
                      SCHEMA, VERSION)


def grounded_payload(steps, layout, settings=None, source=None, skipped=()):
    """The grounded-plan document of ``steps`` (without its schema and version)."""
    ik = [p["ik"] for s in steps for m in s["moves"] for p in m["poses"]]
    legs = [leg for s in steps for m in s["moves"] for leg in m["legs"]]
    payload = {
        "source": source,
        "robot": {"urdf": PANDA_URDF, "grasp_frame": GRASP_FRAME, "arms": list(ARMS),
                  "layout": layout.to_dict(), "actuator_space": list(ACTUATOR_NAMES),
                  "union_space": list(UNION_NAMES)},
        "settings": dict(settings or {}),
        "steps": list(steps),
        "skipped": list(skipped),
        "statistics": {"steps": len(steps), "moves": sum(len(s["moves"]) for s in steps),
                       "ik_solves": len(ik),
                       "ompl_legs": sum(1 for leg in legs if leg["kind"] == "ompl"),
                       "executed": sum(1 for s in steps if s["execution"] is not None),
                       "motion_seconds": round(sum(leg["trajectory"]["duration_s"]
                                                   for leg in legs), 3)},
    }
    return payload


# -- reading -------------------------------------------------------------------------------

class _Checker:
    def __init__(self, source):
        self.source = source

    def fail(self, where, what):
        raise SchemaError(f"{where}: {what}", self.source)

    def get(self, d, key, where, kind=None):
        if not isinstance(d, dict):
            self.fail(where, f"expected an object, found {type(d).__name__}")
        if key not in d:
            self.fail(where, f"missing field {key!r}")
        v = d[key]
        if kind is not None and not isinstance(v, kind):
            names = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
            self.fail(f"{where}.{key}", f"expected {names}, found {type(v).__name__}")
        return v

    def numbers(self, v, where, n=None):
        if not isinstance(v, list) or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                for x in v):
            self.fail(where, "expected a list of finite numbers")
        if n is not None and len(v) != n:
            self.fail(where, f"has {len(v)} numbers, expected {n}")
        return v

    def rows(self, v, where, n):
        if not isinstance(v, list):
            self.fail(where, "expected a list of rows")
        for i, row in enumerate(v):
            self.numbers(row, f"{where}[{i}]", n)
        return v


def _check_leg(c, leg, where):
    arms = c.get(leg, "arms", where, list)
    if not arms or any(a not in ARMS for a in arms):
        c.fail(f"{where}.arms", f"expected arms among {list(ARMS)}, found {arms}")
    c.get(leg, "name", where, str)
    c.get(leg, "stats", where, dict)
    traj = c.get(leg, "trajectory", where, dict)
    w = c.rows(c.get(traj, "waypoints", f"{where}.trajectory", list),
               f"{where}.trajectory.waypoints", 7 * len(arms))
    if len(w) < 2:
        c.fail(f"{where}.trajectory.waypoints", f"has {len(w)} waypoints, expected 2 or more")
    times = c.numbers(c.get(traj, "times_s", f"{where}.trajectory", list),
                      f"{where}.trajectory.times_s", len(w))
    if any(b < a for a, b in zip(times, times[1:])):
        c.fail(f"{where}.trajectory.times_s", "times go backwards")


def _check_move(c, move, where):
    arms = c.get(move, "arms", where, dict)
    if not arms or any(a not in ARMS for a in arms):
        c.fail(f"{where}.arms", f"expected hand tasks of arms among {list(ARMS)}")
    for arm, task in arms.items():
        for key in ("point", "place"):
            c.numbers(c.get(task, key, f"{where}.arms.{arm}"), f"{where}.arms.{arm}.{key}", 2)
    rails = c.get(move, "rails", where, dict)
    for arm in ARMS:
        v = c.get(rails, arm, f"{where}.rails")
        c.numbers([v], f"{where}.rails.{arm}")
    relay = move.get("handover") is not None
    phases = (A_PHASES + B_PHASES) if relay else PHASES
    poses = c.get(move, "poses", where, list)
    for i, p in enumerate(poses):
        w = f"{where}.poses[{i}]"
        if c.get(p, "phase", w, str) not in phases:
            c.fail(f"{w}.phase", f"unknown phase {p['phase']!r} (known: {', '.join(phases)})")
        c.numbers(c.get(p, "target", w), f"{w}.target", 3)
        ik = c.get(p, "ik", w, dict)
        if ik.get("q") is not None:
            c.numbers(ik["q"], f"{w}.ik.q", 7)
    expected = len(phases) if relay else len(arms) * len(PHASES)
    if len(poses) != expected:
        c.fail(f"{where}.poses", f"has {len(poses)} poses, expected {expected} "
                                 + ("(a hand-over)" if relay else
                                    f"({len(arms)} arm(s) x {len(PHASES)} phases)"))
    legs = c.get(move, "legs", where, list)
    if not legs:
        c.fail(f"{where}.legs", "no legs")
    for i, leg in enumerate(legs):
        _check_leg(c, leg, f"{where}.legs[{i}]")


def _check_execution(c, ex, where):
    c.get(ex, "completed", where, bool)
    trace = c.get(ex, "trace", where, dict)
    times = c.numbers(c.get(trace, "times_s", f"{where}.trace", list), f"{where}.trace.times_s")
    for key, n in (("actuator", len(ACTUATOR_NAMES)), ("union", len(UNION_NAMES))):
        rows = c.rows(c.get(trace, key, f"{where}.trace", list), f"{where}.trace.{key}", n)
        if len(rows) != len(times):
            c.fail(f"{where}.trace.{key}", f"has {len(rows)} samples for {len(times)} times")
    c.get(ex, "cloth_after", where, dict)


def check_grounded_plan(doc, source="<grounded plan>"):
    """Check a grounded-plan document (already past its schema and version)."""
    c = _Checker(source)
    robot = c.get(doc, "robot", "$", dict)
    if c.get(robot, "arms", "$.robot", list) != list(ARMS):
        c.fail("$.robot.arms", f"expected {list(ARMS)}")
    steps = c.get(doc, "steps", "$", list)
    for i, sk in enumerate(doc.get("skipped") or []):
        w = f"$.skipped[{i}]"
        c.get(sk, "index", w, int)
        c.get(sk, "operator", w, str)
        c.get(sk, "reason", w, str)
    for i, step in enumerate(steps):
        w = f"$.steps[{i}]"
        prim = c.get(step, "primitive", w, dict)
        c.get(prim, "label", f"{w}.primitive", str)
        folds = c.get(prim, "folds", f"{w}.primitive", list)
        moves = c.get(step, "moves", w, list)
        if not moves:
            c.fail(f"{w}.moves", "a grounded step has at least one move")
        for k, m in enumerate(moves):
            fi = c.get(m, "fold_index", f"{w}.moves[{k}]", int)
            if not 0 <= fi < len(folds):
                c.fail(f"{w}.moves[{k}].fold_index",
                       f"{fi} is not a fold of the primitive (it has {len(folds)})")
            _check_move(c, m, f"{w}.moves[{k}]")
        ex = c.get(step, "execution", w)
        if ex is not None:
            _check_execution(c, ex, f"{w}.execution")
    return doc


def read_grounded_plan(path):
    """The checked document of a grounded-plan file; SchemaError naming what is wrong."""
    doc = read_json(path, SCHEMA, (VERSION,))
    return check_grounded_plan(doc, str(Path(path)))

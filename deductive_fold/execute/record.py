"""``execution.json``: what happened when a plan was carried out (schema
``deductive-fold/execution``, version 1).

    ex = execute(...); ex.save("execution.json"); ex = load_execution("execution.json")

It holds the garment, the loop's settings, the actuator and the observer, the models
(embedded, as in plan.json), every plan made (the first and each re-plan: when, why, from
which observed state, its operators and predicted utilities, UP's verdict), and per step:

- ``operator``, the plan and plan step it came from, ``status`` ("done" or "rejected");
- ``primitive``: the mapping's choice (``FoldChoice.to_dict``) and ``executed``: the
  FoldAction the actuator made (with jitter it differs from the chosen one);
- ``predicted``: the prediction of the step, fluents and utility before and after, and its
  gain; ``made_from`` "observed" (closed loop: the operator's effect from the state seen
  just before the fold) or "plan" (the plan's, made at the last (re-)plan);
- ``plan_prediction``: the plan's prediction of the step (the same as ``predicted`` when
  that is made from the plan);
- ``one_step``: the operator's effect from the state observed before the step;
- ``observed``: the fluents the camera and the extractor measured before and after, their
  utility and the actual gain;
- ``region``: whether the observation stayed in the predicted region, and why not;
- ``expected`` (an actuator that knows what its fold should make: the robot): that cloth,
  observed with the same camera noise, its utility and gain; ``detection``: the shortfall
  of the actual gain from it, the threshold, what the actuator sensed go wrong itself (or
  null) and whether the step was flagged as a fault;
- ``actuator``: what the actuator recorded (the robot: per move the arms, carriages,
  planned and actual pinch and release points, events, grounding and motion statistics);
- ``fault``: the message of a rejected fold (null otherwise); ``cloth``: the stack after.

``faults`` lists the rejected folds, ``totals`` sums up (``flagged``: the steps flagged as
faults), ``end`` says why the loop stopped.
The reader checks every field the benchmark, the report and the narrator read, and names
the file and the field when one is wrong.
"""

from dataclasses import dataclass, field
from pathlib import Path

from .. import fields
from ..artifacts import field_error, finite_number, fluent_values, read_json, write_json

SCHEMA = "deductive-fold/execution"
VERSION = 1
STATUSES = ("done", "rejected")
MODES = ("closed", "open")
PARTS = ("fluents_before", "fluents_after", "utility_before", "utility_after", "gain")


@dataclass(kw_only=True)
class Execution:
    fluent_names: list
    mode: str                     # "closed" (re-plans) or "open"
    garment: dict                 # the garment (its outline JSON) and how it lay
    initial: dict                 # observed fluents and utility of the state before step 1
    plans: list                   # every plan made: index, at_step, reason, operators, ...
    steps: list
    faults: list
    totals: dict
    end: dict                     # reason the loop stopped
    settings: dict                # the loop's and the planner's
    actuator: dict
    observer: dict
    models: dict                  # {"utility": ..., "operators": ...}
    sources: dict = field(default_factory=dict)

    @property
    def done(self):
        """The steps whose fold was made."""
        return [s for s in self.steps if s["status"] == "done"]

    def gains(self):
        """(predicted, one-step, actual) utility gain of every step made."""
        d = self.done
        return ([s["predicted"]["gain"] for s in d], [s["one_step"]["gain"] for s in d],
                [s["observed"]["gain"] for s in d])

    def to_dict(self):
        return {"fluent_names": self.fluent_names, "mode": self.mode, "garment": self.garment,
                "initial": self.initial, "plans": self.plans, "steps": self.steps,
                "faults": self.faults, "totals": self.totals, "end": self.end,
                "settings": self.settings, "actuator": self.actuator,
                "observer": self.observer, "sources": self.sources, "models": self.models}

    def save(self, path):
        return write_json(path, self.to_dict(), SCHEMA, VERSION)

    @classmethod
    def from_dict(cls, doc, source="<dict>"):
        return _parse(doc, source)


def load_execution(path):
    """Read and check an execution.json (SchemaError naming the file and the field)."""
    doc = read_json(path, SCHEMA, (VERSION,))
    return Execution.from_dict(doc, source=str(Path(path)))


_fail, _number, _state = field_error, finite_number, fluent_values


def _object(v, source, where):
    if not isinstance(v, dict):
        _fail(source, where, f"expected an object, got {type(v).__name__}")
    return v


def _prediction(d, names, source, where, parts=PARTS):
    _object(d, source, where)
    for k in parts:
        if k.startswith("fluents"):
            _state(d.get(k), names, source, f"{where}.{k}")
        else:
            _number(d.get(k), source, f"{where}.{k}")


def _parse(doc, source):
    need = ("fluent_names", "mode", "garment", "initial", "plans", "steps", "faults",
            "totals", "end", "settings", "actuator", "observer", "models")
    _object(doc, source, "execution")
    for k in need:
        if k not in doc:
            _fail(source, k, "missing")
    names = doc["fluent_names"]
    if not (isinstance(names, list) and names and all(isinstance(n, str) for n in names)):
        _fail(source, "fluent_names", "expected a non-empty list of names")
    if doc["mode"] not in MODES:
        _fail(source, "mode", f"expected one of {MODES}, got {doc['mode']!r}")
    for k in ("garment", "totals", "end", "settings", "actuator", "observer", "models"):
        _object(doc[k], source, k)
    ini = _object(doc["initial"], source, "initial")
    _state(ini.get("fluents"), names, source, "initial.fluents")
    _number(ini.get("utility"), source, "initial.utility")
    if not isinstance(doc["plans"], list):
        _fail(source, "plans", "expected a list")
    for i, p in enumerate(doc["plans"]):
        w = f"plans[{i}]"
        _object(p, source, w)
        if p.get("index") != i:
            _fail(source, f"{w}.index", f"expected {i}, got {p.get('index')!r}")
        if not (isinstance(p.get("operators"), list)
                and all(isinstance(o, str) for o in p["operators"])):
            _fail(source, f"{w}.operators", "expected a list of operator names")
    if not isinstance(doc["steps"], list):
        _fail(source, "steps", "expected a list")
    n_plans = len(doc["plans"])
    for i, s in enumerate(doc["steps"]):
        _check_step(s, i, names, n_plans, source)
    if not isinstance(doc["faults"], list):
        _fail(source, "faults", "expected a list")
    n_rejected = sum(s["status"] == "rejected" for s in doc["steps"])
    if len(doc["faults"]) != n_rejected:
        _fail(source, "faults", f"lists {len(doc['faults'])} faults, the steps have "
                                f"{n_rejected} rejected folds")
    tot = doc["totals"]
    for k in ("steps", "done", "rejected", "replans"):
        if not (isinstance(tot.get(k), int) and not isinstance(tot.get(k), bool)):
            _fail(source, f"totals.{k}", f"expected a count, got {tot.get(k)!r}")
    if tot["steps"] != len(doc["steps"]):
        _fail(source, "totals.steps", f"says {tot['steps']}, the execution has "
                                      f"{len(doc['steps'])} steps")
    for k in ("utility_initial", "utility_final"):
        _number(tot.get(k), source, f"totals.{k}")
    if not isinstance(doc["end"].get("reason"), str):
        _fail(source, "end.reason", "expected a sentence")
    return Execution(**{k: doc[k] for k in need},
                     sources=fields.string_map(doc.get("sources"), "sources", source))


def _check_step(s, i, names, n_plans, source):
    w = f"steps[{i}]"
    _object(s, source, w)
    if s.get("index") != i + 1:
        _fail(source, f"{w}.index", f"expected {i + 1}, got {s.get('index')!r}")
    if not isinstance(s.get("operator"), str):
        _fail(source, f"{w}.operator", f"expected an operator name, got {s.get('operator')!r}")
    if not (isinstance(s.get("plan"), int) and 0 <= s["plan"] < n_plans):
        _fail(source, f"{w}.plan", f"expected the index of one of the {n_plans} plans, got "
                                   f"{s.get('plan')!r}")
    if s.get("status") not in STATUSES:
        _fail(source, f"{w}.status", f"expected one of {STATUSES}, got {s.get('status')!r}")
    _prediction(s.get("predicted"), names, source, f"{w}.predicted")
    if s["status"] == "rejected":
        if not isinstance(s.get("fault"), str):
            _fail(source, f"{w}.fault", "a rejected fold needs its message")
        _state(_object(s.get("observed"), source, f"{w}.observed").get("fluents_before"),
               names, source, f"{w}.observed.fluents_before")
        return
    _prediction(s.get("one_step"), names, source, f"{w}.one_step",
                ("fluents_after", "utility_after", "gain"))
    _prediction(s.get("observed"), names, source, f"{w}.observed")
    _object(s.get("primitive"), source, f"{w}.primitive")
    if not isinstance(s["primitive"].get("primitive"), str):
        _fail(source, f"{w}.primitive.primitive", "expected the primitive's label")
    region = _object(s.get("region"), source, f"{w}.region")
    if not isinstance(region.get("inside"), bool):
        _fail(source, f"{w}.region.inside", f"expected true or false, got "
                                            f"{region.get('inside')!r}")
    if "expected" in s:
        _prediction(s["expected"], names, source, f"{w}.expected",
                    ("fluents_after", "utility_after", "gain"))
    if s.get("detection") is not None:
        det = _object(s["detection"], source, f"{w}.detection")
        for k in ("shortfall", "threshold"):
            _number(det.get(k), source, f"{w}.detection.{k}")
        if not isinstance(det.get("flagged"), bool):
            _fail(source, f"{w}.detection.flagged", "expected true or false")
        if not isinstance(det.get("sensed"), (str, type(None))):
            _fail(source, f"{w}.detection.sensed", "expected a sentence or null")
    info = s.get("actuator")
    if isinstance(info, dict) and info.get("kind") == "robot":
        _check_robot_step(info, source, f"{w}.actuator")


def _point(v, source, where):
    if not (isinstance(v, list) and len(v) >= 2):
        _fail(source, where, f"expected a point [x, y], got {v!r}")
    for j, c in enumerate(v):
        _number(c, source, f"{where}[{j}]")


def _check_robot_step(info, source, w):
    """What the narrator's ``what`` reads of a step the robot made."""
    moves = info.get("moves")
    if not isinstance(moves, list):
        _fail(source, f"{w}.moves", "expected a list of moves")
    for k, m in enumerate(moves):
        mw = f"{w}.moves[{k}]"
        _object(m, source, mw)
        rails = _object(m.get("rails"), source, f"{mw}.rails")
        hands = m.get("hands")
        if not isinstance(hands, list) or not 1 <= len(hands) <= 2:
            _fail(source, f"{mw}.hands", "expected one or two hands")
        for j, h in enumerate(hands):
            hw = f"{mw}.hands[{j}]"
            _object(h, source, hw)
            if h.get("arm") not in rails:
                _fail(source, f"{hw}.arm", f"expected an arm with a carriage in {mw}.rails, "
                                           f"got {h.get('arm')!r}")
            _number(rails[h["arm"]], source, f"{mw}.rails.{h['arm']}")
            for key in ("planned_point", "planned_place"):
                _point(h.get(key), source, f"{hw}.{key}")
            for key in ("travel_m", "lift_m"):
                _number(h.get(key), source, f"{hw}.{key}")
            for key in ("grasp_error_m", "place_error_m"):
                if h.get(key) is not None:
                    _number(h[key], source, f"{hw}.{key}")
        if not isinstance(m.get("legs"), list):
            _fail(source, f"{mw}.legs", "expected a list of legs")
    st = _object(info.get("statistics"), source, f"{w}.statistics")
    for key in ("motion_seconds", "ik_median_ms"):
        _number(st.get(key), source, f"{w}.statistics.{key}")

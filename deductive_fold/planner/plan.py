"""Plans: make one (goal identification + search), check it with unified-planning, save it.

    plan = make_plan(utility, operators, table.state("31:0"), initial_label="31:0",
                     demonstrations=(table, utility.train_videos_), forbid=["sleeve"])
    plan.save("plan.json"); plan = load_plan("plan.json")

``plan.json`` (schema ``deductive-fold/plan``) records the initial state, the goal (the
utility-ranked target, whether it was reached, the best reachable and best demonstrated
states, the top of the ranking), per step the operator, its precondition cost and
probability, the predicted fluents and utility before and after, and the per-fluent
contributions to the utility gain, the totals, the planner settings, the search's
statistics, the PDDL text of the plan (UP's PDDLWriter), and the result of checking it
with UP's SequentialPlanValidator and SequentialSimulator against the Problem. The
utility and operator models the plan was made with are embedded, so the narrator explains
it with exactly the numbers it was made with.

The Problem checked against is the domain's (``domain.build_problem``: one action per
allowed operator, regions as preconditions) with the planner's state bounds and its floor
on the extents (``planner.support``: no fold makes narrower cloth, and with a user's floor
none starts on it) added to each action's preconditions; with ``applicability="cost"`` the
region preconditions are replaced by the precondition-cost condition ``sum_W ((f - pg_u) /
s)^2 <= max_cost^2``. Its goal is the explicit goal box if one was given, else the box
(``domain.goal_box``, +- ``GOAL_TOLERANCE`` std of the demonstrations' final states) around
the plan's final state.
"""

import math
from dataclasses import asdict, dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np

from .. import fields
from ..artifacts import field_error, finite_number, fluent_values, read_json, write_json
from ..checks import check_integer, check_number
from ..domain.problem import PART_SEPARATOR, SLEEVE_PREDICATE, counted_operator
from ..errors import DataError, ModelError, SchemaError
from ..operators.model import MAX_EPSILON
from .errors import NotApplicableError
from .goals import demonstrated_candidates, identify_goal
from .search import (
    BEAM_WIDTH,
    MAX_DEPTH,
    MAX_SEARCH_DEPTH,
    MODES,
    search_plans,
)
from .select import select_operators
from .space import APPLICABILITY, FluentSpace, resolve_bounds
from .support import (
    SUPPORT_MARGIN,
    extent_floor,
    min_step_gain,
    start_floor,
    support_bounds,
    support_floor,
    with_floor,
)

SCHEMA = "deductive-fold/plan"
VERSION = 1


@dataclass
class PlannerSettings:
    """How a plan is searched for (see ``search.py`` and ``space.py``)."""
    mode: str = "beam"                # beam or exhaustive
    beam_width: int = BEAM_WIDTH
    max_depth: int = MAX_DEPTH
    step_cost: float = 0.0
    applicability: str = "region"     # region or cost
    max_cost: float = 3.0             # threshold of applicability="cost"
    epsilon: float = None             # region widening; None: the operator model's
    bounds: object = "physical"       # state bounds: physical, none, or {fluent: (lo, hi)}
    digits: int = 4
    allow: list = None
    forbid: list = None
    timeout: float = None
    support_margin: float = SUPPORT_MARGIN   # None: plans may leave the demonstrated support
    min_extent: float = None          # user's floor on width and height (m), above the data's
    min_gain: object = "auto"         # least gain of a step (and tie tolerance); "auto": data
    occurrences: object = True        # no operator more often than in any one demonstration
    #                                   (or {operator: uses already made}, when continuing)
    sleeves_first: bool = True        # the demonstrations' order: every sleeve, then the rest
    #                                   (lifted for a plan when no plan keeps it)

    def check(self):
        if self.mode not in MODES:
            raise ModelError(f"mode must be one of {MODES}, got {self.mode!r}")
        if self.applicability not in APPLICABILITY:
            raise ModelError(f"applicability must be one of {APPLICABILITY}, got "
                             f"{self.applicability!r}")
        check_integer(self.beam_width, "beam_width", 1, error=ModelError)
        check_integer(self.max_depth, "max_depth", 0, MAX_SEARCH_DEPTH, ModelError)
        check_number(self.step_cost, "step_cost", 0, error=ModelError)
        check_number(self.max_cost, "max_cost", 0, error=ModelError)
        if self.epsilon is not None:
            check_number(self.epsilon, "epsilon", 0, MAX_EPSILON, error=ModelError)
        check_integer(self.digits, "digits", 1, 4, ModelError)
        if self.timeout is not None:
            check_number(self.timeout, "timeout", 0, lo_open=True, error=ModelError)
        if not (self.bounds in ("physical", "none", None) or isinstance(self.bounds, dict)):
            raise ModelError(f"bounds must be 'physical', 'none' or {{fluent: (lo, hi)}}, got "
                             f"{self.bounds!r}")
        for name in ("allow", "forbid"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (list, tuple))
                                      and all(isinstance(x, str) for x in v)):
                raise ModelError(f"{name} must be a list of operator names, got {v!r}")
        if self.support_margin is not None:
            check_number(self.support_margin, "support_margin", 0, error=ModelError)
        if self.min_extent is not None:
            check_number(self.min_extent, "min_extent (metres)", 0, error=ModelError)
        if not isinstance(self.sleeves_first, bool):
            raise ModelError(f"sleeves_first must be true or false, got {self.sleeves_first!r}")
        if not isinstance(self.occurrences, bool):
            if not (isinstance(self.occurrences, dict) and all(
                    isinstance(k, str) for k in self.occurrences)):
                raise ModelError(f"occurrences must be true, false or {{operator: uses}}, got "
                                 f"{self.occurrences!r}")
            for k, v in self.occurrences.items():
                check_integer(v, f"occurrences[{k!r}]", 0, MAX_SEARCH_DEPTH, ModelError)
        if not (isinstance(self.min_gain, str) and self.min_gain == "auto"):
            if isinstance(self.min_gain, str):
                raise ModelError(f"min_gain must be 'auto' or a number >= 0, got "
                                 f"{self.min_gain!r}")
            check_number(self.min_gain, "min_gain", 0, error=ModelError)
        return self

    def to_dict(self):
        d = asdict(self)
        if isinstance(self.bounds, dict):
            d["bounds"] = bounds_to_json(self.bounds)
        return d

    @classmethod
    def from_dict(cls, d):
        d = dict(d)
        if isinstance(d.get("bounds"), dict):
            d["bounds"] = bounds_from_json(d["bounds"])
        known = set(cls.__dataclass_fields__)
        return cls(**{k: v for k, v in d.items() if k in known})


def bounds_to_json(bounds):
    """{fluent: (lo, hi)} with infinite sides as null (JSON has no infinity)."""
    return {n: [None if math.isinf(a) else float(a), None if math.isinf(b) else float(b)]
            for n, (a, b) in bounds.items()}


def bounds_from_json(doc):
    return {n: (-math.inf if a is None else float(a), math.inf if b is None else float(b))
            for n, (a, b) in doc.items()}


# -- the plan ---------------------------------------------------------------------------
@dataclass(kw_only=True)
class Plan:
    fluent_names: list
    initial: dict                 # label, fluents, utility
    goal: dict
    steps: list                   # dicts, see make_plan
    totals: dict
    settings: dict
    operators_allowed: list
    search: dict
    validation: dict
    pddl: str
    models: dict                  # {"utility": dict, "operators": dict}
    sources: dict = field(default_factory=dict)
    demonstrations: dict = field(default_factory=dict)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    # -- views ----------------------------------------------------------------------------
    @property
    def operators(self):
        return [s["operator"] for s in self.steps]

    def __len__(self):
        return len(self.steps)

    def utility_model(self):
        if "utility" not in self._cache:
            from ..utility import UtilityModel
            self._cache["utility"] = self._embedded(UtilityModel, "utility")
        return self._cache["utility"]

    def operator_model(self):
        if "operators" not in self._cache:
            from ..operators import OperatorModel
            self._cache["operators"] = self._embedded(OperatorModel, "operators")
        return self._cache["operators"]

    def _embedded(self, cls, key):
        """The model embedded under ``models.<key>``; its errors name that path."""
        source = self.sources.get("plan")
        try:
            return cls.from_dict(self.models[key], source=source)
        except SchemaError as exc:
            raise SchemaError(f"models.{key}.{exc.message}", source) from None

    def planner_settings(self):
        return PlannerSettings.from_dict(self.settings)

    def space(self):
        """The planning space the plan was made in (the allowed operators only)."""
        if "space" not in self._cache:
            s = self.planner_settings()
            ops = self.operator_model()
            x0 = [self.initial["fluents"][n] for n in self.fluent_names]
            bounds = self.settings.get("state_bounds")     # with the support floor
            bounds = s.bounds if bounds is None else bounds_from_json(bounds)
            sp = FluentSpace.from_operators(ops, x0, s.applicability, s.epsilon, s.max_cost,
                                            bounds, s.digits,
                                            flat=self.settings.get("flat") or None,
                                            support=bounds_from_json(
                                                self.settings.get("support") or {}),
                                            occurrences=s.occurrences,
                                            sleeves=self.settings.get("sleeves"),
                                            floor=self.settings.get("start_floor") or None,
                                            # what the plan kept (a plan written before
                                            # the rule has no such key: it had none)
                                            order=self.settings.get("sleeves_first_kept",
                                                                    False),
                                            order_out=self.settings.get("sleeves_first_out", 0))
            self._cache["space"] = sp.restrict(self.operators_allowed)
        return self._cache["space"]

    @property
    def flat(self):
        """The garment's flat extents the plan was made with ({relative fluent: value}, the
        space's rounded numbers; and ``body_<fluent>``: the body reference, where the
        garment's body was known), or None when the operator model has no relative
        fluents."""
        return dict(self.settings.get("flat") or {}) or None

    def garment_facts(self):
        """The GarmentFacts the plan was made for, if it names them, else None."""
        from ..domain.garment import GarmentFacts

        doc = self.settings.get("garment")
        return GarmentFacts.from_dict(doc, self.sources.get("plan", "<plan>")) if doc else None

    def utility_evaluator(self):
        """The utility model's fast U on states in the plan's fluent order."""
        return self.utility_model().evaluator(self.fluent_names)

    def state(self, i):
        """Float fluent vector before step i (1-based); i = len + 1: the final state."""
        if i == len(self.steps) + 1:
            d = self.steps[-1]["fluents_after"] if self.steps else self.initial["fluents"]
        else:
            d = self.steps[i - 1]["fluents_before"]
        return np.array([d[n] for n in self.fluent_names])

    def validation_problem(self):
        """The unified-planning FoldingProblem the plan was checked in, rebuilt from the
        embedded models and settings (its goal: the box of ``validation["goal"]``), or
        None if the plan was not checked."""
        goal = self.validation.get("goal")
        if not goal:
            return None
        exact = lambda v: Fraction(v).limit_denominator(10 ** 9)   # noqa: E731
        box = {n: (exact(lo), exact(hi)) for n, (lo, hi) in goal.items()}
        return planning_problem(self.operator_model(), self.space(), box)

    def exact_state(self, i):
        """The exact state (as the Problem holds it) before step i (1-based), replayed from
        the initial state in the plan's space."""
        if "exact" not in self._cache:
            self._cache["exact"] = self.space().replay(self.operators)[0]
        return self._cache["exact"][i - 1]

    # -- persistence ----------------------------------------------------------------------
    def to_dict(self):
        return {"fluent_names": self.fluent_names, "initial": self.initial, "goal": self.goal,
                "steps": self.steps, "totals": self.totals, "settings": self.settings,
                "operators_allowed": self.operators_allowed, "search": self.search,
                "validation": self.validation, "pddl": self.pddl,
                "demonstrations": self.demonstrations, "sources": self.sources,
                "models": self.models}

    def save(self, path):
        return write_json(path, self.to_dict(), SCHEMA, VERSION)

    @classmethod
    def from_dict(cls, doc, source="<dict>"):
        return _parse_plan(doc, source)


def load_plan(path):
    """Read and check a plan.json (SchemaError naming the file and the bad field)."""
    doc = read_json(path, SCHEMA, (VERSION,))
    return Plan.from_dict(doc, source=str(Path(path)))


# -- reading ----------------------------------------------------------------------------
_fail, _number, _state = field_error, finite_number, fluent_values


def _parse_plan(doc, source):
    """The Plan of a plan.json document, every field the narrator reads checked: a
    SchemaError names the field, never a KeyError later."""
    need = ("fluent_names", "initial", "goal", "steps", "totals", "settings",
            "operators_allowed", "search", "validation", "pddl", "models")
    if not isinstance(doc, dict):
        _fail(source, "plan", "not a JSON object")
    for k in need:
        if k not in doc:
            _fail(source, k, "missing")
    names = doc["fluent_names"]
    if not (isinstance(names, list) and names and all(isinstance(n, str) for n in names)):
        _fail(source, "fluent_names", "expected a non-empty list of names")
    ini = doc["initial"]
    if not isinstance(ini, dict):
        _fail(source, "initial", "expected an object")
    _state(ini.get("fluents"), names, source, "initial.fluents")
    _number(ini.get("utility"), source, "initial.utility")
    models = doc["models"]
    if not (isinstance(models, dict) and isinstance(models.get("utility"), dict)
            and isinstance(models.get("operators"), dict)):
        _fail(source, "models", "expected the embedded utility and operator models")
    fields.string(ini.get("label"), "initial.label", source, optional=True)
    _check_settings(doc["settings"], source)
    sources = fields.string_map(doc.get("sources"), "sources", source)
    demos = fields.obj(doc.get("demonstrations") or {}, "demonstrations", source)
    if demos:
        fields.string(demos.get("source"), "demonstrations.source", source, optional=True)
        fields.integers(fields.get(demos, "videos", "demonstrations", source),
                        "demonstrations.videos", source, lo=0)
    plan = Plan(fluent_names=names, initial=ini, goal=doc["goal"], steps=doc["steps"],
                totals=doc["totals"], settings=doc["settings"],
                operators_allowed=doc["operators_allowed"], search=doc["search"],
                validation=doc["validation"], pddl=doc["pddl"], models=models,
                sources=dict(sources), demonstrations=dict(demos))
    plan.sources["plan"] = source
    ops = plan.operator_model()        # SchemaError if the embedded models are malformed
    util = plan.utility_model()
    if list(ops.fluent_names) != list(names):
        _fail(source, "models.operators", "its fluents differ from the plan's fluent_names")
    missing = [n for n in util.fluent_names_ if n not in names]
    if missing:
        _fail(source, "models.utility", f"needs fluents {missing} the plan does not have")
    allowed = doc["operators_allowed"]
    if not (isinstance(allowed, list) and allowed and all(a in ops.names for a in allowed)):
        _fail(source, "operators_allowed", f"expected operator names of the plan's model "
                                           f"({', '.join(ops.names)}), got {allowed!r}")
    _check_steps(doc["steps"], names, allowed, ini["fluents"], source)
    _check_totals(doc["totals"], len(doc["steps"]), source)
    _check_goal(doc["goal"], names, source)
    return plan


def _check_goal(goal, names, source):
    """The goal as the narrator reads it: its kind, whether it was reached, the box (of
    the plan's fluents, lo <= hi) and the best demonstrated state it names."""
    f = fields
    f.obj(goal, "goal", source)
    kind = f.get(goal, "kind", "goal", source)
    if kind not in ("box", "max-utility"):
        f.fail(source, "goal.kind", f"expected 'box' or 'max-utility', got {f.describe(kind)}")
    reached = f.boolean(f.get(goal, "reached", "goal", source), "goal.reached", source)
    box = goal.get("box")
    if kind == "box" or box is not None:
        for n, pair in f.obj(box, "goal.box", source).items():
            w = f"goal.box.{n}"
            if n not in names:
                f.fail(source, w, "is not a fluent of the plan")
            lo, hi = f.numbers(pair, w, source, 2)
            if lo > hi:
                f.fail(source, w, f"lower bound {lo:g} exceeds upper bound {hi:g}")
    bd = goal.get("best_demonstrated")
    if bd is not None or (kind == "max-utility" and not reached):
        f.obj(bd, "goal.best_demonstrated", source)
        f.string(f.get(bd, "ref", "goal.best_demonstrated", source),
                 "goal.best_demonstrated.ref", source)
        f.number(f.get(bd, "utility", "goal.best_demonstrated", source),
                 "goal.best_demonstrated.utility", source)


def _check_settings(settings, source):
    try:
        PlannerSettings.from_dict(settings).check()
    except (TypeError, ValueError, ModelError) as exc:
        _fail(source, "settings", f"malformed ({exc})")
    missing = [k for k in PlannerSettings.__dataclass_fields__ if k not in settings
               and k not in ("support_margin", "min_gain", "min_extent", "sleeves_first")]
    if missing:    # the narrator reads them as written (make_plan writes every one)
        _fail(source, "settings", f"missing {missing}")
    out = settings.get("sleeves_first_out", 0)
    if not (isinstance(out, int) and not isinstance(out, bool) and 0 <= out <= 2):
        _fail(source, "settings.sleeves_first_out", f"expected 0, 1 or 2 sleeves, got {out!r}")
    for key in ("state_bounds", "support"):     # what Plan.space() rebuilds the space with
        if settings.get(key) is None:
            continue
        for n, pair in fields.obj(settings[key], f"settings.{key}", source).items():
            where = f"settings.{key}.{n}"
            if len(fields.array(pair, where, source)) != 2:
                _fail(source, where, "expected [lo, hi]")
            for v in pair:
                fields.number(v, where, source, optional=True)


def _check_steps(steps, names, allowed, initial, source):
    """Each step: its index, an allowed operator, states that continue from the previous
    one, numbers, the precondition and the contributions."""
    if not isinstance(steps, list):
        _fail(source, "steps", "expected a list")
    prev = initial
    for i, s in enumerate(steps):
        w = f"steps[{i}]"
        if not isinstance(s, dict):
            _fail(source, w, "expected an object")
        if s.get("index") != i + 1:
            _fail(source, f"{w}.index", f"expected {i + 1}, got {s.get('index')!r}")
        if s.get("operator") not in allowed:
            _fail(source, f"{w}.operator", f"{s.get('operator')!r} is not an allowed operator "
                                           f"of the plan ({', '.join(allowed)})")
        before = _state(s.get("fluents_before"), names, source, f"{w}.fluents_before")
        _state(s.get("fluents_after"), names, source, f"{w}.fluents_after")
        if any(before[n] != prev[n] for n in names):
            _fail(source, f"{w}.fluents_before", "does not continue from the previous state")
        prev = s["fluents_after"]
        for k in ("utility_before", "utility_after", "gain"):
            _number(s.get(k), source, f"{w}.{k}")
        _check_precondition(s.get("precondition"), names, source, f"{w}.precondition")
        contrib = s.get("contributions")
        if not isinstance(contrib, dict):
            _fail(source, f"{w}.contributions", "expected {fluent: value}")
        for n, v in contrib.items():
            _number(v, source, f"{w}.contributions.{n}")


def _check_precondition(pre, names, source, where):
    if not isinstance(pre, dict):
        _fail(source, where, "expected an object")
    for k in ("cost", "probability"):
        _number(pre.get(k), source, f"{where}.{k}")
    rel = pre.get("relevant_fluents")
    if not (isinstance(rel, list) and all(n in names for n in rel)):
        _fail(source, f"{where}.relevant_fluents",
              f"expected a list of the plan's fluents, got {rel!r}")
    if not isinstance(pre.get("example"), str):
        _fail(source, f"{where}.example",
              f"expected the example's transition V:F-V:F, got {pre.get('example')!r}")


def _check_totals(tot, n_steps, source):
    if not isinstance(tot, dict):
        _fail(source, "totals", "expected an object")
    for k in ("utility_initial", "utility_final", "gain", "score"):
        _number(tot.get(k), source, f"totals.{k}")
    if tot.get("length") != n_steps:
        _fail(source, "totals.length", f"says {tot.get('length')!r}, the plan has "
                                       f"{n_steps} steps")


# -- making ----------------------------------------------------------------------------
def _initial_check(space, operators, floor=None, floor_source=None, starts=None, label=None):
    """NotApplicableError, saying why, when no operator applies to the initial state; and,
    when some operator is kept from applying by the limits on where plans go alone (the
    support, the floor on the extents: ``floor``, ``floor_source``, ``starts`` as
    make_plan has them), which, and by what (the error's ``support_limited``). ``label``: the
    initial state's name (``make_plan``'s ``initial_label``), said in the message."""
    ok = space.applicable(space.initial[None])[0]
    if ok.any():
        return
    x = space.to_float(space.initial)
    flat = _flat(space)
    costs = {n: float(operators.operator(n).precondition_cost(x, flat))
             for n in space.operator_names}
    near = min(costs, key=costs.get)
    why = space.violations(space.initial, near)
    parts = []
    for v in why[:3]:
        if v["kind"] == "region":
            bound = v["lo"] if v["side"] == "below" else v["hi"]
            parts.append(f"{v['fluent']} {v['value']:.4g} is {v['side']} {bound:.4g}")
        elif v["kind"] == "cost":
            parts.append(f"precondition cost {v['cost']:.2f} > {v['max_cost']:.2f}")
        elif v["kind"] == "state bound":
            parts.append(f"{v['fluent']} would leave its bound ({v['after']:.4g})")
        elif v["kind"] == "used up":
            c, op = v["counter"], counted_operator(v["counter"])
            parts.append("no sleeve is left to fold" if c == SLEEVE_PREDICATE else
                         f"{op} has been made {v['value']} time(s), as often as people make "
                         "it in one demonstration" if op else f"{c} is {v['value']}: used up")
        elif v["kind"] == "order":
            parts.append(f"{v['value']} sleeve(s) still out, and the demonstrations fold "
                         "every sleeve first")
    limited = _support_blocks(space, floor or {}, floor_source or {}, starts or {})
    said = ""
    if limited:
        first = limited[0]
        said = (f"; only the limits on where plans go keep {first['operator']} from "
                f"applying: " + ", ".join(_limit_text(w) for w in first["limits"]))
    named = f" ({label})" if label else ""
    exc = NotApplicableError(
        f"none of the available operators ({', '.join(space.operator_names)}) applies to "
        f"the initial state{named}; the closest, {near} (precondition cost {costs[near]:.2f}), "
        f"fails because {'; '.join(parts) or 'its precondition does not hold'}{said}")
    exc.support_limited = limited
    raise exc


LIMITS = {"demonstrations": "the narrowest cloth in the demonstrations",
          "user": "the user's floor (min_extent)",
          "support": "the demonstrated range (relative to the flat garment)"}


def _limit_text(w):
    what = LIMITS[w["limit"]]
    if w["kind"] == "start":
        return f"it would start on {w['fluent']} {w['value']:.3f} m, under {what} " \
               f"({w['bound']:.3f} m)"
    side = "under" if w["side"] == "below" else "over"
    return f"it would make {w['fluent']} {w['after']:.3f} m, {side} {what} ({w['bound']:.3f} m)"


def _support_blocks(space, floor, floor_source, starts):
    """The operators that the support, the data's floor or a user's floor alone keeps from
    applying at the space's initial state, best first (in the space's order):
    [{"operator", "limits": [{kind ("after" or "start"), fluent, value or after, bound,
    side, limit ("demonstrations", "user" or "support")}]}]."""
    from ..domain.problem import exact

    d = int(round(math.log10(space.scale)))
    lo_floor = {n: float(exact(v, d, "up")) for n, v in floor.items()}
    lo_start = {n: float(exact(v, d, "up")) for n, v in starts.items()}
    out = []
    for name in space.operator_names:
        why = space.violations(space.initial, name)
        limits = []
        for v in why:
            n = v.get("fluent")
            if v["kind"] == "state bound" and (v["side"] == "above" or v["bound"] > 0):
                src = (floor_source.get(n, "demonstrations")
                       if v["side"] == "below" and lo_floor.get(n) == v["bound"] else "support")
                limits.append({"kind": "after", "fluent": n, "after": v["after"],
                               "bound": v["bound"], "side": v["side"], "limit": src})
            elif (v["kind"] == "region" and v["side"] == "below" and n in lo_start
                  and v["lo"] == lo_start[n]):
                limits.append({"kind": "start", "fluent": n, "value": v["value"],
                               "bound": v["lo"], "side": "below", "limit": "user"})
        if why and len(limits) == len(why):
            out.append({"operator": name, "limits": limits})
    return out


def _check_metres(operators, floor_source):
    """A user's floor is in metres: the extents it bounds must be measured in metres."""
    units = dict(zip(operators.fluent_names, getattr(operators, "units", None) or []))
    wrong = [f"{n} ({units[n]})" for n, src in floor_source.items()
             if src == "user" and units.get(n) not in (None, "m")]
    if wrong:
        raise ModelError(f"min_extent is in metres; the operators measure {', '.join(wrong)}")


def _flat(space):
    """The space's flat extents as floats ({} -> None: no relative fluents)."""
    return {n: float(v) for n, v in (space.flat or {}).items()} or None


def _step_records(space, utility_of, operators, names):
    states, ok = space.replay(names)
    if not all(ok):
        raise ModelError(f"internal: the plan {names} does not replay in its space")
    X = space.to_float(states)
    U = utility_of(X)
    C = utility_of.contributions(X)
    unames = utility_of.model_fluent_names
    fl = space.fluent_names
    flat = _flat(space)
    steps, args = [], space.arguments(names)
    for i, name in enumerate(names):
        op = operators.operator(name)
        div = op.divisor(flat)
        xb, xa = X[i], X[i + 1]
        rel = op.relevant_fluents
        # an operator split in regimes acts by the part whose condition holds (its own action)
        part = None if op.regime is None else op.regime.parts[
            int(space.above(states[i][None], [space.index(name)])[0])].name
        steps.append({
            "index": i + 1, "operator": name,
            **({} if part is None else {"part": part,
                                        "regime": f"{part}: {op.regime.describe()}"
                                                  f" {'holds' if part == 'hi' else 'fails'}"}),
            "action": f"{name if part is None else name + PART_SEPARATOR + part}"
                      f"({', '.join(args[i])})",
            "precondition": {
                "cost": float(op.precondition_cost(xb, flat)),
                "probability": float(op.precondition_probability(xb, flat)),
                "relevant_fluents": rel, "example": op.example_ref,
                "example_fluents": {n: float(op.example[fl.index(n)] * div[fl.index(n)])
                                    for n in rel}},
            "fluents_before": dict(zip(fl, map(float, xb))),
            "fluents_after": dict(zip(fl, map(float, xa))),
            "utility_before": float(U[i]), "utility_after": float(U[i + 1]),
            "gain": float(U[i + 1] - U[i]),
            "contributions": dict(zip(unames, map(float, C[i + 1] - C[i])))})
    return steps, X, U


def planning_problem(operators, space, goal_bounds, name="cloth_folding"):
    """The unified-planning FoldingProblem a plan in ``space`` is checked against (see the
    module docstring): the domain's Problem of the space's operators, with its state
    bounds, region or cost condition, digits and epsilon."""
    from ..domain.problem import GoalBox, build_problem

    s = space.settings
    return build_problem(operators, space.to_float(space.initial), GoalBox(dict(goal_bounds)),
                         name=name, digits=s["digits"], epsilon=s["epsilon"],
                         operators=space.operator_names, state_bounds=s["state_bounds"],
                         applicability=space.applicability, max_cost=space.max_cost,
                         flat=_flat(space), support=s.get("support") or None,
                         floor=s.get("floor") or None,
                         occurrences=s.get("occurrences", True), sleeves=s.get("sleeves"),
                         order=s.get("order", True), order_out=s.get("order_out", 0))


def validate(fp, operator_names, expected):
    """Check a plan with UP: SequentialPlanValidator (applicability and goal) and the
    SequentialSimulator's states against ``expected`` ({fluent: Fraction} per state, exact)."""
    from unified_planning.engines import SequentialPlanValidator
    from unified_planning.io import PDDLWriter
    from unified_planning.plans import SequentialPlan
    from unified_planning.shortcuts import SequentialSimulator

    plan = SequentialPlan(fp.action_instances(operator_names))
    res = SequentialPlanValidator().validate(fp.problem, plan)
    errors = []
    with SequentialSimulator(problem=fp.problem, name="sequential_simulator") as sim:
        state = sim.get_initial_state()
        for k, ai in enumerate([None] + list(plan.actions)):
            if ai is not None:
                if not sim.is_applicable(state, ai):
                    errors.append(f"step {k}: {ai} is not applicable")
                    break
                state = sim.apply(state, ai)
            for n, f in fp.fluent_of.items():
                v = Fraction(state.get_value(f(fp.garment)).constant_value())
                if v != expected[k][n]:
                    errors.append(f"step {k}: {n} is {v}, the planner predicted "
                                  f"{expected[k][n]}")
    text = PDDLWriter(fp.problem).get_plan(plan)
    return {"validator": "SequentialPlanValidator", "status": res.status.name,
            "valid": bool(res.status.name == "VALID"),
            "reason": None if res.reason is None else res.reason.name,
            "simulator": "UPSequentialSimulator", "states_match": not errors,
            "mismatches": errors[:5], "problem": fp.problem.name,
            "goal": {n: [float(lo), float(hi)] for n, (lo, hi) in fp.goal.bounds.items()}}, text


def _check_in_problem(operators, space, names, final, box):
    """UP's check of a plan (``validate``) in the Problem of its space, whose goal is
    ``box`` when the plan reached it, else the box around the plan's final state."""
    from ..domain.problem import GOAL_TOLERANCE, goal_box

    fl = space.fluent_names
    goal = box if box is not None else goal_box(operators, final, GOAL_TOLERANCE).bounds
    fp = planning_problem(operators, space, goal)
    exact_states = [{n: Fraction(v) for n, v in zip(fl, st)} for st in space.replay(names)[0]]
    validation, pddl = validate(fp, names, exact_states)
    validation["goal_kind"] = "given box" if box is not None else "box around the final state"
    return validation, pddl


def _support_limited(free, utility_of, s, result, min_gain, gi, limit="support"):
    """Whether a limit (``limit``: "support", the data's; "min_extent", the user's floor;
    "order", the demonstrations' order of the sleeves) kept the plan from a better score:
    the plan the planner would pick in the space ``free`` (the same without that limit), by
    the same rule as the plan (``gi``: shortest within the tolerance of the best, not below
    the best demonstrated score where the best reaches it), when it beats the plan at all,
    and whether by more than the tolerance (the minimum step gain, within which plans count
    as equally good); None otherwise (or without the limit)."""
    if free is None:
        return None
    other = search_plans(free, utility_of, s.mode, s.beam_width, s.max_depth, s.step_cost,
                         s.timeout, min_gain=min_gain)
    demo = gi.best_demonstrated
    o = other.pick(other.in_goal if gi.box is not None else None,
                   None if demo is None else demo.score)
    if o is None:
        return None
    mine, theirs = result.score(gi.plan_node), other.score(o)
    if theirs <= mine + 1e-9:
        return None
    return {f"utility_without_{limit}": float(other.utility[o]),
            f"plan_without_{limit}": other.plan(o),
            f"utility_with_{limit}": float(result.utility[gi.plan_node]),
            "beyond_tolerance": bool(theirs > mine + result.tolerance)}


def _shorter_tied(result, node, in_box):
    """When the plan is shorter than the best-scoring one and within the tolerance of it
    (the minimum step gain), so chosen: that plan and its utility; else None."""
    idx = np.flatnonzero(result.ends(result.in_goal if in_box else None))
    score = result.score()
    best = int(idx[np.argmax(score[idx])]) if len(idx) else node
    if score[best] <= score[node] + 1e-9:
        return None
    return {"utility_best": float(result.utility[best]), "plan_best": result.plan(best),
            "tolerance": float(result.tolerance),
            "rule": "plans within the tolerance (the minimum step gain) of the best are "
                    "equally good; the shorter wins"}


def _totals(U, steps, step_cost):
    u0, u1 = float(U[0]), float(U[-1])
    return {"length": len(steps), "utility_initial": u0, "utility_final": u1,
            "gain": u1 - u0, "step_cost": float(step_cost),
            "score": u1 - step_cost * len(steps),
            "precondition_cost": float(sum(st["precondition"]["cost"] for st in steps))}


def make_plan(utility, operators, initial, initial_label="given fluents", demonstrations=None,
              goal=None, goal_label=None, settings=None, validate_plan=True, sources=None,
              garment=None, **options):
    """Plan from ``initial`` (a fluent vector or dict) with the utility and operators.

    ``demonstrations``: (table, videos) whose final states are goal candidates (default:
    none). ``goal``: an explicit goal box {fluent: (lo, hi)} or a ``GoalBox``; the plan
    then maximises utility inside it. ``garment``: the garment's facts (a GarmentFacts or
    {fluent: flat value}), whose flat extents the relative fluents are measured in
    (default: the initial state, the garment lying flat). ``settings``: a PlannerSettings,
    or its fields as keyword ``options``. Returns a Plan; when the goal cannot be reached
    the Plan says so (``plan.goal["reached"]`` is False) and holds the best reachable
    plan."""
    from ..domain.problem import GoalBox

    s = (settings or PlannerSettings(**options)).check()
    if settings is not None and options:
        raise ModelError("give either settings or keyword options, not both")
    allowed = select_operators(operators.names, s.allow, s.forbid)
    x = operators.as_state(initial)
    utility_of = utility.evaluator(list(operators.fluent_names))
    support = support_bounds(operators, s.support_margin)
    data_floor = support_floor(operators, s.support_margin)
    floor, floor_source = extent_floor(operators, s.support_margin, s.min_extent)
    starts = start_floor(operators, s.min_extent)
    _check_metres(operators, floor_source)
    given = resolve_bounds(s.bounds, list(operators.fluent_names),
                           getattr(operators, "units", None))
    bounds = with_floor(given, floor)
    min_gain = float(s.min_gain) if s.min_gain != "auto" else (
        min_step_gain(utility_of, *demonstrations) if demonstrations is not None else 0.0)
    box = None
    if goal is not None:
        box = dict(goal.bounds if isinstance(goal, GoalBox) else goal)
        if not box:
            raise DataError("the goal box constrains no fluent")
    demos = []
    if demonstrations is not None:
        table, videos = demonstrations
        demos = demonstrated_candidates(table, videos, utility_of,
                                        list(operators.fluent_names), s.step_cost)

    def search(order, out=0):
        sp = FluentSpace.from_operators(operators, x, s.applicability, s.epsilon, s.max_cost,
                                        bounds, s.digits, flat=garment, support=support,
                                        occurrences=s.occurrences, floor=starts,
                                        order=order, order_out=out).restrict(allowed)
        sp = sp.with_goal(box) if box is not None else sp
        _initial_check(sp, operators, floor, floor_source, starts, initial_label)
        res = search_plans(sp, utility_of, s.mode, s.beam_width, s.max_depth, s.step_cost,
                           s.timeout, min_gain=min_gain)
        return sp, res, identify_goal(res, sp, demos, box)

    rule = ("the demonstrations fold every sleeve before any other fold; a plan keeps that "
            "order unless the best plan that keeps it leaves a sleeve out; then the other "
            "folds wait only for the sleeves that plan folded (none: the order is lifted)")
    order_relaxed = None
    try:
        space, result, gi = search(s.sleeves_first)
    except NotApplicableError:
        if not s.sleeves_first:
            raise
        space, result, gi = search(False)      # its own error if nothing applies at all
        if space.settings["sleeves"]:
            order_relaxed = {"plan_with_order": [], "sleeves_left": space.settings["sleeves"],
                             "utility_with_order": None, "sleeves_out_allowed": None,
                             "rule": rule}
    else:
        if space.settings["sleeves_first"]:
            kept = result.plan(gi.plan_node)
            left = space.counters(space.replay(kept)[0][-1]).get(SLEEVE_PREDICATE, 0)
            if left:   # the order let no other fold start: a sleeve cannot be folded
                n = space.settings["sleeves"]
                order_relaxed = {"plan_with_order": kept, "sleeves_left": int(left),
                                 "utility_with_order": float(result.utility[gi.plan_node]),
                                 "sleeves_out_allowed": int(left) if left < n else None,
                                 "rule": rule}
                # the others wait for the sleeves it could fold; for none, the order goes
                space, result, gi = search(True, int(left)) if left < n else search(False)
    node = gi.plan_node
    names = result.plan(node)
    steps, X, U = _step_records(space, utility_of, operators, names)
    fl = space.fluent_names
    validation, pddl = {"status": "SKIPPED", "valid": None}, ""
    if validate_plan:
        validation, pddl = _check_in_problem(operators, space, names, X[-1],
                                             box if gi.reached else None)
    goal_doc = gi.to_dict(fl)
    goal_doc["label"] = goal_label
    user = {n: v for n, v in floor.items() if floor_source[n] == "user"}

    def without(floor, support=None, starts=None, order=None):
        sp = FluentSpace.from_operators(operators, x, s.applicability, s.epsilon, s.max_cost,
                                        with_floor(given, floor), s.digits, flat=garment,
                                        support=support, occurrences=s.occurrences,
                                        floor=starts, order=space.settings["order"]
                                        if order is None else order,
                                        order_out=space.settings["order_out"]
                                        if order is None else 0).restrict(allowed)
        return sp.with_goal(box) if box is not None else sp

    # the data's limits lifted (a user's floor kept: the user asked for it); and, with a
    # user's floor, that floor lifted (the data's kept)
    free = without(user, None, starts) if support or data_floor else None
    goal_doc["support_limited"] = _support_limited(free, utility_of, s, result, min_gain, gi)
    goal_doc["min_extent_limited"] = _support_limited(
        without(data_floor, support) if starts else None, utility_of, s, result, min_gain,
        gi, "min_extent")
    goal_doc["order_limited"] = _support_limited(
        without(floor, support, starts, order=False) if space.settings["sleeves_first"]
        else None, utility_of, s, result, min_gain, gi, "order")
    goal_doc["shorter_tied"] = _shorter_tied(result, node, box is not None)
    goal_doc["max_depth"] = s.max_depth
    goal_doc["order_relaxed"] = order_relaxed
    u0 = float(U[0])
    settings_doc = s.to_dict()
    settings_doc["epsilon"] = space.settings["epsilon"]
    settings_doc["state_bounds"] = bounds_to_json(space.settings["state_bounds"])
    settings_doc["support"] = bounds_to_json(support)
    settings_doc["support_floor"] = {
        "bounds": floor, "source": floor_source, "demonstrations": data_floor,
        "user": None if s.min_extent is None else float(s.min_extent),
        "rule": "per extent the higher of the smallest value over the training key frames "
        "(source 'demonstrations') and the user's min_extent (source 'user'), in metres; no "
        "fold makes narrower cloth; with a user's floor, none starts on narrower cloth either "
        "(start_floor)"
        if floor else "none (no support limit, or a model without the demonstrations' "
        "extents)"}
    settings_doc["start_floor"] = space.settings["floor"]   # what Plan.space() rebuilds
    settings_doc["flat"] = space.settings["flat"]
    settings_doc["flat_source"] = space.settings["flat_source"]
    settings_doc["sleeves"] = space.settings["sleeves"]
    settings_doc["sleeves_first_kept"] = space.settings["sleeves_first"]   # what it kept:
    settings_doc["sleeves_first_out"] = space.settings["order_out"]   # all sleeves but these
    settings_doc["sleeves_first_support"] = operators.sleeves_first()
    settings_doc["occurrence_limits"] = space.settings["occurrence_limits"]
    settings_doc["min_gain_value"] = min_gain
    settings_doc["min_gain_rule"] = (
        "given" if s.min_gain != "auto" else "half the 5th percentile of the training "
        "demonstrations' step gains" if demonstrations is not None else "no demonstrations: 0")
    settings_doc["min_gain_steps"] = (
        "every step gains at least min_gain_value, or loses nothing and with the next step "
        "gains at least twice it (the utility is flat beyond the demonstrated range); no "
        "plan ends on such a step")
    if garment is not None and hasattr(garment, "to_dict"):
        settings_doc["garment"] = garment.to_dict()
    demo_doc = {}
    if demonstrations is not None:
        demo_doc = {"source": demonstrations[0].source,
                    "videos": [int(v) for v in demonstrations[1]]}
    return Plan(fluent_names=fl,
                initial={"label": initial_label, "fluents": dict(zip(fl, map(float, X[0]))),
                         "given": dict(zip(fl, map(float, x))), "utility": u0},
                goal=goal_doc, steps=steps, totals=_totals(U, steps, s.step_cost),
                settings=settings_doc,
                operators_allowed=list(allowed), search=result.summary(),
                validation=validation, pddl=pddl,
                models={"utility": utility.to_dict(), "operators": operators.to_dict()},
                sources=dict(sources or {}), demonstrations=demo_doc)


def pddl_unavailable(plan):
    """Why the plan's Problem cannot be written as PDDL that reads back exactly, or None."""
    if not plan.validation.get("goal"):
        return "the plan was not checked, so it has no problem"
    if plan.settings.get("applicability") == "cost":
        return ("the precondition-cost condition of --applicability cost has constants "
                "that PDDL's decimals cannot represent exactly")
    return None


def write_plan_pddl(plan, out_dir):
    """The plan as three PDDL files in ``out_dir``: ``domain.pddl`` and ``problem.pddl`` of
    the Problem it was checked in (``Plan.validation_problem``, written and read back by
    ``domain.write_pddl``) and ``plan.pddl``, its plan text. Before they are kept, the plan
    text is read back with UP's PDDLReader against the files as written and checked with
    its SequentialPlanValidator, as an external validator would. Returns the three paths."""
    from unified_planning.engines import SequentialPlanValidator
    from unified_planning.io import PDDLReader

    from ..artifacts import atomic_write_text
    from ..domain.pddl import write_pddl

    why = pddl_unavailable(plan)
    if why:
        raise DataError(f"no PDDL written: {why}")
    fp = plan.validation_problem()
    domain, problem = write_pddl(fp.problem, out_dir)
    text_path = atomic_write_text(Path(out_dir) / "plan.pddl", plan.pddl)
    reader = PDDLReader()
    back = reader.parse_problem(str(domain), str(problem))
    res = SequentialPlanValidator().validate(back, reader.parse_plan(back, str(text_path)))
    if res.status.name != "VALID":
        from ..errors import CheckFailed
        raise CheckFailed(f"{text_path}: the plan does not validate against {domain} and "
                          f"{problem} as written ({res.status.name})")
    return domain, problem, text_path

"""A unified-planning Problem from an OperatorModel: the numeric PDDL domain of folding.

    goal = goal_box(model, table.state("31:27"))              # a box around a target
    fp = build_problem(model, table.state("31:0"), goal)      # a FoldingProblem
    fp.problem                                                 # the UP Problem
    fp.operator_name("fold_half_h")                            # action -> operator

The problem has

- a type ``garment`` and one object of it (``shirt``);
- one real-valued fluent ``f(?g - garment)`` per fluent of the table;
- one action per operator, ``(?g - garment)``, whose preconditions are its precondition
  region (``lo <= f(?g) <= hi`` on each relevant fluent, widened by the model's epsilon) and
  whose effects increase or decrease each fluent by the operator's mean change;
- the initial state (a fluent vector, e.g. ``table.state("V:F")``) and a goal box
  (``lo <= f(shirt) <= hi`` on some fluents).

Numbers are exact: every constant is a ``fractions.Fraction`` with ``digits`` (default 4)
decimal places, so the PDDL text holds exactly the numbers of the Problem and reads back to
the same Problem. Region and goal bounds round outwards (the exact box contains the float
box), effects and initial values to the nearest. Four places keep every non-zero constant
at or above 1e-4 in size, which the PDDL writer prints as a plain decimal.
"""

import math
import re
from dataclasses import dataclass, field
from decimal import ROUND_CEILING, ROUND_FLOOR, ROUND_HALF_EVEN, Decimal
from fractions import Fraction

import numpy as np

from ..errors import DataError, ModelError

PDDL_RESERVED = {
    "define", "domain", "requirements", "types", "constants", "predicates", "problem",
    "either", "number", "action", "parameters", "precondition", "effect", "and", "forall",
    "or", "not", "imply", "exists", "increase", "decrease", "derived", "objects", "init",
    "goal", "when", "metric", "minimize", "maximize", "total-time", "time", "at", "over",
    "start", "end", "all", "duration", "condition", "object", "garment",
}
# Half-width of a goal box around a target state, in standard deviations of the training
# demonstrations' final states: about the band that holds 95% of them. The one default of
# the domain, the planner, the demo and the CLI.
GOAL_TOLERANCE = 2.0
ROUNDING = {"down": ROUND_FLOOR, "up": ROUND_CEILING, "nearest": ROUND_HALF_EVEN}


def quantize(x, digits=4, rounding="nearest"):
    """``x`` (a float, Fraction or Decimal) as a Decimal with ``digits`` decimal places,
    rounded down, up or to the nearest (``ROUNDING``)."""
    if isinstance(x, Fraction):
        x = Decimal(x.numerator) / Decimal(x.denominator)
    q = Decimal(repr(float(x))) if not isinstance(x, Decimal) else x
    if not q.is_finite():
        raise DataError(f"cannot put the non-finite number {x} in a planning problem")
    return q.quantize(Decimal(1).scaleb(-int(digits)), rounding=ROUNDING[rounding])


def exact(x, digits=4, rounding="nearest"):
    """``x`` as a Fraction with ``digits`` decimal places (rounding down, up or nearest)."""
    return Fraction(quantize(x, digits, rounding))


def pddl_name(text, taken=()):
    """A PDDL identifier from ``text``: lower case, [a-z0-9_], starting with a letter, not
    a PDDL keyword, not in ``taken``."""
    s = re.sub(r"[^a-z0-9_]+", "_", str(text).lower()).strip("_") or "x"
    if not s[0].isalpha():
        s = "f_" + s
    if s in PDDL_RESERVED:
        s = s + "_"
    base, i = s, 2
    while s in taken:
        s, i = f"{base}_{i}", i + 1
    return s


@dataclass
class GoalBox:
    """A box over some fluents: ``bounds[name] = (lo, hi)``; other fluents are free."""
    bounds: dict
    target: dict = None          # the state the box is around, when it is around one
    note: str = ""

    def __post_init__(self):
        for name, (lo, hi) in self.bounds.items():
            if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
                raise DataError(f"goal box: fluent {name!r} has bounds [{lo}, {hi}]")

    @property
    def fluents(self):
        return list(self.bounds)

    def contains(self, state, fluent_names):
        x = dict(zip(fluent_names, np.asarray(state, float).tolist()))
        return all(lo <= x[n] <= hi for n, (lo, hi) in self.bounds.items())

    def to_dict(self):
        return {"bounds": {n: [float(lo), float(hi)] for n, (lo, hi) in self.bounds.items()},
                "target": self.target, "note": self.note}


def goal_fluents(model, fluents="agreeing"):
    """Which fluents a goal constrains: "agreeing" (those the training demonstrations'
    final states agree on, ``model.demonstrations['goal_fluents']``), "all", or a list."""
    if fluents == "agreeing":
        names = list(model.demonstrations["goal_fluents"])
        if not names:
            raise ModelError("the demonstrations' final states agree on no fluent; name the "
                             "goal fluents (or use all)")
        return names
    if fluents == "all":
        return list(model.fluent_names)
    unknown = [n for n in fluents if n not in model.fluent_names]
    if unknown:
        raise DataError(f"goal: unknown fluent(s) {unknown} (known: "
                        f"{', '.join(model.fluent_names)})")
    if not fluents:
        raise DataError("goal: no fluents given")
    return list(fluents)


def goal_box(model, target, tolerance=GOAL_TOLERANCE, fluents="agreeing"):
    """The box target +- tolerance * spread on the goal fluents, where the spread of a
    fluent is its standard deviation over the training demonstrations' final states (how
    much people's finished folds differ; its std over all key frames if that is zero).

    Defaults: the fluents the final states agree on (``goal_fluents``), ``GOAL_TOLERANCE``
    standard deviations."""
    x = model.as_state(target)
    if not (np.isfinite(tolerance) and tolerance >= 0):
        raise DataError(f"goal tolerance must be a number >= 0, got {tolerance}")
    names = goal_fluents(model, fluents)
    demo = model.demonstrations
    spread = np.where(demo["final_std"] > 0, demo["final_std"], demo["state_std"])
    bounds = {}
    for n in names:
        j = model.fluent_names.index(n)
        bounds[n] = (float(x[j] - tolerance * spread[j]), float(x[j] + tolerance * spread[j]))
    return GoalBox(bounds, dict(zip(model.fluent_names, x.tolist())),
                   f"+-{tolerance:g} std of the demonstrations' final states")


@dataclass
class FoldingProblem:
    """A UP Problem built from an OperatorModel, with the names that map back to it."""
    problem: object                 # unified_planning.model.Problem
    model: object                   # the OperatorModel
    garment: object                 # the UP Object of type garment
    fluent_of: dict                 # table fluent name -> UP Fluent
    action_of: dict                 # operator name -> UP InstantaneousAction
    initial: dict                   # table fluent name -> Fraction
    goal: GoalBox
    digits: int
    epsilon: float
    effects: dict = field(default_factory=dict)   # operator name -> {fluent: Fraction}

    def operator_name(self, action_name):
        """The operator an action (by its PDDL/UP name) stands for."""
        for op, a in self.action_of.items():
            if a.name == action_name:
                return op
        raise ModelError(f"no action {action_name!r} in problem {self.problem.name!r}")

    def fluent_name(self, up_name):
        for n, f in self.fluent_of.items():
            if f.name == up_name:
                return n
        raise ModelError(f"no fluent {up_name!r} in problem {self.problem.name!r}")

    def simulate(self, operator_names):
        """The exact (Fraction) states after each step of a plan, initial state first."""
        state = dict(self.initial)
        out = [dict(state)]
        for op in operator_names:
            for n, d in self.effects[op].items():
                state[n] += d
            out.append(dict(state))
        return out


APPLICABILITY = ("region", "cost")


def state_bound_preconditions(effect, bounds, digits=4):
    """The state bounds {fluent: (lo, hi)} as preconditions of an action whose effect adds
    ``effect`` ({fluent: exact change}): an action may not push a fluent beyond a bound, so a
    lowering effect d < 0 needs ``f >= lo - d`` and a raising one ``f <= hi - d`` (bounds
    rounded inwards to ``digits`` places). Returns {fluent: (lowest, highest)} as exact
    Fractions, None for a side with no precondition. The planner's fluent space reads the
    same numbers (``FluentSpace.from_operators``)."""
    out = {}
    for n, (lo, hi) in bounds.items():
        d = Fraction(effect.get(n, 0))
        low = exact(lo, digits, "up") - d if d < 0 and math.isfinite(lo) else None
        high = exact(hi, digits, "down") - d if d > 0 and math.isfinite(hi) else None
        if low is not None or high is not None:
            out[n] = (low, high)
    return out


def check_problem_options(digits=4, applicability="region", max_cost=None):
    """ModelError unless the options are ones a Problem (and the planner's fluent space,
    which holds the same numbers) can be built with."""
    if not 1 <= int(digits) <= 4:
        raise ModelError("digits must be 1 to 4, so every constant prints as a plain decimal")
    if applicability not in APPLICABILITY:
        raise ModelError(f"applicability must be one of {APPLICABILITY}, got "
                         f"{applicability!r}")
    if applicability == "cost" and not (max_cost is not None and math.isfinite(max_cost)
                                        and max_cost >= 0):
        raise ModelError(f"max_cost must be a number >= 0, got {max_cost!r}")


def build_problem(model, initial, goal, name="cloth_folding", garment="shirt", digits=4,
                  epsilon=None, operators=None, state_bounds=None, applicability="region",
                  max_cost=None):
    """The UP Problem of reaching ``goal`` (a GoalBox) from ``initial`` (a fluent vector or
    {fluent: value}) with the operators of ``model``; see the module docstring.

    The planner checks its plans in a variant: ``operators`` (names) makes actions of those
    operators only, in that order; ``state_bounds`` {fluent: (lo, hi)} adds each bound an
    action could break as its precondition (``state_bound_preconditions``);
    ``applicability="cost"`` replaces each action's region by its precondition cost
    ``sum_W ((f - pg_u) / s)^2 <= max_cost^2``."""
    from unified_planning.shortcuts import Object, Problem, UserType

    x = model.as_state(initial)
    if not isinstance(goal, GoalBox):
        raise DataError("the goal must be a GoalBox (see goal_box)")
    unknown = [n for n in goal.bounds if n not in model.fluent_names]
    if unknown:
        raise DataError(f"goal: unknown fluent(s) {unknown}")
    check_problem_options(digits, applicability, max_cost)
    names = list(model.names) if operators is None else list(operators)
    for n in names:
        model.operator(n)                  # ModelError naming the unknown operator
    eps = model.epsilon if epsilon is None else float(epsilon)
    taken = set()
    problem_name = pddl_name(name, taken)
    gtype = UserType("garment")
    obj = Object(pddl_name(garment, taken | {"garment"}), gtype)
    taken |= {problem_name, obj.name, "garment"}
    problem = Problem(problem_name)
    problem.add_object(obj)
    fluents = _add_fluents(problem, model.fluent_names, gtype, taken)
    initial = {}
    for n, v in zip(model.fluent_names, x):
        initial[n] = exact(v, digits)
        problem.set_initial_value(fluents[n](obj), initial[n])
    actions, effects = {}, {}
    for op in model:     # every operator reserves its PDDL name, in model order
        action_name = pddl_name(op.name, taken)
        taken.add(action_name)
        if op.name in names:
            actions[op.name], effects[op.name] = _action(
                op, action_name, gtype, fluents, digits, eps, state_bounds or {},
                applicability, max_cost)
    for n in names:
        problem.add_action(actions[n])
    box = _add_goal(problem, goal, fluents, obj, digits)
    return FoldingProblem(problem, model, obj, fluents, {n: actions[n] for n in names},
                          initial, box, int(digits), eps, {n: effects[n] for n in names})


def _add_fluents(problem, fluent_names, gtype, taken):
    """One real fluent ``f(?g - garment)`` per table fluent: {table name: UP Fluent}."""
    from unified_planning.shortcuts import Fluent, RealType

    fluents = {}
    for n in fluent_names:
        f = Fluent(pddl_name(n, taken), RealType(), g=gtype)
        taken.add(f.name)
        fluents[n] = f
        problem.add_fluent(f)
    return fluents


def _action(op, action_name, gtype, fluents, digits, eps, state_bounds, applicability,
            max_cost):
    """The action of an operator and its exact effect {fluent: change}: the region (or the
    cost condition) and the state bounds as preconditions, the mean change as effects."""
    from unified_planning.shortcuts import GE, LE, InstantaneousAction, Minus, Plus, Times

    a = InstantaneousAction(action_name, g=gtype)
    g = a.parameter("g")
    names = list(fluents)
    if applicability == "region":
        lo, hi = op.region(eps)
        for j, n in enumerate(names):
            if op.relevant[j]:
                a.add_precondition(GE(fluents[n](g), exact(lo[j], digits, "down")))
                a.add_precondition(LE(fluents[n](g), exact(hi[j], digits, "up")))
    else:
        terms = []
        for j, n in enumerate(names):
            if op.relevant[j]:
                d = Minus(fluents[n](g), Fraction(float(op.example[j])))
                terms.append(Times(d, d, 1 / Fraction(float(op.scales.s[j])) ** 2))
        if terms:
            bound = Fraction(float(max_cost)) ** 2
            a.add_precondition(LE(Plus(*terms) if len(terms) > 1 else terms[0], bound))
    effect = {}
    for j, n in enumerate(names):
        d = exact(op.effect_mean[j], digits)
        if d != 0:
            effect[n] = d
    if not effect:
        raise ModelError(f"operator {op.name!r} changes no fluent at {digits} decimal "
                         "places; it cannot be an action")
    limits = state_bound_preconditions(effect, state_bounds, digits)
    for n in names:
        low, high = limits.get(n, (None, None))
        if low is not None:
            a.add_precondition(GE(fluents[n](g), low))
        if high is not None:
            a.add_precondition(LE(fluents[n](g), high))
    for n, d in effect.items():
        if d > 0:
            a.add_increase_effect(fluents[n](g), d)
        else:
            a.add_decrease_effect(fluents[n](g), -d)
    return a, effect


def _add_goal(problem, goal, fluents, obj, digits):
    """The goal box as goals, rounded outwards; the exact GoalBox."""
    from unified_planning.shortcuts import GE, LE, And

    exact_goal = {}
    for n, (lo, hi) in goal.bounds.items():
        lo_q, hi_q = exact(lo, digits, "down"), exact(hi, digits, "up")
        problem.add_goal(And(GE(fluents[n](obj), lo_q), LE(fluents[n](obj), hi_q)))
        exact_goal[n] = (lo_q, hi_q)
    if not exact_goal:
        raise DataError("the goal box constrains no fluent")
    return GoalBox(exact_goal, goal.target, goal.note)


def state_of_video(table, ref, model):
    """A fluent vector for ``V:F`` of ``table`` in the model's fluent order."""
    missing = [n for n in model.fluent_names if n not in table.fluent_names]
    if missing:
        raise DataError(f"table lacks the operator model's fluents {missing}", table.source)
    return table.select_fluents(model.fluent_names).state(ref)

"""A unified-planning Problem from an OperatorModel: the numeric PDDL domain of folding.

    goal = goal_box(model, table.state("31:27"))              # a box around a target
    fp = build_problem(model, table.state("31:0"), goal)      # a FoldingProblem
    fp.problem                                                 # the UP Problem
    fp.operator_name("fold_half_h")                            # action -> operator

The problem has

- a type ``garment`` and one object of it (``shirt``);
- one real-valued fluent ``f(?g - garment)`` per fluent of the table;
- static fluents ``flat_width(?g)``, ``flat_height(?g)``: the garment's flat extents (from
  its facts, or its initial state), for the operator model's relative fluents; and where
  the garment's body is known (its facts' ``body_width``, ``body_height``) and the model
  has a body ratio (``FluentScales.references``), ``body_ref_width(?g)``,
  ``body_ref_height(?g)``: its body reference, which every action but a sleeve fold's is
  in units of, and ``sleeve_extra_width(?g)``, ``sleeve_extra_height(?g)``: what each
  sleeve fold changes the extent by besides its learned change (added in its effect);
- one action per operator, ``(?g - garment)``, whose preconditions are its precondition
  region (``lo <= f(?g) <= hi`` on each relevant fluent, widened by the model's epsilon;
  ``lo * flat_f(?g) <= f(?g)`` for a relative fluent) and the bounds on the state it makes,
  and whose effects are affine: ``(increase f c)`` for a change that does not depend on the
  state, ``(assign f (+ (* k f) c))`` for one that does (``k`` = 1 + the learned slope; ``c``
  times ``flat_f(?g)`` for a relative fluent), and for a paired law (an experience-refined
  model's, ``operators.refine``) ``(assign f (+ (* k f) (* c_p p) c))``, which reads the
  fluent's partner ``p`` too (width with height, x with y symmetry), and for a law in
  every fluent (``operators refine``'s default) a term ``(* c_q q)`` for each other
  fluent ``q`` it reads;
- the initial state (a fluent vector, e.g. ``table.state("V:F")``) and a goal box
  (``lo <= f(shirt) <= hi`` on some fluents);
- what a fold uses up, which the fluents cannot see (``resources``):

  - a type ``sleeve``, one object per sleeve the garment has (``left_sleeve``,
    ``right_sleeve``; none for a towel or pants) and a predicate ``(sleeve_out ?s -
    sleeve)``, true at the start; each sleeve operator (group ``sleeve``) takes the sleeve
    it folds, ``(?g - garment ?s - sleeve)``, needs ``(sleeve_out ?s)`` and makes it false.
    So a plan never folds a sleeve that is not there, nor one already folded. Where the
    demonstrations fold every sleeve before any other fold (``OperatorModel.sleeves_first``:
    all 30 training videos do), every other action also needs ``(forall (?s - sleeve)
    (not (sleeve_out ?s)))``: the sleeves come first (``order=False`` lifts it; the planner
    does, as far as needed, when no plan keeps it, ``planner.plan``: with ``order_out=1``
    another fold may start once one of two sleeves is folded, ``(exists (?s - sleeve) (not
    (sleeve_out ?s)))``);
  - per operator a numeric fluent ``folds_<operator>(?g)`` (a whole number), 0 at the
    start, that each of its actions increases by one and may not take past the most times
    the operator occurs in one training demonstration (``OperatorModel.occurrence_limits``;
    ``occurrences=False`` lifts it): ``(<= (folds_fold_half_v ?g) 1)`` for a fold people
    make at most twice. A task that continues a folding starts each count at the uses
    already made (``occurrences={operator: uses}``).

Numbers are exact: every constant is a ``fractions.Fraction`` with ``digits`` (default 4)
decimal places, so the PDDL text holds exactly the numbers of the Problem and reads back to
the same Problem. Region and goal bounds round outwards (the exact box contains the float
box), effect coefficients and initial values to the nearest; ``ExactOperator`` holds an
operator's rounded numbers, read by the planner's fluent space too. Four places keep
every non-zero constant at or above 1e-4 in size, which the PDDL writer prints as a plain decimal.
"""

import math
import re
from dataclasses import dataclass, field, replace
from decimal import ROUND_CEILING, ROUND_FLOOR, ROUND_HALF_EVEN, Decimal
from fractions import Fraction

import numpy as np

from ..errors import DataError, ModelError
from ..operators.params import BODY_PREFIX, EXTRA_PREFIX

PDDL_RESERVED = {
    "define", "domain", "requirements", "types", "constants", "predicates", "problem",
    "either", "number", "action", "parameters", "precondition", "effect", "and", "forall",
    "or", "not", "imply", "exists", "increase", "decrease", "derived", "objects", "init",
    "goal", "when", "metric", "minimize", "maximize", "total-time", "time", "at", "over",
    "start", "end", "all", "duration", "condition", "object", "garment", "sleeve",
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


PART_SEPARATOR = "__"     # the action of a regime part: <operator>__lo, <operator>__hi


@dataclass(frozen=True)
class ExactRegime:
    """A regime split as the Problem holds it (``operators.model.Regime``): the ``hi`` part
    applies where ``f_a - threshold * ref >= 0``, ref = ``f_b`` (a ratio, ``over`` b) or the
    flat extent of a (``over`` None; 1 for a fluent that is not relative), the ``lo`` part
    elsewhere. ``factor``/``offset``: per part (lo, hi), as ExactOperator's."""
    fluent: int
    over: int            # or None
    threshold: Fraction
    names: tuple         # ("lo", "hi")
    factor: tuple        # (lo factors, hi factors)
    offset: tuple

    def above(self, x, flat=1):
        """Whether the exact state ``x`` (table units; ``flat`` the flat extent of the
        fluent, for ``over`` None) lies in the hi part."""
        ref = x[self.over] if self.over is not None else flat
        return x[self.fluent] - self.threshold * ref >= 0


@dataclass(frozen=True)
class ExactOperator:
    """An operator's numbers as the Problem holds them, in model coordinates (a relative
    fluent in units of the garment's flat extent): ``f' = factor * f + offset * flat`` per
    fluent, the region ``[lo * flat, hi * flat]`` on the relevant fluents (+-inf elsewhere).
    ``factor`` (1 + slope) and ``offset`` are rounded to ``digits`` places to the nearest,
    the region bounds outwards. The Problem and the planner's fluent space both read these
    (``exact_operator``), so they hold the same numbers."""
    name: str
    factor: tuple        # Fractions
    offset: tuple        # Fractions, model units
    region_lo: tuple     # Fractions or -inf, model units
    region_hi: tuple
    regime: ExactRegime = None   # with a split: factor/offset are the lo part's
    # the other fluents a law reads (a paired law's partner, a law in every fluent's):
    # f_j' also + c * f_k for each (j, k, c) (table units, c a Fraction; () where none, as
    # a split has)
    cross: tuple = ()

    @property
    def changes(self):
        """Per fluent: whether the action (any part of it) changes it."""
        laws = [(self.factor, self.offset)] if self.regime is None else list(
            zip(self.regime.factor, self.regime.offset))
        reads = {j for j, _, c in self.cross if c != 0}
        return tuple(any(k[j] != 1 or c[j] != 0 for k, c in laws) or j in reads
                     for j in range(len(self.factor)))

    def cross_of(self, j):
        """[(k, c)]: the other fluents fluent j's new value reads, and their coefficients."""
        return [(k, c) for i, k, c in self.cross if i == j]

    def parts(self):
        """[(action suffix or None, factor, offset)]: one per action of the operator."""
        if self.regime is None:
            return [(None, self.factor, self.offset)]
        return list(zip(self.regime.names, self.regime.factor, self.regime.offset))

    def law(self, x, flat):
        """(factor, offset) at the exact state ``x`` (``flat``: {fluent index: exact flat
        extent}): the part's whose condition holds there."""
        if self.regime is None:
            return self.factor, self.offset
        r = self.regime
        k = int(bool(r.above(x, flat.get(r.fluent, 1))))
        return r.factor[k], r.offset[k]


def exact_operator(op, epsilon, digits=4):
    """The ExactOperator of ``op`` with its region widened by ``epsilon``; ModelError when
    it changes no fluent at ``digits`` places."""
    lo, hi = op.region(epsilon)
    rlo, rhi = [], []

    def law(intercept, slope):
        return (tuple(exact(1.0 + b, digits) if b else Fraction(1) for b in slope),
                tuple(exact(a, digits) for a in intercept))
    factor, offset = law(op.effect_intercept, op.effect_slope)
    terms = op.cross_terms() if hasattr(op, "cross_terms") else []
    cross = tuple((j, k, v) for j, k, v in ((j, k, exact(c, digits)) for j, k, c in terms)
                  if v != 0)
    for j in range(len(op.fluent_names)):
        rlo.append(exact(lo[j], digits, "down") if op.region_mask[j] else -math.inf)
        rhi.append(exact(hi[j], digits, "up") if op.region_mask[j] else math.inf)
    regime = None
    r = getattr(op, "regime", None)
    if r is not None:
        names = list(op.fluent_names)
        laws = [law(p.intercept, p.slope) for p in r.parts]
        regime = ExactRegime(names.index(r.fluent), None if r.over is None
                             else names.index(r.over), exact(r.threshold, digits),
                             tuple(p.name for p in r.parts), tuple(k for k, _ in laws),
                             tuple(c for _, c in laws))
        factor, offset = laws[0]
    eo = ExactOperator(op.name, factor, offset, tuple(rlo), tuple(rhi), regime, cross)
    if not any(eo.changes):
        raise ModelError(f"operator {op.name!r} changes no fluent at {digits} decimal "
                         "places; it cannot be an action")
    return eo


def exact_bounds(fluent_names, bounds=None, support=None, digits=4):
    """{fluent: (lo, hi, lo_rel, hi_rel)}: the state bounds (table units, rounded inwards;
    +-inf for an open side) and the support bounds (model units, rounded inwards) as exact
    numbers, for the fluents that have either."""
    out = {}
    for n in fluent_names:
        a, b = (bounds or {}).get(n, (-math.inf, math.inf))
        c, d = (support or {}).get(n, (-math.inf, math.inf))
        if all(math.isinf(v) for v in (a, b, c, d)):
            continue
        out[n] = (_bound(a, digits, "up"), _bound(b, digits, "down"),
                  _bound(c, digits, "up"), _bound(d, digits, "down"))
    return out


def _bound(v, digits, rounding):
    return float(v) if math.isinf(v) else exact(v, digits, rounding)


def flat_extents(model, flat, initial, digits=4):
    """{relative fluent: exact flat extent, and where the garment's body is known
    ``body_ref_<fluent>``: exact body reference, ``sleeve_extra_<fluent>``: exact sleeve
    extra (``FluentScales.references``)}: from ``flat`` (a GarmentFacts or such a dict),
    else from ``initial`` (the task starts with the garment flat); and a phrase saying
    which."""
    rel = model.scales.relative_fluents
    if not rel:
        return {}, "no relative fluents"
    if flat is None:
        x = dict(zip(model.fluent_names, model.as_state(initial).tolist()))
        values, source = {n: x[n] for n in rel}, "the initial state (the garment taken as flat)"
    else:
        values = model.scales.references(flat)
        source = getattr(flat, "source", "") or "the given flat extents"
    out = {}
    for n in rel:
        for key, what in ((n, "flat"), (BODY_PREFIX + n, "body reference of its"),
                          (EXTRA_PREFIX + n, "sleeve extra of its")):
            v = values.get(key)
            if v is None and key != n:
                continue
            extra = key.startswith(EXTRA_PREFIX)          # a change: any sign
            if v is None or not (math.isfinite(v) and (extra or v > 0)):
                raise DataError(f"the garment's {what} {n} must be a "
                                f"{'number' if extra else 'length > 0'}, got {v!r}")
            out[key] = exact(v, digits)
            if out[key] <= 0 and not extra:
                raise DataError(f"the garment's {what} {n} {v!r} rounds to 0 at {digits} "
                                "places")
    return out, source


def reference_of(flats, operator_name):
    """{relative fluent: key of ``flats``} an operator's regions and effects are measured
    in: the flat extent for a sleeve fold, the body reference (where ``flats`` holds one)
    for any other (``FluentScales.references``)."""
    body = not uses_sleeve(operator_name)
    return {n: BODY_PREFIX + n if body and BODY_PREFIX + n in flats else n
            for n in flats if not n.startswith((BODY_PREFIX, EXTRA_PREFIX))}


def extra_of(flats, operator_name):
    """{relative fluent: key of ``flats``} of the sleeve extras a sleeve fold changes the
    fluent by besides its learned change (``FluentScales.references``); {} for any other
    fold."""
    if not uses_sleeve(operator_name):
        return {}
    return {k[len(EXTRA_PREFIX):]: k for k in flats if k.startswith(EXTRA_PREFIX)}


def static_name(key):
    """The static fluent of a key of ``flat_extents``: ``flat_<fluent>`` for a flat extent,
    the key itself for a body reference or a sleeve extra."""
    return key if key.startswith((BODY_PREFIX, EXTRA_PREFIX)) else f"flat_{key}"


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
    effects: dict = field(default_factory=dict)   # operator name -> ExactOperator
    flat: dict = field(default_factory=dict)      # relative fluent (body_ref_<fluent>,
    #                             sleeve_extra_<fluent>) -> exact flat extent (the others)
    flat_of: dict = field(default_factory=dict)   # the same keys -> UP Fluent (static)
    resources: list = field(default_factory=list)  # Resources (sleeves, occurrence counts)
    counted: dict = field(default_factory=dict)   # resource name -> UP Fluent (and objects)

    @property
    def sleeves(self):
        """The UP objects of the garment's sleeves (none without sleeve operators)."""
        return list(self.counted.get(SLEEVE_PREDICATE, (None, []))[1])

    def reference(self, operator_name):
        """{relative fluent: exact extent} the operator's numbers are in units of (its
        flat extent, or for a fold other than a sleeve fold its body reference)."""
        return {n: self.flat[k] for n, k in reference_of(self.flat, operator_name).items()}

    def extra(self, operator_name):
        """{relative fluent: exact sleeve extra} of a sleeve fold ({} otherwise)."""
        return {n: self.flat[k] for n, k in extra_of(self.flat, operator_name).items()}

    def action_key(self, operator_name, state):
        """The key in ``action_of`` of the action an operator takes at the exact ``state``
        ({fluent: Fraction}): the operator's name, or ``<name>__<part>`` for the part of a
        regime split whose condition holds there."""
        eo = self.effects.get(operator_name)
        if eo is None or eo.regime is None:
            return operator_name
        r = eo.regime
        names = list(self.fluent_of)
        x = [state[n] for n in names]
        ref = self.reference(operator_name)
        part = r.names[int(bool(r.above(x, ref.get(names[r.fluent], 1))))]
        return f"{operator_name}{PART_SEPARATOR}{part}"

    def action_instances(self, operator_names):
        """UP ActionInstances of a plan: each sleeve fold takes the first sleeve still out
        (the sleeves are alike: which one is folded first does not change the fluents);
        an operator split in regimes takes the action of the part its state lies in."""
        from unified_planning.plans import ActionInstance

        out, sleeves = [], list(self.sleeves)
        states = self.simulate(operator_names)
        for n, state in zip(operator_names, states):
            key = self.action_key(n, state)
            if key not in self.action_of:
                raise ModelError(f"no action of operator {n!r} in problem "
                                 f"{self.problem.name!r}")
            args = (self.garment,)
            if uses_sleeve(n) and len(self.action_of[key].parameters) == 2:
                if not sleeves:
                    raise ModelError(f"{n} folds a sleeve, and the garment has none left")
                args += (sleeves.pop(0),)
            out.append(ActionInstance(self.action_of[key], args))
        return out

    def operator_name(self, action_name):
        """The operator an action (by its PDDL/UP name) stands for (a regime part's
        action: its operator)."""
        for key, a in self.action_of.items():
            if a.name == action_name:
                return key.split(PART_SEPARATOR, 1)[0] if key not in self.effects else key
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
        names = list(self.fluent_of)
        for op in operator_names:
            ref, extra = self.reference(op), self.extra(op)
            eo = self.effects[op]
            factor, offset = eo.law(
                [state[n] for n in names], {j: ref[n] for j, n in enumerate(names) if n in ref})
            cross = {n: sum(c * state[names[k]] for k, c in eo.cross_of(j))
                     for j, n in enumerate(names)}
            state = {n: factor[j] * state[n] + offset[j] * ref.get(n, 1) + extra.get(n, 0)
                     + cross.get(n, 0) for j, n in enumerate(names)}
            out.append(dict(state))
        return out


APPLICABILITY = ("region", "cost")
SLEEVE_GROUP = "sleeve"                         # operators.groups: the folds that use a sleeve
SLEEVE_OBJECTS = ("left_sleeve", "right_sleeve")
SLEEVE_PREDICATE = "sleeve_out"
DEFAULT_SLEEVES = 2      # a garment known only by its extents: the demonstrations' t-shirts
COUNT_PREFIX = "folds_"  # an occurrence count's fluent: folds_<operator>


@dataclass(frozen=True)
class Resource:
    """Something a fold uses up, counted: the sleeves still out, or how often an operator
    was used. ``change`` {operator: +-1}; a state an operator makes keeps the count within
    [lo, hi]. The Problem states a sleeve count as sleeve objects and a predicate, an
    occurrence count as an integer fluent; the planner's fluent space as a counter column."""
    name: str
    initial: int
    change: dict
    lo: float = -math.inf
    hi: float = math.inf
    objects: tuple = ()           # the sleeve objects of a sleeve count
    waits: tuple = ()             # operators that may fold only once the count is at most
    waits_for: int = 0            # this (0: every sleeve folded, the demonstrations' order)

    @property
    def is_sleeves(self):
        return self.name == SLEEVE_PREDICATE


def counted_operator(counter):
    """The operator whose uses a counter counts (``folds_<operator>``), None for another
    counter (the sleeves still out)."""
    return counter[len(COUNT_PREFIX):] if counter.startswith(COUNT_PREFIX) else None


def uses_sleeve(operator_name):
    """Whether the operator folds a sleeve (its group is ``sleeve``)."""
    from ..operators.groups import in_group

    return in_group(operator_name, SLEEVE_GROUP)


def garment_sleeves(garment):
    """How many sleeves the garment has: its facts' (a GarmentFacts), else
    ``DEFAULT_SLEEVES``."""
    n = getattr(garment, "sleeves", None)
    return DEFAULT_SLEEVES if n is None else int(n)


def resources(model, operators, garment=None, occurrences=True, sleeves=None, order=True,
              order_out=0):
    """The Resources of a task with the operators ``operators`` (names) of ``model`` on
    ``garment`` (see the module docstring): the sleeves out (when an operator folds one;
    ``sleeves``, else the garment's; with ``order`` and where the demonstrations fold the
    sleeves first, the other operators wait for every sleeve but ``order_out``), then one
    occurrence count per operator (``occurrences``: True, False, or {operator: uses already
    made}, the counts' start)."""
    out = []
    sleeve_ops = [n for n in operators if uses_sleeve(n)]
    if sleeve_ops:
        n = garment_sleeves(garment) if sleeves is None else int(sleeves)
        if not 0 <= n <= len(SLEEVE_OBJECTS):
            raise DataError(f"a garment has 0 to {len(SLEEVE_OBJECTS)} sleeves, got {n}")
        if not (isinstance(order_out, int) and not isinstance(order_out, bool)
                and 0 <= order_out <= len(SLEEVE_OBJECTS)):
            raise ModelError(f"order_out must be 0 to {len(SLEEVE_OBJECTS)} sleeves, got "
                             f"{order_out!r}")
        waits = tuple(o for o in operators if not uses_sleeve(o)) if (
            order and order_out < n and model.sleeves_first()["holds"]) else ()
        out.append(Resource(SLEEVE_PREDICATE, n, {o: -1 for o in sleeve_ops}, lo=0,
                            objects=SLEEVE_OBJECTS[:n], waits=waits,
                            waits_for=int(order_out) if waits else 0))
    if occurrences:
        used = occurrences if isinstance(occurrences, dict) else {}
        limits = model.occurrence_limits()
        for o in operators:
            out.append(Resource(f"{COUNT_PREFIX}{o}", int(used.get(o, 0)), {o: 1},
                                hi=limits[o]))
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
                  max_cost=None, flat=None, support=None, occurrences=True, sleeves=None,
                  floor=None, order=True, order_out=0):
    """The UP Problem of reaching ``goal`` (a GoalBox) from ``initial`` (a fluent vector or
    {fluent: value}) with the operators of ``model``; see the module docstring.

    ``flat`` (a GarmentFacts or {fluent: value}; default: ``initial``, the garment lying
    flat) gives the garment's flat extents, static fluents ``flat_width``, ``flat_height``
    of the Problem that relative regions and effects are multiplied by, and (GarmentFacts)
    its sleeves (default ``DEFAULT_SLEEVES``; ``sleeves`` overrides). ``occurrences``: bound
    each operator's uses by the data; ``order``: the demonstrations' sleeves first, all but
    ``order_out`` of them (``resources``).

    The planner checks its plans in a variant: ``operators`` (names) makes actions of those
    operators only, in that order; ``state_bounds`` {fluent: (lo, hi)} (table units) and
    ``support`` {fluent: (lo, hi)} (model units) bound the state an action makes, on each
    fluent it changes, as its preconditions; ``applicability="cost"`` replaces each action's
    region by its precondition cost ``sum_W ((f / flat - pg_u) / s)^2 <= max_cost^2``;
    ``floor`` {fluent: lo} (table units, rounded up) is a precondition ``lo <= f(?g)`` of
    every action: no fold starts on cloth narrower than the planner's floor."""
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
    flats, _ = flat_extents(model, flat, x, digits)
    taken = set()
    problem_name = pddl_name(name, taken)
    gtype = UserType("garment")
    obj = Object(pddl_name(garment, taken | {"garment"}), gtype)
    taken |= {problem_name, obj.name, "garment"}
    problem = Problem(problem_name)
    problem.add_object(obj)
    res = resources(model, names, flat, occurrences, sleeves, order, order_out)
    fluents = _add_fluents(problem, model.fluent_names, gtype, taken)
    flat_of = _add_fluents(problem, [static_name(n) for n in flats], gtype, taken)
    flat_of = {n: flat_of[static_name(n)] for n in flats}
    initial = {}
    for n, v in zip(model.fluent_names, x):
        initial[n] = exact(v, digits)
        problem.set_initial_value(fluents[n](obj), initial[n])
    for n, v in flats.items():
        problem.set_initial_value(flat_of[n](obj), v)
    limits = exact_bounds(model.fluent_names, state_bounds, support, digits)
    counted = _add_resources(problem, res, obj, gtype, taken)
    actions, effects = {}, {}
    keys = {}
    for op in model:     # every operator reserves its PDDL name(s), in model order
        eo = exact_operator(op, eps, digits)
        keys[op.name] = []
        for part, factor, offset in eo.parts():
            key = op.name if part is None else f"{op.name}{PART_SEPARATOR}{part}"
            action_name = pddl_name(key, taken)
            taken.add(action_name)
            keys[op.name].append(key)
            if op.name not in names:
                continue
            effects[op.name] = eo
            sleeve = counted[SLEEVE_PREDICATE][2] if (
                SLEEVE_PREDICATE in counted and uses_sleeve(op.name)) else None
            refs = {n: flat_of[k] for n, k in reference_of(flats, op.name).items()}
            extras = {n: flat_of[k] for n, k in extra_of(flats, op.name).items()}
            actions[key] = _action(op, replace(eo, factor=factor, offset=offset, regime=None),
                                   action_name, gtype, fluents, refs, limits,
                                   applicability, max_cost, sleeve,
                                   None if part is None else (eo.regime, part), extras)
            _add_floor(actions[key], fluents, floor, digits)
            _use_resources(actions[key], op.name, res, counted)
    for n in names:
        for key in keys[n]:
            problem.add_action(actions[key])
    box = _add_goal(problem, goal, fluents, obj, digits)
    return FoldingProblem(problem, model, obj, fluents,
                          {key: actions[key] for n in names for key in keys[n]},
                          initial, box, int(digits), eps, {n: effects[n] for n in names},
                          dict(flats), flat_of, res, counted)


def _add_resources(problem, res, obj, gtype, taken):
    """The sleeve type, objects and predicate, and the occurrence-count fluents, with their
    initial values: {resource name: (UP fluent, [objects])}."""
    from unified_planning.shortcuts import BoolType, Fluent, Object, RealType, UserType

    taken.add("sleeve")

    out = {}
    for r in res:
        if r.is_sleeves:
            stype = UserType("sleeve")
            objs = []
            for o in r.objects:
                objs.append(Object(pddl_name(o, taken), stype))
                taken.add(objs[-1].name)
            p = Fluent(pddl_name(r.name, taken), BoolType(), s=stype)
            taken.add(p.name)
            problem.add_fluent(p, default_initial_value=False)
            for o in objs:
                problem.add_object(o)
                problem.set_initial_value(p(o), True)
            out[r.name] = (p, objs, stype)
        else:
            # a count is a whole number; PDDL's numeric fluents are all "number" (real), so
            # the fluent is real and stays integral (it starts at 0 and goes up by 1)
            f = Fluent(pddl_name(r.name, taken), RealType(), g=gtype)
            taken.add(f.name)
            problem.add_fluent(f)
            problem.set_initial_value(f(obj), Fraction(r.initial))
            out[r.name] = (f, [], None)
    return out


def _use_resources(action, name, res, counted):
    """Add to ``action`` (of operator ``name``) what it uses up: the sleeve it folds (a
    parameter ``?s - sleeve``, ``(sleeve_out ?s)`` before, not after) and its occurrence
    count (at most the limit after its increase); or, for an operator that waits for the
    sleeves, that none is out (or, ``waits_for`` 1 of 2, that one is folded)."""
    from unified_planning.shortcuts import LE, Exists, Forall, Not, Variable

    g = action.parameter("g")
    for r in res:
        f, objs, stype = counted[r.name]
        if name in r.waits:
            s = Variable("s", stype)
            if r.waits_for == 0:            # every sleeve folded
                action.add_precondition(Forall(Not(f(s)), s))
            elif r.waits_for == len(objs) - 1:      # one of them folded
                action.add_precondition(Exists(Not(f(s)), s))
            else:
                raise ModelError(f"no precondition says 'at most {r.waits_for} of "
                                 f"{len(objs)} sleeves out'")
        if name not in r.change:
            continue
        if r.is_sleeves:
            s = action.parameter("s")
            action.add_precondition(f(s))
            action.add_effect(f(s), False)
        else:
            if math.isfinite(r.hi):
                action.add_precondition(LE(f(g), Fraction(int(r.hi) - r.change[name])))
            action.add_increase_effect(f(g), Fraction(r.change[name]))


def _add_fluents(problem, fluent_names, gtype, taken):
    """One real fluent ``f(?g - garment)`` per name: {name: UP Fluent}."""
    from unified_planning.shortcuts import Fluent, RealType

    fluents = {}
    for n in fluent_names:
        f = Fluent(pddl_name(n, taken), RealType(), g=gtype)
        taken.add(f.name)
        fluents[n] = f
        problem.add_fluent(f)
    return fluents


def _scaled(c, n, g, flat_of):
    """The constant ``c`` of fluent ``n`` in table units: ``c * flat_n(?g)`` for a relative
    fluent, ``c`` otherwise."""
    from unified_planning.shortcuts import Times

    return Times(c, flat_of[n](g)) if n in flat_of else c


def _action(op, eo, action_name, gtype, fluents, flat_of, limits, applicability, max_cost,
            sleeve_type=None, part=None, extras=None):
    """The action of an operator (or of one part of its regime split, ``part`` = (the
    ExactRegime, the part's name)): the region (or the cost condition), the part's
    condition and the bounds on the state it makes as preconditions, its affine effect as
    increase/decrease (factor 1) or assign effects; ``extras`` {fluent: static fluent}: a
    sleeve fold's change of that fluent besides the learned one, ``(sleeve_extra_f ?g)``
    added to it."""
    from unified_planning.shortcuts import GE, LE, LT, Div, InstantaneousAction, Minus, Plus, Times

    a = (InstantaneousAction(action_name, g=gtype) if sleeve_type is None
         else InstantaneousAction(action_name, g=gtype, s=sleeve_type))
    g = a.parameter("g")
    names = list(fluents)
    if part is not None:
        r, name = part
        n = names[r.fluent]
        ref = (Times(r.threshold, fluents[names[r.over]](g)) if r.over is not None
               else _scaled(r.threshold, n, g, flat_of))
        test = GE if name == r.names[1] else LT
        a.add_precondition(test(Minus(fluents[n](g), ref), Fraction(0)))
    if applicability == "region":
        for j, n in enumerate(names):
            if op.region_mask[j]:
                a.add_precondition(GE(fluents[n](g), _scaled(eo.region_lo[j], n, g, flat_of)))
                a.add_precondition(LE(fluents[n](g), _scaled(eo.region_hi[j], n, g, flat_of)))
    else:
        terms = []
        for j, n in enumerate(names):
            if op.relevant[j]:
                f = Div(fluents[n](g), flat_of[n](g)) if n in flat_of else fluents[n](g)
                d = Minus(f, Fraction(float(op.example[j])))
                terms.append(Times(d, d, 1 / Fraction(float(op.scales.s[j])) ** 2))
        if terms:
            bound = Fraction(float(max_cost)) ** 2
            a.add_precondition(LE(Plus(*terms) if len(terms) > 1 else terms[0], bound))
    for j, n in enumerate(names):
        if not eo.changes[j] and (extras or {}).get(n) is None:
            continue
        k, c = eo.factor[j], eo.offset[j]
        f, off = fluents[n](g), _scaled(c, n, g, flat_of)
        extra = (extras or {}).get(n)
        value = Plus(f, off) if k == 1 else off if k == 0 else Plus(Times(k, f), off)
        if extra is not None:                # a sleeve fold's extra, added to its change
            value = Plus(value, extra(g))
        cross = eo.cross_of(j)
        for q, coef in cross:                # a paired law's partner, a law in every fluent
            value = Plus(value, Times(coef, fluents[names[q]](g)))
        lo, hi, lo_rel, hi_rel = limits.get(n, (-math.inf, math.inf, -math.inf, math.inf))
        for bound, rel, test in ((lo, False, GE), (hi, False, LE), (lo_rel, True, GE),
                                 (hi_rel, True, LE)):
            if not math.isinf(bound):
                a.add_precondition(test(value, _scaled(bound, n, g, flat_of) if rel else bound))
        if k != 1 or extra is not None or cross:
            a.add_effect(f, value)
        elif c > 0:
            a.add_increase_effect(f, off)
        else:
            a.add_decrease_effect(f, _scaled(-c, n, g, flat_of))
    return a


def _add_floor(action, fluents, floor, digits):
    """``lo <= f(?g)`` for each {fluent: lo} of ``floor`` (the planner's; rounded up)."""
    from unified_planning.shortcuts import GE

    g = action.parameter("g")
    for n, lo in (floor or {}).items():
        if n not in fluents:
            raise DataError(f"floor: unknown fluent {n!r}")
        action.add_precondition(GE(fluents[n](g), exact(float(lo), digits, "up")))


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

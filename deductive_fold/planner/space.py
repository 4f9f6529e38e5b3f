"""The fluent space the planners search: exact states, operators as boxes and effects.

A state is a vector of integers in units of 10^-digits (``scale``), exactly the numbers of
the unified-planning Problem the domain builds (``domain.build_problem`` rounds every
constant to ``digits`` decimal places): initial values to the nearest, effects to the
nearest, region bounds outwards. So an operator applies in the search exactly when its
action applies in the Problem, and a plan found here validates there without rounding
slips. Equal states reached by different orders of operators are equal integer vectors,
which is what the dynamic programming of the beam search merges on.

An operator applies where

- ``applicability="region"``: the state is in its precondition region (the box of its
  members' start values on the relevant fluents W, widened by epsilon), or
- ``applicability="cost"``: its precondition cost ``||W (pg - pg_u) / s||`` (the
  OperatorModel's) is at most ``max_cost``,

and, in both cases, its effect keeps the state within the state bounds (``bounds``):
"physical" (default) keeps every fluent measured in a length unit non-negative, "none"
sets no bound, or a dict {fluent: (lo, hi)}. A bound only stops an operator from pushing a
fluent beyond it (``lo - effect <= f`` when the effect lowers f), so it is a precondition
of the action too, and the Problem built for validation carries it.

Two constructors give the same space: ``from_operators`` (fast, from an OperatorModel,
used by the planners) and ``from_problem`` (from any unified-planning Problem of this form:
one object, real fluents, actions with one parameter whose preconditions are conjunctions
of numeric comparisons and whose effects add constants; used by the UP engines).
"""

import math
import re
from dataclasses import dataclass, field, replace
from fractions import Fraction

import numpy as np

from ..domain.problem import (  # noqa: F401 (APPLICABILITY is re-exported)
    APPLICABILITY,
    check_problem_options,
    exact,
    quantize,
    state_bound_preconditions,
)
from ..errors import DataError, ModelError
from ..fluents import fluent_spec
from .errors import UnsupportedProblem

NO_LO = -(2 ** 60)   # "unconstrained" in integer units, far from any reachable state
NO_HI = 2 ** 60
_LENGTH_UNIT = re.compile(r"^(m|cm|mm)(\^?2|²|\^?3|³)?$")


def physical_bounds(fluent_names, units=None):
    """{fluent: (0, inf)} for every fluent measured in a length, area or volume unit: a
    size cannot be negative. Units come from ``units`` or the fluent registry."""
    units = units or [fluent_spec(n).unit for n in fluent_names]
    return {n: (0.0, math.inf) for n, u in zip(fluent_names, units)
            if _LENGTH_UNIT.match(str(u or "").strip())}


def resolve_bounds(bounds, fluent_names, units=None):
    """The state bounds as {fluent: (lo, hi)} from "physical", "none"/None or a dict."""
    if bounds is None or bounds == "none":
        return {}
    if bounds == "physical":
        return physical_bounds(fluent_names, units)
    if isinstance(bounds, dict):
        out = {}
        for n, pair in bounds.items():
            if n not in fluent_names:
                raise DataError(f"state bounds: unknown fluent {n!r} (known: "
                                f"{', '.join(fluent_names)})")
            lo, hi = (float(pair[0]), float(pair[1]))
            if math.isnan(lo) or math.isnan(hi) or lo > hi:
                raise DataError(f"state bounds: fluent {n!r} has bounds [{lo}, {hi}]")
            out[n] = (lo, hi)
        return out
    raise DataError(f"state bounds must be 'physical', 'none' or a dict, got {bounds!r}")


def units(x, digits, rounding="nearest"):
    """``exact(x, digits, rounding) * 10**digits`` as an int, without the Fraction."""
    return int(quantize(x, digits, rounding).scaleb(int(digits)))


def _int(fraction, scale, what):
    v = Fraction(fraction) * scale
    if v.denominator != 1:
        raise UnsupportedProblem(f"{what} = {fraction} is not a multiple of 1/{scale}")
    return int(v)


@dataclass(kw_only=True)
class FluentSpace:
    fluent_names: list
    operator_names: list
    scale: int                      # states are integers in units of 1/scale
    initial: np.ndarray             # (m,) int64
    effects: np.ndarray             # (k, m) int64
    region_lo: np.ndarray           # (k, m) int64, NO_LO where unconstrained
    region_hi: np.ndarray
    limit_lo: np.ndarray            # (k, m) the state bounds as preconditions
    limit_hi: np.ndarray
    applicability: str = "region"
    max_cost: float = None
    cost_model: object = None       # the OperatorModel, for precondition costs
    conditions: list = None         # per operator: compiled non-box conditions (from_problem)
    goal_lo: np.ndarray = None      # (m,) int64 goal box, or None
    goal_hi: np.ndarray = None
    settings: dict = field(default_factory=dict)

    def __post_init__(self):
        self._lo = np.maximum(self.region_lo, self.limit_lo)
        self._hi = np.minimum(self.region_hi, self.limit_hi)

    # -- shape ------------------------------------------------------------------------
    @property
    def n_operators(self):
        return len(self.operator_names)

    @property
    def n_fluents(self):
        return len(self.fluent_names)

    @property
    def lo(self):
        """(k, m) lower bounds of the box preconditions (region and state bounds)."""
        return self._lo

    @property
    def hi(self):
        return self._hi

    def index(self, operator_name):
        try:
            return self.operator_names.index(operator_name)
        except ValueError:
            raise ModelError(f"no operator {operator_name!r} (known: "
                             f"{', '.join(self.operator_names)})") from None

    def to_float(self, X):
        return np.asarray(X, dtype=np.int64) / self.scale

    def to_int(self, x, rounding="nearest"):
        """A float state in the space's integer units, rounded as build_problem rounds."""
        x = np.asarray(x, float)
        if not np.all(np.isfinite(x)):
            raise DataError("a fluent value is NaN or infinite")
        d = self._digits()
        if 10 ** d != self.scale:
            return np.array([_int(Fraction(v).limit_denominator(self.scale), self.scale,
                                  "value") for v in np.atleast_1d(x)], dtype=np.int64)
        return np.array([units(v, d, rounding) for v in np.atleast_1d(x)], dtype=np.int64)

    def _digits(self):
        return int(round(math.log10(self.scale)))

    # -- applicability ----------------------------------------------------------------
    def _cost_ok(self, X):
        """(N, k) whether each operator's precondition cost is within max_cost."""
        x = self.to_float(X)
        ops = [self.cost_model.operator(n) for n in self.operator_names]
        return np.column_stack([op.precondition_cost(x) <= self.max_cost + 1e-12
                                for op in ops])

    def applicable(self, X):
        """(N, k) bool: operator j applies to state i (X: (N, m) int states)."""
        X = np.atleast_2d(np.asarray(X, dtype=np.int64))
        if self.applicability == "cost":
            ok = np.all((X[:, None, :] >= self.limit_lo[None]) &
                        (X[:, None, :] <= self.limit_hi[None]), axis=2)
            return ok & self._cost_ok(X)
        ok = np.all((X[:, None, :] >= self.lo[None]) & (X[:, None, :] <= self.hi[None]), axis=2)
        if self.conditions:
            x = self.to_float(X)
            for j, conds in enumerate(self.conditions):
                for c in conds:
                    ok[:, j] &= c(x)
        return ok

    def in_goal(self, X):
        X = np.atleast_2d(np.asarray(X, dtype=np.int64))
        if self.goal_lo is None:
            return np.ones(len(X), bool)
        return np.all((X >= self.goal_lo) & (X <= self.goal_hi), axis=1)

    def violations(self, x, operator_name):
        """Why an operator does not apply to state x (int): a list of dicts with the fluent,
        its value, the bound and its kind ("region", "state bound", "cost")."""
        j = self.index(operator_name)
        x = np.asarray(x, dtype=np.int64)
        out = []
        if self.applicability == "cost":
            op = self.cost_model.operator(operator_name)
            c = float(op.precondition_cost(self.to_float(x)))
            if c > self.max_cost + 1e-12:
                out.append({"kind": "cost", "cost": c, "max_cost": float(self.max_cost)})
        else:
            for i, n in enumerate(self.fluent_names):
                lo, hi = self.region_lo[j, i], self.region_hi[j, i]
                if x[i] < lo or x[i] > hi:
                    out.append({"kind": "region", "fluent": n, "value": x[i] / self.scale,
                                "lo": lo / self.scale if lo > NO_LO else None,
                                "hi": hi / self.scale if hi < NO_HI else None,
                                "side": "below" if x[i] < lo else "above"})
            if self.conditions and self.conditions[j]:
                xf = self.to_float(x[None])
                if not all(c(xf)[0] for c in self.conditions[j]):
                    out.append({"kind": "condition"})
        for i, n in enumerate(self.fluent_names):
            lo, hi = self.limit_lo[j, i], self.limit_hi[j, i]
            if x[i] < lo or x[i] > hi:
                after = (x[i] + self.effects[j, i]) / self.scale
                out.append({"kind": "state bound", "fluent": n, "value": x[i] / self.scale,
                            "after": after, "side": "below" if x[i] < lo else "above",
                            "bound": (lo + self.effects[j, i]) / self.scale if x[i] < lo
                            else (hi + self.effects[j, i]) / self.scale})
        return out

    # -- variants ---------------------------------------------------------------------
    def restrict(self, operator_names):
        """The same space with only these operators (in the given order)."""
        idx = [self.index(n) for n in operator_names]
        return replace(self, operator_names=[self.operator_names[i] for i in idx],
                       effects=self.effects[idx], region_lo=self.region_lo[idx],
                       region_hi=self.region_hi[idx], limit_lo=self.limit_lo[idx],
                       limit_hi=self.limit_hi[idx],
                       conditions=None if self.conditions is None
                       else [self.conditions[i] for i in idx])

    def with_initial(self, x_int):
        return replace(self, initial=np.asarray(x_int, dtype=np.int64).copy())

    def with_goal(self, bounds):
        """The space with a goal box {fluent: (lo, hi)} (floats, rounded outwards), or
        None for no goal."""
        if bounds is None:
            return replace(self, goal_lo=None, goal_hi=None)
        lo = np.full(self.n_fluents, NO_LO, dtype=np.int64)
        hi = np.full(self.n_fluents, NO_HI, dtype=np.int64)
        d = self._digits()
        for n, (a, b) in bounds.items():
            if n not in self.fluent_names:
                raise DataError(f"goal: unknown fluent {n!r}")
            i = self.fluent_names.index(n)
            lo[i] = units(a, d, "down") if 10 ** d == self.scale else \
                _int(exact(a, d, "down"), self.scale, "goal bound")
            hi[i] = units(b, d, "up") if 10 ** d == self.scale else \
                _int(exact(b, d, "up"), self.scale, "goal bound")
        return replace(self, goal_lo=lo, goal_hi=hi)

    def replay(self, operator_names, x0=None):
        """The int states along a sequence of operators (initial first) and, per step,
        whether it applied."""
        x = self.initial.copy() if x0 is None else np.asarray(x0, dtype=np.int64).copy()
        states, ok = [x.copy()], []
        for name in operator_names:
            j = self.index(name)
            ok.append(bool(self.applicable(x[None])[0, j]))
            x = x + self.effects[j]
            states.append(x.copy())
        return np.array(states), ok

    # -- constructors -----------------------------------------------------------------
    @classmethod
    def from_operators(cls, model, initial, applicability="region", epsilon=None,
                       max_cost=3.0, bounds="physical", digits=4, goal=None):
        """The space of an OperatorModel from ``initial`` (a fluent vector or dict), with the
        numbers ``domain.build_problem`` would put in the Problem."""
        check_problem_options(digits, applicability, max_cost)
        eps = model.epsilon if epsilon is None else float(epsilon)
        if not (math.isfinite(eps) and eps >= 0):
            raise ModelError(f"epsilon must be a number >= 0, got {epsilon!r}")
        names = list(model.fluent_names)
        scale = 10 ** int(digits)
        x = model.as_state(initial)
        q = lambda v, r="nearest": units(v, digits, r)  # noqa: E731
        x0 = np.array([q(v) for v in x], dtype=np.int64)
        k, m = len(model.operators), len(names)
        E = np.zeros((k, m), np.int64)
        RL = np.full((k, m), NO_LO, np.int64)
        RH = np.full((k, m), NO_HI, np.int64)
        for i, op in enumerate(model.operators):
            E[i] = [q(v) for v in op.effect_mean]
            if not E[i].any():
                raise ModelError(f"operator {op.name!r} changes no fluent at {digits} decimal "
                                 "places; it cannot be an action")
            lo, hi = op.region(eps)
            for j in np.flatnonzero(op.relevant):
                RL[i, j], RH[i, j] = q(lo[j], "down"), q(hi[j], "up")
        b = resolve_bounds(bounds, names, getattr(model, "units", None))
        LL, LH = _limits(E, b, names, digits, scale)
        space = cls(fluent_names=names, operator_names=list(model.names), scale=scale,
                    initial=x0, effects=E, region_lo=RL, region_hi=RH, limit_lo=LL,
                    limit_hi=LH, applicability=applicability,
                    max_cost=float(max_cost) if applicability == "cost" else None,
                    cost_model=model,
                    settings={"applicability": applicability, "epsilon": eps,
                              "max_cost": float(max_cost) if applicability == "cost" else None,
                              "bounds": bounds if isinstance(bounds, str) or bounds is None
                              else dict(b),
                              "state_bounds": dict(b),
                              "digits": int(digits)})
        return space.with_goal(goal) if goal is not None else space

    @classmethod
    def from_problem(cls, problem, fluent_names=None, cost_model=None):
        """The space of a unified-planning Problem (see the module docstring); raises
        UnsupportedProblem with the reason otherwise. ``fluent_names`` maps UP fluent names
        to the names the state vector uses (default: the UP names).

        The integer grid is the coarsest that holds every box bound, effect, goal and
        initial value exactly; other conditions (e.g. a precondition cost) are compiled to
        numpy and evaluated on float states."""
        obj, ups = _garment_and_fluents(problem)
        col = {f.name: i for i, f in enumerate(ups)}
        init = _initial_values(problem, ups)
        scale = _grid(problem, col, init)
        k, m = len(problem.actions), len(ups)
        E = np.zeros((k, m), np.int64)
        RL = np.full((k, m), NO_LO, np.int64)
        RH = np.full((k, m), NO_HI, np.int64)
        conditions = [[] for _ in range(k)]
        for i, a in enumerate(problem.actions):
            E[i] = _action_effects(a, col, scale)
            for atom in (x for c in a.preconditions for x in _conjuncts(c)):
                box = _box_atom(atom, col, scale)
                if box is None:
                    conditions[i].append(_compile(atom, col))
                else:
                    j, lo, hi = box
                    RL[i, j], RH[i, j] = max(RL[i, j], lo), min(RH[i, j], hi)
        goal_lo, goal_hi = _goal_box(problem, col, scale, m)
        mapping = dict(fluent_names or {})
        return cls(fluent_names=[mapping.get(f.name, f.name) for f in ups],
                   operator_names=[a.name for a in problem.actions], scale=scale,
                   initial=np.array([_int(init[f.name], scale, f"initial {f.name}")
                                     for f in ups], np.int64),
                   effects=E, region_lo=RL, region_hi=RH,
                   limit_lo=np.full((k, m), NO_LO, np.int64),
                   limit_hi=np.full((k, m), NO_HI, np.int64),
                   cost_model=cost_model, conditions=conditions if any(conditions) else None,
                   goal_lo=goal_lo, goal_hi=goal_hi,
                   settings={"applicability": "problem", "object": obj.name})


def _garment_and_fluents(problem):
    """The Problem's one object and its numeric fluents of one parameter."""
    objs = list(problem.all_objects)
    if len(objs) != 1:
        raise UnsupportedProblem(f"the problem has {len(objs)} objects; the fluent-space "
                                 "planners handle one garment")
    ups = list(problem.fluents)
    for f in ups:
        if not (f.type.is_real_type() or f.type.is_int_type()) or len(f.signature) != 1:
            raise UnsupportedProblem(f"fluent {f.name!r} is not a numeric fluent of the "
                                     "garment")
    return objs[0], ups


def _initial_values(problem, ups):
    """{UP fluent name: exact initial value}; every fluent needs one."""
    names = {f.name for f in ups}
    init = {fe.fluent().name: Fraction(v.constant_value())
            for fe, v in problem.initial_values.items() if fe.fluent().name in names}
    missing = [f.name for f in ups if f.name not in init]
    if missing:
        raise UnsupportedProblem(f"no initial value for {missing}")
    return init


def _grid(problem, col, init):
    """The integer units of the space: the smallest power of ten (else the least common
    denominator itself) that makes every box bound, effect, goal and initial value an
    integer."""
    consts = []
    for a in problem.actions:
        for c in a.preconditions:
            for atom in _conjuncts(c):
                if _box_atom(atom, col, 1, probe=True) is not None:
                    consts += _constants(atom)
        for e in a.effects:
            consts += _constants(e.value)
    for g in problem.goals:
        consts += _constants(g)
    consts += list(init.values())
    den = 1
    for c in consts:
        den = math.lcm(den, Fraction(c).denominator)
        if den > 10 ** 9:
            raise UnsupportedProblem("the problem's constants need a finer grid than "
                                     "1e-9; round them (build_problem's digits)")
    return next((10 ** p for p in range(10) if (10 ** p) % den == 0), den)


def _action_effects(action, col, scale):
    """The constant change (int units) an action adds to each fluent."""
    if len(action.parameters) != 1:
        raise UnsupportedProblem(f"action {action.name!r} has {len(action.parameters)} "
                                 "parameters; expected one garment")
    out = np.zeros(len(col), np.int64)
    for e in action.effects:
        if e.is_conditional() or not (e.is_increase() or e.is_decrease()):
            raise UnsupportedProblem(f"action {action.name!r}: effect {e} is not an "
                                     "unconditional increase/decrease")
        if not e.value.is_constant():
            raise UnsupportedProblem(f"action {action.name!r}: effect {e} does not add a "
                                     "constant")
        d = _int(e.value.constant_value(), scale, f"effect {e}")
        out[col[e.fluent.fluent().name]] += d if e.is_increase() else -d
    return out


def _goal_box(problem, col, scale, m):
    """(goal_lo, goal_hi) int vectors of the Problem's goals (bounds on single fluents), or
    (None, None) when it has no goals."""
    if not problem.goals:
        return None, None
    lo = np.full(m, NO_LO, np.int64)
    hi = np.full(m, NO_HI, np.int64)
    for g in problem.goals:
        for atom in _conjuncts(g):
            box = _box_atom(atom, col, scale)
            if box is None:
                raise UnsupportedProblem(f"goal {atom} is not a bound on one fluent")
            j, a, b = box
            lo[j], hi[j] = max(lo[j], a), min(hi[j], b)
    return lo, hi


def _limits(E, bounds, names, digits, scale):
    """State bounds as preconditions: an operator may not push a fluent beyond them (the
    domain's ``state_bound_preconditions``, in integer units)."""
    k, m = E.shape
    LL = np.full((k, m), NO_LO, np.int64)
    LH = np.full((k, m), NO_HI, np.int64)
    for i in range(k):
        effect = {n: Fraction(int(E[i, j]), scale) for j, n in enumerate(names) if E[i, j]}
        for n, (low, high) in state_bound_preconditions(effect, bounds, digits).items():
            j = names.index(n)
            if low is not None:
                LL[i, j] = _int(low, scale, "state bound")
            if high is not None:
                LH[i, j] = _int(high, scale, "state bound")
    return LL, LH


def _constants(e):
    out = []
    stack = [e]
    while stack:
        x = stack.pop()
        if x.is_int_constant() or x.is_real_constant():
            out.append(Fraction(x.constant_value()))
        stack.extend(x.args)
    return out


def _conjuncts(e):
    if e.is_and():
        return [x for a in e.args for x in _conjuncts(a)]
    return [e]


def _box_atom(atom, col, scale, probe=False):
    """(fluent index, lo, hi) of ``c <= f``, ``f <= c``, ``c < f``, ``f < c`` (ints), or None.
    With ``probe``, only whether the atom is of that form."""
    if not (atom.is_le() or atom.is_lt()):
        return None
    a, b = atom.args
    if probe:
        ok = ((a.is_constant() and b.is_fluent_exp() and b.fluent().name in col)
              or (b.is_constant() and a.is_fluent_exp() and a.fluent().name in col))
        return True if ok else None
    strict = 1 if atom.is_lt() else 0
    if a.is_constant() and b.is_fluent_exp() and b.fluent().name in col:
        v = Fraction(a.constant_value()) * scale
        lo = math.floor(v) + 1 if strict and v.denominator == 1 else math.ceil(v)
        return col[b.fluent().name], lo, NO_HI
    if b.is_constant() and a.is_fluent_exp() and a.fluent().name in col:
        v = Fraction(b.constant_value()) * scale
        hi = math.ceil(v) - 1 if strict and v.denominator == 1 else math.floor(v)
        return col[a.fluent().name], NO_LO, hi
    return None


def _compile(e, col):
    """A numpy function of float states (N, m) for a numeric/boolean UP expression."""
    if e.is_fluent_exp():
        j = col[e.fluent().name]
        return lambda x: x[:, j]
    if e.is_int_constant() or e.is_real_constant():
        v = float(e.constant_value())
        return lambda x: np.full(len(x), v)
    if e.is_bool_constant():
        v = bool(e.constant_value())
        return lambda x: np.full(len(x), v)
    args = [_compile(a, col) for a in e.args]
    ops = {"is_plus": lambda v: np.sum(v, axis=0), "is_times": lambda v: np.prod(v, axis=0),
           "is_minus": lambda v: v[0] - v[1], "is_div": lambda v: v[0] / v[1],
           "is_le": lambda v: v[0] <= v[1] + 1e-12, "is_lt": lambda v: v[0] < v[1],
           "is_equals": lambda v: np.abs(v[0] - v[1]) <= 1e-12,
           "is_and": lambda v: np.all(v, axis=0), "is_or": lambda v: np.any(v, axis=0),
           "is_not": lambda v: ~v[0]}
    for test, fn in ops.items():
        if getattr(e, test)():
            return lambda x, fn=fn: fn(np.array([a(x) for a in args]))
    raise UnsupportedProblem(f"cannot evaluate the condition {e}")

"""The fluent space the planners search: exact states, operators as boxes and affine effects.

A state is a vector of exact rationals (``fractions.Fraction``, numpy object arrays), the
numbers of the unified-planning Problem the domain builds (``domain.build_problem``): the
initial values rounded to ``digits`` decimal places, and then whatever the actions make of
them. An operator's effect on fluent j is affine, ``f_j' = factor_j * f_j + offset_j``
(``factor`` 1 for a change that does not depend on the state; a paired law adds
``c * f_p``, its partner fluent's value, and a law in every fluent ``c_k * f_k`` for each
other fluent it reads: ``cross``), with
``factor`` and the relative ``offset`` rounded to ``digits`` places and the offset of a
relative fluent (width, height) multiplied by the garment's flat extent (itself rounded
to ``digits`` places; for a fold other than a sleeve fold its body reference where the
garment's body is known,
``domain.problem.reference_of``; a sleeve fold's offset plus the garment's sleeve extra,
``domain.problem.extra_of``), as the PDDL states it. Region bounds are rounded
outwards in model coordinates and multiplied by the same extent. So an operator applies
in the search exactly when its action applies in the Problem, a plan found here
validates there, and UP's simulator reaches the same states to the last digit (a test
checks it). Equal states reached by different
orders of operators are equal vectors, which is what the dynamic programming of the beam
search merges on. The denominators grow with the depth of a plan (10^digits per step of a
state-dependent effect); a plan of ten steps keeps numbers of about 40 digits, which
Python's integers hold exactly.

An operator applies where

- ``applicability="region"``: the state is in its precondition region (the box of its
  members' start values on the relevant fluents W, widened by epsilon), or
- ``applicability="cost"``: its precondition cost ``||W (pg - pg_u) / s||`` (the
  OperatorModel's) is at most ``max_cost``,

and, in both cases, the state it makes stays within the state bounds on every fluent it
changes: ``bounds`` ("physical", default: every fluent measured in a length unit stays
non-negative; "none"; or a dict {fluent: (lo, hi)} in the table's units) and ``support``
({fluent: (lo, hi)} in model coordinates: the demonstrated states' range widened by a
margin, see ``planner.support``). Both are preconditions of the action too (``lo <=
factor * f + offset <= hi``), and the Problem built for validation carries them.

What a fold uses up (``domain.problem.resources``: the sleeves still out, how often each
operator was used) is counted in columns after the fluents (``counter_names``): an exact
state is the m fluents followed by the counters, a sleeve fold takes one from
``sleeve_out`` and may not take it below 0 (and, where the demonstrations fold the
sleeves first, every other operator's region bounds that count at 0), an operator's use
adds one to its ``folds_<operator>`` and may not take it past its limit. The Problem
states the same with sleeve objects, a predicate (and ``(forall (?s - sleeve) (not
(sleeve_out ?s)))``, or ``(exists ...)`` where the order waits for one of two sleeves only:
a bound 1) and integer fluents. ``to_float`` gives the fluents alone, the
states the utility reads; ``to_exact`` of a fluent vector appends the initial counters.

Two constructors give the same space: ``from_operators`` (fast, from an OperatorModel,
used by the planners) and ``from_problem`` (from any unified-planning Problem of this form:
one garment object, real fluents, actions with the garment as parameter whose
preconditions are conjunctions of linear comparisons and whose effects are affine in the
fluents (a paired law reads its partner, a law in every fluent all of them), static fluents
(changed by no action, e.g. the flat extents) read as their initial values; integer
fluents and the sleeve predicate as counters, a second parameter of type sleeve as the
sleeve folded; used by the UP engines).
"""

import math
from dataclasses import dataclass, field, replace
from fractions import Fraction

import numpy as np

from ..domain.problem import (  # noqa: F401 (APPLICABILITY is re-exported)
    APPLICABILITY,
    COUNT_PREFIX,
    SLEEVE_PREDICATE,
    check_problem_options,
    exact,
    exact_bounds,
    exact_operator,
    extra_of,
    flat_extents,
    quantize,
    reference_of,
    resources,
)
from ..errors import DataError, ModelError
from ..fluents import fluent_spec, is_length_unit
from ..operators.params import BODY_PREFIX, EXTRA_PREFIX
from .errors import UnsupportedProblem

# the static fluents a Problem holds (changed by no action): flat extents, body references
# and sleeve extras (``domain.problem.static_name``)
STATIC_PREFIXES = ("flat_", BODY_PREFIX, EXTRA_PREFIX)
NO_LO = -math.inf    # "unconstrained"
NO_HI = math.inf
ONE = Fraction(1)
ZERO = Fraction(0)


def physical_bounds(fluent_names, units=None):
    """{fluent: (0, inf)} for every fluent measured in a length, area or volume unit: a
    size cannot be negative. Units come from ``units`` or the fluent registry."""
    units = units or [fluent_spec(n).unit for n in fluent_names]
    return {n: (0.0, math.inf) for n, u in zip(fluent_names, units)
            if is_length_unit(u)}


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


def as_exact(x):
    """An object array of Fractions (exact) from ints, Fractions or an object array."""
    a = np.asarray(x, dtype=object)
    return np.vectorize(Fraction, otypes=[object])(a) if a.size else a


def exact_bound(v, digits, rounding):
    """A bound as an exact Fraction (rounded to ``digits`` places ``rounding``), or +-inf."""
    return v if math.isinf(v) else exact(v, digits, rounding)


def _obj(shape, value):
    a = np.empty(shape, dtype=object)
    a.fill(value)
    return a


@dataclass(kw_only=True)
class FluentSpace:
    fluent_names: list
    operator_names: list
    scale: int                      # 10^digits: the grid of initial values and bounds
    initial: np.ndarray             # (m,) exact state (object array of Fractions)
    factor: np.ndarray              # (k, m) f' = factor * f + offset (exact)
    offset: np.ndarray              # (k, m) in table units (a relative offset times flat)
    region_lo: np.ndarray           # (k, m) exact bound, or NO_LO where unconstrained
    region_hi: np.ndarray
    bound_lo: np.ndarray            # (k, m) bounds on the state an operator makes, on the
    bound_hi: np.ndarray            #        fluents it changes (NO_LO/NO_HI elsewhere)
    floor_lo: np.ndarray = None     # (m + c,) exact floor every fold starts at or above
    #                                 (NO_LO where none); also in region_lo
    applicability: str = "region"
    max_cost: float = None
    cost_model: object = None       # the OperatorModel, for precondition costs
    flat: dict = None               # {relative fluent: exact flat extent}
    conditions: list = None         # per operator: compiled non-box conditions (from_problem)
    goal_lo: np.ndarray = None      # (m + c,) exact goal box, or None
    goal_hi: np.ndarray = None
    settings: dict = field(default_factory=dict)
    counter_names: list = field(default_factory=list)   # c counters after the m fluents
    garment_object: str = "shirt"   # the Problem's objects, for a plan's action instances
    sleeve_objects: list = field(default_factory=list)
    sleeve_operators: list = field(default_factory=list)  # operators taking a sleeve
    # regime splits (from_operators): per operator None or (a, b, t) -- the hi part's law
    # (factor_hi, offset_hi) applies where f_a - t * f_b >= 0 (b None: f_a - t >= 0, t
    # already times the flat extent), factor/offset elsewhere
    regimes: list = None
    factor_hi: np.ndarray = None
    offset_hi: np.ndarray = None
    # laws that read other fluents (a paired law's partner, a law in every fluent): per
    # operator a tuple of (i, k, c), f_i' also + c * f_k (exact; None: no operator's does)
    cross: list = None

    # -- shape ------------------------------------------------------------------------
    @property
    def n_operators(self):
        return len(self.operator_names)

    @property
    def n_fluents(self):
        return len(self.fluent_names)

    @property
    def width(self):
        """Columns of a state: the fluents and the counters."""
        return len(self.fluent_names) + len(self.counter_names)

    def counters(self, x):
        """{counter: int} of an exact state."""
        m = self.n_fluents
        return {n: int(v) for n, v in zip(self.counter_names, np.asarray(x)[m:])}

    def arguments(self, operator_names):
        """The objects of each step's action: the garment, and for a sleeve fold the first
        sleeve still out (they are alike)."""
        out, left = [], list(self.sleeve_objects)
        for n in operator_names:
            args = (self.garment_object,)
            if n in self.sleeve_operators:
                if not left:
                    raise ModelError(f"{n} folds a sleeve, and the garment has none left")
                args += (left.pop(0),)
            out.append(args)
        return out

    @property
    def lo(self):
        """(k, m) lower bounds of the region preconditions."""
        return self.region_lo

    @property
    def hi(self):
        return self.region_hi

    @property
    def changes(self):
        """(k, m) bool: operator j changes fluent i (in any part of a regime split)."""
        out = (self.factor != 1) | (self.offset != 0)
        if self.cross is not None:
            out = out.copy()
            for j, terms in enumerate(self.cross):
                for i, _, c in terms:
                    out[j, i] |= c != 0
        if self.regimes is not None:
            out = out | (self.factor_hi != 1) | (self.offset_hi != 0)
        return out

    def above(self, X, j_idx):
        """(N,) bool: whether state X[i] lies in the hi part of operator j_idx[i]'s regime
        split (False for an operator without one)."""
        X = np.asarray(X, dtype=object)
        j_idx = np.asarray(j_idx)
        out = np.zeros(len(X), bool)
        if self.regimes is None:
            return out
        for j in np.unique(j_idx):
            r = self.regimes[j]
            if r is None:
                continue
            a, b, t = r
            rows = np.flatnonzero(j_idx == j)
            diff = X[rows, a] - (t * X[rows, b] if b is not None else t)
            out[rows] = (diff >= 0).astype(bool)
        return out

    def index(self, operator_name):
        try:
            return self.operator_names.index(operator_name)
        except ValueError:
            raise ModelError(f"no operator {operator_name!r} (known: "
                             f"{', '.join(self.operator_names)})") from None

    def to_float(self, X):
        """The fluents of exact state(s) as floats (the counters left out)."""
        return np.asarray(X, dtype=object)[..., :self.n_fluents].astype(float)

    def to_exact(self, x, rounding="nearest", counters=None):
        """A float fluent vector on the space's grid (``digits`` places), as build_problem
        rounds an initial state; a vector of the m fluents is followed by ``counters`` (an
        exact state's, or a list; default: the initial ones). Any other length is rounded
        value by value."""
        x = np.asarray(x, float)
        if not np.all(np.isfinite(x)):
            raise DataError("a fluent value is NaN or infinite")
        x = np.atleast_1d(x)
        d = self._digits()
        out = [exact(v, d, rounding) if 10 ** d == self.scale
               else Fraction(v).limit_denominator(self.scale) for v in x]
        tail = [] if len(x) != self.n_fluents else (
            self.initial[self.n_fluents:] if counters is None else
            np.asarray(counters, dtype=object)[-len(self.counter_names):]
            if self.counter_names else [])
        return np.array(out + [Fraction(v) for v in tail], dtype=object)

    def _digits(self):
        return int(round(math.log10(self.scale)))

    @staticmethod
    def key(x):
        """A hashable key of an exact state (dynamic programming merges on it)."""
        return tuple(x)

    # -- effects ----------------------------------------------------------------------
    def step(self, x, operator):
        """The exact state operator ``operator`` (index or name) makes from state x."""
        j = operator if isinstance(operator, (int, np.integer)) else self.index(operator)
        x = np.asarray(x, dtype=object)
        if self.regimes is not None and self.above(x[None], [j])[0]:
            return x * self.factor_hi[j] + self.offset_hi[j]
        y = x * self.factor[j] + self.offset[j]
        if self.cross is not None:
            for i, k, c in self.cross[j]:
                y[i] = y[i] + c * x[k]
        return y

    def children(self, X, b_idx, j_idx):
        """The states operators ``j_idx`` make from states ``X[b_idx]``."""
        P = X[b_idx]
        Y = P * self.factor[j_idx] + self.offset[j_idx]
        if self.cross is not None:
            j_idx = np.asarray(j_idx)
            for j in np.unique(j_idx):
                if self.cross[j]:
                    rows = np.flatnonzero(j_idx == j)
                    for i, k, c in self.cross[j]:
                        Y[rows, i] = Y[rows, i] + c * P[rows, k]
        if self.regimes is not None:
            hi = self.above(P, j_idx)
            if hi.any():
                j = np.asarray(j_idx)[hi]
                Y[hi] = P[hi] * self.factor_hi[j] + self.offset_hi[j]
        return Y

    # -- applicability ----------------------------------------------------------------
    def _cost_ok(self, X):
        """(N, k) whether each operator's precondition cost is within max_cost."""
        x = self.to_float(X)
        flat = {n: float(v) for n, v in (self.flat or {}).items()}
        ops = [self.cost_model.operator(n) for n in self.operator_names]
        return np.column_stack([op.precondition_cost(x, flat or None) <= self.max_cost + 1e-12
                                for op in ops])

    def _bounds_ok(self, X):
        """(N, k) whether the state each operator makes stays within its bounds."""
        Y = X[:, None, :] * self.factor[None] + self.offset[None]
        if self.cross is not None:
            for j, terms in enumerate(self.cross):
                for i, k, c in terms:
                    Y[:, j, i] = Y[:, j, i] + c * X[:, k]
        if self.regimes is not None:
            for j, r in enumerate(self.regimes):
                if r is None:
                    continue
                hi = self.above(X, np.full(len(X), j))
                if hi.any():
                    Y[hi, j] = X[hi] * self.factor_hi[j] + self.offset_hi[j]
        return np.all((Y >= self.bound_lo[None]) & (Y <= self.bound_hi[None]),
                      axis=2).astype(bool)

    def applicable(self, X):
        """(N, k) bool: operator j applies to state i (X: (N, m) exact states)."""
        X = np.atleast_2d(np.asarray(X, dtype=object))
        ok = self._bounds_ok(X)
        if self.applicability == "cost":
            ok &= self._cost_ok(X)
            if self.floor_lo is not None:       # the region (which holds it) is not read
                ok &= np.all(X >= self.floor_lo[None], axis=1)[:, None]
            m = self.n_fluents                  # but its bounds on the counters are (the
            C = X[:, None, m:]                  # sleeves first)
            ok &= np.all((C >= self.lo[None, :, m:]) & (C <= self.hi[None, :, m:]),
                         axis=2).astype(bool)
            return ok
        ok &= np.all((X[:, None, :] >= self.lo[None]) & (X[:, None, :] <= self.hi[None]),
                     axis=2).astype(bool)
        if self.conditions:
            x = self.to_float(X)
            for j, conds in enumerate(self.conditions):
                for c in conds:
                    ok[:, j] &= c(x)
        return ok

    def in_goal(self, X):
        X = np.atleast_2d(np.asarray(X, dtype=object))
        if self.goal_lo is None:
            return np.ones(len(X), bool)
        return np.all((X >= self.goal_lo) & (X <= self.goal_hi), axis=1).astype(bool)

    def violations(self, x, operator_name):
        """Why an operator does not apply to state x (exact): a list of dicts with the
        fluent, its value, the bound and its kind ("region", "state bound", "cost")."""
        j = self.index(operator_name)
        x = np.asarray(x, dtype=object)
        out = []
        if self.applicability == "cost":
            op = self.cost_model.operator(operator_name)
            flat = {n: float(v) for n, v in (self.flat or {}).items()}
            c = float(op.precondition_cost(self.to_float(x), flat or None))
            if c > self.max_cost + 1e-12:
                out.append({"kind": "cost", "cost": c, "max_cost": float(self.max_cost)})
            for i, n in enumerate(self.fluent_names):
                lo = NO_LO if self.floor_lo is None else self.floor_lo[i]
                if x[i] < lo:
                    out.append({"kind": "region", "fluent": n, "value": float(x[i]),
                                "lo": float(lo), "hi": None, "side": "below"})
        else:
            for i, n in enumerate(self.fluent_names):
                lo, hi = self.region_lo[j, i], self.region_hi[j, i]
                if x[i] < lo or x[i] > hi:
                    out.append({"kind": "region", "fluent": n, "value": float(x[i]),
                                "lo": float(lo) if lo > NO_LO else None,
                                "hi": float(hi) if hi < NO_HI else None,
                                "side": "below" if x[i] < lo else "above"})
            if self.conditions and self.conditions[j]:
                xf = self.to_float(x[None])
                if not all(c(xf)[0] for c in self.conditions[j]):
                    out.append({"kind": "condition"})
        y = self.step(x, j)
        m = self.n_fluents
        for i, n in enumerate(self.counter_names, m):
            if n == SLEEVE_PREDICATE and x[i] > self.region_hi[j, i]:   # waits for sleeves
                out.append({"kind": "order", "counter": n, "value": int(x[i])})
            elif not (self.region_lo[j, i] <= x[i]
                      and self.bound_lo[j, i] <= y[i] <= self.bound_hi[j, i]):
                out.append({"kind": "used up", "counter": n, "value": int(x[i])})
        for i, n in enumerate(self.fluent_names):
            lo, hi = self.bound_lo[j, i], self.bound_hi[j, i]
            if y[i] < lo or y[i] > hi:
                out.append({"kind": "state bound", "fluent": n, "value": float(x[i]),
                            "after": float(y[i]), "side": "below" if y[i] < lo else "above",
                            "bound": float(lo) if y[i] < lo else float(hi)})
        return out

    # -- variants ---------------------------------------------------------------------
    def restrict(self, operator_names):
        """The same space with only these operators (in the given order)."""
        idx = [self.index(n) for n in operator_names]
        return replace(self, operator_names=[self.operator_names[i] for i in idx],
                       factor=self.factor[idx], offset=self.offset[idx],
                       cross=None if self.cross is None else [self.cross[i] for i in idx],
                       regimes=None if self.regimes is None
                       else [self.regimes[i] for i in idx],
                       factor_hi=None if self.factor_hi is None else self.factor_hi[idx],
                       offset_hi=None if self.offset_hi is None else self.offset_hi[idx],
                       region_lo=self.region_lo[idx], region_hi=self.region_hi[idx],
                       bound_lo=self.bound_lo[idx], bound_hi=self.bound_hi[idx],
                       conditions=None if self.conditions is None
                       else [self.conditions[i] for i in idx])

    def with_initial(self, x):
        """The space from another exact initial state (fluents alone: the counters of the
        current initial state follow)."""
        x = as_exact(x)
        if len(x) == self.n_fluents and self.counter_names:
            x = np.concatenate([x, self.initial[self.n_fluents:]])
        return replace(self, initial=x.copy())

    def with_goal(self, bounds):
        """The space with a goal box {fluent: (lo, hi)} (floats, rounded outwards), or
        None for no goal."""
        if bounds is None:
            return replace(self, goal_lo=None, goal_hi=None)
        lo, hi = _obj(self.width, NO_LO), _obj(self.width, NO_HI)
        d = self._digits()
        for n, (a, b) in bounds.items():
            if n not in self.fluent_names:
                raise DataError(f"goal: unknown fluent {n!r}")
            i = self.fluent_names.index(n)
            lo[i], hi[i] = exact(a, d, "down"), exact(b, d, "up")
        return replace(self, goal_lo=lo, goal_hi=hi)

    def replay(self, operator_names, x0=None):
        """The exact states along a sequence of operators (initial first) and, per step,
        whether it applied."""
        x = (self.initial if x0 is None else self.with_initial(x0).initial).copy()
        states, ok = [x.copy()], []
        for name in operator_names:
            j = self.index(name)
            ok.append(bool(self.applicable(x[None])[0, j]))
            x = self.step(x, j)
            states.append(x.copy())
        return np.array(states, dtype=object), ok

    # -- constructors -----------------------------------------------------------------
    @classmethod
    def from_operators(cls, model, initial, applicability="region", epsilon=None,
                       max_cost=3.0, bounds="physical", digits=4, goal=None, flat=None,
                       support=None, occurrences=True, sleeves=None, floor=None, order=True,
                       order_out=0):
        """The space of an OperatorModel from ``initial`` (a fluent vector or dict), with the
        numbers ``domain.build_problem`` would put in the Problem: ``floor`` {fluent: lo}
        (table units) the least value of each of those fluents a fold may start at (every
        operator's precondition, beside its region; ``planner.support``), ``flat`` the garment's
        facts (a GarmentFacts, or {fluent: value} of its flat extents; default: the initial
        state, two sleeves), ``support`` {fluent: (lo, hi)} model-unit bounds on the states
        operators make, ``occurrences`` the data's limits on each operator's uses, ``sleeves``
        how many sleeves it has (default: ``flat``'s, else two), ``order`` the
        demonstrations' sleeves first, all but ``order_out`` (``domain.problem.resources``)."""
        check_problem_options(digits, applicability, max_cost)
        eps = model.epsilon if epsilon is None else float(epsilon)
        if not (math.isfinite(eps) and eps >= 0):
            raise ModelError(f"epsilon must be a number >= 0, got {epsilon!r}")
        names = list(model.fluent_names)
        x = model.as_state(initial)
        flats, flat_source = flat_extents(model, flat, x, digits)
        x0 = np.array([exact(v, digits) for v in x], dtype=object)
        res = resources(model, list(model.names), flat, occurrences, sleeves, order, order_out)
        k, m = len(model.operators), len(names)
        w = m + len(res)
        K, C = _obj((k, w), ONE), _obj((k, w), ZERO)
        RL, RH = _obj((k, w), NO_LO), _obj((k, w), NO_HI)
        BL, BH = _obj((k, w), NO_LO), _obj((k, w), NO_HI)
        b = resolve_bounds(bounds, names, getattr(model, "units", None))
        limits = exact_bounds(names, b, support, digits)
        KH, CH = _obj((k, w), ONE), _obj((k, w), ZERO)
        cross = [()] * k
        regimes = [None] * k
        for i, op in enumerate(model.operators):
            eo = exact_operator(op, eps, digits)
            ref = {n: flats[key] for n, key in reference_of(flats, op.name).items()}
            fl = np.array([ref.get(n, ONE) for n in names], dtype=object)
            extra = {n: flats[key] for n, key in extra_of(flats, op.name).items()}
            ex = np.array([extra.get(n, ZERO) for n in names], dtype=object)
            if eo.regime is not None:
                r = eo.regime
                regimes[i] = (r.fluent, r.over, r.threshold if r.over is not None
                              else r.threshold * fl[r.fluent])
                for j in range(m):
                    KH[i, j], CH[i, j] = r.factor[1][j], r.offset[1][j] * fl[j] + ex[j]
            cross[i] = tuple(eo.cross)
            for j, n in enumerate(names):
                K[i, j], C[i, j] = eo.factor[j], eo.offset[j] * fl[j] + ex[j]
                if eo.regime is None:
                    KH[i, j], CH[i, j] = K[i, j], C[i, j]
                if op.region_mask[j]:
                    RL[i, j], RH[i, j] = eo.region_lo[j] * fl[j], eo.region_hi[j] * fl[j]
                if (eo.changes[j] or n in extra) and n in limits:
                    lo, hi, lo_rel, hi_rel = limits[n]
                    BL[i, j] = max(lo, lo_rel * fl[j] if math.isfinite(lo_rel) else lo_rel)
                    BH[i, j] = min(hi, hi_rel * fl[j] if math.isfinite(hi_rel) else hi_rel)
            for j, r in enumerate(res, m):
                if op.name in r.waits:
                    RH[i, j] = Fraction(r.waits_for)
                if op.name in r.change:
                    C[i, j] = CH[i, j] = Fraction(r.change[op.name])
                    BL[i, j] = r.lo if math.isinf(r.lo) else Fraction(r.lo)
                    BH[i, j] = r.hi if math.isinf(r.hi) else Fraction(r.hi)
        x0 = np.concatenate([x0, np.array([Fraction(r.initial) for r in res], dtype=object)])
        floor_lo = None
        if floor:
            floor_lo = _obj(w, NO_LO)
            for n, v in floor.items():
                if n not in names:
                    raise DataError(f"floor: unknown fluent {n!r}")
                j = names.index(n)
                floor_lo[j] = exact(float(v), digits, "up")      # as build_problem rounds it
                for i in range(k):
                    RL[i, j] = max(RL[i, j], floor_lo[j])
        sleeves = next((r for r in res if r.is_sleeves), None)
        space = cls(fluent_names=names, operator_names=list(model.names), scale=10 ** digits,
                    initial=x0, factor=K, offset=C, region_lo=RL, region_hi=RH, bound_lo=BL,
                    cross=cross if any(cross) else None,
                    bound_hi=BH, applicability=applicability, floor_lo=floor_lo,
                    max_cost=float(max_cost) if applicability == "cost" else None,
                    cost_model=model, flat=flats,
                    settings={"applicability": applicability, "epsilon": eps,
                              "max_cost": float(max_cost) if applicability == "cost" else None,
                              "bounds": bounds if isinstance(bounds, str) or bounds is None
                              else dict(b),
                              "state_bounds": dict(b),
                              "support": dict(support or {}),
                              "floor": {n: float(v) for n, v in (floor or {}).items()},
                              "flat": {n: float(v) for n, v in flats.items()},
                              "flat_source": flat_source,
                              "digits": int(digits), "occurrences": dict(occurrences)
                              if isinstance(occurrences, dict) else bool(occurrences),
                              "sleeves": None if sleeves is None else sleeves.initial,
                              "order": bool(order),
                              "order_out": int(order_out),
                              "sleeves_first": bool(sleeves is not None and sleeves.waits),
                              "occurrence_limits": {r.name[len("folds_"):]: int(r.hi)
                                                    for r in res if not r.is_sleeves}},
                    counter_names=[r.name for r in res],
                    sleeve_objects=[] if sleeves is None else list(sleeves.objects),
                    sleeve_operators=[] if sleeves is None else list(sleeves.change),
                    **({} if not any(r is not None for r in regimes) else
                       dict(regimes=regimes, factor_hi=KH, offset_hi=CH)))
        return space.with_goal(goal) if goal is not None else space

    @classmethod
    def from_problem(cls, problem, fluent_names=None, cost_model=None):
        """The space of a unified-planning Problem (see the module docstring); raises
        UnsupportedProblem with the reason otherwise. ``fluent_names`` maps UP fluent names
        to the names the state vector uses (default: the UP names).

        Static fluents (changed by no action, e.g. the garment's flat extents) are read as
        their initial values and are not part of the state. Linear comparisons of one
        fluent become box bounds; other conditions (e.g. a precondition cost) are compiled
        to numpy and evaluated on float states."""
        obj, ups, pred, sleeves = _garment_and_fluents(problem)
        init = _initial_values(problem, ups)
        changed = {e.fluent.fluent().name for a in problem.actions for e in a.effects}
        static = {f.name: init[f.name] for f in ups if f.name not in changed
                  and f.name.startswith(STATIC_PREFIXES)}
        ups = [f for f in ups if f.name not in static]
        counts = [f for f in ups if f.name.startswith(COUNT_PREFIX)]
        ups = [f for f in ups if not f.name.startswith(COUNT_PREFIX)]
        columns = [f.name for f in ups] + ([pred.name] if pred is not None else []) + [
            f.name for f in counts]
        col = {n: i for i, n in enumerate(columns)}
        k, m, w = len(problem.actions), len(ups), len(columns)
        K, C = _obj((k, w), ONE), _obj((k, w), ZERO)
        RL, RH = _obj((k, w), NO_LO), _obj((k, w), NO_HI)
        conditions = [[] for _ in range(k)]
        takes = []
        cross = [()] * k
        for i, a in enumerate(problem.actions):
            K[i], C[i], cross[i] = _action_effects(a, col, static, pred)
            if len(a.parameters) == 2:
                takes.append(a.name)
            for atom in (x for c in a.preconditions for x in _conjuncts(c)):
                if pred is not None and _is_sleeve_atom(atom, pred):
                    RL[i, col[pred.name]] = max(RL[i, col[pred.name]], ONE)
                    continue
                if pred is not None and _is_no_sleeve_atom(atom, pred):
                    RH[i, col[pred.name]] = ZERO
                    continue
                if pred is not None and _is_no_sleeve_atom(atom, pred, "exists"):
                    # one sleeve object not out: at most all of them but one out
                    n_all = len(list(problem.objects(pred.signature[0].type)))
                    RH[i, col[pred.name]] = min(RH[i, col[pred.name]], Fraction(n_all - 1))
                    continue
                box = _box_atom(atom, col, static)
                if box is None:
                    conditions[i].append(_compile(atom, col, static))
                else:
                    j, lo, hi = box
                    RL[i, j], RH[i, j] = max(RL[i, j], lo), min(RH[i, j], hi)
        goal_lo, goal_hi = _goal_box(problem, col, static, w)
        mapping = dict(fluent_names or {})
        x0 = np.array([init[f.name] for f in ups] + (
            [Fraction(len(sleeves))] if pred is not None else []) + [
            init[f.name] for f in counts], dtype=object)
        return cls(fluent_names=[mapping.get(f.name, f.name) for f in ups],
                   operator_names=[a.name for a in problem.actions],
                   scale=_grid(problem, init), initial=x0, factor=K, offset=C,
                   cross=cross if any(cross) else None,
                   region_lo=RL, region_hi=RH, bound_lo=_obj((k, w), NO_LO),
                   bound_hi=_obj((k, w), NO_HI), cost_model=cost_model,
                   conditions=conditions if any(conditions) else None,
                   goal_lo=goal_lo, goal_hi=goal_hi,
                   counter_names=columns[m:], garment_object=obj.name,
                   sleeve_objects=[o.name for o in sleeves], sleeve_operators=takes,
                   settings={"applicability": "problem", "object": obj.name,
                             "static": {n: float(v) for n, v in static.items()}})


def _garment_and_fluents(problem):
    """The Problem's garment, its numeric fluents of one parameter, the sleeve predicate
    (a boolean fluent of one object of another type, or None) and the sleeves it holds of
    at the start."""
    ups = [f for f in problem.fluents if not f.type.is_bool_type()]
    bools = [f for f in problem.fluents if f.type.is_bool_type()]
    for f in ups:
        if not (f.type.is_real_type() or f.type.is_int_type()) or len(f.signature) != 1:
            raise UnsupportedProblem(f"fluent {f.name!r} is not a numeric fluent of the "
                                     "garment")
    if len(bools) > 1 or any(len(f.signature) != 1 for f in bools):
        raise UnsupportedProblem("the fluent-space planners handle one predicate, of the "
                                 "sleeves")
    gtypes = {f.signature[0].type for f in ups}
    garments = [o for o in problem.all_objects if o.type in gtypes]
    if len(gtypes) != 1 or len(garments) != 1:
        raise UnsupportedProblem(f"the problem has {len(garments)} garments; the "
                                 "fluent-space planners handle one")
    pred = bools[0] if bools else None
    others = [o for o in problem.all_objects if o not in garments]
    if others and (pred is None or any(o.type != pred.signature[0].type for o in others)):
        raise UnsupportedProblem(f"objects {[o.name for o in others]} are neither the garment "
                                 "nor sleeves")
    sleeves = []
    if pred is not None:
        for o in problem.objects(pred.signature[0].type):
            v = problem.initial_value(pred(o))
            if v.bool_constant_value():
                sleeves.append(o)
    return garments[0], ups, pred, sleeves


def _is_sleeve_atom(atom, pred):
    """Whether ``atom`` is ``(pred ?s)`` of the action's sleeve parameter."""
    return (atom.is_fluent_exp() and atom.fluent() == pred
            and atom.args[0].is_parameter_exp())


def _is_no_sleeve_atom(atom, pred, quantifier="forall"):
    """Whether ``atom`` is ``(forall (?s - sleeve) (not (pred ?s)))``: no sleeve is out (or,
    ``quantifier="exists"``, ``(exists ...)``: a sleeve is not out)."""
    if not ((atom.is_forall() if quantifier == "forall" else atom.is_exists())
            and len(atom.variables()) == 1):
        return False
    body = atom.args[0]
    return (body.is_not() and body.args[0].is_fluent_exp() and body.args[0].fluent() == pred
            and body.args[0].args[0].is_variable_exp()
            and body.args[0].args[0].variable() == atom.variables()[0])


def _initial_values(problem, ups):
    """{UP fluent name: exact initial value}; every fluent needs one."""
    names = {f.name for f in ups}
    init = {fe.fluent().name: Fraction(v.constant_value())
            for fe, v in problem.initial_values.items() if fe.fluent().name in names}
    missing = [f.name for f in ups if f.name not in init]
    if missing:
        raise UnsupportedProblem(f"no initial value for {missing}")
    return init


def _grid(problem, init):
    """The grid of the initial values: the smallest power of ten (at most 10^9) that makes
    each an integer; 10^4 when none does."""
    den = 1
    for v in init.values():
        den = math.lcm(den, v.denominator)
    return next((10 ** p for p in range(10) if (10 ** p) % den == 0), 10 ** 4)


def _affine(e, col, static):
    """({column: coefficient}, constant) of a linear UP expression over the state's fluents
    (static fluents read as their values); UnsupportedProblem if it is not linear."""
    if e.is_int_constant() or e.is_real_constant():
        return {}, Fraction(e.constant_value())
    if e.is_fluent_exp():
        n = e.fluent().name
        if n in static:
            return {}, static[n]
        return {col[n]: ONE}, ZERO
    parts = [_affine(a, col, static) for a in e.args]
    if e.is_plus() or e.is_minus():
        coef, const = dict(parts[0][0]), parts[0][1]
        sign = -1 if e.is_minus() else 1
        for c, k in parts[1:]:
            for j, v in c.items():
                coef[j] = coef.get(j, ZERO) + sign * v
            const += sign * k
        return {j: v for j, v in coef.items() if v != 0}, const
    if e.is_times():
        coef, const = {}, ONE
        for c, k in parts:
            if c and coef:
                raise UnsupportedProblem(f"{e} is not linear in the fluents")
            if c:
                coef = {j: v * const for j, v in c.items()}
                const = const * k
            else:
                coef = {j: v * k for j, v in coef.items()}
                const = const * k
        return {j: v for j, v in coef.items() if v != 0}, const
    if e.is_div() and not parts[1][0] and parts[1][1] != 0:
        c, k = parts[0]
        d = parts[1][1]
        return {j: v / d for j, v in c.items()}, k / d
    raise UnsupportedProblem(f"{e} is not a linear expression of the fluents")


def _action_effects(action, col, static, pred=None):
    """(factor, offset, ((fluent column, other column, coefficient), ...)) of an action:
    each effect must be unconditional and affine in the fluents (a paired law reads its
    partner, a law in every fluent the others); a second parameter is a sleeve the action
    folds (it needs ``(pred ?s)`` and makes it false: one sleeve fewer out)."""
    n_par = len(action.parameters)
    sleeve = n_par == 2 and pred is not None and action.parameters[1].type == \
        pred.signature[0].type
    if n_par != 1 and not sleeve:
        raise UnsupportedProblem(f"action {action.name!r} has {n_par} parameters; expected "
                                 "the garment (and a sleeve)")
    K, C = _obj(len(col), ONE), _obj(len(col), ZERO)
    cross = []
    if sleeve:
        needs = [x for c in action.preconditions for x in _conjuncts(c)
                 if _is_sleeve_atom(x, pred)]
        folds = [e for e in action.effects if e.fluent.fluent() == pred]
        if not (needs and len(folds) == 1 and folds[0].value.is_false()
                and not folds[0].is_conditional()):
            raise UnsupportedProblem(f"action {action.name!r} takes a sleeve but does not "
                                     f"need ({pred.name} ?s) and make it false")
        C[col[pred.name]] = -ONE
    for e in action.effects:
        if pred is not None and e.fluent.fluent() == pred:
            if not sleeve:
                raise UnsupportedProblem(f"action {action.name!r} changes {pred.name} "
                                         "without taking a sleeve")
            continue
        n = e.fluent.fluent().name
        if e.is_conditional() or n not in col:
            raise UnsupportedProblem(f"action {action.name!r}: effect {e} is conditional or "
                                     "changes a static fluent")
        j = col[n]
        coef, const = _affine(e.value, col, static)
        if e.is_increase() or e.is_decrease():
            if coef:
                raise UnsupportedProblem(f"action {action.name!r}: effect {e} does not add a "
                                         "constant")
            C[j] += const if e.is_increase() else -const
        elif e.is_assignment():
            K[j], C[j] = coef.get(j, ZERO), const
            cross += [(j, q, coef[q]) for q in sorted(set(coef) - {j})]
        else:
            raise UnsupportedProblem(f"action {action.name!r}: effect {e} is not an "
                                     "increase, decrease or assignment")
    return K, C, tuple(cross)


def _goal_box(problem, col, static, m):
    """(goal_lo, goal_hi) exact vectors of the Problem's goals (bounds on single fluents),
    or (None, None) when it has no goals."""
    if not problem.goals:
        return None, None
    lo, hi = _obj(m, NO_LO), _obj(m, NO_HI)
    for g in problem.goals:
        for atom in _conjuncts(g):
            box = _box_atom(atom, col, static)
            if box is None:
                raise UnsupportedProblem(f"goal {atom} is not a bound on one fluent")
            j, a, b = box
            lo[j], hi[j] = max(lo[j], a), min(hi[j], b)
    return lo, hi


def _conjuncts(e):
    if e.is_and():
        return [x for a in e.args for x in _conjuncts(a)]
    return [e]


def _box_atom(atom, col, static):
    """(fluent index, lo, hi) of a linear comparison of one fluent (``a <= b``, ``a < b``;
    a strict bound is kept as the non-strict one, the Problem's numbers being exact), or
    None. A comparison of constants alone is a bound that always or never holds."""
    if not (atom.is_le() or atom.is_lt()):
        return None
    try:
        ca, ka = _affine(atom.args[0], col, static)
        cb, kb = _affine(atom.args[1], col, static)
    except UnsupportedProblem:
        return None
    coef = {j: cb.get(j, ZERO) - ca.get(j, ZERO) for j in set(ca) | set(cb)}
    coef = {j: v for j, v in coef.items() if v != 0}
    const = kb - ka                       # sum coef * f + const >= 0 (> 0 if strict)
    if len(coef) > 1:
        return None
    if not coef:
        holds = const > 0 if atom.is_lt() else const >= 0
        return 0, (NO_LO if holds else NO_HI), NO_HI
    (j, c), = coef.items()
    v = -const / c
    return (j, v, NO_HI) if c > 0 else (j, NO_LO, v)


def _compile(e, col, static):
    """A numpy function of float states (N, m) for a numeric/boolean UP expression."""
    if e.is_fluent_exp():
        n = e.fluent().name
        if n in static:
            v = float(static[n])
            return lambda x: np.full(len(x), v)
        j = col[n]
        return lambda x: x[:, j]
    if e.is_int_constant() or e.is_real_constant():
        v = float(e.constant_value())
        return lambda x: np.full(len(x), v)
    if e.is_bool_constant():
        v = bool(e.constant_value())
        return lambda x: np.full(len(x), v)
    args = [_compile(a, col, static) for a in e.args]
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

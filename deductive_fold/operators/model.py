"""Operator and OperatorModel: what the learner found, and what the planner uses.

An operator u (paper section 4) is a cluster of demonstrated transitions. It carries

- ``relevant`` — the binary mask W over the fluents (see ``relevance.py``);
- ``example`` — the representative example pg_u, F_start of the medoid member;
- the precondition cost ``||W (pg - pg_u) / s||_2``, with s the standard deviation of each
  fluent over the training start states, so every fluent counts in its own spread;
- the precondition probability ``P(X = pg | u) = exp(-cost^2 / (2 tau_u^2))``, tau_u the
  root-mean-square cost of u's own members (1 at pg_u, e^-1/2 at a typical member);
- a precondition region: the box of the members' start values on the region's fluents
  (``region_fluents``, a part of W: by default its sizes, see ``OperatorLearner``), widened
  on each side by epsilon times the fluent's range over the training start states
  (``in_region``); other fluents are unconstrained;
- the effect: per fluent, dF = intercept + slope * F_start (``effects.py`` fits the slope
  by ridge regression with cross-validation over whole videos, and keeps the mean change,
  slope 0, where the data do not support more), the members' mean dF and its spread (std).

Model coordinates. The fluents named in ``FluentScales.relative`` (by default ``width``
and ``height``) are measured relative to the garment's own flat extents (the value of the
fluent in the garment's flat, unfolded state), so the same operator folds a small and a
large garment: its region, example, effect and scales are in those units. Every method
that takes a state takes it in the table's absolute units with ``flat`` (a GarmentFacts
or {fluent: flat value}) and divides by it first; a model without relative fluents (all
version-1 files) needs no ``flat``. A fold that is not a sleeve fold divides by the
garment's body reference instead where its body is known (``FluentScales.references``):
the flat extents a training t-shirt with the same body would have; and a sleeve fold
changes an extent by its learned change plus the garment's sleeve extra, so that folding
the sleeves leads to the garment's own body.

The spreads of the fluents over the training transitions (``FluentScales``: start_std,
start_range, delta_std, as the JSON names them) and epsilon belong to the model; each of its
operators is made with a reference to them, nothing is filled in afterwards. The one
number the scales hold that the operators' laws decide, the sleeve folds' response to an
extra change (``FluentScales.sleeve_response``), an OperatorModel derives when it is made;
where it differs from its scales', its operators are copied onto scales that hold it.

The model saves and loads as JSON (schema ``deductive-fold/operator-model``).
"""

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import fields
from ..artifacts import read_json, write_json
from ..errors import DataError, ModelError
from ..table import MAX_FLUENT_MAGNITUDE
from .groups import in_group
from .params import BODY_PREFIX, CLUSTER_ON, EXTENT_FLUENTS, EXTRA_PREFIX, partner_index

SCHEMA = "deductive-fold/operator-model"
VERSION = 5     # 5: laws in every fluent (an effect's coupling); 4: paired laws (an
# effect's partner slope); 3: regime splits of an effect;
# 2: linear effects (intercept, slope) and relative fluents; 1 to 3 still read
# per-fluent vectors of the model file's "features" (the clustering's StandardScaler
# mean_/scale_ and weights of dF and F_start) and "demonstrations"
FEATURE_VECTORS = ("delta_mean", "delta_scale", "delta_weights", "start_mean", "start_scale",
                   "start_weights")
# ... and, for a model clustered on the extents' log ratios (cluster_on="extent_ratios";
# absent: "changes"), their StandardScaler's mean_/scale_ (width, height, area)
RATIO_VECTORS = ("ratio_mean", "ratio_scale")
N_RATIOS = len(EXTENT_FLUENTS) + 1      # each extent and their product
DEMONSTRATION_VECTORS = ("final_mean", "final_std", "state_std")
# where a relative extent's precondition bound reaching the flat size is lifted to (see
# Operator.region)
FLAT_CEILING = 1.25
# the smallest body ratio a model file may hold: sleeves that take more than 90% of an
# extent leave no body to measure against
MIN_BODY_RATIO = 0.1
# the least response of the sleeve folds' extent to an extra change (beta): below it, an
# extra would have to be huge to move the extent; none is given
MIN_SLEEVE_RESPONSE = 0.1
SLEEVES = 2     # the sleeves of a garment that has sleeves (domain.problem.SLEEVE_OBJECTS)
# the demonstrations' order of sleeve folds is a rule of the domain where this share of
# them (and at least this many) fold every sleeve before any other fold (sleeves_first)
SLEEVES_FIRST_SUPPORT = 0.9
MIN_ORDER_VIDEOS = 3
MAX_EPSILON = 10.0   # widest region widening: 10 ranges either side already admits anything
# version 2: the training key frames' range in model coordinates (the planner's support)
# and their smallest values in the table's units (the planner's floor on the extents)
SUPPORT_VECTORS = ("support_min", "support_max", "extent_min")


def extent_log_ratios(start, end, fluent_names, source=None):
    """(n, 3) ``log(F_end / F_start)`` of width, of height and of their product, for the
    extent-ratio clustering (``cluster_on="extent_ratios"``); DataError (naming ``source``)
    if the fluents lack width or height, or an extent is not > 0."""
    names = list(fluent_names)
    missing = [n for n in EXTENT_FLUENTS if n not in names]
    if missing:
        raise DataError(f"cluster_on='extent_ratios' needs the fluents "
                        f"{', '.join(EXTENT_FLUENTS)}; missing {', '.join(missing)}", source)
    start, end = np.atleast_2d(np.asarray(start, float)), np.atleast_2d(np.asarray(end, float))
    out = []
    for n in EXTENT_FLUENTS:
        j = names.index(n)
        a, b = start[:, j], end[:, j]
        bad = ~((a > 0) & (b > 0))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            v = float(a[i] if not a[i] > 0 else b[i])
            raise DataError(f"{n} {v:g} is not > 0 (transition {i}); extent ratios need "
                            "positive extents", source)
        out.append(np.log(b / a))
    return np.column_stack(out + [out[0] + out[1]])


def sleeve_response(laws, fluent_names, body_ratio):
    """``FluentScales.sleeve_response`` of sleeve folds whose laws (intercept, slope), in
    model order, are ``laws``: one per sleeve of a garment with sleeves (the last again
    where there are fewer), each ``dz = a + b z`` composed from z = 1 with an extra eps each,
    z = alpha + beta eps at the end, per fluent of ``body_ratio``. None without a body ratio
    or sleeve folds."""
    if not body_ratio or not laws:
        return None
    names = list(fluent_names)
    seq = [laws[min(k, len(laws) - 1)] for k in range(SLEEVES)]
    out = {}
    for n in body_ratio:
        j = names.index(n)
        alpha, beta = 1.0, 0.0
        for a, b in seq:
            a, b = float(a[j]), float(b[j])
            alpha, beta = (1 + b) * alpha + a, (1 + b) * beta + 1
        out[n] = (alpha, beta)
    return out


@dataclass(frozen=True, eq=False)
class FluentScales:
    """How much each fluent varies over the training transitions; one per OperatorModel,
    shared by its operators. A scale of 0 marks a constant fluent."""
    fluent_names: list
    start_std: np.ndarray       # std of F_start: the precondition cost's s
    start_range: np.ndarray     # max - min of F_start: the unit of epsilon
    delta_std: np.ndarray       # std of dF: how far an operator moves a fluent, relatively
    relative: np.ndarray = None  # bool (m,): fluent in units of the garment's flat value
    # {relative fluent: the training garments' extent once every sleeve is folded, per flat
    # extent} (median over the demonstrations; None: no sleeve operators, or an older file).
    # It turns a garment's body into the reference of its other folds (``divisor``)
    body_ratio: dict = None
    # {relative fluent: (alpha, beta)}: where the model's own sleeve folds, one per sleeve
    # of a garment with sleeves (two) in the demonstrations' order, take an extent (per flat
    # extent) from the flat garment when each also changes it by eps: alpha + beta * eps.
    # Derived from the operators by OperatorModel (not saved); None: alpha = body_ratio,
    # beta = 2
    sleeve_response: dict = None
    # the response is kept as given (and saved), not derived from the operators' laws: an
    # experience-refined model's sleeve laws were fitted on the changes less the extras of
    # the model the experience was seen with, so they predict with those extras
    # (``operators.refine``)
    sleeve_response_fixed: bool = False
    s: np.ndarray = field(init=False, repr=False)   # start_std, 1 where 0: the cost's divisor

    def __post_init__(self):
        object.__setattr__(self, "fluent_names", [str(n) for n in self.fluent_names])
        m = len(self.fluent_names)
        rel = np.zeros(m, bool) if self.relative is None else np.asarray(self.relative, bool)
        if rel.shape != (m,):
            raise ValueError(f"scales.relative has shape {rel.shape}, expected ({m},)")
        rel.setflags(write=False)
        object.__setattr__(self, "relative", rel)
        for key in ("start_std", "start_range", "delta_std"):
            v = np.asarray(getattr(self, key), float)
            if v.shape != (m,):
                raise ValueError(f"scales.{key} has shape {v.shape}, expected ({m},)")
            v.setflags(write=False)
            object.__setattr__(self, key, v)
        object.__setattr__(self, "s", self.nonzero("start_std"))
        if self.body_ratio is not None:
            ratio = {str(n): float(v) for n, v in dict(self.body_ratio).items()}
            bad = [n for n in ratio if n not in self.relative_fluents]
            if bad:
                raise ValueError(f"scales.body_ratio names {bad}, which are not relative fluents")
            if not all(math.isfinite(v) and v > 0 for v in ratio.values()):
                raise ValueError(f"scales.body_ratio must hold numbers > 0, got {ratio}")
            object.__setattr__(self, "body_ratio", ratio or None)
        if self.sleeve_response is not None:
            object.__setattr__(self, "sleeve_response", {
                str(n): (float(a), float(b)) for n, (a, b) in dict(self.sleeve_response).items()})

    def nonzero(self, key):
        """The scale ``key`` with 1 for a constant fluent (it is never relevant, and a
        change of it counts in the fluent's own units)."""
        v = getattr(self, key)
        return np.where(v > 0, v, 1.0)

    @property
    def relative_fluents(self):
        return [n for n, r in zip(self.fluent_names, self.relative) if r]

    def divisor(self, flat, body=False):
        """(m,) what a state is divided by into model coordinates: the garment's flat value
        of each relative fluent (from ``flat``, a GarmentFacts or {fluent: value}), 1
        elsewhere. ``body`` (an operator that folds no sleeve): its body reference instead
        where the garment's body is known (``references``)."""
        d = np.ones(len(self.fluent_names))
        if not self.relative.any():
            return d
        if flat is None:
            raise ModelError("the operators measure " + ", ".join(self.relative_fluents) +
                             " relative to the garment's flat extents; give the garment's "
                             "facts (its kind, outline or flat state)")
        values = self.references(flat)
        for j in np.flatnonzero(self.relative):
            n = self.fluent_names[j]
            key = BODY_PREFIX + n if body and values.get(BODY_PREFIX + n) is not None else n
            v = values.get(key)
            if v is None or not (np.isfinite(v) and v > 0):
                what = f"flat {n}" if key == n else f"body reference of {n} ({key})"
                raise DataError(f"the garment's {what} must be a length > 0, got {v!r}")
            d[j] = float(v)
        return d

    def references(self, flat):
        """{fluent: flat extent, ``body_ref_<fluent>``: body reference,
        ``sleeve_extra_<fluent>``: sleeve extra} of ``flat`` (a GarmentFacts, or such a
        dict, returned as it is).

        The body reference of an extent is what a training garment's flat extent would be
        for this garment's body: its extent once every sleeve is folded
        (``GarmentFacts.body_width``) divided by ``body_ratio``, the training garments'
        extent then per flat extent. A fold other than a sleeve fold measures the garment
        against it, so its region and effect, learned on t-shirts after their sleeves,
        apply to a long-sleeve shirt's body (whose arms make its flat width far larger) and
        to a towel (which has nothing to fold first) where they apply to a t-shirt's body.

        The sleeve extra of an extent is what each of the garment's sleeve folds takes of
        it besides the learned change (metres; negative: more), such that the model's
        sleeve folds, one per sleeve (a garment with sleeves has two, ``SLEEVES``; the
        facts' ``sleeves`` count those still out, and the extra is the garment's, whichever
        is folded first) in the demonstrations' order, lead from the flat garment to its
        body, where the other folds take over, and not to the training t-shirts'
        proportions (a long-sleeve shirt's sleeves take a third of its flat width, a
        training t-shirt's a tenth): ``(body / flat - alpha) / beta * flat`` with
        ``sleeve_response``'s alpha and beta (without one, ``(body - body_ratio * flat) /
        2``). Without a known body (a garment known by its flat state only) or a body ratio
        (no sleeve operators), the reference is the flat extent and the extra 0; nor is
        there an extra once no sleeve is out."""
        if not hasattr(flat, "flat"):
            return dict(flat)
        out = dict(flat.flat)
        body = getattr(flat, "body", None)
        sleeves = int(getattr(flat, "sleeves", 0) or 0)
        if body and self.body_ratio:
            for n, r in self.body_ratio.items():
                if n not in body or n not in out:
                    continue
                out[BODY_PREFIX + n] = float(body[n]) / r
                if not sleeves:
                    continue
                alpha, beta = (r, float(SLEEVES)) if self.sleeve_response is None else \
                    self.sleeve_response.get(n, (None, None))
                if beta is not None and beta >= MIN_SLEEVE_RESPONSE:
                    out[EXTRA_PREFIX + n] = (float(body[n]) / out[n] - alpha) / beta * out[n]
        return out

    def extra(self, flat):
        """(m,) the sleeve extra of each fluent (``references``; metres): 0 where none is
        known."""
        e = np.zeros(len(self.fluent_names))
        if flat is None or not self.relative.any():
            return e
        values = self.references(flat)
        for j in np.flatnonzero(self.relative):
            v = values.get(EXTRA_PREFIX + self.fluent_names[j])
            if v is not None:
                if not np.isfinite(v):
                    raise DataError(f"the garment's sleeve extra of {self.fluent_names[j]} "
                                    f"must be a number, got {v!r}")
                e[j] = float(v)
        return e

    def to_dict(self):
        return {**{k: getattr(self, k).tolist() for k in ("start_std", "start_range",
                                                           "delta_std")},
                "relative_fluents": self.relative_fluents,
                **({} if self.body_ratio is None else {"body_ratio": dict(self.body_ratio)}),
                **({"sleeve_response": {n: list(v) for n, v in self.sleeve_response.items()}}
                   if self.sleeve_response_fixed and self.sleeve_response else {})}


@dataclass(kw_only=True, eq=False)
class Operator:
    name: str
    members: list                 # "V:F-V:F" of each member transition
    relevant: np.ndarray          # W, bool (m,)
    agree: np.ndarray             # fluents whose start values agree across members
    change: np.ndarray            # fluents whose change defines the operator
    example: np.ndarray           # pg_u, F_start of the medoid member
    example_ref: str              # "V:F-V:F" of the medoid member
    start_min: np.ndarray         # members' smallest start value per fluent
    start_max: np.ndarray         # members' largest start value per fluent
    effect_mean: np.ndarray       # mean dF
    effect_std: np.ndarray        # std of dF over the members (the spread)
    effect_intercept: np.ndarray = None  # dF = intercept + slope * F_start (model units)
    effect_slope: np.ndarray = None      # 0 where the mean change is kept
    # ... plus partner * F_partner (table units; operators.params.PARTNER_PAIRS: width with
    # height, x with y symmetry), 0 where the law reads only the fluent's own start value
    effect_partner: np.ndarray = None
    # ... plus sum_k coupling[j, k] * F_k (table units, (m, m), diagonal 0: a law in every
    # fluent's start value, operators.effects.fit_effects_dense), 0 where the law does not
    effect_coupling: np.ndarray = None
    effect_selection: dict = field(default_factory=dict)  # how each fluent's effect was chosen
    cost_scale: float             # tau_u: RMS precondition cost of the members
    scales: FluentScales = field(repr=False)   # the model's (the cost's s, epsilon's unit)
    epsilon: float = field(repr=False)         # the model's widening of the region
    member_labels: list = None    # labels of the members when labels were given (judging only)
    notes: list = field(default_factory=list)   # degenerate cases and their fallbacks
    region_fluents: np.ndarray = None   # bool (m,): the part of W the region bounds (None: W)
    regime: "Regime" = None       # a split of the effect into two parts of the state, or None

    def __post_init__(self):
        m = len(self.example)
        if self.effect_intercept is None:
            self.effect_intercept = np.asarray(self.effect_mean, float).copy()
        if self.effect_slope is None:
            self.effect_slope = np.zeros(m)
        self.effect_intercept = np.asarray(self.effect_intercept, float)
        self.effect_slope = np.asarray(self.effect_slope, float)
        self.effect_partner = (np.zeros(m) if self.effect_partner is None
                               else np.asarray(self.effect_partner, float))
        self.effect_coupling = (np.zeros((m, m)) if self.effect_coupling is None
                                else np.asarray(self.effect_coupling, float))
        if self.effect_coupling.shape != (m, m):
            raise ModelError(f"operator {self.name!r}: its coupling is "
                             f"{self.effect_coupling.shape}, not ({m}, {m})")
        if np.any(np.diag(self.effect_coupling)):
            raise ModelError(f"operator {self.name!r}: its coupling reads a fluent's own "
                             "value (its slope does)")
        if self.regime is not None and (np.any(self.effect_partner)
                                        or np.any(self.effect_coupling)):
            raise ModelError(f"operator {self.name!r}: a regime split's parts read their "
                             "fluents' own start values only; its law cannot read the "
                             "partner axis or other fluents too")
        self.region_fluents = (np.asarray(self.relevant, bool).copy()
                               if self.region_fluents is None
                               else np.asarray(self.region_fluents, bool) & self.relevant)

    @property
    def fluent_names(self):
        return self.scales.fluent_names

    @property
    def linear(self):
        """(m,) bool: fluents whose change depends on their start value."""
        return self.effect_slope != 0

    @property
    def relative(self):
        return self.scales.relative

    @property
    def folds_sleeve(self):
        """Whether it is a sleeve fold (group ``sleeve``, ``operators.groups``)."""
        return in_group(self.name, "sleeve")

    def divisor(self, flat):
        """(m,) what it divides a state by into model coordinates: the garment's flat
        extents for a sleeve fold, its body reference for any other fold
        (``FluentScales.references``)."""
        return self.scales.divisor(flat, body=not self.folds_sleeve)

    def extra(self, flat):
        """(m,) what it changes besides its learned change (metres): the garment's sleeve
        extras for a sleeve fold, 0 for any other (``FluentScales.references``)."""
        if not self.folds_sleeve:
            return np.zeros(len(self.fluent_names))
        return self.scales.extra(flat)

    # -- what it needs --------------------------------------------------------------------
    @property
    def n_members(self):
        return len(self.members)

    @property
    def relevant_fluents(self):
        return [n for n, w in zip(self.fluent_names, self.relevant) if w]

    @property
    def max_occurrences(self):
        """The most times the operator occurs in one demonstration: the largest number of
        its members that come from one video (members are "V:F-V:F")."""
        counts = {}
        for m in self.members:
            v = str(m).split(":", 1)[0]
            counts[v] = counts.get(v, 0) + 1
        return max(counts.values(), default=0)

    @property
    def region_mask(self):
        """(m,) bool: the fluents the precondition region bounds (a part of W)."""
        return self.region_fluents

    @property
    def changed_fluents(self):
        """Fluents whose change defines the operator (part of W)."""
        return [n for n, w in zip(self.fluent_names, self.change) if w]

    def _states(self, state, flat=None):
        """State(s) in model coordinates (divided by the garment's flat extents)."""
        x = np.asarray(state, float)
        if x.shape[-1] != len(self.example):
            raise DataError(f"a state has {x.shape[-1]} fluents; operator {self.name!r} "
                            f"expects {len(self.example)}")
        return x / self.divisor(flat)

    def precondition_cost(self, state, flat=None):
        """||W (pg - pg_u) / s||_2: 0 at the example; a scalar per state."""
        x = self._states(state, flat)
        d = np.where(self.relevant, (x - self.example) / self.scales.s, 0.0)
        return np.sqrt(np.sum(d * d, axis=-1))

    def precondition_probability(self, state, flat=None):
        """P(X = pg | u) = exp(-cost^2 / (2 tau_u^2)), in (0, 1]."""
        c = self.precondition_cost(state, flat) / self.cost_scale
        return np.exp(-0.5 * c * c)

    def region(self, epsilon=None):
        """(lo, hi) of the precondition region over all fluents in model coordinates;
        -inf/inf outside W."""
        eps = self.epsilon if epsilon is None else float(epsilon)
        pad = eps * self.scales.start_range
        lo = np.where(self.region_mask, self.start_min - pad, -np.inf)
        hi = np.where(self.region_mask, self.start_max + pad, np.inf)
        # an upper bound on a relative extent that reaches the garment's flat size (1)
        # means "up to flat": no fold makes a cloth wider than it lies flat, and a folded
        # cloth seen a few per cent over it (the camera's error, a fold's bulge) is still in
        # the region, so such a bound is lifted to FLAT_CEILING times the flat extent
        hi = np.where(self.scales.relative & (hi >= 1.0), np.maximum(hi, FLAT_CEILING), hi)
        return lo, hi

    def in_region(self, state, epsilon=None, flat=None):
        """Whether a state lies in the (epsilon-widened) precondition region."""
        x = self._states(state, flat)
        lo, hi = self.region(epsilon)
        return np.all((x >= lo) & (x <= hi), axis=-1)

    # -- what it does ---------------------------------------------------------------------
    @property
    def effect(self):
        """The members' mean change dF (model coordinates)."""
        return self.effect_mean

    @property
    def spread(self):
        return self.effect_std

    def part(self, state, flat=None):
        """The regime part (index into ``regime.parts``) each state lies in; None without a
        regime split."""
        if self.regime is None:
            return None
        x = np.asarray(state, float)
        side = self.regime.above(x, self.divisor(flat), self.fluent_names)
        return side.astype(int) if np.ndim(side) else int(side)

    def law(self, state, flat=None):
        """(intercept, slope) of the effect at ``state``: its regime part's, else the
        operator's one law (arrays (m,), or (n, m) for n states)."""
        if self.regime is None:
            return self.effect_intercept, self.effect_slope
        k = self.part(state, flat)
        a = np.array([p.intercept for p in self.regime.parts])
        b = np.array([p.slope for p in self.regime.parts])
        return a[k], b[k]

    def delta(self, state, flat=None):
        """The predicted change dF at ``state`` (absolute units):
        (intercept + slope * F) in model coordinates, times the flat extents (the body
        reference), plus partner * F_partner (a paired law, table units), plus coupling
        times every fluent (a law in all fluents, table units), plus a sleeve
        fold's extra (``extra``); with a regime split, the law of the part the state lies
        in."""
        div = self.divisor(flat)
        z = self._states(state, flat)
        a, b = self.law(state, flat)
        return ((a + b * z) * div + self.partner_term(state) + self.coupling_term(state)
                + self.extra(flat))

    def partner_term(self, state):
        """partner * F_partner per fluent (table units; 0 where the law reads no partner)."""
        if not np.any(self.effect_partner):
            return np.zeros(np.shape(state))
        p = np.asarray(partner_index(self.fluent_names))
        x = np.asarray(state, float)
        return self.effect_partner * np.where(p >= 0, x[..., np.maximum(p, 0)], 0.0)

    def coupling_term(self, state):
        """sum_k coupling[j, k] * F_k per fluent (table units; 0 where the law reads no
        other fluent)."""
        if not np.any(self.effect_coupling):
            return np.zeros(np.shape(state))
        return np.asarray(state, float) @ self.effect_coupling.T

    @property
    def reads_others(self):
        """(m,) bool: fluents whose law reads another fluent's start value (its partner's,
        or every fluent's)."""
        return (self.effect_partner != 0) | np.any(self.effect_coupling != 0, axis=1)

    def cross_terms(self):
        """[(j, k, coefficient)]: every other fluent k whose start value fluent j's change
        reads (table units), of a paired law or a law in all fluents."""
        p = partner_index(self.fluent_names)
        out = [(j, p[j], float(c)) for j, c in enumerate(self.effect_partner) if c]
        out += [(j, k, float(self.effect_coupling[j, k]))
                for j, k in zip(*np.nonzero(self.effect_coupling))]
        return sorted(out)

    def apply(self, state, flat=None):
        """The predicted next state: state + dF(state)."""
        return np.asarray(state, float) + self.delta(state, flat)

    def describe_effect(self, k=3):
        """The k largest mean changes relative to their spread, e.g. ``width -0.231``, and
        for a state-dependent one its law, e.g. ``height -0.165 (dF = -0.41 F +0.12)``
        (model coordinates: relative fluents in units of the flat garment's value)."""
        z = np.abs(self.effect_mean) / self.scales.nonzero("delta_std")
        order = [j for j in np.argsort(-z) if self.effect_mean[j] != 0][:k]

        def one(j):
            text = f"{self.fluent_names[j]} {self.effect_mean[j]:+.3g}"
            if self.effect_slope[j] or self.reads_others[j]:
                terms = sorted(((c, k) for i, k, c in self.cross_terms() if i == j),
                               key=lambda t: -abs(t[0]))
                shown = [(c, k) for c, k in terms[:2] if abs(c) >= 0.005]   # as printed
                cross = "".join(f" {c:+.2f} {self.fluent_names[k]}" for c, k in shown)
                cross += " ..." if len(terms) > len(shown) else ""
                text += (f" (dF = {self.effect_slope[j]:+.2f} F{cross} "
                         f"{self.effect_intercept[j]:+.3g})")
            return text
        text = ", ".join(one(j) for j in order)
        if self.regime is not None:
            text += f"; its law splits at {self.regime.describe()}"
        return text

    # -- persistence ----------------------------------------------------------------------
    def to_dict(self):
        names = self.fluent_names
        return {
            "name": self.name,
            "members": list(self.members),
            "member_labels": None if self.member_labels is None else list(self.member_labels),
            "relevant_fluents": [n for n, w in zip(names, self.relevant) if w],
            "region_fluents": [n for n, w in zip(names, self.region_mask) if w],
            "agreeing_fluents": [n for n, w in zip(names, self.agree) if w],
            "changing_fluents": [n for n, w in zip(names, self.change) if w],
            "example": {"transition": self.example_ref, "start": self.example.tolist()},
            "precondition": {"start_min": self.start_min.tolist(),
                             "start_max": self.start_max.tolist(),
                             "cost_scale": float(self.cost_scale)},
            "effect": {"mean": self.effect_mean.tolist(), "std": self.effect_std.tolist(),
                       "intercept": self.effect_intercept.tolist(),
                       "slope": self.effect_slope.tolist(),
                       **({"partner": self.effect_partner.tolist()}
                          if np.any(self.effect_partner) else {}),
                       **({"coupling": self.effect_coupling.tolist()}
                          if np.any(self.effect_coupling) else {}),
                       "selection": self.effect_selection,
                       **({} if self.regime is None else {"regime": self.regime.to_dict()})},
            "notes": list(self.notes),
        }

    @classmethod
    def from_dict(cls, d, scales, epsilon, where="operator", source=None):
        """An operator of a model file (``where`` its JSON path); SchemaError naming the
        file and the field if anything is missing, mistyped or out of range."""
        f = fields
        names = scales.fluent_names
        m = len(names)
        f.obj(d, where, source)
        name = f.string(f.get(d, "name", where, source), f"{where}.name", source)

        def mask(key):
            given = f.strings(f.get(d, key, where, source), f"{where}.{key}", source,
                              allowed=names)
            return np.array([n in set(given) for n in names])

        def vec(part, key, lo=-MAX_FLUENT_MAGNITUDE):
            w = f"{where}.{part}"
            return f.numbers(f.get(f.obj(f.get(d, part, where, source), w, source), key, w,
                                   source), f"{w}.{key}", source, m, lo, MAX_FLUENT_MAGNITUDE)

        def matrix(part, key):
            w = f"{where}.{part}.{key}"
            rows = f.array(f.get(f.obj(f.get(d, part, where, source), f"{where}.{part}",
                                       source), key, f"{where}.{part}", source), w, source)
            if len(rows) != m:
                f.fail(source, w, f"{len(rows)} rows for {m} fluents")
            out = np.array([f.numbers(r, f"{w}[{i}]", source, m, -MAX_FLUENT_MAGNITUDE,
                                      MAX_FLUENT_MAGNITUDE) for i, r in enumerate(rows)])
            if np.any(np.diag(out)):
                f.fail(source, w, "reads a fluent's own value on its diagonal (its slope "
                                  "does)")
            return out

        ex = f.obj(f.get(d, "example", where, source), f"{where}.example", source)
        pre = f.obj(f.get(d, "precondition", where, source), f"{where}.precondition", source)
        labels = d.get("member_labels")
        members = f.strings(f.get(d, "members", where, source), f"{where}.members", source)
        if labels is not None:
            labels = f.array(labels, f"{where}.member_labels", source)
            if len(labels) != len(members):
                f.fail(source, f"{where}.member_labels", f"{len(labels)} labels for "
                                                         f"{len(members)} members")
            for i, x in enumerate(labels):
                f.string(x, f"{where}.member_labels[{i}]", source, optional=True)
        eff = f.obj(f.get(d, "effect", where, source), f"{where}.effect", source)
        linear = {}
        if "slope" in eff:        # version 2; version 1 has the mean effect only
            linear = dict(effect_intercept=vec("effect", "intercept"),
                          effect_slope=vec("effect", "slope"),
                          effect_partner=vec("effect", "partner") if "partner" in eff
                          else None,           # version 4
                          effect_coupling=matrix("effect", "coupling") if "coupling" in eff
                          else None,           # version 5
                          effect_selection=dict(f.obj(eff.get("selection") or {},
                                                      f"{where}.effect.selection", source)))
        if "regime" in eff:       # version 3
            linear["regime"] = Regime.from_dict(eff["regime"], names,
                                                f"{where}.effect.regime", source)
        try:
            op = cls(**linear, name=name, members=members,
                     relevant=mask("relevant_fluents"), agree=mask("agreeing_fluents"),
                     region_fluents=mask("region_fluents") if "region_fluents" in d else None,
                     change=mask("changing_fluents"), example=vec("example", "start"),
                     example_ref=f.string(f.get(ex, "transition", f"{where}.example", source),
                                          f"{where}.example.transition", source),
                     start_min=vec("precondition", "start_min"),
                     start_max=vec("precondition", "start_max"),
                     effect_mean=vec("effect", "mean"), effect_std=vec("effect", "std", 0.0),
                     cost_scale=f.number(f.get(pre, "cost_scale", f"{where}.precondition", source),
                                         f"{where}.precondition.cost_scale", source),
                     scales=scales, epsilon=float(epsilon), member_labels=labels,
                     notes=f.strings(d.get("notes", []), f"{where}.notes", source))
        except ModelError as exc:
            f.fail(source, f"{where}.effect", str(exc))
        if not op.cost_scale > 0:
            f.fail(source, f"{where}.precondition.cost_scale", "must be > 0")
        if np.any(op.start_min > op.start_max):
            f.fail(source, f"{where}.precondition", "start_min exceeds start_max")
        return op


@dataclass(frozen=True)
class RegimePart:
    """One part of a regime split: its name (the action's suffix), its law dF = intercept +
    slope * F (model coordinates), the spread of its members' residuals, how many members."""
    name: str
    intercept: np.ndarray
    slope: np.ndarray
    std: np.ndarray
    members: int
    selection: dict = field(default_factory=dict)

    def to_dict(self):
        return {"name": self.name, "intercept": self.intercept.tolist(),
                "slope": self.slope.tolist(), "std": self.std.tolist(),
                "members": int(self.members), "selection": self.selection}


REGIME_PARTS = ("lo", "hi")     # below the threshold, at or above it
THRESHOLD_DIGITS = 4            # a threshold is a 4-place decimal: the PDDL holds it exactly


@dataclass(frozen=True)
class Regime:
    """A split of an operator's effect by one linear condition on the state in the table's
    units (``operators.effects.fit_regimes``): ``F_fluent >= threshold * F_over`` (a ratio,
    e.g. height >= 0.4 width) or, with ``over`` None, ``F_fluent >= threshold * flat`` (in
    model coordinates: the flat extent for a relative fluent, 1 otherwise). ``parts``: the
    law below the threshold (``lo``), then at or above it (``hi``). The threshold has
    ``THRESHOLD_DIGITS`` decimal places, so the PDDL's condition is exactly this one."""
    fluent: str
    over: str
    threshold: float
    parts: tuple
    report: dict = field(default_factory=dict)   # how the split was chosen (CV errors)

    def values(self, x, divisor, fluent_names):
        """What the threshold is compared with, per state: F_a / F_b, or F_a / flat_a."""
        x = np.asarray(x, float)
        a = fluent_names.index(self.fluent)
        if self.over is None:
            return x[..., a] / np.asarray(divisor, float)[..., a]
        b = fluent_names.index(self.over)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(x[..., b] > 0, x[..., a] / x[..., b], np.inf)

    def above(self, x, divisor, fluent_names):
        """Whether each state lies in the ``hi`` part (in table units, as the PDDL states
        it: ``F_a - t F_b >= 0``, ``F_a - t flat_a >= 0``)."""
        x = np.asarray(x, float)
        a = fluent_names.index(self.fluent)
        ref = (np.asarray(divisor, float)[..., a] if self.over is None
               else x[..., fluent_names.index(self.over)])
        return x[..., a] - self.threshold * ref >= 0

    def describe(self):
        over = self.over or "its flat value"
        return f"{self.fluent} >= {self.threshold:g} {over}"

    def to_dict(self):
        return {"fluent": self.fluent, "over": self.over, "threshold": float(self.threshold),
                "parts": [p.to_dict() for p in self.parts], "report": self.report}

    @classmethod
    def from_dict(cls, d, names, where, source):
        f = fields
        m = len(names)
        f.obj(d, where, source)
        fluent = f.string(f.get(d, "fluent", where, source), f"{where}.fluent", source)
        over = f.string(d.get("over"), f"{where}.over", source, optional=True)
        for key, v in (("fluent", fluent), ("over", over)):
            if v is not None and v not in names:
                f.fail(source, f"{where}.{key}", f"unknown fluent {v!r}")
        t = f.number(f.get(d, "threshold", where, source), f"{where}.threshold", source,
                     -MAX_FLUENT_MAGNITUDE, MAX_FLUENT_MAGNITUDE)
        if round(t, THRESHOLD_DIGITS) != t:
            f.fail(source, f"{where}.threshold", f"must have at most {THRESHOLD_DIGITS} "
                                                 f"decimal places, got {t!r}")
        raw = f.array(f.get(d, "parts", where, source), f"{where}.parts", source)
        if len(raw) != len(REGIME_PARTS):
            f.fail(source, f"{where}.parts", f"expected {len(REGIME_PARTS)} parts "
                                             f"({', '.join(REGIME_PARTS)}), got {len(raw)}")
        parts = []
        for i, (p, want) in enumerate(zip(raw, REGIME_PARTS)):
            w = f"{where}.parts[{i}]"
            f.obj(p, w, source)
            name = f.string(f.get(p, "name", w, source), f"{w}.name", source)
            if name != want:
                f.fail(source, f"{w}.name", f"expected {want!r}, got {name!r}")

            def vec(key, lo=-MAX_FLUENT_MAGNITUDE, p=p, w=w):
                return f.numbers(f.get(p, key, w, source), f"{w}.{key}", source, m, lo,
                                 MAX_FLUENT_MAGNITUDE)
            parts.append(RegimePart(name, vec("intercept"), vec("slope"), vec("std", 0.0),
                                    f.integer(f.get(p, "members", w, source),
                                              f"{w}.members", source, 0),
                                    dict(f.obj(p.get("selection") or {}, f"{w}.selection",
                                               source))))
        return cls(fluent, over, t, tuple(parts),
                   dict(f.obj(d.get("report") or {}, f"{where}.report", source)))


class OperatorModel:
    """The learned operators, how to assign a transition to one, and the demonstrations'
    statistics a goal needs. Made by ``OperatorLearner.fit``; saved with ``save``."""

    def __init__(self, *, units, scales, epsilon, operators, features, selection,
                 demonstrations, training, hyperparameters, notes=()):
        self.scales = scales
        self.fluent_names = scales.fluent_names
        self.units = list(units)
        self.epsilon = float(epsilon)
        self.operators = list(operators)
        self.features = {k: float(v) if k == "start_weight" else str(v) if k == "cluster_on"
                         else np.asarray(v, float) for k, v in features.items()}
        self.features.setdefault("cluster_on", "changes")
        self.selection = dict(selection)
        self.demonstrations = {k: (np.asarray(v, float) if k != "goal_fluents" else list(v))
                               for k, v in demonstrations.items()}
        self.training = dict(training)
        self.hyperparameters = dict(hyperparameters)
        self.notes = list(notes)
        for op in self.operators:
            if op.scales is not scales or op.epsilon != self.epsilon:
                raise ModelError(f"operator {op.name!r} was made with other scales or another "
                                 "epsilon than its model's")
        response = (scales.sleeve_response if scales.sleeve_response_fixed
                    else self._sleeve_response())
        if response != scales.sleeve_response:      # the scales its operators' laws make
            self.scales = scales = replace(scales, sleeve_response=response)
            self.operators = [replace(op, scales=scales) for op in self.operators]
        names = [op.name for op in self.operators]
        if len(set(names)) != len(names):
            raise ModelError(f"operator names are not unique: {names}")

    def _sleeve_response(self):
        """``FluentScales.sleeve_response`` of the operators: their sleeve folds in model
        order (the demonstrations'), one per sleeve of a garment with sleeves (the last
        again where the model has fewer sleeve folds), each law ``dz = a + b z`` (the one law of
        an operator split in regimes) composed from z = 1 with an extra eps each. None
        without a body ratio or sleeve folds."""
        sleeve = [(op.effect_intercept, op.effect_slope) for op in self.operators
                  if in_group(op.name, "sleeve")]
        return sleeve_response(sleeve, self.fluent_names, self.scales.body_ratio)

    # -- lookup ---------------------------------------------------------------------------
    def __len__(self):
        return len(self.operators)

    def __iter__(self):
        return iter(self.operators)

    def __getitem__(self, i):
        return self.operators[i]

    @property
    def names(self):
        return [op.name for op in self.operators]

    @property
    def n_fluents(self):
        return len(self.fluent_names)

    def operator(self, name):
        for op in self.operators:
            if op.name == name:
                return op
        raise ModelError(f"no operator {name!r} (known: {', '.join(self.names)})")

    def as_state(self, state):
        """A fluent vector from an array or a {fluent: value} dict, checked."""
        if isinstance(state, dict):
            missing = [n for n in self.fluent_names if n not in state]
            unknown = [n for n in state if n not in self.fluent_names]
            if missing or unknown:
                raise DataError(f"state: missing fluents {missing}, unknown fluents {unknown}")
            state = [state[n] for n in self.fluent_names]
        x = np.asarray(state, float)
        if x.shape[-1:] != (self.n_fluents,):
            raise DataError(f"a state has {x.shape[-1] if x.ndim else 1} fluents; the operator "
                            f"model has {self.n_fluents} ({', '.join(self.fluent_names)})")
        if not np.all(np.isfinite(x)):
            raise DataError("a fluent value is NaN or infinite")
        return x

    # -- assignment (no labels) -----------------------------------------------------------
    def embed(self, start, delta):
        """The clustering's feature space: [w_d * z(dF), start_weight * w_s * z(F_start)],
        or, clustered on the extents' log ratios, their z."""
        f = self.features
        start, delta = np.atleast_2d(self.as_state(start)), np.atleast_2d(self.as_state(delta))
        if f["cluster_on"] == "extent_ratios":
            R = extent_log_ratios(start, start + delta, self.fluent_names)
            return (R - f["ratio_mean"]) / f["ratio_scale"]
        zd = f["delta_weights"] * (delta - f["delta_mean"]) / f["delta_scale"]
        zs = f["start_weights"] * (start - f["start_mean"]) / f["start_scale"]
        return np.hstack([zd, f["start_weight"] * zs])

    def assign(self, start, delta):
        """Index of the operator whose cluster centre is nearest to each transition."""
        z = self.embed(start, delta)
        c = self.features["centres"]
        d2 = ((z[:, None, :] - c[None, :, :]) ** 2).sum(axis=-1)
        return np.argmin(d2, axis=1)

    def assign_transitions(self, trans):
        return self.assign(trans.start, trans.delta)

    # -- for the planner ------------------------------------------------------------------
    @property
    def relative_fluents(self):
        return self.scales.relative_fluents

    def applicable(self, state, epsilon=None, flat=None):
        """Operators whose precondition region holds the state."""
        x = self.as_state(state)
        return [op for op in self.operators if op.in_region(x, epsilon, flat)]

    def precondition_costs(self, state, flat=None):
        x = self.as_state(state)
        return np.array([op.precondition_cost(x, flat) for op in self.operators])

    def apply(self, state, name, flat=None):
        return self.operator(name).apply(self.as_state(state), flat)

    def occurrence_limits(self):
        """{operator: the most times it occurs in one training demonstration}: what the
        data support of repeating a fold (``Operator.max_occurrences``)."""
        return {op.name: op.max_occurrences for op in self.operators}

    def sleeves_first(self):
        """How the training demonstrations order their sleeve folds, from the operators'
        members ("V:F-V:F"): {"videos": demonstrations with a sleeve fold and another
        fold, "agree": those in which every sleeve fold starts before every other fold,
        "holds": whether at least ``SLEEVES_FIRST_SUPPORT`` of them (and ``MIN_ORDER_VIDEOS``
        or more) agree}. Where it holds, the domain lets a fold other than a sleeve fold
        start only once every sleeve is folded (``domain.problem.resources``)."""
        starts = {}
        for op in self.operators:
            sleeve = in_group(op.name, "sleeve")
            for m in op.members:
                v, f = str(m).split("-", 1)[0].split(":", 1)
                starts.setdefault(v, ([], []))[0 if sleeve else 1].append(int(f))
        both = [(s, o) for s, o in starts.values() if s and o]
        agree = sum(max(s) < min(o) for s, o in both)
        return {"videos": len(both), "agree": int(agree),
                "holds": bool(len(both) >= MIN_ORDER_VIDEOS
                              and agree >= SLEEVES_FIRST_SUPPORT * len(both))}

    # -- persistence ----------------------------------------------------------------------
    def to_dict(self):
        f = self.features
        return {
            "fluent_names": self.fluent_names,
            "units": self.units,
            "epsilon": self.epsilon,
            "scales": self.scales.to_dict(),
            "operators": [op.to_dict() for op in self.operators],
            "features": {"start_weight": f["start_weight"], "cluster_on": f["cluster_on"],
                         **{k: f[k].tolist() for k in FEATURE_VECTORS + ("centres",)
                            + (RATIO_VECTORS if f["cluster_on"] == "extent_ratios" else ())}},
            "selection": self.selection,
            "demonstrations": {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                               for k, v in self.demonstrations.items()},
            "training": self.training,
            "hyperparameters": self.hyperparameters,
            "notes": self.notes,
        }

    def save(self, path):
        return write_json(path, self.to_dict(), SCHEMA, VERSION)

    @classmethod
    def from_dict(cls, doc, source="<dict>"):
        """The model of an operator-model document; every field is checked and a
        SchemaError names the file and the field."""
        f = fields
        f.obj(doc, "", source)
        names = f.strings(f.get(doc, "fluent_names", "", source), "fluent_names", source,
                          unique=True)
        m = len(names)
        if not m:
            f.fail(source, "fluent_names", "the model has no fluents")
        units = doc.get("units")
        units = [""] * m if units is None else f.strings(units, "units", source, m)
        sc = f.obj(f.get(doc, "scales", "", source), "scales", source)
        rel = f.strings(sc.get("relative_fluents", []), "scales.relative_fluents", source,
                        allowed=names)
        body = None
        if sc.get("body_ratio") is not None:       # absent in older files: no body reference
            b = f.obj(sc["body_ratio"], "scales.body_ratio", source)
            f.strings(list(b), "scales.body_ratio", source, allowed=rel)
            body = {n: f.number(v, f"scales.body_ratio.{n}", source, MIN_BODY_RATIO,
                                 FLAT_CEILING)
                    for n, v in b.items()}
        response = None
        if sc.get("sleeve_response") is not None:   # a refined model's, kept as fitted
            r = f.obj(sc["sleeve_response"], "scales.sleeve_response", source)
            f.strings(list(r), "scales.sleeve_response", source, allowed=list(body or ()))
            response = {}
            for n, v in r.items():
                ab = f.numbers(v, f"scales.sleeve_response.{n}", source, 2,
                               -MAX_FLUENT_MAGNITUDE, MAX_FLUENT_MAGNITUDE)
                response[n] = (float(ab[0]), float(ab[1]))
        scales = FluentScales(fluent_names=names, relative=[n in rel for n in names],
                              body_ratio=body or None, sleeve_response=response,
                              sleeve_response_fixed=response is not None, **{
            k: f.numbers(f.get(sc, k, "scales", source), f"scales.{k}", source, m, 0,
                         MAX_FLUENT_MAGNITUDE) for k in ("start_std", "start_range", "delta_std")})
        epsilon = f.number(f.get(doc, "epsilon", "", source), "epsilon", source, 0, MAX_EPSILON)
        ops = [Operator.from_dict(d, scales, epsilon, f"operators[{i}]", source)
               for i, d in enumerate(f.array(f.get(doc, "operators", "", source), "operators",
                                             source))]
        if not ops:
            f.fail(source, "operators", "the operator model has no operators")
        k = len(ops)
        feat = f.obj(f.get(doc, "features", "", source), "features", source)
        features = {"start_weight": f.number(f.get(feat, "start_weight", "features", source),
                                             "features.start_weight", source, 0)}
        for key in FEATURE_VECTORS:
            features[key] = f.numbers(f.get(feat, key, "features", source), f"features.{key}",
                                      source, m, -MAX_FLUENT_MAGNITUDE, MAX_FLUENT_MAGNITUDE)
        for key in ("delta_scale", "start_scale"):
            if np.any(features[key] <= 0):
                f.fail(source, f"features.{key}", "scales must be > 0")
        on = feat.get("cluster_on", "changes")
        if on not in CLUSTER_ON:
            f.fail(source, "features.cluster_on", f"must be one of {CLUSTER_ON}, got {on!r}")
        features["cluster_on"] = on
        width = 2 * m
        if on == "extent_ratios":
            width = N_RATIOS
            for key in RATIO_VECTORS:
                features[key] = f.numbers(f.get(feat, key, "features", source),
                                          f"features.{key}", source, N_RATIOS,
                                          -MAX_FLUENT_MAGNITUDE, MAX_FLUENT_MAGNITUDE)
            if np.any(features["ratio_scale"] <= 0):
                f.fail(source, "features.ratio_scale", "scales must be > 0")
            missing = [n for n in EXTENT_FLUENTS if n not in names]
            if missing:
                f.fail(source, "features.cluster_on", "extent_ratios needs the fluents "
                       f"{', '.join(EXTENT_FLUENTS)}; the model lacks {', '.join(missing)}")
        features["centres"] = f.matrix(f.get(feat, "centres", "features", source),
                                       "features.centres", source, (k, width))
        demo = f.obj(f.get(doc, "demonstrations", "", source), "demonstrations", source)
        demonstrations = {key: f.numbers(f.get(demo, key, "demonstrations", source),
                                         f"demonstrations.{key}", source, m,
                                         -MAX_FLUENT_MAGNITUDE, MAX_FLUENT_MAGNITUDE)
                          for key in DEMONSTRATION_VECTORS}
        for key in SUPPORT_VECTORS:       # version 2
            if key in demo:
                demonstrations[key] = f.numbers(demo[key], f"demonstrations.{key}", source, m,
                                                -MAX_FLUENT_MAGNITUDE, MAX_FLUENT_MAGNITUDE)
        demonstrations["goal_fluents"] = f.strings(
            f.get(demo, "goal_fluents", "demonstrations", source),
            "demonstrations.goal_fluents", source, allowed=names)
        selection = _selection(f.get(doc, "selection", "", source), source)
        training = _training(f.get(doc, "training", "", source), source)
        hyper = f.obj(doc.get("hyperparameters", {}), "hyperparameters", source)
        notes = f.strings(doc.get("notes", []), "notes", source)
        try:
            return cls(units=units, scales=scales, epsilon=epsilon, operators=ops,
                       features=features, selection=selection, demonstrations=demonstrations,
                       training=training, hyperparameters=hyper, notes=notes)
        except ModelError as exc:
            f.fail(source, "operators", str(exc))


def _selection(sel, source):
    """How k was chosen, as ``report.model_lines`` reads it."""
    f = fields
    f.obj(sel, "selection", source)
    mode = f.get(sel, "mode", "selection", source)
    if mode not in ("auto", "fixed", "fallback"):
        f.fail(source, "selection.mode", f"expected auto, fixed or fallback, got "
                                         f"{f.describe(mode)}")
    f.integer(f.get(sel, "k", "selection", source), "selection.k", source, 1)
    if mode == "auto":
        f.string(f.get(sel, "criterion", "selection", source), "selection.criterion", source)
        for k, v in f.obj(f.get(sel, "scores", "selection", source), "selection.scores",
                          source).items():
            f.number(v, f"selection.scores.{k}", source)
        if "larger_is_better" in sel:
            f.boolean(sel["larger_is_better"], "selection.larger_is_better", source)
    return dict(sel)


def _training(tr, source):
    """What the model was trained on, as the CLI, the report and the planner read it."""
    f = fields
    f.obj(tr, "training", source)
    f.integers(f.get(tr, "videos", "training", source), "training.videos", source, lo=0)
    f.integer(f.get(tr, "n_transitions", "training", source), "training.n_transitions",
              source, 0)
    eps = f.obj(f.get(tr, "epsilon", "training", source), "training.epsilon", source)
    f.string(f.get(eps, "mode", "training.epsilon", source), "training.epsilon.mode", source)
    f.string(tr.get("source"), "training.source", source, optional=True)
    return dict(tr)


def load_operators(path) -> OperatorModel:
    doc = read_json(path, SCHEMA, (1, 2, 3, 4, VERSION))
    return OperatorModel.from_dict(doc, source=str(Path(path)))

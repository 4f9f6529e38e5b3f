"""Operator and OperatorModel: what the learner found, and what the planner uses.

An operator u (paper section 4) is a cluster of demonstrated transitions. It carries

- ``relevant`` — the binary mask W over the fluents (see ``relevance.py``);
- ``example`` — the representative example pg_u, F_start of the medoid member;
- the precondition cost ``||W (pg - pg_u) / s||_2``, with s the standard deviation of each
  fluent over the training start states, so every fluent counts in its own spread;
- the precondition probability ``P(X = pg | u) = exp(-cost^2 / (2 tau_u^2))``, tau_u the
  root-mean-square cost of u's own members (1 at pg_u, e^-1/2 at a typical member);
- a precondition region: the box of the members' start values on the relevant fluents,
  widened on each side by epsilon times the fluent's range over the training start states
  (``in_region``); fluents outside W are unconstrained;
- the effect: mean dF of its members (``apply`` adds it to a state) and its spread (std).

The spreads of the fluents over the training transitions (``FluentScales``: start_std,
start_range, delta_std, as the JSON names them) and epsilon belong to the model; each of its
operators is made with a reference to them, nothing is filled in afterwards.

The model saves and loads as JSON (schema ``deductive-fold/operator-model``).
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..artifacts import read_json, write_json
from ..errors import DataError, ModelError, SchemaError

SCHEMA = "deductive-fold/operator-model"
VERSION = 1
# per-fluent vectors of the model file's "features" (the clustering's StandardScaler
# mean_/scale_ and weights of dF and F_start) and "demonstrations"
FEATURE_VECTORS = ("delta_mean", "delta_scale", "delta_weights", "start_mean", "start_scale",
                   "start_weights")
DEMONSTRATION_VECTORS = ("final_mean", "final_std", "state_std")


def _require(doc, part, keys):
    """KeyError/TypeError (made a SchemaError by the reader) unless ``doc[part]`` is an
    object holding ``keys``."""
    if not isinstance(doc[part], dict):
        raise TypeError(f"{part} is not an object")
    missing = [k for k in keys if k not in doc[part]]
    if missing:
        raise KeyError(f"{part} lacks {', '.join(missing)}")


@dataclass(frozen=True, eq=False)
class FluentScales:
    """How much each fluent varies over the training transitions; one per OperatorModel,
    shared by its operators. A scale of 0 marks a constant fluent."""
    fluent_names: list
    start_std: np.ndarray       # std of F_start: the precondition cost's s
    start_range: np.ndarray     # max - min of F_start: the unit of epsilon
    delta_std: np.ndarray       # std of dF: how far an operator moves a fluent, relatively
    s: np.ndarray = field(init=False, repr=False)   # start_std, 1 where 0: the cost's divisor

    def __post_init__(self):
        object.__setattr__(self, "fluent_names", [str(n) for n in self.fluent_names])
        m = len(self.fluent_names)
        for key in ("start_std", "start_range", "delta_std"):
            v = np.asarray(getattr(self, key), float)
            if v.shape != (m,):
                raise ValueError(f"scales.{key} has shape {v.shape}, expected ({m},)")
            v.setflags(write=False)
            object.__setattr__(self, key, v)
        object.__setattr__(self, "s", self.nonzero("start_std"))

    def nonzero(self, key):
        """The scale ``key`` with 1 for a constant fluent (it is never relevant, and a
        change of it counts in the fluent's own units)."""
        v = getattr(self, key)
        return np.where(v > 0, v, 1.0)

    def to_dict(self):
        return {k: getattr(self, k).tolist() for k in ("start_std", "start_range", "delta_std")}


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
    cost_scale: float             # tau_u: RMS precondition cost of the members
    scales: FluentScales = field(repr=False)   # the model's (the cost's s, epsilon's unit)
    epsilon: float = field(repr=False)         # the model's widening of the region
    member_labels: list = None    # labels of the members when labels were given (judging only)
    notes: list = field(default_factory=list)   # degenerate cases and their fallbacks

    @property
    def fluent_names(self):
        return self.scales.fluent_names

    # -- what it needs --------------------------------------------------------------------
    @property
    def n_members(self):
        return len(self.members)

    @property
    def relevant_fluents(self):
        return [n for n, w in zip(self.fluent_names, self.relevant) if w]

    @property
    def changed_fluents(self):
        """Fluents whose change defines the operator (part of W)."""
        return [n for n, w in zip(self.fluent_names, self.change) if w]

    def _states(self, state):
        x = np.asarray(state, float)
        if x.shape[-1] != len(self.example):
            raise DataError(f"a state has {x.shape[-1]} fluents; operator {self.name!r} "
                            f"expects {len(self.example)}")
        return x

    def precondition_cost(self, state):
        """||W (pg - pg_u) / s||_2: 0 at the example; a scalar per state."""
        x = self._states(state)
        d = np.where(self.relevant, (x - self.example) / self.scales.s, 0.0)
        return np.sqrt(np.sum(d * d, axis=-1))

    def precondition_probability(self, state):
        """P(X = pg | u) = exp(-cost^2 / (2 tau_u^2)), in (0, 1]."""
        c = self.precondition_cost(state) / self.cost_scale
        return np.exp(-0.5 * c * c)

    def region(self, epsilon=None):
        """(lo, hi) of the precondition region over all fluents; -inf/inf outside W."""
        eps = self.epsilon if epsilon is None else float(epsilon)
        pad = eps * self.scales.start_range
        lo = np.where(self.relevant, self.start_min - pad, -np.inf)
        hi = np.where(self.relevant, self.start_max + pad, np.inf)
        return lo, hi

    def in_region(self, state, epsilon=None):
        """Whether a state lies in the (epsilon-widened) precondition region."""
        x = self._states(state)
        lo, hi = self.region(epsilon)
        return np.all((x >= lo) & (x <= hi), axis=-1)

    # -- what it does ---------------------------------------------------------------------
    @property
    def effect(self):
        """The predicted change dF (the members' mean)."""
        return self.effect_mean

    @property
    def spread(self):
        return self.effect_std

    def apply(self, state):
        """The predicted next state: state + mean dF."""
        return self._states(state) + self.effect_mean

    def describe_effect(self, k=3):
        """The k largest changes relative to their spread, e.g. ``width -0.231``."""
        z = np.abs(self.effect_mean) / self.scales.nonzero("delta_std")
        order = [j for j in np.argsort(-z) if self.effect_mean[j] != 0][:k]
        return ", ".join(f"{self.fluent_names[j]} {self.effect_mean[j]:+.3g}" for j in order)

    # -- persistence ----------------------------------------------------------------------
    def to_dict(self):
        names = self.fluent_names
        return {
            "name": self.name,
            "members": list(self.members),
            "member_labels": None if self.member_labels is None else list(self.member_labels),
            "relevant_fluents": [n for n, w in zip(names, self.relevant) if w],
            "agreeing_fluents": [n for n, w in zip(names, self.agree) if w],
            "changing_fluents": [n for n, w in zip(names, self.change) if w],
            "example": {"transition": self.example_ref, "start": self.example.tolist()},
            "precondition": {"start_min": self.start_min.tolist(),
                             "start_max": self.start_max.tolist(),
                             "cost_scale": float(self.cost_scale)},
            "effect": {"mean": self.effect_mean.tolist(), "std": self.effect_std.tolist()},
            "notes": list(self.notes),
        }

    @classmethod
    def from_dict(cls, d, scales, epsilon):
        names = scales.fluent_names

        def mask(key):
            unknown = [n for n in d[key] if n not in names]
            if unknown:
                raise ValueError(f"operator {d['name']!r}: {key} names unknown fluents {unknown}")
            return np.array([n in set(d[key]) for n in names])

        def vec(x):
            v = np.array(x, float)
            if v.shape != (len(names),) or not np.all(np.isfinite(v)):
                raise ValueError(f"operator {d['name']!r}: a vector has shape {v.shape} or "
                                 f"non-finite values; expected {len(names)} finite numbers")
            return v

        pre, eff = d["precondition"], d["effect"]
        return cls(name=str(d["name"]), members=list(d["members"]),
                   relevant=mask("relevant_fluents"), agree=mask("agreeing_fluents"),
                   change=mask("changing_fluents"), example=vec(d["example"]["start"]),
                   example_ref=str(d["example"]["transition"]), start_min=vec(pre["start_min"]),
                   start_max=vec(pre["start_max"]), effect_mean=vec(eff["mean"]),
                   effect_std=vec(eff["std"]), cost_scale=float(pre["cost_scale"]),
                   scales=scales, epsilon=float(epsilon), member_labels=d.get("member_labels"),
                   notes=list(d.get("notes", [])))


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
        self.features = {k: np.asarray(v, float) if k != "start_weight" else float(v)
                         for k, v in features.items()}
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
        names = [op.name for op in self.operators]
        if len(set(names)) != len(names):
            raise ModelError(f"operator names are not unique: {names}")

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
        """The clustering's feature space: [w_d * z(dF), start_weight * w_s * z(F_start)]."""
        f = self.features
        start, delta = np.atleast_2d(self.as_state(start)), np.atleast_2d(self.as_state(delta))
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
    def applicable(self, state, epsilon=None):
        """Operators whose precondition region holds the state."""
        x = self.as_state(state)
        return [op for op in self.operators if op.in_region(x, epsilon)]

    def precondition_costs(self, state):
        x = self.as_state(state)
        return np.array([op.precondition_cost(x) for op in self.operators])

    def apply(self, state, name):
        return self.operator(name).apply(self.as_state(state))

    # -- persistence ----------------------------------------------------------------------
    def to_dict(self):
        f = self.features
        return {
            "fluent_names": self.fluent_names,
            "units": self.units,
            "epsilon": self.epsilon,
            "scales": self.scales.to_dict(),
            "operators": [op.to_dict() for op in self.operators],
            "features": {"start_weight": f["start_weight"],
                         **{k: f[k].tolist() for k in FEATURE_VECTORS + ("centres",)}},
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
        try:
            _require(doc, "features", ("start_weight",) + FEATURE_VECTORS + ("centres",))
            _require(doc, "demonstrations", DEMONSTRATION_VECTORS + ("goal_fluents",))
            names = [str(n) for n in doc["fluent_names"]]
            sc = doc["scales"]
            scales = FluentScales(fluent_names=names, start_std=sc["start_std"],
                                  start_range=sc["start_range"], delta_std=sc["delta_std"])
            epsilon = float(doc["epsilon"])
            ops = [Operator.from_dict(d, scales, epsilon) for d in doc["operators"]]
            model = cls(units=doc.get("units") or [""] * len(names), scales=scales,
                        epsilon=epsilon, operators=ops, features=doc["features"],
                        selection=doc["selection"], demonstrations=doc["demonstrations"],
                        training=doc["training"],
                        hyperparameters=doc.get("hyperparameters", {}),
                        notes=doc.get("notes", []))
        except (KeyError, TypeError, ValueError, ModelError) as exc:
            raise SchemaError(f"malformed operator model ({type(exc).__name__}: {exc})",
                              source) from None
        m, k = len(names), len(ops)
        if not ops:
            raise SchemaError("operator model has no operators", source)
        f, demo = model.features, model.demonstrations
        shapes = {**{f"features.{key}": f[key].shape for key in FEATURE_VECTORS},
                  **{f"demonstrations.{key}": demo[key].shape for key in DEMONSTRATION_VECTORS}}
        for key, shape in shapes.items():
            if shape != (m,):
                raise SchemaError(f"{key} has shape {shape}, expected ({m},)", source)
        unknown = [n for n in demo["goal_fluents"] if n not in names]
        if unknown:
            raise SchemaError(f"demonstrations.goal_fluents names unknown fluents {unknown}",
                              source)
        if f["centres"].shape != (k, 2 * m):
            raise SchemaError(f"features.centres has shape {f['centres'].shape}, expected "
                              f"({k}, {2 * m})", source)
        if not np.isfinite(model.epsilon) or model.epsilon < 0:
            raise SchemaError(f"epsilon must be a finite number >= 0, got {model.epsilon}", source)
        for op in ops:
            if not (np.isfinite(op.cost_scale) and op.cost_scale > 0):
                raise SchemaError(f"operator {op.name!r}: cost_scale must be > 0", source)
            if np.any(op.start_min > op.start_max):
                raise SchemaError(f"operator {op.name!r}: start_min exceeds start_max", source)
        return model


def load_operators(path) -> OperatorModel:
    doc = read_json(path, SCHEMA, (VERSION,))
    return OperatorModel.from_dict(doc, source=str(Path(path)))

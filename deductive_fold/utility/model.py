"""UtilityModel: a scikit-learn-style estimator of the human utility over fluent states.

    model = UtilityModel().fit(table, videos)   # dense ranking, 6 knots, C=1, smoothness 10
    model.utility(table.state("31:0"))           # U of one state
    model.contributions(x)                       # lambda_j(f_j) of each fluent
    model.evaluator(names)(X)                    # U of many states, fast (a search's)
    model.save("utility.json"); load_utility("utility.json")

``kind="piecewise"`` is the paper's model (one piecewise-linear lambda per fluent).
``kind="linear"`` is the linear rankSVM baseline U = w . z on the same pairs.
"""

from pathlib import Path

import numpy as np
import scipy.sparse as sp
from sklearn.base import BaseEstimator

from .. import fields
from ..artifacts import read_json, write_json
from ..checks import check_integer, check_number, check_seed
from ..errors import DataError, ModelError
from ..table import MAX_FLUENT_MAGNITUDE, FluentTable
from . import basis
from .pairs import ranking_pairs
from .params import KINDS, MAX_C, RANKINGS, SOLVERS
from .solvers import solve_ranking_svm

SCHEMA = "deductive-fold/utility-model"
VERSION = 1
MAX_LAMBDA_VALUE = 1e9   # largest |lambda| at a knot a model file may hold (fits give < 1e5)
MIN_SPAN = 1e-12         # the normaliser's smallest range (basis.normaliser)
MIN_KNOT_GAP = 5e-10     # knots are rounded to 9 decimals (basis.knot_positions)


class UtilityModel(BaseEstimator):
    """Human utility U(pg) = sum_j lambda_j(f_j(pg)) learned from ranked demonstrations.

    Parameters
    ----------
    kind : "piecewise" (paper) or "linear" (rankSVM baseline).
    ranking : "dense" (all ordered pairs within a video) or "sparse" (first < last).
    n_knots : knots per lambda (piecewise kind).
    knots : "uniform" on the normalised range, or "quantile" of the training values.
    C : weight of the slack (larger: fewer violations, rougher lambdas).
    smoothness : weight of 1/2 ||second differences of each lambda's knot values||^2 in
        the objective (0: the increments alone are regularised, each knot on its own).
    pursuit : choose relevant fluents greedily by ranking pursuit (see ``pursuit.py``);
        False (default): every fluent (of ``fluents``) has a lambda.
    pursuit_tol : stop pursuit when the best next fluent removes fewer than this share of
        the training pairs' violations (and always when it removes none).
    max_fluents : upper bound on the fluents pursuit may choose.
    fluents : restrict the model to these fluent names (pursuit chooses among them).
    solver : "liblinear" (fast, default) or "cvxpy" (CLARABEL, the literal eq. 2).
    tol, seed : solver tolerance and seed (liblinear's coordinate order).

    The defaults (no pursuit, 6 knots, C = 1, smoothness 10) were chosen by
    ``benchmarks/utility_selection.py`` (cross-validation over whole videos; README).

    After ``fit``, ``tie_tolerance(phi)`` bounds how far each score difference phi . d can
    be from the exact optimum's, from the solver's duality gap (``solvers.py``): a
    comparison within it is a tie.
    """

    def __init__(self, kind="piecewise", ranking="dense", n_knots=6, knots="uniform", C=1.0,
                 smoothness=10.0, pursuit=False, pursuit_tol=0.01, max_fluents=None,
                 fluents=None, solver="liblinear", tol=1e-5, seed=0):
        self.kind = kind
        self.ranking = ranking
        self.n_knots = n_knots
        self.knots = knots
        self.C = C
        self.smoothness = smoothness
        self.pursuit = pursuit
        self.pursuit_tol = pursuit_tol
        self.max_fluents = max_fluents
        self.fluents = fluents
        self.solver = solver
        self.tol = tol
        self.seed = seed

    # -- fitting ------------------------------------------------------------------------
    def _check_params(self):
        if self.kind not in KINDS:
            raise ModelError(f"kind must be one of {KINDS}, got {self.kind!r}")
        if self.ranking not in RANKINGS:
            raise ModelError(f"ranking must be one of {RANKINGS}, got {self.ranking!r}")
        if self.solver not in SOLVERS:
            raise ModelError(f"solver must be one of {SOLVERS}, got {self.solver!r}")
        if self.knots not in basis.PLACEMENTS:
            raise ModelError(f"knots must be one of {basis.PLACEMENTS}, got {self.knots!r}")
        check_integer(self.n_knots, "n_knots", 2, basis.MAX_KNOTS, ModelError)
        check_number(self.C, "C", 0, MAX_C, lo_open=True, error=ModelError)
        check_number(self.smoothness, "smoothness", 0, error=ModelError)
        if not isinstance(self.pursuit, (bool, np.bool_)):
            raise ModelError(f"pursuit must be True or False, got {self.pursuit!r}")
        check_number(self.pursuit_tol, "pursuit_tol", 0, 1, hi_open=True, error=ModelError)
        if self.max_fluents is not None:
            check_integer(self.max_fluents, "max_fluents", 1, error=ModelError)
        if self.fluents is not None and (
                not isinstance(self.fluents, (list, tuple))
                or not all(isinstance(f, str) for f in self.fluents)
                or not len(self.fluents) or len(set(self.fluents)) != len(self.fluents)):
            raise ModelError(f"fluents must be a list of different fluent names, got "
                             f"{self.fluents!r}")
        check_number(self.tol, "tol", 0, 1, lo_open=True, error=ModelError)
        check_seed(self.seed, "seed", ModelError)

    def fit(self, table: FluentTable, videos=None):
        """Fit on the ranked key frames of ``videos`` (default: all) of ``table``."""
        self._check_params()
        videos = table.video_ids() if videos is None else list(videos)
        sub = table.subset(videos).check_rankable()
        names = list(self.fluents) if self.fluents else list(table.fluent_names)
        sub = sub.select_fluents(names)
        self.fluent_names_ = names
        self.units_ = list(sub.units)
        self.train_videos_ = [int(v) for v in videos]
        self.source_ = table.source
        self.lo_, self.hi_ = basis.normaliser(sub.values)
        z = basis.normalise(sub.values, self.lo_, self.hi_)
        if self.kind == "linear":
            self.knots_ = [np.array([0.0, 1.0]) for _ in names]
        else:
            self.knots_ = [basis.knot_positions(z[:, j], self.n_knots, self.knots)
                           for j in range(len(names))]
        self.extrapolate_ = self.kind == "linear"
        pairs = ranking_pairs(sub, ranking=self.ranking)
        blocks = self._pair_blocks(z, pairs)
        penalties = self._penalties()
        self.n_pairs_ = len(pairs)
        if self.pursuit:
            from .pursuit import ranking_pursuit
            self.selected_, self.pursuit_trace_, self.pursuit_stop_ = ranking_pursuit(
                blocks, names, C=self.C, tol=self.pursuit_tol, max_fluents=self.max_fluents,
                solver=self.solver, solver_tol=self.tol, seed=self.seed, penalties=penalties)
        else:
            self.selected_, self.pursuit_trace_, self.pursuit_stop_ = list(names), [], None
        sel = [names.index(s) for s in self.selected_]
        D = (sp.hstack([blocks[j] for j in sel], format="csr") if sel
             else sp.csr_matrix((len(pairs), 0)))
        d, info = solve_ranking_svm(D, C=self.C, solver=self.solver, tol=self.tol, seed=self.seed,
                                    P=self._penalty(sel))
        self.values_ = [np.zeros(len(t)) for t in self.knots_]
        offset = 0
        for j in sel:
            k = len(self.knots_[j]) - 1
            self.values_[j] = np.concatenate([[0.0], np.cumsum(d[offset:offset + k])])
            offset += k
        self.solver_info_ = info
        self.objective_ = info["objective"]
        self.train_violations_ = int(np.sum(D @ d <= 1e-12)) if D.shape[1] else len(pairs)
        return self

    def _penalties(self):
        """Per fluent, sqrt(smoothness) times the second differences of its knot values."""
        return [np.sqrt(self.smoothness) * basis.second_differences(t) for t in self.knots_]

    def _penalty(self, sel):
        """The smoothness rows P over the increments of the fluents ``sel`` (block diagonal)."""
        mats = [self._penalties()[j] for j in sel]
        return sp.block_diag(mats, format="csr") if mats else None

    def _pair_blocks(self, z, pairs):
        """Per fluent, the sparse (n_pairs, K-1) difference of ramp features later - earlier."""
        out = []
        for j, t in enumerate(self.knots_):
            R = basis.ramp_features(z[:, j], t, self.extrapolate_)
            out.append(sp.csr_matrix(R[pairs[:, 1]] - R[pairs[:, 0]]))
        return out

    # -- prediction -----------------------------------------------------------------------
    def _check_fitted(self):
        if not hasattr(self, "values_"):
            raise ModelError("the utility model is not fitted yet")

    def _as_matrix(self, X):
        self._check_fitted()
        if isinstance(X, FluentTable):
            missing = [n for n in self.fluent_names_ if n not in X.fluent_names]
            if missing:
                raise DataError(f"table lacks the model's fluents {missing}", X.source)
            X = X.select_fluents(self.fluent_names_).values
        X = np.asarray(X, float)
        one = X.ndim == 1
        X = np.atleast_2d(X)
        if X.shape[1] != len(self.fluent_names_):
            raise DataError(f"a state has {X.shape[1]} fluents; the model expects "
                            f"{len(self.fluent_names_)} ({', '.join(self.fluent_names_)})")
        if not np.all(np.isfinite(X)):
            raise DataError("a fluent value is NaN or infinite")
        if np.any(np.abs(X) > MAX_FLUENT_MAGNITUDE):
            raise DataError(f"a fluent value is beyond the largest fluent magnitude "
                            f"{MAX_FLUENT_MAGNITUDE:g}")
        return X, one

    def contributions(self, X):
        """lambda_j(f_j) of each fluent: (n, n_fluents), or (n_fluents,) for one state."""
        X, one = self._as_matrix(X)
        z = basis.normalise(X, self.lo_, self.hi_)
        C = np.column_stack([basis.evaluate_lambda(z[:, j], t, v, self.extrapolate_)
                             for j, (t, v) in enumerate(zip(self.knots_, self.values_))])
        return C[0] if one else C

    def evaluator(self, fluent_names=None):
        """The model's fast U for many states whose columns are ``fluent_names`` (default:
        the model's), without input checks: a ``UtilityEvaluator`` (``evaluator.py``)."""
        from .evaluator import UtilityEvaluator

        return UtilityEvaluator(self, fluent_names)

    def features(self, X):
        """Ramp features of the chosen fluents, (n, p): U(x) = features(x) . d with d the
        fit's increments, so a comparison's score difference is phi . d for phi a signed
        sum of feature rows (``tie_tolerance``)."""
        X, _ = self._as_matrix(X)
        z = basis.normalise(X, self.lo_, self.hi_)
        cols = [basis.ramp_features(z[:, j], self.knots_[j], self.extrapolate_)
                for j in self._selected_columns()]
        return np.hstack(cols) if cols else np.zeros((len(X), 0))

    def _selected_columns(self):
        return [self.fluent_names_.index(s) for s in self.selected_]

    def tie_tolerance(self, phi):
        """Per row of ``phi`` (differences of ``features`` rows), the largest amount by
        which phi . d can differ from the exact optimum's: ||R^-T phi|| sqrt(2 gap) from
        the fit's duality gap, plus a float floor. Within it a comparison is a tie."""
        from .solvers import penalty_factor, score_bound

        sel = self._selected_columns()
        p = sum(len(self.knots_[j]) - 1 for j in sel)
        R = penalty_factor(self._penalty(sel), p)
        return score_bound(phi, R, float(self.solver_info_.get("radius", 0.0)))

    def utility(self, X):
        """U of each state (scalar for one state)."""
        c = self.contributions(X)
        return float(c.sum()) if c.ndim == 1 else c.sum(axis=1)

    predict = utility

    def gain(self, before, after):
        """Utility gain of a transition, and the per-fluent contributions to it."""
        contrib = self.contributions(after) - self.contributions(before)
        return float(np.sum(contrib)), contrib

    def gibbs(self, X, temperature=1.0):
        """p(pg) proportional to exp(U(pg) / T) over the given states."""
        u = np.atleast_1d(self.utility(X)) / float(temperature)
        e = np.exp(u - u.max())
        return e / e.sum()

    def score(self, table, videos=None):
        """Dense pairwise accuracy on ``videos`` of ``table`` (sklearn's score convention)."""
        from .evaluate import dense_pairwise_accuracy
        return dense_pairwise_accuracy(self, table, videos)

    # -- persistence ----------------------------------------------------------------------
    def to_dict(self):
        self._check_fitted()
        return {
            "kind": self.kind,
            "hyperparameters": {k: v for k, v in self.get_params().items()},
            "fluent_names": self.fluent_names_,
            "units": self.units_,
            "normalisation": {"method": "min-max over training key frames",
                              "lo": self.lo_.tolist(), "hi": self.hi_.tolist()},
            "selected_fluents": self.selected_,
            "pursuit_trace": self.pursuit_trace_,
            "pursuit_stop": self.pursuit_stop_,
            "lambdas": [{"fluent": n, "knots": t.tolist(), "values": v.tolist(),
                         "extrapolate": bool(self.extrapolate_)}
                        for n, t, v in zip(self.fluent_names_, self.knots_, self.values_)],
            "training": {"source": self.source_, "videos": self.train_videos_,
                         "n_pairs": self.n_pairs_, "violations": self.train_violations_,
                         "objective": self.objective_,
                         "solver": {k: v for k, v in self.solver_info_.items()}},
        }

    def save(self, path):
        return write_json(path, self.to_dict(), SCHEMA, VERSION)

    @classmethod
    def from_dict(cls, doc, source="<dict>"):
        """The model of a utility-model document; every field the model uses is checked
        and a SchemaError names the file and the field (``_fields_from_dict``)."""
        model = cls.__new__(cls)
        _fields_from_dict(model, doc, source)
        return model


def _fields_from_dict(model, doc, source):
    f = fields
    f.obj(doc, "", source)
    hp = dict(f.obj(f.get(doc, "hyperparameters", "", source), "hyperparameters", source))
    unknown = sorted(set(hp) - set(UtilityModel._get_param_names()))
    if unknown:
        f.fail(source, "hyperparameters", f"unknown {', '.join(map(str, unknown))[:80]}")
    hp.setdefault("smoothness", 0.0)     # files written before it existed had none
    if isinstance(hp.get("fluents"), list):
        hp["fluents"] = list(hp["fluents"])
    UtilityModel.__init__(model, **hp)
    try:
        model._check_params()
    except ModelError as exc:
        f.fail(source, "hyperparameters", str(exc))
    if f.get(doc, "kind", "", source) != model.kind:
        f.fail(source, "kind", f"{f.describe(doc['kind'])} differs from hyperparameters.kind "
                               f"{model.kind!r}")
    names = f.strings(f.get(doc, "fluent_names", "", source), "fluent_names", source,
                      unique=True)
    n = len(names)
    if not n:
        f.fail(source, "fluent_names", "the model has no fluents")
    if model.fluents is not None and list(model.fluents) != names:
        f.fail(source, "fluent_names", f"differ from hyperparameters.fluents {model.fluents}")
    model.fluent_names_ = names
    units = f.get(doc, "units", "", source, None)
    model.units_ = [""] * n if units is None else f.strings(units, "units", source, n)
    norm = f.obj(f.get(doc, "normalisation", "", source), "normalisation", source)
    big = MAX_FLUENT_MAGNITUDE
    model.lo_ = f.numbers(f.get(norm, "lo", "normalisation", source), "normalisation.lo",
                          source, n, -big, big)
    model.hi_ = f.numbers(f.get(norm, "hi", "normalisation", source), "normalisation.hi",
                          source, n, -big, big)
    bad = np.flatnonzero(~(model.hi_ - model.lo_ > MIN_SPAN))
    if len(bad):
        f.fail(source, "normalisation", f"hi must exceed lo by more than {MIN_SPAN:g} for "
                                        f"every fluent; not for {names[bad[0]]!r}")
    lams = f.array(f.get(doc, "lambdas", "", source), "lambdas", source)
    order = [f.get(f.obj(d, f"lambdas[{i}]", source), "fluent", f"lambdas[{i}]", source)
             for i, d in enumerate(lams)]
    if order != names:
        f.fail(source, "lambdas", f"are for the fluents {order} but fluent_names are "
                                  f"{names}")
    model.knots_, model.values_, extrapolate = [], [], []
    for i, (name, d) in enumerate(zip(names, lams)):
        w = f"lambdas[{i}]"
        t = f.numbers(f.get(d, "knots", w, source), f"{w}.knots", source)
        if not (2 <= len(t) <= basis.MAX_KNOTS and t[0] == 0 and t[-1] == 1
                and np.all(np.diff(t) >= MIN_KNOT_GAP)):
            f.fail(source, f"{w}.knots", f"lambda of {name!r} has bad knots (it needs 2 to "
                                         f"{basis.MAX_KNOTS}, increasing from 0 to 1 on the "
                                         "normalised fluent)")
        v = f.numbers(f.get(d, "values", w, source), f"{w}.values", source, len(t),
                      -MAX_LAMBDA_VALUE, MAX_LAMBDA_VALUE)
        model.knots_.append(t)
        model.values_.append(v)
        extrapolate.append(f.boolean(f.get(d, "extrapolate", w, source), f"{w}.extrapolate",
                                     source))
    model.extrapolate_ = model.kind == "linear"
    if any(e != model.extrapolate_ for e in extrapolate):
        f.fail(source, "lambdas", f"a {model.kind} model's lambdas "
                                  f"{'extrapolate' if model.extrapolate_ else 'are constant'} "
                                  "beyond their knots")
    model.selected_ = f.strings(f.get(doc, "selected_fluents", "", source), "selected_fluents",
                                source, unique=True, allowed=names)
    trace = f.array(f.get(doc, "pursuit_trace", "", source, []), "pursuit_trace", source)
    for i, t in enumerate(trace):
        w = f"pursuit_trace[{i}]"
        f.integer(f.get(t, "step", w, source), f"{w}.step", source, 1)
        f.string(f.get(t, "fluent", w, source), f"{w}.fluent", source)
        f.integer(f.get(t, "violations", w, source), f"{w}.violations", source, 0)
        f.integer(f.get(t, "n_pairs", w, source), f"{w}.n_pairs", source, 1)
        f.number(f.get(t, "objective", w, source), f"{w}.objective", source)
    model.pursuit_trace_ = list(trace)
    stop = doc.get("pursuit_stop")
    model.pursuit_stop_ = None if stop is None else dict(f.obj(stop, "pursuit_stop", source))
    tr = f.obj(f.get(doc, "training", "", source), "training", source)
    model.source_ = f.string(tr.get("source"), "training.source", source, optional=True)
    model.train_videos_ = f.integers(f.get(tr, "videos", "training", source),
                                     "training.videos", source, lo=0)
    model.n_pairs_ = f.integer(f.get(tr, "n_pairs", "training", source), "training.n_pairs",
                               source, 0)
    model.train_violations_ = f.integer(f.get(tr, "violations", "training", source),
                                        "training.violations", source, 0)
    model.objective_ = f.number(f.get(tr, "objective", "training", source),
                                "training.objective", source)
    model.solver_info_ = dict(f.obj(tr.get("solver", {}), "training.solver", source))
    if "radius" in model.solver_info_:        # the duality gap's bound (tie_tolerance)
        f.number(model.solver_info_["radius"], "training.solver.radius", source, 0)
    return model


def load_utility(path) -> UtilityModel:
    doc = read_json(path, SCHEMA, (VERSION,))
    return UtilityModel.from_dict(doc, source=str(Path(path)))

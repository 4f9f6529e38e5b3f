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

from ..artifacts import read_json, write_json
from ..errors import DataError, ModelError, SchemaError
from ..table import FluentTable
from . import basis
from .pairs import RANKINGS, ranking_pairs
from .solvers import SOLVERS, solve_ranking_svm

SCHEMA = "deductive-fold/utility-model"
VERSION = 1
KINDS = ("piecewise", "linear")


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
        if not (isinstance(self.n_knots, (int, np.integer)) and self.n_knots >= 2):
            raise ModelError(f"n_knots must be an integer >= 2, got {self.n_knots!r}")
        if not (np.isfinite(self.C) and self.C > 0):
            raise ModelError(f"C must be a positive number, got {self.C!r}")
        if not (np.isfinite(self.smoothness) and self.smoothness >= 0):
            raise ModelError(f"smoothness must be a number >= 0, got {self.smoothness!r}")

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
        try:
            hp = dict(doc["hyperparameters"])
            hp.setdefault("smoothness", 0.0)     # files written before it existed had none
            if hp.get("fluents") is not None:
                hp["fluents"] = list(hp["fluents"])
            model = cls(**hp)
            model.fluent_names_ = list(doc["fluent_names"])
            model.units_ = list(doc.get("units") or [""] * len(model.fluent_names_))
            model.lo_ = np.array(doc["normalisation"]["lo"], float)
            model.hi_ = np.array(doc["normalisation"]["hi"], float)
            lams = {d["fluent"]: d for d in doc["lambdas"]}
            model.knots_ = [np.array(lams[n]["knots"], float) for n in model.fluent_names_]
            model.values_ = [np.array(lams[n]["values"], float) for n in model.fluent_names_]
            model.extrapolate_ = bool(doc["lambdas"][0]["extrapolate"]) if doc["lambdas"] else False
            model.selected_ = list(doc["selected_fluents"])
            model.pursuit_trace_ = list(doc.get("pursuit_trace", []))
            model.pursuit_stop_ = doc.get("pursuit_stop")
            tr = doc["training"]
            model.source_ = tr.get("source")
            model.train_videos_ = list(tr["videos"])
            model.n_pairs_ = int(tr["n_pairs"])
            model.train_violations_ = int(tr["violations"])
            model.objective_ = float(tr["objective"])
            model.solver_info_ = dict(tr.get("solver", {}))
        except (KeyError, TypeError, ValueError) as exc:
            raise SchemaError(f"malformed utility model ({type(exc).__name__}: {exc})",
                              source) from None
        n = len(model.fluent_names_)
        if not (len(model.lo_) == len(model.hi_) == len(model.knots_) == n):
            raise SchemaError("utility model arrays do not match its fluent names", source)
        for name, t, v in zip(model.fluent_names_, model.knots_, model.values_):
            if len(t) < 2 or len(t) != len(v) or np.any(np.diff(t) <= 0):
                raise SchemaError(f"lambda of {name!r} has bad knots or values", source)
            if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
                raise SchemaError(f"lambda of {name!r} has non-finite numbers", source)
        return model


def load_utility(path) -> UtilityModel:
    doc = read_json(path, SCHEMA, (VERSION,))
    return UtilityModel.from_dict(doc, source=str(Path(path)))

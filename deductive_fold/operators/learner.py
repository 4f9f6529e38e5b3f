"""OperatorLearner: operators from clustered fluent changes (paper section 4, Figure 4).

    learner = OperatorLearner().fit(table, train_videos)          # no labels used
    model = learner.model_                                         # an OperatorModel
    learner = OperatorLearner().fit(table, train_videos, segments) # labels only name them

Features. Each transition (F_start, dF, F_end) between consecutive key frames becomes
``[w_d * z(dF), start_weight * w_s * z(F_start)]``: z standardises each fluent over the
training transitions (scikit-learn's StandardScaler). The weights ``w`` (``fluent_weights=
"decorrelate"``) divide each fluent by the square root of its summed squared correlation
with all fluents, so p perfectly correlated fluents (the seven Hu moments of one mask move
together) count as much as one fluent instead of outvoting the others.
``start_weight`` (0.5) lets where the fold starts count half as much as what it changes.

``cluster_on="extent_ratios"`` clusters on what a fold keeps of the garment's box instead:
``log(F_end / F_start)`` of width, of height and of their product (the box's area),
standardised (``extent_log_ratios``). A half fold keeps about 1/2 of the extent it folds, a
third fold 2/3, a sleeve fold most of both; ``benchmarks/third_folds.py`` measures how far
this sets the demonstrations' third folds apart (the horizontal ones: all 13 in one
cluster, with 7 halves), ``benchmarks/faithfulness.py --operators`` what the operators it
makes do in the cloth world (README, "Why no third fold").

Clustering. k-means (or Ward's agglomerative clustering) from scikit-learn. The number of
operators, unless given (``n_operators``), is the k in [k_min, k_max] with the best
``criterion`` (mean silhouette by default; Calinski-Harabasz or Davies-Bouldin on request),
all scikit-learn metrics. Labels are never looked at while clustering: passing segments only
names the operators afterwards (by majority mirror-merged label) and records the members'
labels for judging.

Per operator: W (``relevance.py``), the medoid as example pg_u, the precondition box and its
epsilon, the effect's mean and spread (``model.py``) and its state-dependent law
(``effects.py``). These are in model coordinates: each ``relative_fluents`` fluent
(width and height by default) of a transition is divided by its value in the first key
frame of its video, where the garment lies flat, so regions and effects carry across
garment sizes. The clustering itself sees the fluents as measured.

Regions. The precondition cost reads all of W; the region box (the planner's default
applicability) bounds only the fluents ``region_fluents`` names: "sizes" (default) the
fluents of W measured in a length unit (thickness; width and height relative to the flat
garment), "relevant" all of W. The shape fluents (symmetries, Hu moments) of W agree
across the members only because people fold one kind of garment in one order -- a half
fold came after the sleeves -- and a towel or a pair of pants lies outside every such box
although nothing stops folding it in half; sizes carry across garments, and what the sizes
cannot say (a sleeve still there to fold) the domain says with the garment's facts. An
operator whose W holds no size keeps W.

Epsilon. ``epsilon="auto"`` calibrates the widening of the precondition boxes without labels.
It is the smallest epsilon on a grid (0 to 0.5 of each fluent's range, step 0.025) under
which at least ``coverage`` (95%) of the training transitions pass two checks: (a) held out
(5-fold cross-validation over the training videos, boxes from the other folds' members),
the observed start state lies in the box of its operator; (b) replayed as a plan (each
training video's operators' effects chained from its initial state), the *predicted*
state satisfies each precondition. (b) is what a planner does with the model: a region that
only held the states seen would reject the states a plan predicts.

Degenerate data. A cluster with one member, a fluent with zero variance, or a data set whose
transitions are all equal do not fail: fewer than three distinct transitions give a single
operator; a constant fluent gets unit scale and is never relevant; a one-member operator
keeps every non-constant fluent relevant, a box that is its start state widened by epsilon,
zero spread, and tau_u = 1 (cost in units of the fluents' spread). Each such case is written
in ``notes_`` (and the model's notes), so the CLI can say so.
"""

import warnings
from dataclasses import replace

import numpy as np
from sklearn.base import BaseEstimator
from sklearn.cluster import AgglomerativeClustering, KMeans
from sklearn.exceptions import ConvergenceWarning
from sklearn.metrics import calinski_harabasz_score, davies_bouldin_score, silhouette_score
from sklearn.preprocessing import StandardScaler
from threadpoolctl import threadpool_limits

from ..checks import check_integer, check_number, check_seed
from ..errors import DataError, ModelError
from ..fluents import is_length_unit
from ..progress import progress
from .effects import MIN_MEMBERS, fit_effects, fit_effects_paired, partner_values
from .groups import in_group
from .labels import majority, mirror_merged
from .model import (
    FLAT_CEILING,
    MAX_EPSILON,
    MIN_BODY_RATIO,
    MIN_ORDER_VIDEOS,
    FluentScales,
    Operator,
    OperatorModel,
    extent_log_ratios,
)
from .params import (
    CLUSTER_ON,
    FLUENT_WEIGHTS,
    MAX_OPERATORS,
    MAX_START_WEIGHT,
    METHODS,
    REGION_FLUENTS,
    partner_index,
)
from .relevance import agreeing, relevance_mask, spread_scale
from .transitions import Transitions

CRITERIA = {
    # name (params.CRITERION_NAMES): (score function, larger is better)
    "silhouette": (silhouette_score, True),
    "calinski_harabasz": (calinski_harabasz_score, True),
    "davies_bouldin": (davies_bouldin_score, False),
}
EPSILON_GRID = np.round(np.arange(0.0, 0.5001, 0.025), 3)
MAX_TRANSITIONS = 10_000  # the clustering is quadratic in them (silhouette, ward)


def decorrelation_weights(z):
    """1 / sqrt(sum_k corr(j, k)^2) per column; a constant column gets weight 1."""
    z = np.asarray(z, float)
    if z.shape[0] < 2:
        return np.ones(z.shape[1])
    sd = z.std(axis=0)
    ok = sd > 0
    corr = np.eye(z.shape[1])
    if ok.sum() > 1:
        corr[np.ix_(ok, ok)] = np.corrcoef(z[:, ok].T)
    return 1.0 / np.sqrt((corr ** 2).sum(axis=0))


class OperatorLearner(BaseEstimator):
    """Learn operators from the fluent changes of demonstrations (see the module docstring).

    Parameters
    ----------
    n_operators : fixed number of operators, or None to choose it by ``criterion``.
    k_min, k_max : the range of k the criterion searches.
    criterion : "silhouette" (default), "calinski_harabasz" or "davies_bouldin".
    method : "kmeans" (default) or "ward".
    cluster_on : "changes" (default: dF and F_start of every fluent) or "extent_ratios"
        (what a fold keeps of width, height and area; see above).
    start_weight : weight of F_start next to dF in the features (0: dF only).
    fluent_weights : "decorrelate" (default) or "equal".
    agree_tol, change_tol : the relevance rule of W (``relevance.py``).
    epsilon : widening of the precondition boxes as a share of each fluent's range, or
        "auto" (cross-validated to ``coverage``).
    coverage : target share of held-out transitions inside their box, for epsilon="auto".
    region_fluents : "sizes" (the length fluents of W, default) or "relevant" (all of W):
        what the precondition region bounds (see Regions above).
    relative_fluents : fluents measured relative to the garment's flat value (the first key
        frame of each video) in the regions and effects; "auto": width and height, where
        the table has them; () for absolute units.
    linear_effects : fit state-dependent effects (``effects.py``); False keeps the mean.
    paired_effects : let each fluent of a pair (width with height, x with y symmetry) read
        its partner's start value too where cross-validation over whole videos beats its
        own law (``effects.fit_effects_paired``); never a sleeve fold's (its laws compose
        to the garment's body). Off by default: see the README, "Laws of the fluents".
    min_effect_members : fewest members (and videos/2) for a state-dependent effect.
    n_init, seed : k-means restarts and seed.
    """

    def __init__(self, n_operators=None, k_min=2, k_max=12, criterion="silhouette",
                 method="kmeans", cluster_on="changes", start_weight=0.5,
                 fluent_weights="decorrelate",
                 agree_tol=0.5, change_tol=1.0, epsilon="auto", coverage=0.95,
                 relative_fluents="auto", region_fluents="sizes", linear_effects=True,
                 paired_effects=False, min_effect_members=MIN_MEMBERS, n_init=20, seed=0):
        self.n_operators = n_operators
        self.k_min = k_min
        self.k_max = k_max
        self.criterion = criterion
        self.method = method
        self.cluster_on = cluster_on
        self.start_weight = start_weight
        self.fluent_weights = fluent_weights
        self.agree_tol = agree_tol
        self.change_tol = change_tol
        self.epsilon = epsilon
        self.coverage = coverage
        self.relative_fluents = relative_fluents
        self.region_fluents = region_fluents
        self.linear_effects = linear_effects
        self.paired_effects = paired_effects
        self.min_effect_members = min_effect_members
        self.n_init = n_init
        self.seed = seed

    # -- checks ---------------------------------------------------------------------------
    def _check_params(self):
        if self.criterion not in CRITERIA:
            raise ModelError(f"criterion must be one of {tuple(CRITERIA)}, got {self.criterion!r}")
        if self.method not in METHODS:
            raise ModelError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.cluster_on not in CLUSTER_ON:
            raise ModelError(f"cluster_on must be one of {CLUSTER_ON}, got {self.cluster_on!r}")
        if self.fluent_weights not in FLUENT_WEIGHTS:
            raise ModelError(f"fluent_weights must be one of {FLUENT_WEIGHTS}, got "
                             f"{self.fluent_weights!r}")
        if self.n_operators is not None:
            check_integer(self.n_operators, "n_operators", 1, MAX_OPERATORS, ModelError)
        check_integer(self.k_min, "k_min", 2, MAX_OPERATORS, ModelError)
        check_integer(self.k_max, "k_max", 2, MAX_OPERATORS, ModelError)
        if self.k_min > self.k_max:
            raise ModelError(f"need integers 2 <= k_min <= k_max, got {self.k_min}, {self.k_max}")
        check_number(self.start_weight, "start_weight", 0, MAX_START_WEIGHT, error=ModelError)
        for name in ("agree_tol", "change_tol"):
            check_number(getattr(self, name), name, 0, error=ModelError)
        if not (isinstance(self.epsilon, str) and self.epsilon == "auto"):
            if isinstance(self.epsilon, str):
                raise ModelError(f"epsilon must be 'auto' or a number >= 0, got {self.epsilon!r}")
            check_number(self.epsilon, "epsilon", 0, MAX_EPSILON, error=ModelError)
        check_number(self.coverage, "coverage", 0, 1, lo_open=True, error=ModelError)
        check_integer(self.n_init, "n_init", 1, 1000, ModelError)
        check_seed(self.seed, "seed", ModelError)
        if self.region_fluents not in REGION_FLUENTS:
            raise ModelError(f"region_fluents must be one of {REGION_FLUENTS}, got "
                             f"{self.region_fluents!r}")
        if isinstance(self.relative_fluents, str) and self.relative_fluents != "auto":
            raise ModelError("relative_fluents must be a list of fluent names, got the string "
                             f"{self.relative_fluents!r}")
        check_integer(self.min_effect_members, "min_effect_members", 2, error=ModelError)

    # -- fitting --------------------------------------------------------------------------
    def fit(self, table, videos=None, segments=None):
        """Cluster the transitions of ``videos`` (default: all) of ``table``. ``segments``,
        if given, only name the operators and record their members' labels."""
        self._check_params()
        videos = table.video_ids() if videos is None else [int(v) for v in videos]
        trans = Transitions.from_table(table, videos, segments)
        if len(trans) == 0:
            raise ModelError("no transitions to learn from: every video has a single key frame")
        if len(trans) > MAX_TRANSITIONS:
            raise DataError(f"{len(trans)} transitions exceed the limit of {MAX_TRANSITIONS} "
                            "the clustering handles (fewer videos or key frames)", table.source)
        self.notes_ = []
        self.transitions_ = trans
        start, delta = trans.start, trans.delta
        self.start_scaler_ = StandardScaler().fit(start)
        self.delta_scaler_ = StandardScaler().fit(delta)
        zs, zd = self.start_scaler_.transform(start), self.delta_scaler_.transform(delta)
        if self.fluent_weights == "decorrelate":
            wd, ws = decorrelation_weights(zd), decorrelation_weights(zs)
        else:
            wd = ws = np.ones(start.shape[1])
        Z = np.hstack([wd * zd, self.start_weight * ws * zs])
        self.ratio_scaler_ = None
        if self.cluster_on == "extent_ratios":
            R = extent_log_ratios(start, trans.end, trans.fluent_names, table.source)
            self.ratio_scaler_ = StandardScaler().fit(R)
            Z = self.ratio_scaler_.transform(R)
        self.features_ = Z
        constant = (spread_scale(start) == 0) & (spread_scale(delta) == 0)
        for j in np.flatnonzero(constant):
            self.notes_.append(f"fluent {trans.fluent_names[j]!r} is constant over the training "
                               "transitions: unit scale, never relevant")
        with threadpool_limits(1):   # a few hundred points: threads only add overhead
            self.labels_, self.selection_ = self._cluster(Z)
        self.relative_ = self._relative(trans.fluent_names)
        unknown = [n for n in self.relative_ if n not in trans.fluent_names]
        if unknown:
            raise ModelError(f"relative_fluents: the table has no fluent(s) {unknown}")
        self.model_ = self._build_model(table, trans, Z, wd, ws, segments is not None)
        return self

    def _relative(self, names):
        if self.relative_fluents == "auto":
            return [n for n in ("width", "height") if n in names]
        return list(self.relative_fluents)

    def _model_coordinates(self, table, trans):
        """The transitions with each relative fluent divided by its video's flat value
        (first key frame), the relative mask, and the (n, m) divisors (1 elsewhere)."""
        names = list(trans.fluent_names)
        rel = np.array([n in set(self.relative_) for n in names])
        if not rel.any():
            return trans, rel, np.ones(trans.start.shape)
        sub = table.select_fluents(names)
        div = np.ones((len(trans), len(names)))
        for v in np.unique(trans.videos):
            first = sub.values[sub.rows_of(int(v))[0]]
            bad = [n for n, r, x in zip(names, rel, first) if r and not x > 0]
            if bad:
                raise ModelError(f"video {int(v)}: the flat value of {bad} is not > 0; cannot "
                                 "measure it relative to the flat garment")
            div[trans.videos == v] = np.where(rel, first, 1.0)
        return replace(trans, start=trans.start / div, end=trans.end / div), rel, div

    def _cluster_k(self, Z, k):
        if self.method == "ward":
            return AgglomerativeClustering(n_clusters=k, linkage="ward").fit_predict(Z)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)  # duplicate points
            return KMeans(n_clusters=k, n_init=self.n_init, random_state=self.seed).fit_predict(Z)

    def _cluster(self, Z):
        n_distinct = len(np.unique(np.round(Z, 12), axis=0))
        if self.n_operators is not None:
            k = int(self.n_operators)
            if k > n_distinct:
                raise ModelError(f"cannot make {k} operators from {n_distinct} distinct "
                                 f"transition(s); ask for at most {n_distinct}")
            labels = np.zeros(len(Z), int) if k == 1 else self._cluster_k(Z, k)
            return labels, {"mode": "fixed", "criterion": None, "k": k, "scores": {}}
        hi = min(int(self.k_max), n_distinct - 1, len(Z) - 1)
        if hi < int(self.k_min):
            self.notes_.append(f"{len(Z)} transition(s), {n_distinct} distinct: too few to "
                               f"choose k in [{self.k_min}, {self.k_max}] by {self.criterion}; "
                               "one operator")
            return np.zeros(len(Z), int), {"mode": "fallback", "criterion": self.criterion,
                                           "k": 1, "scores": {}}
        score, larger = CRITERIA[self.criterion]
        scores, best, best_labels = {}, None, None
        for k in progress(range(int(self.k_min), hi + 1), "choosing k", unit="k"):
            labels = self._cluster_k(Z, k)
            if len(np.unique(labels)) < 2:
                continue
            s = float(score(Z, labels))
            scores[k] = s
            if best is None or (s > scores[best] if larger else s < scores[best]):
                best, best_labels = k, labels
        if best is None:
            self.notes_.append("clustering found a single group at every k; one operator")
            return np.zeros(len(Z), int), {"mode": "fallback", "criterion": self.criterion,
                                           "k": 1, "scores": {}}
        return best_labels, {"mode": "auto", "criterion": self.criterion, "k": best,
                             "larger_is_better": larger,
                             "scores": {str(k): v for k, v in scores.items()}}

    # -- operators ------------------------------------------------------------------------
    def _order_clusters(self, trans, labels):
        """Clusters in the order they tend to happen in a demonstration (mean relative
        position of their members), so operator 0 is an early fold."""
        pos = np.zeros(len(trans))
        for v in np.unique(trans.videos):
            idx = np.flatnonzero(trans.videos == v)
            pos[idx] = np.arange(len(idx)) / max(len(idx) - 1, 1)
        ids = np.unique(labels)
        return sorted(ids, key=lambda c: (pos[labels == c].mean(), -np.sum(labels == c), c))

    def _build_model(self, table, measured, Z, wd, ws, labelled):
        trans, rel, divisor = self._model_coordinates(table, measured)
        start, delta = trans.start, trans.delta
        names = list(trans.fluent_names)
        scales = FluentScales(fluent_names=names, start_std=spread_scale(start),
                              start_range=start.max(axis=0) - start.min(axis=0),
                              delta_std=spread_scale(delta), relative=rel)
        order = self._order_clusters(trans, self.labels_)
        relabel = {c: i for i, c in enumerate(order)}
        self.labels_ = np.array([relabel[c] for c in self.labels_])
        sizes = np.array([is_length_unit(u) for u in table.units])
        parts = [self._operator_parts(trans, Z, np.flatnonzero(self.labels_ == i), scales,
                                      labelled, sizes) for i in range(len(order))]
        centres = [Z[self.labels_ == i].mean(0) for i in range(len(order))]
        op_names = self._name_operators(parts, names, scales.delta_std)
        if self.linear_effects and self.paired_effects:
            for i, (n, part) in enumerate(zip(op_names, parts)):
                idx = np.flatnonzero(self.labels_ == i)
                if in_group(n, "sleeve") or len(idx) < 2:
                    continue
                a, b, c, sel = fit_effects_paired(
                    trans.start[idx], trans.delta[idx],
                    partner_values(measured.start[idx], divisor[idx], names),
                    trans.videos[idx], names, self.min_effect_members,
                    max(2, self.min_effect_members // 2))
                part.update(effect_intercept=a, effect_slope=b, effect_partner=c,
                            effect_selection=sel)
        self.notes_ += [f"operator {n}: {note}" for n, part in zip(op_names, parts)
                        for note in part["notes"]]
        scales = replace(scales, body_ratio=self._body_ratio(trans, op_names))
        epsilon, eps_info = self._epsilon(trans, parts, scales.start_range, divisor)
        ops = [Operator(name=n, scales=scales, epsilon=epsilon, **part)
               for n, part in zip(op_names, parts)]
        train_videos = [int(v) for v in dict.fromkeys(trans.videos.tolist())]
        sub = table.subset(train_videos)
        finals, states = sub.values[sub.final_rows()], sub.values
        state_std = spread_scale(states)
        final_std = spread_scale(finals)
        goal = agreeing(finals, state_std, self.agree_tol)
        features = {"start_weight": float(self.start_weight),
                    "delta_mean": self.delta_scaler_.mean_,
                    "delta_scale": self.delta_scaler_.scale_,
                    "delta_weights": wd, "start_mean": self.start_scaler_.mean_,
                    "start_scale": self.start_scaler_.scale_, "start_weights": ws,
                    "centres": np.array(centres), "cluster_on": self.cluster_on}
        if self.ratio_scaler_ is not None:
            features["ratio_mean"] = self.ratio_scaler_.mean_
            features["ratio_scale"] = self.ratio_scaler_.scale_
        model_states = self._states_in_model_coordinates(sub, rel)
        demos = {"final_mean": finals.mean(0), "final_std": final_std, "state_std": state_std,
                 "goal_fluents": [n for n, g in zip(names, goal) if g],
                 "support_min": model_states.min(0), "support_max": model_states.max(0),
                 "extent_min": states.min(0)}
        training = {"source": table.source, "videos": train_videos, "n_transitions": len(trans),
                    "labelled": bool(labelled), "epsilon": eps_info}
        return OperatorModel(units=list(table.units), scales=scales, epsilon=epsilon,
                             operators=ops, features=features, selection=self.selection_,
                             demonstrations=demos, training=training,
                             hyperparameters=self.get_params(), notes=self.notes_)

    def _body_ratio(self, trans, op_names):
        """{relative fluent: median over the training videos of its value (model
        coordinates: per flat extent) at the end of the video's last sleeve fold}: how much
        of a training garment is body, once its sleeves are folded. None without sleeve
        operators, or with fewer than ``MIN_ORDER_VIDEOS`` videos that fold a sleeve."""
        rel = [j for j, n in enumerate(trans.fluent_names) if n in set(self.relative_)]
        sleeve = np.isin(self.labels_, [i for i, n in enumerate(op_names)
                                        if in_group(n, "sleeve")])
        ends = []
        for v in np.unique(trans.videos[sleeve]):
            idx = np.flatnonzero(sleeve & (trans.videos == v))
            ends.append(trans.end[idx[np.argmax(trans.end_frames[idx])]])
        if not rel or len(ends) < MIN_ORDER_VIDEOS:
            return None
        med = np.median(np.array(ends), axis=0)
        out = {trans.fluent_names[j]: float(med[j]) for j in rel
               if MIN_BODY_RATIO <= med[j] <= FLAT_CEILING}
        return out or None

    @staticmethod
    def _states_in_model_coordinates(sub, rel):
        """Every key frame of ``sub`` with its relative fluents divided by its video's
        first key frame's."""
        out = sub.values.copy()
        for v in sub.video_ids():
            rows = sub.rows_of(v)
            out[rows] = out[rows] / np.where(rel, sub.values[rows[0]], 1.0)
        return out

    def _operator_parts(self, trans, Z, idx, scales, labelled, sizes):
        """Everything an Operator of the members ``idx`` holds but its name, scales and
        epsilon (which need all the operators): W, the medoid as pg_u, the box, the effect,
        tau_u and notes of degenerate cases."""
        start, delta = trans.start, trans.delta
        S, D, z = start[idx], delta[idx], Z[idx]
        W, agree, change = relevance_mask(S, D, scales.start_std, scales.delta_std,
                                          self.agree_tol, self.change_tol)
        region = W.copy()
        if self.region_fluents == "sizes":
            region = W & sizes if (W & sizes).any() else W
        dist = np.sqrt(((z[:, None, :] - z[None, :, :]) ** 2).sum(-1)).sum(1)
        medoid = idx[int(np.argmin(dist))]
        example = start[medoid]
        costs = np.sqrt((np.where(W, (S - example) / scales.s, 0.0) ** 2).sum(1))
        tau = float(np.sqrt(np.mean(costs ** 2)))
        notes = []
        if len(idx) == 1:
            notes.append("one member: every non-constant fluent relevant, zero spread, "
                         "region = its start state widened by epsilon")
        if not tau > 0:
            notes.append("members' start states coincide on the relevant fluents: "
                         "tau_u = 1 (cost in units of the fluents' spread)")
            tau = 1.0
        refs = trans.refs
        if self.linear_effects:
            intercept, slope, selection = fit_effects(
                S, D, trans.videos[idx], trans.fluent_names, self.min_effect_members,
                max(2, self.min_effect_members // 2))
        else:
            intercept, slope, selection = D.mean(0), np.zeros(D.shape[1]), {
                "rule": "mean change (linear_effects=False)"}
        return dict(members=[refs[j] for j in idx], relevant=W, region_fluents=region,
                    agree=agree, change=change,
                    example=example.copy(), example_ref=refs[medoid], start_min=S.min(0),
                    start_max=S.max(0), effect_mean=D.mean(0), effect_std=D.std(0),
                    effect_intercept=intercept, effect_slope=slope,
                    effect_selection=selection, cost_scale=tau,
                    member_labels=[trans.labels[j] for j in idx] if labelled else None,
                    notes=notes)

    def _name_operators(self, parts, names, delta_std):
        """Majority mirror-merged label when labels were given, else the dominant changes
        (e.g. ``height_down_y_symmetry_up``); repeated names get _2, _3 ..."""
        raw = []
        for i, part in enumerate(parts):
            name = None
            if part["member_labels"] is not None:
                name = majority([mirror_merged(x) for x in part["member_labels"]])
            if name is None:
                z = part["effect_mean"] / np.where(delta_std > 0, delta_std, np.inf)
                top = [j for j in np.argsort(-np.abs(z)) if part["change"][j]][:2]
                name = "_".join(f"{names[j]}_{'up' if z[j] > 0 else 'down'}"
                                for j in top) if top else f"op{i}"
            raw.append(name)
        seen, out = {}, []
        for name in raw:
            seen[name] = seen.get(name, 0) + 1
            out.append(name if seen[name] == 1 else f"{name}_{seen[name]}")
        return out

    def _epsilon(self, trans, parts, start_range, divisor=None):
        if self.epsilon != "auto":
            return float(self.epsilon), {"mode": "fixed", "value": float(self.epsilon)}
        scale = np.where(start_range > 0, start_range, 1.0)

        def need(x, part, lo, hi):
            """Smallest epsilon that puts state(s) x inside the box [lo, hi] on W."""
            w = part["region_fluents"]
            d = np.maximum(lo[w] - x[..., w], x[..., w] - hi[w]) / scale[w]
            return np.max(np.maximum(d, 0.0), axis=-1, initial=0.0)

        # (a) observed start states of held-out videos, boxes from the other folds
        videos = np.unique(trans.videos)
        n_folds = min(5, len(videos))
        held = []
        if n_folds >= 2:
            perm = np.random.default_rng(self.seed).permutation(videos)
            fold_of = {int(v): i % n_folds for i, v in enumerate(perm)}
            fold = np.array([fold_of[int(v)] for v in trans.videos])
            for f in range(n_folds):
                for i, part in enumerate(parts):
                    mine = self.labels_ == i
                    fit, out = mine & (fold != f), mine & (fold == f)
                    if out.any() and fit.any():
                        S = trans.start[fit]
                        held.extend(need(trans.start[out], part, S.min(0), S.max(0)).tolist())
        # (b) each training video replayed as a plan: its operators' mean effects chained
        #     from its initial state; the predicted state must satisfy each precondition
        replay = []
        partner = np.array(partner_index(trans.fluent_names))
        for v in videos:
            idx = np.flatnonzero(trans.videos == v)
            x = trans.start[idx[0]].copy()
            div = np.ones(len(x)) if divisor is None else divisor[idx[0]]
            for j in idx:
                part = parts[self.labels_[j]]
                replay.append(float(need(x, part, part["start_min"], part["start_max"])))
                c = part.get("effect_partner")
                cross = 0.0 if c is None or not np.any(c) else np.where(
                    partner >= 0, c * x[np.maximum(partner, 0)]
                    * div[np.maximum(partner, 0)] / div, 0.0)   # a paired law's partner
                x = x + part["effect_intercept"] + part["effect_slope"] * x + cross
        held, replay = np.array(held), np.array(replay)
        info = {"mode": "auto", "coverage_target": float(self.coverage), "folds": n_folds,
                "grid": EPSILON_GRID.tolist(), "n_held_out": int(len(held)),
                "n_replayed": int(len(replay))}
        if not len(held):
            self.notes_.append("epsilon: no operator has members in two folds of videos; "
                               "calibrated on replayed demonstrations only")
        def curve(r):
            return np.array([np.mean(r <= e + 1e-12) if len(r) else 1.0 for e in EPSILON_GRID])

        c_held, c_replay = curve(held), curve(replay)
        ok = np.flatnonzero((c_held >= self.coverage) & (c_replay >= self.coverage))
        if len(ok):
            k = int(ok[0])
        else:
            k = len(EPSILON_GRID) - 1
            self.notes_.append(f"epsilon: even {EPSILON_GRID[k]} covers only "
                               f"{min(c_held[k], c_replay[k]):.0%} of the transitions "
                               f"(target {self.coverage:.0%})")
        return float(EPSILON_GRID[k]), {**info, "value": float(EPSILON_GRID[k]),
                                        "coverage_held_out": c_held.tolist(),
                                        "coverage_replayed": c_replay.tolist()}


def learn_operators(table, videos=None, segments=None, **params):
    """Fit an OperatorLearner with ``params`` and return its OperatorModel."""
    return OperatorLearner(**params).fit(table, videos, segments).model_

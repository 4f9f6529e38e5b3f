"""Does the task model predict what its folds do? The targets of issue 10, measured.

Over seeded garments of the cloth world -- 20 t-shirts (the odd seeds with jitter: laid
off-centre and turned, every fold made with a person's imprecision) and 3 each of
long-sleeve shirt, shorts, pants, towel and skirt -- each garment is laid flat, seen by the
virtual Kinect, measured by the perception pipeline, planned for with the default models
(``domain.bundled``), and executed by ``deductive_fold.execute``: each step mapped to a fold
primitive, made in the cloth world, rendered, measured, and its actual utility gain set
against the predicted one. Closed loop (re-planning when the observation leaves the
predicted region) and open loop (the first plan as it is), from the same first plan.

The baseline is the fixed recipe sleeves-half-third-half (``fold_sleeves``,
``fold_half_v_from_left``, ``fold_third_h_from_bottom``, ``fold_half_h_from_top``; without
the sleeves for a garment that has none), made with the same hands and seen by the same
camera. The 15 real test videos (31-45): a plan from each first key frame, its utility
against the demonstration's final state, its check in unified-planning, and ENHSP on the
Problem it was checked in.

    python benchmarks/faithfulness.py            # the full run, a few minutes on 2 cores
    python benchmarks/faithfulness.py --quick    # 4 t-shirts, 1 of each other kind, 3 videos
    python benchmarks/faithfulness.py --applicability cost --json results.json
    python benchmarks/faithfulness.py --quick --plot gains.png   # predicted vs actual gain

    python benchmarks/faithfulness.py --operators ops.json   # another operator model
    python benchmarks/faithfulness.py --effects experience --refined-model R.json --first-seed 100
        # the same models judged on 35 other garments (seeds 100 and up): how far a figure
        # moves with the garments it is measured on
    python benchmarks/faithfulness.py --effects both --save-refined refined.json
        # also the operator model whose effects are refined on the cloth world's own folds
        # of 35 training garments (seeds 1000+, disjoint from these), side by side: two
        # rounds (--refine-rounds), the videos-only model's folds, then the refined one's;
        # its effects may split in regimes (--no-regimes: one law per operator), on K times
        # the training garments with --training-scale K

A closed-loop step's prediction is made from the state the camera saw just before the fold
(``ExecuteSettings.predict``); the table also gives the plan's own prediction, made at the
last re-plan. ``--replan every`` re-plans from every observation instead of only when an
observation leaves the predicted region.

For each model, r, MAE and bias are given per garment kind (closed and open loop), the
error of every predicted gain is split fluent by fluent (the utility is a sum of one
function per fluent) and operator by operator; and the noise floor -- a few
cloth-world states seen again with other camera seeds, a jittered fold made again -- says
how close any model could come (``--no-noise`` skips it). The closed loop's steps are also
given by the fold's place in its run (first, second, ...), each with the camera's part of
its error measured on the states the run reached: ``STEP_VIEWS`` more views of the cloth
after every fold.

The closed loop runs once more with a user's floor on the extents (``--min-extent``,
default 0.15 m, the plan option of that name): the narrow folds under it against those
under the data's own floor (the narrowest training key frame, 0.121 m), and what the
stricter floor costs in utility and against the recipe.

The final utility against the recipe's reads one camera view of each final cloth, and a
small stack of many layers is seen far less steadily than a flat garment (its symmetries
and Hu moments jump between frames): beside it the benchmark sets the two final clothes
against each other on their geometry (``world.measure``, no camera) and as the mean of
``FINAL_VIEWS`` more camera frames, and gives the std of the perceived final utility
between frames, the plan's and the recipe's.

After each fold of the open loop, the benchmark also says whether the plan's next operator
still applies to the observed state (drift) and whether a plan made from that state would
start with it (re-planning agreement).

Seeded: the same arguments print the same table.
"""

import argparse
import json
import os
import sys
import time
from dataclasses import replace

import numpy as np
from tqdm.auto import tqdm

from deductive_fold.datasets import load_table, paper_split
from deductive_fold.domain.bundled import bundled_models
from deductive_fold.execute import (
    CameraObserver,
    ClothWorldActuator,
    ExecuteSettings,
    execute,
    lay_out,
)
from deductive_fold.parallel import Runner
from deductive_fold.planner.plan import PlannerSettings, make_plan
from deductive_fold.text import format_table

OTHER_KINDS = ("long-sleeve-shirt", "shorts", "pants", "towel", "skirt")
RECIPE = ("fold_sleeves", "fold_half_v_from_left", "fold_third_h_from_bottom",
          "fold_half_h_from_top")
NARROW_M = 0.15          # a fold on cloth narrower than this is a fold people do not make


def garments(quick, first_seed=0):
    """The judged garments: 20 t-shirts (odd seeds jittered) and 3 of each other kind, seeds
    from ``first_seed`` (``--quick``: 4 and 1)."""
    n_shirts, n_other = (4, 1) if quick else (20, 3)
    out = [("t-shirt", seed, seed % 2 == 1)
           for seed in range(first_seed, first_seed + n_shirts)]
    out += [(kind, seed, False) for kind in OTHER_KINDS
            for seed in range(first_seed, first_seed + n_other)]
    return out


FINAL_VIEWS = 5          # more camera frames of each final cloth (how far one view is off)
FINAL_VIEW_BASE = 1 << 20    # their frame numbers, apart from the loop's and the recipe's


class KeepsCloth(ClothWorldActuator):
    """The cloth world's hands, keeping the cloth of every fold made (``made``, in order;
    ``last`` the last one's)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.made = []

    @property
    def last(self):
        return self.made[-1] if self.made else None

    def act(self, cloth, choice, index=0):
        result = super().act(cloth, choice, index)
        self.made.append(result.cloth)
        return result


STEP_VIEWS = 2           # more camera frames of the cloth after each closed-loop fold
STEP_VIEW_BASE = 1 << 21     # their frame numbers, apart from the loop's and the final ones


def seen_utility(view, ops, camera, cloth, frame):
    """The utility (``view``, a utility evaluator) of ``cloth`` as ``camera`` (a
    CameraObserver) sees it in frame number ``frame``."""
    return float(view(ops.as_state(camera.observe(cloth, frame).fluents)[None])[0])


def step_views(made, seed, utility, ops):
    """The perceived utility of each cloth in ``made`` in ``STEP_VIEWS`` more frames of the
    loop's camera, each drawn as the loop draws an observation (its own wrinkles and
    sensor noise): how far one view of the state after a fold is off, fold by fold."""
    view = utility.evaluator(list(ops.fluent_names))
    cam = CameraObserver(seed=seed)
    return [[seen_utility(view, ops, cam, c, STEP_VIEW_BASE + STEP_VIEWS * k + j)
             for j in range(STEP_VIEWS)] for k, c in enumerate(made)]


def final_views(cloth, seed, utility, ops):
    """A final cloth measured apart from the one camera view the comparison reads: its
    utility on the cloth's geometry (``world.measure``: no camera) and in ``FINAL_VIEWS``
    more frames of the same camera (their mean and std)."""
    from deductive_fold.world.measure import cloth_fluents

    view = utility.evaluator(list(ops.fluent_names))
    cam = CameraObserver(seed=seed)
    us = [seen_utility(view, ops, cam, cloth, FINAL_VIEW_BASE + k) for k in range(FINAL_VIEWS)]
    return {"utility_geometry": float(view(ops.as_state(cloth_fluents(cloth))[None])[0]),
            "utility_views_mean": float(np.mean(us)),
            "utility_views_std": float(np.std(us, ddof=1))}


def recipe(kind, seed, jitter):
    """The fixed recipe made on the garment: (final utility observed, final max layers,
    folds made, folds rejected, ``final_views`` of its final cloth)."""
    utility, ops = bundled_models()        # the fluents it reads only, whatever the effects
    cloth, _ = lay_out(kind, seed, jitter)
    hands = ClothWorldActuator(jitter=jitter, seed=seed)
    labels = RECIPE if cloth.garment.has_sleeves else RECIPE[1:]
    made = 0
    from deductive_fold.world.folding import FoldError
    for i, label in enumerate(labels, 1):
        try:
            cloth = hands.make(cloth, label, i).cloth
            made += 1
        except FoldError:
            pass
    seen = CameraObserver(seed=seed).observe(cloth, 99)
    x = ops.as_state(seen.fluents)
    u = float(utility.evaluator(list(ops.fluent_names))(x[None])[0])
    return u, cloth.max_layers, made, len(labels) - made, final_views(cloth, seed, utility, ops)


def run_garment(job):
    """Closed loop, open loop and the recipe on one garment: plain numbers; with a user's
    floor on the extents (``job[5]``, metres), the closed loop again under it
    ("closed_floor"); ``job[6]``: when the closed loop plans again (ExecuteSettings.replan)."""
    kind, seed, jitter, planner, refined, *rest = job
    floor = rest[0] if rest else None
    replan = rest[1] if len(rest) > 1 else ExecuteSettings().replan
    utility, ops = bundled_models()
    ops = refined or ops
    table = load_table()
    demos = (table, utility.train_videos_)
    out = {"kind": kind, "seed": seed, "jitter": jitter}
    for mode in ("closed", "open") + (("closed_floor",) if floor is not None else ()):
        cloth, garment = lay_out(kind, seed, jitter)
        hands = KeepsCloth(jitter=jitter, seed=seed)
        ex = execute(utility, ops, cloth, planner=planner if mode != "closed_floor" else
                     replace(planner, min_extent=floor), demonstrations=demos,
                     garment=garment,
                     settings=ExecuteSettings(closed_loop=mode != "open", validate=False,
                                              replan=replan),
                     actuator=hands, observer=CameraObserver(seed=seed))
        first = ex.plans[0] if ex.plans else None
        steps, errors, narrow, seen_narrow = [], [], 0, 0
        extent = min(ex.initial["cloth"]["extent_m"])
        for s in ex.steps:
            if s["status"] != "done":
                continue
            narrow += extent < NARROW_M
            seen = s["observed"]["fluents_before"]     # what the planner's floor reads
            seen_narrow += min(seen["width"], seen["height"]) < NARROW_M
            extent = min(s["cloth"]["extent_m"])
            steps.append((s["predicted"]["gain"], s["one_step"]["gain"],
                          s["observed"]["gain"],
                          s.get("plan_prediction", s["predicted"])["gain"]))
            errors.append(gain_error(utility, s, ops.fluent_names))
        agree = replan_agreement(utility, ops, ex, planner, demos) if mode == "open" else []
        views = []
        if mode == "closed":
            if len(hands.made) != len(steps):
                raise RuntimeError(f"{kind} seed {seed}: {len(hands.made)} folds made for "
                                   f"{len(steps)} steps done")
            views = step_views(hands.made, seed, utility, ops)
        out[mode] = {"planned": bool(first and first["operators"]),
                     "garment_facts": ex.initial["garment_facts"],
                     "next_applies": [s["region"]["next_applies"] for s in ex.steps
                                      if s["status"] == "done"
                                      and s["region"]["next_applies"] is not None],
                     "replan_agrees": agree,
                     "first_plan": first["operators"] if first else [],
                     "steps": steps, "step_views": views, "errors": errors,
                     "done": ex.totals["done"],
                     "rejected": ex.totals["rejected"], "replans": ex.totals["replans"],
                     "utility_initial": ex.totals["utility_initial"],
                     "utility_final": ex.totals["utility_final"],
                     "layers": ex.totals["final_cloth"]["max_layers"], "narrow": narrow,
                     "narrow_seen": seen_narrow,
                     "min_extent": floor if mode == "closed_floor" else None,
                     "end_support_limited": bool(ex.end.get("support_limited")),
                     "end": ex.end["reason"]}
        out[mode].update(final_views(hands.last or cloth, seed, utility, ops))
    u, layers, made, missed, views = recipe(kind, seed, jitter)
    out["recipe"] = {"utility_final": u, "layers": layers, "made": made, "rejected": missed,
                     **views}
    return out


def gain_error(utility, step, names):
    """One fold's error of predicted gain, fluent by fluent: the utility is a sum of one
    function per fluent, so predicted minus actual gain is the sum over the fluents of
    (u_f(after) - u_f(before)) predicted minus the same observed. For the plan's prediction
    (from the state it predicted before the step) and the one-step one (from the state
    observed before it: u_f(one-step after) - u_f(observed after))."""
    def c(fl):
        return utility.contributions(np.array([fl[n] for n in utility.fluent_names_]))

    p, o, a = step["predicted"], step["one_step"], step["observed"]
    act = c(a["fluents_after"]) - c(a["fluents_before"])
    return {"operator": step["operator"],
            "observed_before": [a["fluents_before"][n] for n in names],
            "observed_after": [a["fluents_after"][n] for n in names],
            "plan": (c(p["fluents_after"]) - c(p["fluents_before"]) - act).tolist(),
            "one_step": (c(o["fluents_after"]) - c(a["fluents_after"])).tolist()}


def attribution(results, mode, key, names):
    """Per fluent and per operator: where the error of predicted gain comes from. A
    fluent's share is sum_steps e_f * e / sum_steps e^2 (e the step's error, e_f its
    fluent's part): the shares add up to 1 and a fluent whose errors cancel others' has a
    negative one."""
    errs = [e for r in results for e in r[mode]["errors"]]
    if not errs:
        return [], []
    E = np.array([e[key] for e in errs])
    ops = np.array([e["operator"] for e in errs])
    tot = E.sum(1)
    ss = float(tot @ tot) or 1.0
    fluents = [(n, float(np.abs(E[:, j]).mean()), float(E[:, j].mean()),
                float(E[:, j] @ tot) / ss) for j, n in enumerate(names)]
    per_op = []
    for o in sorted(set(ops)):
        m = ops == o
        t = tot[m]
        share = (E[m] * t[:, None]).sum(0) / (float(t @ t) or 1.0)
        top = np.argsort(-np.abs(share))[:3]
        per_op.append((o, int(m.sum()), float(np.abs(t).mean()), float(t.mean()),
                       float(t @ t) / ss,
                       ", ".join(f"{names[j]} {share[j]:+.2f}" for j in top)))
    return fluents, per_op


FLUENT_GROUPS = (("thickness", ("thickness",)), ("width, height", ("width", "height")),
                 ("symmetries", ("x_symmetry", "y_symmetry")),
                 ("Hu moments", tuple(f"hu{i}" for i in range(1, 8))),
                 ("width, height, symmetries", ("width", "height", "x_symmetry",
                                                "y_symmetry")))


def exact_fluents(results, mode, names):
    """What predicting some fluents exactly would give: the utility is a sum over fluents,
    so a one-step prediction whose error on a group of fluents is taken away is the
    prediction of a model that gets those fluents' changes right and keeps its errors on
    the others. Per group of ``FLUENT_GROUPS`` (those in ``names``): (group, r, MAE) of
    that prediction against the actual gains."""
    steps = [s for r in results for s in r[mode]["steps"]]
    errs = [e for r in results for e in r[mode]["errors"]]
    if len(steps) < 2:
        return []
    one, act = np.array([s[1] for s in steps]), np.array([s[2] for s in steps])
    E = np.array([e["one_step"] for e in errs])
    out = [("none (the model as it is)", pearson(one, act), float(np.mean(np.abs(one - act))))]
    for label, group in FLUENT_GROUPS:
        cols = [names.index(n) for n in group if n in names]
        if not cols:
            continue
        fixed = one - E[:, cols].sum(1)
        out.append((label, pearson(fixed, act), float(np.mean(np.abs(fixed - act)))))
    return out


NOISE_GARMENTS = (("t-shirt", 900, False), ("t-shirt", 901, True), ("pants", 900, False),
                  ("towel", 900, False))


def noise_floor(n_views=6):
    """How well can any model predict a gain here? Each of a few garments is laid flat and
    folded by the recipe; every state is seen by the camera ``n_views`` times with
    different noise seeds (wrinkles, sensor), and each fold of a jittered garment is made
    again ``n_views`` times with other draws of the hands' imprecision (measured on the
    cloth's geometry, without a camera). Returns the pooled std of the perceived utility
    of one state, of a gain (two independent views), and of a gain from the hands alone."""
    from deductive_fold.world.folding import FoldError
    from deductive_fold.world.measure import cloth_fluents

    utility, ops = bundled_models()
    view = utility.evaluator(list(ops.fluent_names))

    def U(fl):
        return float(view(ops.as_state(fl)[None])[0])

    u_var, g_var, hand_var = [], [], []
    for kind, seed, jitter in NOISE_GARMENTS:
        cloth, _ = lay_out(kind, seed, jitter)
        labels = RECIPE if cloth.garment.has_sleeves else RECIPE[1:]
        states = [cloth]
        for i, label in enumerate(labels, 1):
            try:
                before = states[-1]
                states.append(ClothWorldActuator(jitter=jitter, seed=seed).make(before, label,
                                                                                i).cloth)
            except FoldError:
                continue
            if jitter:
                g = [U(cloth_fluents(ClothWorldActuator(jitter=True, seed=seed + 1 + k)
                                     .make(before, label, i).cloth)) for k in range(n_views)]
                hand_var.append(np.var(g, ddof=1))
        us = np.array([[U(CameraObserver(seed=10_000 + v).observe(c, k).fluents)
                        for v in range(n_views)] for k, c in enumerate(states)])
        u_var += list(us.var(1, ddof=1))
        g_var += list((us[1:] - us[:-1]).var(1, ddof=1))
    return {"states": len(u_var), "views": n_views, "u_std": float(np.sqrt(np.mean(u_var))),
            "gain_std": float(np.sqrt(np.mean(g_var))),
            "hand_gain_std": float(np.sqrt(np.mean(hand_var))) if hand_var else float("nan")}


def ceilings(noise, actual, jittered):
    """The best r and MAE a model without error could reach against the gains observed.
    A one-step prediction starts from the state observed before the fold, as the actual
    gain does, so that view's noise cancels in their difference (but for what the fold
    carries of it) and the error of a perfect model is the noise of the view after the
    fold: s^2 = the camera's variance of U, plus the hands' variance of a gain on the
    fraction ``jittered`` of the folds made with a person's imprecision. Then r <= sqrt(1
    - s^2 / var(actual)) and MAE >= s sqrt(2 / pi)."""
    hand = noise["hand_gain_std"] if np.isfinite(noise["hand_gain_std"]) else 0.0
    s2 = noise["u_std"] ** 2 + jittered * hand ** 2
    v = float(np.var(actual)) if len(actual) > 1 else float("nan")
    return {"gain_noise": float(np.sqrt(s2)),
            "r_max": float(np.sqrt(max(0.0, 1 - s2 / v))) if v > 0 else float("nan"),
            "mae_min": float(np.sqrt(s2) * np.sqrt(2 / np.pi))}


def replan_agreement(utility, ops, ex, planner, demos):
    """After each fold of an open-loop run that the plan follows with another: would a plan
    made from the observed state start with the same operator? True, False, or None when
    nothing applies there (for the garment as it then is, as the closed loop re-plans: its
    sleeves less those folded, the folds made counted against each operator's limit, and
    the folds left of the budget)."""
    from dataclasses import replace

    from deductive_fold.domain.garment import GarmentFacts
    from deductive_fold.domain.problem import uses_sleeve
    from deductive_fold.planner.errors import NoOperatorsError, NotApplicableError

    facts = GarmentFacts.from_dict(ex.initial["garment_facts"])
    out, made = [], []
    for s in ex.steps:
        if s["status"] != "done":
            continue
        made.append(s["operator"])
        nxt = s["region"]["next_operator"]
        if nxt is None:
            continue
        here = replace(facts, sleeves=max(facts.sleeves - sum(map(uses_sleeve, made)), 0))
        try:
            p = make_plan(utility, ops, s["observed"]["fluents_after"], demonstrations=demos,
                          settings=replace(planner, max_depth=planner.max_depth - len(made),
                                           occurrences={o: made.count(o) for o in made}),
                          validate_plan=False, garment=here)
            out.append(p.operators[0] == nxt if p.operators else None)
        except (NotApplicableError, NoOperatorsError):
            out.append(None)
    return out


def real_videos(quick, planner, enhsp, progress=False, operators=None):
    """Per test video: (video, demonstrated U, plan U, UP valid, ENHSP status), with
    ``operators`` (default: the bundled videos-only model)."""
    from deductive_fold.planner.plan import planning_problem

    utility, ops = bundled_models()
    ops = operators or ops
    table = load_table()
    _, test = paper_split(table)
    rows = []
    for v in tqdm(test[:3] if quick else test, desc="videos", unit="video", leave=False,
                  disable=None if progress else True):
        rr = table.rows_of(v)
        x0 = table.values[rr[0]]
        demo_u = float(utility.utility(table.values[rr[-1]]))
        plan = make_plan(utility, ops, x0, f"{v}:0", demonstrations=(table, utility.train_videos_),
                         settings=planner)
        val = plan.validation
        valid = bool(val.get("valid") and val.get("states_match"))
        status = "skipped"
        if enhsp:
            from deductive_fold.domain import solve
            goal = {n: tuple(b) for n, b in val["goal"].items()}
            fp = planning_problem(ops, plan.space(), goal, name=f"fold_video_{v}")
            status = solve(fp, timeout=30.0).status
        rows.append((v, demo_u, plan.totals["utility_final"], len(plan), valid, status))
    return rows


def per_kind(results):
    """{garment kind: {mode: (folds, r, MAE, bias)}} of the steps' predicted against actual
    gains (the step's prediction), closed and open loop, kinds in the order they ran."""
    out = {}
    for kind in dict.fromkeys(r["kind"] for r in results):
        out[kind] = {}
        for mode in ("closed", "open"):
            steps = [s for r in results if r["kind"] == kind for s in r[mode]["steps"]]
            pred = np.array([s[0] for s in steps], float)
            act = np.array([s[2] for s in steps], float)
            err = pred - act
            out[kind][mode] = (len(steps), pearson(pred, act),
                               float(np.mean(np.abs(err))) if steps else float("nan"),
                               float(np.mean(err)) if steps else float("nan"))
    return out


FOLD_NUMBERS = 5         # folds 1..5 each in a row of their own, the later ones together


def by_fold_number(results, mode="closed"):
    """Rows (fold, folds, r, MAE, bias, view std, camera floor) of the steps' predicted
    against actual gains by the fold's place in its run (the first fold of a garment, the
    second, ...; the last row all of them). ``view std``: the std of the perceived utility
    of the state after the fold between two more views of it (``step_views``; the RMS of
    |u1 - u2| / sqrt 2); ``camera floor``: the MAE against one view of a model that knew
    the expected view of that state exactly, mean |u1 - u2| / sqrt 2 (E|u - E u| for a
    normal noise), the part of the error no prediction from the state can remove."""
    groups = {}
    for r in results:
        views = r[mode].get("step_views") or [None] * len(r[mode]["steps"])
        for k, (s, v) in enumerate(zip(r[mode]["steps"], views)):
            key = min(k + 1, FOLD_NUMBERS + 1)
            groups.setdefault(key, []).append((s[0], s[2], v))
    rows = []
    for key, items in [*sorted(groups.items()),
                       ("all", [x for g in groups.values() for x in g])]:
        pred = np.array([p for p, _, _ in items], float)
        act = np.array([a for _, a, _ in items], float)
        d = np.array([abs(v[0] - v[1]) for _, _, v in items if v], float)
        label = key if key == "all" or key <= FOLD_NUMBERS else f"{FOLD_NUMBERS + 1}+"
        rows.append((str(label), len(items), pearson(pred, act),
                     float(np.mean(np.abs(pred - act))), float(np.mean(pred - act)),
                     float(np.sqrt(np.mean(d ** 2) / 2)) if len(d) else float("nan"),
                     float(np.mean(d) / np.sqrt(2)) if len(d) else float("nan")))
    return rows


def pearson(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 2 or a.std() == 0 or b.std() == 0:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def bootstrap_ci(results, mode, column=0, draws=2000, seed=0):
    """95% intervals of the per-step r and MAE of ``column`` of each step (0 the step's
    prediction, 1 the one-step one, 3 the plan's) against the actual gain, resampling whole
    garments (their steps are not independent): ((r lo, r hi), (MAE lo, MAE hi))."""
    parts = [np.array([[s[column], s[2]] for s in r[mode]["steps"]], float).reshape(-1, 2)
             for r in results]
    rng = np.random.default_rng(seed)
    rs, maes = [], []
    for _ in range(draws):
        S = np.vstack([parts[i] for i in rng.integers(0, len(parts), len(parts))])
        if len(S) > 1 and S[:, 0].std() > 0 and S[:, 1].std() > 0:
            rs.append(np.corrcoef(S[:, 0], S[:, 1])[0, 1])
            maes.append(np.mean(np.abs(S[:, 0] - S[:, 1])))
    if not rs:
        return (float("nan"),) * 2, (float("nan"),) * 2
    return tuple(np.percentile(rs, [2.5, 97.5])), tuple(np.percentile(maes, [2.5, 97.5]))


def pooled_view_std(results, key):
    """The std of the perceived final utility between frames, pooled (RMS) over the
    garments' ``results[i][key]``; nan without final views."""
    if not results or "utility_views_std" not in results[0][key]:
        return float("nan")
    return float(np.sqrt(np.mean([r[key]["utility_views_std"] ** 2 for r in results
                                  if "utility_views_std" in r[key]])))


def summarise(results, mode):
    steps = [s for r in results for s in r[mode]["steps"]]
    pred, one, act = (np.array([s[i] for s in steps]) for i in range(3)) if steps else \
        (np.array([]),) * 3
    planned = [r for r in results if r[mode]["planned"]]
    full = [r for r in planned if r[mode]["rejected"] == 0]
    beat = [r for r in results
            if r[mode]["utility_final"] >= r["recipe"]["utility_final"] - 1e-9]
    return {"n": len(results), "steps": len(steps),
            "r": pearson(pred, act), "mae": float(np.mean(np.abs(pred - act))) if steps else
            float("nan"), "r_one_step": pearson(one, act),
            "mae_one_step": float(np.mean(np.abs(one - act))) if steps else float("nan"),
            # the plan's prediction, made at the last (re-)plan (a closed-loop step's own
            # is made from the state seen just before it: ExecuteSettings.predict)
            "r_plan": pearson([s[-1] for s in steps], act),
            "mae_plan": float(np.mean(np.abs(np.array([s[-1] for s in steps]) - act)))
            if steps else float("nan"),
            "planned": len(planned), "executed_fully": len(full),
            "rejected": sum(r[mode]["rejected"] for r in results),
            "replans": sum(r[mode]["replans"] for r in results),
            "beat_recipe": len(beat),
            # the same, both final clothes measured apart from the one view: on their
            # geometry (no camera), and as the mean of FINAL_VIEWS more camera frames
            "beat_recipe_geometry": sum(
                r[mode]["utility_geometry"] >= r["recipe"]["utility_geometry"] - 1e-9
                for r in results if "utility_geometry" in r[mode]),
            "beat_recipe_views": sum(
                r[mode]["utility_views_mean"] >= r["recipe"]["utility_views_mean"] - 1e-9
                for r in results if "utility_views_mean" in r[mode]),
            "final_view_std": pooled_view_std(results, mode),
            "recipe_view_std": pooled_view_std(results, "recipe"),
            # over the garments that got a plan (one left flat is no shallow stack), and
            # the recipe's over the same garments
            "median_layers": float(np.median([r[mode]["layers"] for r in planned]))
            if planned else float("nan"),
            "recipe_layers": float(np.median([r["recipe"]["layers"] for r in planned]))
            if planned else float("nan"),
            "narrow": sum(r[mode]["narrow"] for r in results),
            "narrow_seen": sum(r[mode].get("narrow_seen", 0) for r in results),
            "mean_utility": float(np.mean([r[mode]["utility_final"] for r in results])),
            "ended_by_limits": sum(bool(r[mode].get("end_support_limited")) for r in results),
            "next_applies": [a for r in results for a in r[mode]["next_applies"]],
            "replan_agrees": [a for r in results for a in r[mode]["replan_agrees"]]}


def demonstrated_narrow(table, videos):
    """(folds that start on cloth under NARROW_M across, folds, the narrowest start) over the
    demonstrations ``videos``, as the camera measured them: the shorter of width and height
    at each key frame a fold starts from. People fold a strip lengthwise: the narrowest
    cloth they folded is the planner's floor (``planner.support.support_floor``)."""
    names = list(table.fluent_names)
    w, h = names.index("width"), names.index("height")
    starts = np.concatenate([np.minimum(X[:-1, w], X[:-1, h]) for X in
                             (table.values[table.rows_of(int(v))] for v in videos)])
    return int((starts < NARROW_M).sum()), len(starts), float(starts.min())


def pct(k, n):
    """k of n, with its percentage."""
    return f"{k}/{n} ({100 * k / n:.0f}%)" if n else "-"


def floor_table(closed, floored, floor, data_floor):
    """The closed loop under the data's floor on the extents (the narrowest training key
    frame) and again under a user's ``floor`` (metres): the narrow folds and what the
    stricter floor costs."""

    def narrow(s):
        return (f"{s['narrow']} of {s['steps']} (as the camera saw the cloth: "
                f"{s['narrow_seen']})")

    lo = ", ".join(f"{n} {v:.3f}" for n, v in data_floor.items()) or "none"
    rows = [
        (f"folds on cloth under {NARROW_M} m across", "none", narrow(closed), narrow(floored)),
        ("final actual utility >= the recipe's", ">= 90%", pct(closed["beat_recipe"], closed["n"]),
         pct(floored["beat_recipe"], floored["n"])),
        ("mean final actual utility", "", f"{closed['mean_utility']:.3f}",
         f"{floored['mean_utility']:.3f}"),
        ("median stack depth (layers) vs the recipe's, garments with a plan", "<= 1.25x",
         f"{closed['median_layers']:.0f} vs {closed['recipe_layers']:.0f}",
         f"{floored['median_layers']:.0f} vs {floored['recipe_layers']:.0f}"),
        ("garments that get a plan", "100%", pct(closed["planned"], closed["n"]),
         pct(floored["planned"], floored["n"])),
        ("runs that end where only the limits on where plans go (support, floor) keep a "
         "fold from applying", "", pct(closed["ended_by_limits"], closed["n"]),
         pct(floored["ended_by_limits"], floored["n"])),
    ]
    return format_table(["measure", "target", f"closed loop, the data's floor ({lo} m)",
                         f"closed loop, user floor {floor:g} m"], rows)


def targets_table(closed, open_, videos, demo_narrow=None):

    def gain(s):
        return f"r {s['r']:.2f}, MAE {s['mae']:.2f}"

    n = len(videos)
    ge = sum(r[2] >= r[1] - 1e-3 for r in videos)
    valid = sum(r[4] for r in videos)
    solved = sum(r[5] == "solved" for r in videos)
    rows = [
        ("per-step predicted vs actual gain", "r >= 0.8, MAE <= 0.2", gain(closed), gain(open_)),
        ("  the same, predicted one step from the observed state", "",
         f"r {closed['r_one_step']:.2f}, MAE {closed['mae_one_step']:.2f}",
         f"r {open_['r_one_step']:.2f}, MAE {open_['mae_one_step']:.2f}"),
        ("  the same, the plan's prediction (made at the last re-plan)", "",
         f"r {closed['r_plan']:.2f}, MAE {closed['mae_plan']:.2f}",
         f"r {open_['r_plan']:.2f}, MAE {open_['mae_plan']:.2f}"),
        ("garments that get a plan", "100%", pct(closed["planned"], closed["n"]),
         pct(open_["planned"], open_["n"])),
        ("planned steps the world can execute (plans without a rejected fold)", "100%",
         pct(closed["executed_fully"], closed["planned"]),
         pct(open_["executed_fully"], open_["planned"])),
        ("final actual utility >= the recipe's", ">= 90%", pct(closed["beat_recipe"], closed["n"]),
         pct(open_["beat_recipe"], open_["n"])),
        ("  the same, both final clothes on their geometry (no camera)", "",
         pct(closed["beat_recipe_geometry"], closed["n"]),
         pct(open_["beat_recipe_geometry"], open_["n"])),
        (f"  the same, the mean of {FINAL_VIEWS} more camera frames of each", "",
         pct(closed["beat_recipe_views"], closed["n"]),
         pct(open_["beat_recipe_views"], open_["n"])),
        ("  std of the perceived final U between frames: the plan's / the recipe's", "",
         f"{closed['final_view_std']:.2f} / {closed['recipe_view_std']:.2f}",
         f"{open_['final_view_std']:.2f} / {open_['recipe_view_std']:.2f}"),
        ("median stack depth (layers) vs the recipe's, garments with a plan", "<= 1.25x",
         f"{closed['median_layers']:.0f} vs {closed['recipe_layers']:.0f}",
         f"{open_['median_layers']:.0f} vs {open_['recipe_layers']:.0f}"),
        (f"folds on cloth under {NARROW_M} m across", "none",
         f"{closed['narrow']} of {closed['steps']}", f"{open_['narrow']} of {open_['steps']}"),
        ("  ... and in the training demonstrations (key frames a fold starts from)", "",
         "-" if demo_narrow is None else
         f"{demo_narrow[0]} of {demo_narrow[1]}, narrowest {demo_narrow[2]:.3f} m", ""),
        ("after a fold, the plan's next operator still applies (open-loop drift)", "",
         pct(sum(closed["next_applies"]), len(closed["next_applies"])),
         pct(sum(open_["next_applies"]), len(open_["next_applies"]))),
        ("re-planning from the observed state picks the plan's next operator", "", "-",
         pct(sum(a is True for a in open_["replan_agrees"]), len(open_["replan_agrees"]))),
        ("  ... or finds nothing applicable", "", "-",
         pct(sum(a is None for a in open_["replan_agrees"]), len(open_["replan_agrees"]))),
        (f"the {n} real test videos: plan >= demonstrated U / valid in UP / ENHSP solves",
         "all", f"{ge}/{n}, {valid}/{n}, " + (
             "not run" if all(r[5] == "skipped" for r in videos) else f"{solved}/{n}"),
         "(same plans)"),
    ]
    return format_table(["measure", "target", "closed loop", "open loop"], rows)


def plot_gains(runs, path):
    """Predicted against actual gain of every fold, closed and open loop (the paper's
    Figure 5 as a scatter), one row per operator model: the plan's prediction and the
    one-step one from the observed state, with the diagonal of a perfect prediction."""
    from deductive_fold.plotting import plt, save_png

    fig, axes = plt.subplots(len(runs), 2, figsize=(10, 4.6 * len(runs)), sharex=True,
                             sharey=True, squeeze=False)
    for row, (key, results) in zip(axes, runs.items()):
        for ax, mode in zip(row, ("closed", "open")):
            steps = np.array([list(s[:3]) + [s[-1]] for r in results
                              for s in r[mode]["steps"]], float).reshape(-1, 4)
            s = summarise(results, mode)
            # closed loop the step's prediction is the one from the observed state: beside
            # it the plan's (made at the last re-plan); open loop the plan's, and beside it
            # the one from the observed state
            ax.scatter(steps[:, 0], steps[:, 2], s=14, alpha=0.7, label=(
                "the step's prediction, from the observed state" if mode == "closed" else
                "the plan's prediction") + f" (r {s['r']:.2f}, MAE {s['mae']:.2f})")
            other, r_o, mae_o, what = (
                (3, s["r_plan"], s["mae_plan"], "the plan's, made at the last re-plan")
                if mode == "closed" else
                (1, s["r_one_step"], s["mae_one_step"], "one step from the observed state"))
            ax.scatter(steps[:, other], steps[:, 2], s=14, alpha=0.5, marker="x",
                       label=f"{what} (r {r_o:.2f}, MAE {mae_o:.2f})")
            lo = float(np.nanmin(steps)) if len(steps) else 0.0
            hi = float(np.nanmax(steps)) if len(steps) else 1.0
            ax.plot([lo, hi], [lo, hi], color="grey", lw=1)
            ax.set_title(f"{key} effects, {mode} loop: {len(steps)} folds on "
                         f"{len(results)} garments", fontsize=10)
            ax.legend(loc="upper left", fontsize=8)
        row[0].set_ylabel("actual utility gain (camera + perception)")
    for ax in axes[-1]:
        ax.set_xlabel("predicted utility gain")
    return save_png(fig, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true",
                    help="4 t-shirts, 1 garment of each other kind, 3 real videos")
    ap.add_argument("--first-seed", type=int, default=0, metavar="N",
                    help="judge the garments of seeds N and up (default 0; another N judges "
                         "the same models on other garments, none of them a training one)")
    ap.add_argument("--applicability", choices=["region", "cost"], default="region",
                    help="operator applicability of every plan (default region)")
    ap.add_argument("--max-cost", type=float, default=PlannerSettings().max_cost,
                    help="precondition-cost threshold of --applicability cost")
    ap.add_argument("--jobs", "--workers", type=int, default=min(2, os.cpu_count() or 1),
                    help="local Dask workers (default: 2; 1: in this process)")
    ap.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                    help="run the garments on a running Dask cluster instead")
    ap.add_argument("--no-enhsp", action="store_true", help="skip ENHSP on the real videos")
    ap.add_argument("--no-noise", action="store_true",
                    help="skip the noise floor (repeated views of the same cloth)")
    ap.add_argument("--effects", choices=["videos", "experience", "both"], default="videos",
                    help="the operators' effects: learned from the videos (default), refined "
                         "on the cloth world's own folds of training garments, or both side "
                         "by side")
    ap.add_argument("--refined-model", metavar="FILE",
                    help="the experience-refined operator model to use (default: gather the "
                         "experience and refine now, a few minutes)")
    ap.add_argument("--operators", metavar="FILE",
                    help="measure this operator model in place of the videos-only default, "
                         "on the garments and the real videos (e.g. one from `operators learn "
                         "--cluster-on extent_ratios`); --effects experience still refines "
                         "the default")
    ap.add_argument("--refine-rounds", type=int, default=2, metavar="N",
                    help="rounds of experience for the refined model (default 2: the "
                         "videos-only model's folds, then the refined model's, pooled)")
    ap.add_argument("--training-scale", type=int, default=1, metavar="K",
                    help="gather the refined model's experience on K times the 35 training "
                         "garments (default 1)")
    ap.add_argument("--no-regimes", dest="regimes", action="store_false",
                    help="the refined model keeps one law per operator (operators refine "
                         "--no-regimes); by default it may split an effect in regimes")
    ap.add_argument("--no-paired", dest="paired", action="store_false",
                    help="the refined model's laws read each fluent's own start value only "
                         "(operators refine --no-paired); by default a law may read its "
                         "partner axis too")
    ap.add_argument("--no-all-fluents", dest="all_fluents", action="store_false",
                    help="the refined model's laws read at most a fluent's own and its "
                         "partner's start value (operators refine --no-all-fluents); by "
                         "default they may read every fluent's where that beats held out")
    ap.add_argument("--save-refined", metavar="FILE",
                    help="write the experience-refined operator model there")
    ap.add_argument("--min-extent", type=min_extent, default=NARROW_M, metavar="METRES",
                    help="also run the closed loop with this user's floor on width and height "
                         "(plan --min-extent), beside the data's floor (default %(default)g; "
                         "'none': not)")
    ap.add_argument("--replan", choices=["region", "every"], default=ExecuteSettings().replan,
                    help="when the closed loop plans again: when an observation leaves the "
                         "predicted region, or from every observation (default %(default)s)")
    ap.add_argument("--any-order", action="store_true",
                    help="plans need not fold every sleeve first (plan --any-order), the "
                         "demonstrations' order the planner keeps by default")
    ap.add_argument("--json", metavar="FILE", help="also write every number as JSON")
    ap.add_argument("--plot", metavar="FILE.png", help="also draw predicted vs actual gain")
    ap.add_argument("--no-progress", action="store_true",
                    help="no progress bars (they show on a terminal only, on stderr)")
    args = ap.parse_args()
    from deductive_fold.execute.experience import training_garments

    if args.first_seed < 0:
        ap.error(f"--first-seed must be 0 or more, got {args.first_seed}")
    trained = {(k, s) for k, s, _ in training_garments(args.training_scale)}
    shared = [f"{k} {s}" for k, s, _ in garments(args.quick, args.first_seed)
              if (k, s) in trained]
    if shared:
        ap.error(f"--first-seed {args.first_seed} judges training garments "
                 f"({', '.join(shared[:3])}{' ...' if len(shared) > 3 else ''})")

    planner = PlannerSettings(applicability=args.applicability, max_cost=args.max_cost,
                              sleeves_first=not args.any_order)
    enhsp = not args.no_enhsp
    if enhsp:
        from deductive_fold.domain.enhsp import PlannerUnavailable, check_enhsp
        try:
            check_enhsp()
        except PlannerUnavailable as exc:
            print(f"ENHSP skipped: {exc}", file=sys.stderr)
            enhsp = False
    t0 = time.perf_counter()
    utility, ops = bundled_models()
    models, experience = {}, None
    if args.effects in ("videos", "both"):
        models["videos"] = None
        if args.operators:
            from deductive_fold.operators import load_operators
            models["videos"] = load_operators(args.operators)
    if args.effects in ("experience", "both"):
        models["experience"], experience = experience_model(args, utility, ops, planner)
    gs = garments(args.quick, args.first_seed)
    runs = {}
    # the garments are units of deductive_fold.parallel: a local Dask cluster of --jobs
    # workers, a running one (--scheduler), or this process (--jobs 1)
    with Runner(workers=None if args.scheduler or args.jobs < 2 else args.jobs,
                scheduler=args.scheduler) as run:
        for key, model in models.items():
            jobs = [(k, s, j, planner, model, args.min_extent, args.replan) for k, s, j in gs]
            runs[key] = run.map(run_garment, jobs, names=[f"{k} seed {s}" for k, s, _ in gs],
                                desc=f"garments ({key})", unit="garment",
                                progress=not args.no_progress, strict=True).results
    t_garments = time.perf_counter() - t0
    videos = real_videos(args.quick, planner, enhsp, not args.no_progress,
                         models.get("videos"))
    elapsed = time.perf_counter() - t0

    n = len(gs)
    print(f"{n} garments ({sum(k == 't-shirt' for k, _, _ in gs)} t-shirts, "
          f"{sum(j for _, _, j in gs)} with jitter), {args.applicability} "
          f"preconditions; default models: utility on {', '.join(utility.selected_)}, "
          f"{len(ops)} operators ({', '.join(ops.names)}); {t_garments:.0f} s for the "
          f"garments, {elapsed:.0f} s in all")
    print("\nThe 15 real test videos (or --quick's 3): plan from the first key frame with the "
          + (f"operator model {args.operators}" if args.operators else "videos-only model"))
    print(format_table(["video", "demonstrated U", "plan U", "steps", "valid in UP", "ENHSP"],
                       videos, "{:.3f}"))
    out = {"videos": videos, "seconds": elapsed}
    demo_narrow = demonstrated_narrow(load_table(), utility.train_videos_)
    out["demonstrated_narrow"] = demo_narrow
    for key, results in runs.items():
        out[key] = report(key, results, videos, list(utility.fluent_names_), models[key],
                          demo_narrow)
    if experience is not None:
        first = next(iter(runs))
        bound = learnability(experience, runs[first], utility, ops)
        out["learnability"] = bound
        gbm, lin = bound["gbm"], bound["linear_all"]
        print(f"\nModels of the whole state: gradient boosting on all {ops.n_fluents} "
              f"fluents, one regressor per operator, fitted on the {len(experience)} folds of "
              f"the training garments to their actual gains, predicts the {gbm['folds']} "
              f"closed-loop folds of the {first} run from the state observed before each "
              f"with r {gbm['r']:.2f}, MAE {gbm['mae']:.2f}; a law of each fluent's change "
              f"linear in all {ops.n_fluents} (ridge per fluent, table units, the same folds; "
              f"the candidate PDDL law the refined model lacks) with r {lin['r']:.2f}, MAE "
              f"{lin['mae']:.2f}.")
    if not args.no_noise:
        results = next(iter(runs.values()))
        noise = noise_floor()
        act = [s[2] for r in results for s in r["closed"]["steps"]]
        jit = [r["jitter"] for r in results for _ in r["closed"]["steps"]]
        ceil = ceilings(noise, act, float(np.mean(jit)) if jit else 0.0)
        noise.update(ceil)
        out["noise_floor"] = noise
        print(f"\nNoise floor: {noise['states']} cloth-world states seen {noise['views']} times "
              f"each with other camera noise: std of the perceived U {noise['u_std']:.3f}, of "
              f"a gain {noise['gain_std']:.3f}; a jittered fold made again with other hand "
              f"draws: std of its gain {noise['hand_gain_std']:.3f}. Against the closed "
              f"loop's actual gains (std {np.std(act):.2f}) a model without error reaches at "
              f"best r {ceil['r_max']:.2f} and MAE {ceil['mae_min']:.2f} (gain noise "
              f"{ceil['gain_noise']:.3f} per fold)."
              + (" The targets r >= 0.8 and MAE <= 0.2 lie within what the noise allows."
                 if ceil["r_max"] >= 0.8 and ceil["mae_min"] <= 0.2 else
                 " The noise alone puts the targets r >= 0.8 and MAE <= 0.2 out of reach."))
    if args.plot:
        print(f"predicted vs actual gain -> {plot_gains(runs, args.plot)}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=str)


def min_extent(text):
    """--min-extent: metres >= 0 (finite), or 'none'."""
    from deductive_fold.checks import check_number
    from deductive_fold.errors import DataError

    if text.strip().lower() == "none":
        return None
    try:
        return check_number(float(text), "--min-extent", 0)
    except (ValueError, DataError) as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc}" if isinstance(exc, DataError)
                                         else f"{text!r} is not a number of metres") from None


def experience_model(args, utility, ops, planner):
    """(the operator model with effects refined on the cloth world's own folds, the
    Experience or None): read from --refined-model, else gathered by the closed loop on
    the training garments (seeds 1000 and up, disjoint from the benchmark's) in
    --refine-rounds rounds, the first with the videos-only model, each later one with the
    round before's refined model, refitted on the folds of all rounds."""
    from deductive_fold.execute.experience import refine_by_experience
    from deductive_fold.operators import load_operators

    if args.refined_model:
        return load_operators(args.refined_model), None
    from deductive_fold.execute.experience import training_garments

    refined, experience, _ = refine_by_experience(
        utility, ops, args.refine_rounds, planner=planner,
        garments=training_garments(args.training_scale),
        demonstrations=(load_table(), utility.train_videos_),
        progress=not args.no_progress, regimes=args.regimes, partners=args.paired,
        dense=args.all_fluents)
    if args.save_refined:
        refined.save(args.save_refined)
    return refined, experience


def learnability(experience, results, utility, ops):
    """How well could a model of the whole fluent state predict these gains? Two regressors,
    one per operator, fitted on the experience's folds (the training garments) and asked
    for the gain of every closed-loop fold of ``results`` from the state observed before
    it: scikit-learn's gradient boosting on all the fluents (model coordinates) fitted to
    the actual gains, a flexible regressor of the gain itself; and the candidate PDDL law
    the refined model does not have, each fluent's change linear in all the fluents, in
    the table's units (``RidgeCV`` per fluent, alpha by cross-validation over whole
    garments; in model coordinates it predicts these gains less well). Neither is a model
    option. {"gbm": {folds, r, mae}, "linear_all": {...}}."""
    from sklearn.ensemble import GradientBoostingRegressor
    from sklearn.linear_model import RidgeCV
    from sklearn.model_selection import GroupKFold

    from deductive_fold.domain.garment import GarmentFacts

    names = list(ops.fluent_names)
    view = utility.evaluator(names)
    ex_ops = np.asarray(experience.operators)
    groups = np.asarray(experience.garments)
    z_tr = experience.start / experience.divisor
    g_tr = view(experience.start + experience.delta) - view(experience.start)
    fitted = {}

    def fit(op):
        m = ex_ops == op
        if m.sum() < 8:
            return None
        gbm = GradientBoostingRegressor(n_estimators=150, max_depth=2, learning_rate=0.05,
                                        random_state=0).fit(z_tr[m], g_tr[m])
        x = experience.start[m]
        mu, sd = x.mean(0), x.std(0)
        sd[sd == 0] = 1.0
        n_g = len(set(groups[m]))
        cv = list(GroupKFold(min(5, n_g)).split(x, groups=groups[m])) if n_g >= 2 else None
        ridges = [RidgeCV(alphas=(0.01, 0.1, 1.0, 10.0, 100.0), cv=cv,
                          scoring="neg_mean_absolute_error").fit((x - mu) / sd, d)
                  for d in experience.delta[m].T]
        return gbm, ridges, mu, sd

    pred = {"gbm": [], "linear_all": []}
    act = []
    for r in results:
        facts = GarmentFacts.from_dict(r["closed"]["garment_facts"])
        for e in r["closed"]["errors"]:
            if e["operator"] not in fitted:
                fitted[e["operator"]] = fit(e["operator"])
            if fitted[e["operator"]] is None:
                continue
            gbm, ridges, mu, sd = fitted[e["operator"]]
            div = ops.operator(e["operator"]).divisor(facts)
            b, a = np.array(e["observed_before"]), np.array(e["observed_after"])
            z = (b / div)[None]
            before = view(b[None])[0]
            pred["gbm"].append(float(gbm.predict(z)[0]))
            after = b + np.array([rg.predict(((b - mu) / sd)[None])[0] for rg in ridges])
            pred["linear_all"].append(float(view(after[None])[0] - before))
            act.append(float(view(a[None])[0] - before))
    return {k: {"folds": len(act), "r": pearson(p, act),
                "mae": float(np.mean(np.abs(np.subtract(p, act)))) if act else float("nan")}
            for k, p in pred.items()}


def report(key, results, videos, names, model, demo_narrow=None):
    """Print the tables of one operator model's runs; their summary numbers."""
    effects = None if model is None else model.training.get("effects")
    label = ("videos-only operator model (the default)" if model is None else
             f"operator model of {model.training.get('source')}, {len(model)} operators "
             f"({', '.join(model.names)}), clustered on "
             f"{model.features.get('cluster_on', 'changes')}" if effects is None else
             "operator model with effects refined on cloth-world experience (" +
             effects["source"] + "; refined: " + ", ".join(effects["refined"]) + ")")
    print(f"\n=== {label} ===")
    rows = []
    for r in results:
        c, o, rc = r["closed"], r["open"], r["recipe"]
        rows.append((r["kind"], r["seed"], "yes" if r["jitter"] else "",
                     " ".join(op.replace("fold_", "") for op in c["first_plan"]) or "(none)",
                     c["done"], c["rejected"], c["replans"], c["utility_final"], o["done"],
                     o["rejected"], o["utility_final"], rc["utility_final"], c["layers"],
                     o["layers"], rc["layers"]))
    print("Per garment: the first plan; closed loop (folds made, rejected, re-plans, final "
          "U); open loop (made, rejected, final U); the recipe's final U; final layers "
          "closed / open / recipe")
    print(format_table(["garment", "seed", "jitter", "first plan", "made", "rej", "replans",
                        "U", "made", "rej", "U", "recipe U", "layers", "open", "recipe"],
                       rows, "{:.2f}"))
    closed, open_ = summarise(results, "closed"), summarise(results, "open")
    print(f"\nTargets (issue 10), {key} model; closed loop: {closed['steps']} folds, "
          f"{closed['replans']} re-plans; open loop: {open_['steps']} folds")
    print(targets_table(closed, open_, videos, demo_narrow))
    (r_lo, r_hi), (m_lo, m_hi) = bootstrap_ci(results, "closed")
    closed["ci"] = {"r": [r_lo, r_hi], "mae": [m_lo, m_hi]}
    print(f"Closed loop, 95% intervals over garments (bootstrap, whole garments resampled): "
          f"per-step r {closed['r']:.2f} [{r_lo:.2f}, {r_hi:.2f}], MAE {closed['mae']:.2f} "
          f"[{m_lo:.2f}, {m_hi:.2f}]")
    print("\nPer garment kind: predicted vs actual gain per step (the step's prediction), "
          "closed loop and open loop: folds, r, MAE, bias (predicted - actual)")
    kinds = per_kind(results)
    print(format_table(["kind", "folds", "r", "MAE", "bias", "open folds", "r", "MAE",
                        "bias"],
                       [[k, *(f"{v:.2f}" if isinstance(v, float) else v
                              for m in ("closed", "open") for v in row[m])]
                        for k, row in kinds.items()]))
    folds = by_fold_number(results)
    print("\nBy the fold's place in its run, closed loop: folds, r, MAE, bias of the step's "
          "prediction; the std of the perceived U of the state after the fold between two "
          "more camera views, and the MAE against one view of a model that knew each such "
          "state's expected view exactly (the camera's part of the error)")
    print(format_table(["fold", "folds", "r", "MAE", "bias", "view std", "camera floor"],
                       folds, "{:.2f}"))
    out = {"garments": results, "closed": closed, "open": open_, "per_kind": kinds,
           "by_fold": folds}
    if results and "closed_floor" in results[0]:
        floored = summarise(results, "closed_floor")
        floor = results[0]["closed_floor"]["min_extent"]
        from deductive_fold.planner.support import support_floor
        print(f"\nThe closed loop again with a user's floor on the extents "
              f"(--min-extent {floor:g}: no plan makes width or height narrower), against the "
              f"data's floor (the narrowest training key frame)")
        print(floor_table(closed, floored, floor, support_floor(model or bundled_models()[1])))
        out["closed_floor"] = floored
    for mode, summary in (("closed", closed), ("open", open_)):
        fl, per_op = attribution(results, mode, "one_step", names)
        fl_plan, per_op_plan = attribution(results, mode, "plan", names)
        summary["attribution"] = {"fluents": fl, "fluents_plan": fl_plan, "operators": per_op,
                                  "operators_plan": per_op_plan}
    a = closed["attribution"]
    print("\nWhere the closed loop's error of predicted gain comes from, fluent by fluent "
          "(the utility is a sum over fluents): mean |error| of the fluent's part, its mean "
          "(bias), its share of the squared error; one step from the observed state, and "
          "the plan's")
    print(format_table(["fluent", "|e| one-step", "bias", "share", "|e| plan", "bias",
                        "share"],
                       [(x[0], x[1], x[2], x[3], y[1], y[2], y[3])
                        for x, y in zip(a["fluents"], a["fluents_plan"])], "{:+.3f}"))
    print("\n... and operator by operator (one step): folds, MAE, bias, share of the squared "
          "error, the fluents that carry it")
    print(format_table(["operator", "folds", "MAE", "bias", "share", "fluents (share)"],
                       a["operators"], "{:+.3f}"))
    exact = exact_fluents(results, "closed", names)
    closed["exact_fluents"] = exact
    print("\n... and what a model that predicted some fluents' changes exactly (and kept its "
          "errors on the others) would reach, one step, closed loop")
    print(format_table(["fluents predicted exactly", "r", "MAE"], exact, "{:.2f}"))
    return out


if __name__ == "__main__":
    main()

"""Choose the default utility by evidence: cross-validation over whole videos.

For each seed, the 45 videos are shuffled into a pool of 30 and 15 held-out videos; models
are fitted on nested random subsets of 5, 10, 20 and 30 pool videos and scored on the
held-out ones (``utility.evaluate.ComparisonSuite``, ties counted apart):

  dense       within-video pairs, later preferred (dense pairwise accuracy)
  f<l         videos whose final state is not preferred to the first (violations)
  states      a state of one video vs a state of another >= GAP behind in relative progress
  gains       gains of transitions of different videos whose progress spans differ >= GAP
  cross       the mean of states and gains: the selection score

Stage 1 scores the whole grid without pursuit (piecewise: knots x C x smoothness; linear:
C). Stage 2 adds ranking pursuit to the best stage-1 models, and scores the previous
default (pursuit, 6 knots, C = 1) with each smoothness of the grid.
Every model is also fitted on the paper's 30/15 split, which must keep 0 first<last
violations and dense accuracy >= 99% to be eligible. The eligible models whose mean cross
score over all sizes and seeds lies within two paired standard errors (over the seeds'
splits) of the best are tied with it; of those resolved better than the previous default
(by 2 paired s.e.) the one that changes the fewest of its hyper-parameters wins (then the
higher score): no choice rests on a difference the splits cannot resolve.

    python benchmarks/utility_selection.py            # the full grid (~minutes)
    python benchmarks/utility_selection.py --quick    # a small grid, 3 seeds
    python benchmarks/utility_selection.py --json out.json
"""

import argparse
import itertools
import json
import time

import numpy as np
from threadpoolctl import threadpool_limits

from deductive_fold.datasets import load_table, paper_split
from deductive_fold.text import format_table
from deductive_fold.utility import UtilityModel
from deductive_fold.utility.evaluate import ComparisonSuite

SIZES = (5, 10, 20, 30)
GAP = 0.25
KINDS = ("dense", "first_last", "cross_states", "cross_gains")
PREVIOUS_DEFAULT = dict(kind="piecewise", n_knots=6, C=1.0, smoothness=0.0, pursuit=True)


def grid(quick):
    knots, Cs, smooth = ((3, 6), (1.0,), (0.0, 10.0)) if quick else \
        ((3, 4, 6, 8, 10), (0.1, 1.0, 10.0), (0.0, 1.0, 10.0, 100.0))
    out = [dict(kind="piecewise", n_knots=k, C=c, smoothness=s, pursuit=False)
           for k, c, s in itertools.product(knots, Cs, smooth)]
    out += [dict(kind="linear", n_knots=2, C=c, smoothness=0.0, pursuit=False) for c in Cs]
    return out


def name(cfg):
    if cfg["kind"] == "linear":
        base = f"linear C={cfg['C']:g}"
    else:
        base = f"pw k={cfg['n_knots']} C={cfg['C']:g} s={cfg['smoothness']:g}"
    return base + (" +pursuit" if cfg["pursuit"] else "")


def splits(table, seeds):
    vids = table.video_ids()
    out = []
    for seed in range(seeds):
        perm = [int(v) for v in np.random.default_rng(seed).permutation(vids)]
        pool, test = perm[:30], sorted(perm[30:])
        out.append((pool, ComparisonSuite(table, test, GAP)))
    return out


def run_config(cfg, table, folds, paper):
    """Scores per size (list over seeds) and the paper split's held-out result."""
    per_size = {n: [] for n in SIZES}
    for pool, suite in folds:
        for n in SIZES:
            m = UtilityModel(**cfg).fit(table, pool[:n])
            per_size[n].append(suite.score(m))
    train, suite = paper
    p = suite.score(UtilityModel(**cfg).fit(table, train))
    return per_size, p


def cross(score):
    return 0.5 * (score["cross_states"]["agree"] + score["cross_gains"]["agree"])


def summarise(cfg, per_size, paper):
    row = {"config": cfg, "name": name(cfg), "sizes": {}}
    all_cross = []
    for n, scores in per_size.items():
        c = np.array([cross(s) for s in scores])
        all_cross.append(c)
        row["sizes"][n] = {
            "cross_mean": float(c.mean()), "cross_min": float(c.min()),
            "cross": c.tolist(),
            "dense_mean": float(np.mean([s["dense"]["agree"] for s in scores])),
            "first_last_violations": int(sum(s["first_last"]["violations"] for s in scores)),
            "ties": float(np.mean([np.mean([s[k]["ties"] for k in KINDS]) for s in scores])),
            "min_margin_ratio": float(min(s[k]["min_margin_ratio"] for s in scores
                                          for k in KINDS)),
        }
    row["per_seed_cross"] = np.mean(all_cross, axis=0).tolist()   # mean over sizes, per seed
    row["score"] = float(np.mean(all_cross))
    c5, c30 = row["sizes"][5]["cross_mean"], row["sizes"][30]["cross_mean"]
    row["gap_5_vs_30"] = (c30 - c5) / c30
    row["paper"] = {"dense": paper["dense"]["agree"],
                    "first_last_violations": paper["first_last"]["violations"],
                    "cross": cross(paper),
                    "ties": float(np.mean([paper[k]["ties"] for k in KINDS]))}
    row["eligible"] = (row["paper"]["first_last_violations"] == 0
                       and row["paper"]["dense"] >= 0.99)
    return row


def table_rows(rows):
    out = []
    for r in rows:
        s = r["sizes"]
        out.append((r["name"], f"{100 * r['score']:.2f}",
                    *(f"{100 * s[n]['cross_mean']:.2f}" for n in SIZES),
                    f"{100 * s[5]['cross_min']:.2f}", f"{100 * r['gap_5_vs_30']:+.2f}",
                    f"{100 * np.mean([s[n]['dense_mean'] for n in SIZES]):.2f}",
                    sum(s[n]["first_last_violations"] for n in SIZES),
                    f"{100 * np.mean([s[n]['ties'] for n in SIZES]):.3f}",
                    f"{100 * r['paper']['dense']:.1f}", r["paper"]["first_last_violations"],
                    "yes" if r["eligible"] else "no"))
    return out


HEADERS = ["model", "cross %", *(f"n={n}" for n in SIZES), "n=5 min", "5 vs 30 %",
           "dense %", "f<l viol.", "ties %", "30/15 dense %", "30/15 f<l", "eligible"]


def changes(cfg):
    """How many hyper-parameters of ``cfg`` differ from the previous default's."""
    keys = ("kind", "C", "smoothness", "pursuit") + (("n_knots",) if cfg["kind"] != "linear"
                                                       else ())
    return sum(cfg[k] != PREVIOUS_DEFAULT[k] for k in keys)


def resolved(a, b):
    """True if ``a`` beats ``b`` by more than 2 paired s.e., False if it loses by more."""
    m, e = paired(a, b)
    return True if m > 2 * e else (False if m < -2 * e else None)


def paired(a, b):
    """Mean difference of the cross score of ``a`` over ``b`` and its paired standard error
    over the seeds' splits."""
    d = np.array(a["per_seed_cross"]) - np.array(b["per_seed_cross"])
    return float(d.mean()), (float(d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1 else 0.0)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="small grid, 3 seeds")
    ap.add_argument("--seeds", type=int, help="seeds (random 30/15 splits; default 10)")
    ap.add_argument("--top", type=int, default=3, help="stage-1 models given pursuit")
    ap.add_argument("--json", metavar="FILE", help="also write every number as JSON")
    args = ap.parse_args()
    seeds = args.seeds or (3 if args.quick else 10)
    t0 = time.perf_counter()
    table = load_table()
    folds = splits(table, seeds)
    train, test = paper_split(table)
    paper = (train, ComparisonSuite(table, test, GAP))

    def score_all(cfgs):
        return [summarise(c, *run_config(c, table, folds, paper)) for c in cfgs]

    with threadpool_limits(1):
        stage1 = score_all(grid(args.quick))
        ranked = sorted(stage1, key=lambda r: -r["score"])
        best = [r["config"] for r in ranked if r["eligible"]][:args.top]
        extra = [{**PREVIOUS_DEFAULT, "smoothness": s} for s in sorted(
            {c["smoothness"] for c in grid(args.quick)})]   # the previous default, smoothed
        stage2 = score_all(list({name(c): c for c in
                                 [{**c, "pursuit": True} for c in best] + extra}.values()))
    rows = sorted(stage1 + stage2, key=lambda r: -r["score"])
    elig = [r for r in rows if r["eligible"]]
    # No choice may rest on a difference the splits cannot resolve (2 paired s.e.): the
    # candidates are the models not resolved worse than the best and resolved better than
    # the previous default; the one changing the fewest of its hyper-parameters wins (then
    # the higher score). With no candidate the previous default stays.
    prev = next(r for r in rows if r["config"] == PREVIOUS_DEFAULT)
    tied = [r for r in elig if r is elig[0] or resolved(elig[0], r) is not True]
    better = [r for r in tied if resolved(r, prev) is True]
    win = min(better, key=lambda r: (changes(r["config"]), -r["score"])) if better else prev
    run = next(r for r in elig if r is not win)
    margin, se = paired(win, run)
    margin_prev, sep = paired(win, prev)

    print(f"utility selection: {seeds} random 30/15 splits, nested training subsets "
          f"{SIZES}, progress gap {GAP}; {len(rows)} models, {time.perf_counter() - t0:.0f} s")
    print("cross % = mean agreement of cross-video states and gains over sizes and seeds;"
          " n=5 min = worst seed at 5 videos;")
    print("5 vs 30 % = (30-video - 5-video) / 30-video; ties % = share of comparisons within "
          "the tie tolerance (never counted as agreement)\n")
    print(format_table(HEADERS, table_rows(rows)))
    print(f"\nwinner: {win['name']}  cross {100 * win['score']:.2f}%, "
          f"{100 * win['sizes'][5]['cross_mean']:.2f}% with 5 videos")
    print(f"  {len(tied)} models are not resolved worse than the best {elig[0]['name']}, "
          f"{len(better)} of them are resolved better than the previous default; the winner "
          f"changes {changes(win['config'])} of its hyper-parameters, the fewest")
    print(f"  over the best other eligible model {run['name']}: {100 * margin:+.3f} points "
          f"(paired s.e. {100 * se:.3f} over {seeds} splits)")
    for key, alt in (("pursuit", True), ("smoothness", 0.0)):
        other = next((r for r in rows if r["config"] == {**win["config"], key: alt}), None)
        if other is not None and other is not win:
            m, e = paired(win, other)
            print(f"  over the same with {key}={alt}: {100 * m:+.3f} points (paired s.e. "
                  f"{100 * e:.3f})")
    print(f"  over the previous default {prev['name']}: {100 * margin_prev:+.3f} points "
          f"(paired s.e. {100 * sep:.3f})")
    w5, w30 = win["sizes"][5]["cross_mean"], win["sizes"][30]["cross_mean"]
    print(f"  mean over {seeds} subsets of 5 videos {100 * w5:.2f}% vs 30 videos "
          f"{100 * w30:.2f}%: {100 * (w30 - w5) / w30:.2f}% apart (target <= 3%)")
    print(f"  paper 30/15: dense {100 * win['paper']['dense']:.1f}%, first<last violations "
          f"{win['paper']['first_last_violations']}, cross {100 * win['paper']['cross']:.2f}%")
    ratios = [r["sizes"][n]["min_margin_ratio"] for r in rows for n in SIZES]
    print(f"  smallest |difference| / tie tolerance among all reported choices: "
          f"{np.nanmin(ratios):.6f} (> 1: no choice rests on a difference within it)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"seeds": seeds, "sizes": SIZES, "gap": GAP, "rows": rows,
                       "winner": win["name"], "runner_up": run["name"],
                       "tied": [r["name"] for r in tied], "better": [r["name"] for r in better],
                       "margin": margin, "paired_se": se,
                       "previous_default": prev["name"], "margin_previous": margin_prev,
                       "paired_se_previous": sep}, fh, indent=1)


if __name__ == "__main__":
    main()

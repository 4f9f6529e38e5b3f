"""Judgements built from held-out demonstrations instead of people, for Figure 3.

    .venv/bin/python examples/decisions_from_videos.py -o outputs/derived_decisions.csv
    deductive-fold evaluate-preferences outputs/utility.json outputs/derived_decisions.csv \
        --curve 30 --draws 10 -o outputs/figures/agreement_curve.png

The paper's human votes are not shipped. Here a decision compares a state of one held-out
video with a state of another that is at least ``--gap`` behind it in relative progress
(key-frame position / (key frames - 1)), or the gains of two transitions of different
videos whose progress spans differ by that much; the more advanced option gets the vote.
A random sample of ``--n`` of each kind (seeded) keeps the file small.
"""

import argparse

import numpy as np

from deductive_fold.datasets import load_table, paper_split
from deductive_fold.utility import preferences as prefs


def main():
    ap = argparse.ArgumentParser(description="decisions CSV from held-out videos")
    ap.add_argument("-o", "--out", default="outputs/derived_decisions.csv")
    ap.add_argument("--n", type=int, default=30, help="decisions of each kind")
    ap.add_argument("--gap", type=float, default=0.25, help="least progress difference")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    table = load_table()
    test = paper_split(table)[1]
    rng = np.random.default_rng(args.seed)
    out = []
    for kind in ("states", "transitions"):
        pool = prefs.decisions_from_videos(table, test, kind, args.gap)
        pick = sorted(rng.choice(len(pool), min(args.n, len(pool)), replace=False))
        for i in pick:              # option a is the advanced one in half of them, at random
            d = pool[i]
            out.append(d if rng.random() < 0.5 else
                       prefs.Decision(d.name, d.b, d.a, d.votes_b, d.votes_a, d.line))
    path = prefs.write_decisions(args.out, out)
    print(f"{len(out)} decisions from the {len(test)} held-out videos -> {path}")


if __name__ == "__main__":
    main()

"""Simulated t-shirt demonstrations against the real ones.

Renders N random t-shirt demonstrations with the virtual Kinect, measures them with the
perception extractor, prints per fluent the real (fluents.dat) and simulated min/max of
initial and final states, and how often the utility learned from the first 30 real
videos ranks a simulated final state above its initial state.

    python examples/simulated_vs_real_fluents.py [--n 50] [--seed 0] [--json]
"""

import argparse
import json
import time

from deductive_fold.datasets import load_table
from deductive_fold.domain.bundled import bundled_models
from deductive_fold.world.consistency import (
    format_range_table,
    range_comparison,
    ranking_agreement,
    simulate_table,
)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=50, help="simulated demonstrations (default 50)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workdir", help="keep the recordings here")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    t0 = time.perf_counter()
    sim, demos = simulate_table(args.n, "t-shirt", args.seed, workdir=args.workdir,
                                progress=not args.json)
    elapsed = time.perf_counter() - t0
    real = load_table()
    model = bundled_models()[0]      # the default utility, learned on the paper's split
    rows = range_comparison(real, sim)
    rank = ranking_agreement(model, sim)
    if args.json:
        print(json.dumps({"n": args.n, "seed": args.seed, "fluents": rows, "ranking": rank,
                          "seconds": elapsed}, indent=2))
        return
    print(f"{args.n} simulated t-shirt demonstrations (seed {args.seed}), "
          f"{len(sim)} states, {elapsed:.0f} s to render and extract")
    print("initial and final states; 'in' = share of simulated values inside the real range\n")
    print(format_range_table(rows))
    print(f"\nthe default utility (learned on real videos {model.train_videos_[0]}-"
          f"{model.train_videos_[-1]}) ranks the final state above the initial one in "
          f"{rank['agreement']:.0%} of {rank['n']} simulated demonstrations "
          f"(smallest gain {min(rank['gains']):.2f})")


if __name__ == "__main__":
    main()

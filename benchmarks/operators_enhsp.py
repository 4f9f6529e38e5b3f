"""Operators on the paper's split and ENHSP on every test video's task. Prints the figures
of issue 3 and a table of ENHSP time per problem:

- operators learned on the first 30 videos (no labels; labels only name and judge them):
  the chosen number of operators, ARI/NMI against the 11 labels and the mirror-merged ones,
  precondition recall and effect error per fluent on the 15 test videos;
- ENHSP through unified-planning on "from test video k's initial state, reach the default
  goal box around its final state" (target: at least 13 of 15 solved), time per problem;
- with --sweep, the solved count for other goal boxes (tolerances, all 12 fluents).

    python benchmarks/operators_enhsp.py [--timeout 30] [--sweep]
"""

import argparse
import sys
import time

import numpy as np

from deductive_fold.datasets import load_segments, load_table, paper_split
from deductive_fold.domain.bundled import default_operators
from deductive_fold.domain.enhsp import solve_videos
from deductive_fold.domain.problem import GOAL_TOLERANCE
from deductive_fold.operators.evaluate import evaluate
from deductive_fold.operators.report import evaluation_lines, model_lines
from deductive_fold.text import format_table


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--timeout", type=float, default=30.0, help="ENHSP limit per problem, s")
    ap.add_argument("--sweep", action="store_true", help="also other goal boxes")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-progress", action="store_true",
                    help="no progress bars (they show on a terminal only, on stderr)")
    args = ap.parse_args()
    bars = sys.stderr.isatty() and not args.no_progress

    table, segments = load_table(), load_segments()
    train, test = paper_split(table)
    t0 = time.perf_counter()
    model = default_operators(table, train, segments, args.seed)
    fit_s = time.perf_counter() - t0
    print(f"operators learned on videos {train[0]}-{train[-1]} in {fit_s:.2f} s")
    print("\n".join(model_lines(model)))
    print("\n".join(evaluation_lines(evaluate(model, table, test, segments))))
    print()

    rows = solve_videos(model, table, test, timeout=args.timeout, progress=bars)
    print("ENHSP (unified-planning OneshotPlanner, gbfs + hadd): from each test video's "
          f"initial state to +-{GOAL_TOLERANCE:g} std of the demonstrations' final states, on "
          "the fluents they "
          f"agree on ({', '.join(model.demonstrations['goal_fluents'])}), around its final state")
    print(format_table(["video", "status", "seconds", "plan", "demo", "goal ok", "plan steps"],
                       [(r["video"], r["status"], r["seconds"], r["plan_length"] or "-",
                         r["demonstrated_length"], "yes" if r["goal_reached"] else "no",
                         " > ".join(r["plan"])) for r in rows], "{:.2f}"))
    secs = np.array([r["seconds"] for r in rows])
    solved = sum(r["status"] == "solved" for r in rows)
    print(f"solved {solved} of {len(rows)}; seconds per problem: mean {secs.mean():.2f}, "
          f"median {np.median(secs):.2f}, max {secs.max():.2f}\n")

    if args.sweep:
        out = []
        for fluents in ("agreeing", "all"):
            for tol in (1.0, 1.5, 2.0, 3.0):
                rs = solve_videos(model, table, test, tolerance=tol, fluents=fluents,
                                  timeout=args.timeout, progress=bars)
                out.append((fluents, tol, sum(r["status"] == "solved" for r in rs),
                            sum(r["status"] == "unsolvable" for r in rs),
                            sum(r["status"] == "timeout" for r in rs),
                            float(np.mean([r["seconds"] for r in rs]))))
        print("goal boxes (tolerance in std of the demonstrations' final states):")
        print(format_table(["goal fluents", "tolerance", "solved", "proved unsolvable",
                            "timeout", "mean s"], out, "{:.2f}"))


if __name__ == "__main__":
    main()

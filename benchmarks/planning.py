"""Three planners on the same 15 problems (the paper's test videos 31-45): from each test
video's initial state, with the models learned on videos 1-30.

- beam: this planner (beam search with dynamic programming, the planner's default width
  and depth), maximising the utility;
- greedy: the paper's original planner, greedy best-first toward the goal vector (the
  utility-ranked target: the demonstrated final state of highest utility), Euclidean
  distance in standardised fluents, up to 1000 expansions, operators applied from their
  nearest example anywhere (the paper's) -- and, as a second row, only where the Problem's
  preconditions hold;
- ENHSP (unified-planning OneshotPlanner), goal = the default box (+-GOAL_TOLERANCE std of
  the demonstrations' final states, on width and height) around the same target, on the
  same Problem (the domain's, with the planner's state bounds as preconditions).

Every plan is scored the same way: replayed in that Problem (mean effects, exact numbers)
up to its first inapplicable step; "U" is the utility where it ends, "ok" whether all of
it was applicable. Times are the planner calls (the beam: building its fluent space from
the models and searching; greedy: the same space and its search; ENHSP: the solve call,
Java start included), not the learning. Also prints beam vs exhaustive search at depths
1-5 and the 15-video table of the plan's utility against the demonstration's.

    python benchmarks/planning.py [--no-enhsp] [--repeat 5] [--timeout 30]
"""

import argparse
import statistics
import sys
import time

import numpy as np
from tqdm.auto import tqdm

from deductive_fold.datasets import load_table, paper_split
from deductive_fold.domain import goal_box
from deductive_fold.domain.bundled import bundled_models
from deductive_fold.planner.baseline import greedy_plan, member_examples
from deductive_fold.planner.goals import demonstrated_candidates, rank
from deductive_fold.planner.plan import planning_problem
from deductive_fold.planner.search import BEAM_WIDTH, search_plans
from deductive_fold.planner.space import FluentSpace
from deductive_fold.text import format_table


def score(space, view, names):
    """(utility where the plan ends in the Problem, all applicable, steps executed)."""
    x = space.initial.copy()
    done = 0
    for n in names:
        j = space.index(n)
        if not space.applicable(x[None])[0, j]:
            break
        x = space.step(x, j)
        done += 1
    return float(view(space.to_float(x[None]))[0]), done == len(names), done


def timed(fn, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--no-enhsp", action="store_true", help="skip ENHSP")
    ap.add_argument("--repeat", type=int, default=5, help="time each call as the best of N")
    ap.add_argument("--timeout", type=float, default=30.0, help="ENHSP limit per problem, s")
    ap.add_argument("--no-progress", action="store_true",
                    help="no progress bars (they show on a terminal only, on stderr)")
    args = ap.parse_args()

    table = load_table()
    train, test = paper_split(table)
    utility, ops = bundled_models()
    names = list(ops.fluent_names)
    view = utility.evaluator(names)
    examples = member_examples(ops, table)
    demos = rank(demonstrated_candidates(table, train, view, names))
    target = demos[0]
    box = goal_box(ops, target.fluents).bounds
    std = ops.demonstrations["state_std"]
    enhsp_ok = not args.no_enhsp
    if enhsp_ok:
        from deductive_fold.domain.enhsp import PlannerUnavailable, check_enhsp
        try:
            check_enhsp()
        except PlannerUnavailable as exc:
            print(f"ENHSP skipped: {exc}", file=sys.stderr)
            enhsp_ok = False
    print(f"models learned on videos {train[0]}-{train[-1]}: utility on "
          f"{', '.join(utility.selected_)}; {len(ops)} operators ({', '.join(ops.names)})")
    print(f"utility-ranked target (greedy's goal vector, ENHSP's goal box): demonstrated "
          f"final state {target.ref}, U = {target.utility:.3f}; box "
          + ", ".join(f"{n} in [{lo:.3f}, {hi:.3f}]" for n, (lo, hi) in box.items()) + "\n")

    variants = {"greedy (paper)": dict(applicability="any", goal_box=None),
                "greedy, stops in the box": dict(applicability="any", goal_box=box),
                "greedy, Problem's preconditions": dict(applicability="space", goal_box=None)}
    rows, res = [], {k: [] for k in ["beam", *variants, "ENHSP"]}
    quiet = True if args.no_progress else None          # None: bars on a terminal only
    for v in tqdm(test, desc="planners", unit="problem", leave=False, disable=quiet):
        rr = table.rows_of(v)
        x0, demo_u = table.values[rr[0]], float(utility.utility(table.values[rr[-1]]))

        def beam(x0=x0):
            sp = FluentSpace.from_operators(ops, x0)
            r = search_plans(sp, view)
            return sp, r.plan(r.best)

        (space, plan_b), t_b = timed(beam, args.repeat)
        u_b, ok_b, _ = score(space, view, plan_b)
        res["beam"].append({"U": u_b, "len": len(plan_b), "s": t_b, "ok": ok_b})
        row = [v, demo_u, u_b, len(plan_b), 1e3 * t_b]
        for name, kw in variants.items():
            def greedy(kw=kw, x0=x0):
                sp = FluentSpace.from_operators(ops, x0)
                return greedy_plan(sp, examples, target.fluents, None, 1000,
                                   kw["goal_box"], std, kw["applicability"])

            g, t_g = timed(greedy, 1 if kw["goal_box"] is None else args.repeat)
            u_g, ok_g, _ = score(space, view, g.plan)
            res[name].append({"U": u_g, "len": len(g.plan), "s": t_g, "ok": ok_g,
                              "expansions": g.expansions,
                              "own_U": float(view(g.states[-1:])[0])})
            if name == "greedy (paper)":
                row += [u_g, len(g.plan), "yes" if ok_g else "no", 1e3 * t_g]
        if enhsp_ok:
            from deductive_fold.domain import solve
            fp = planning_problem(ops, space, box, name=f"fold_video_{v}")
            e = solve(fp, timeout=args.timeout)
            u_e, ok_e, _ = score(space, view, e.plan) if e.solved else (np.nan, False, 0)
            res["ENHSP"].append({"U": u_e, "len": len(e.plan), "s": e.seconds, "ok": ok_e,
                                 "status": e.status})
            row += [e.status, u_e, len(e.plan) if e.solved else "-", 1e3 * e.seconds]
        rows.append(row)

    head = ["video", "demo U", "beam U", "len", "ms", "greedy U", "len", "ok", "ms"]
    if enhsp_ok:
        head += ["ENHSP", "U", "len", "ms"]
    print("Per problem: final utility (replayed in the shared Problem), plan length, time "
          "(greedy: the paper's)")
    print(format_table(head, rows, "{:.3f}"))

    b = np.array([r["U"] for r in res["beam"]])
    t_beam = np.array([r["s"] for r in res["beam"]])
    summary = []
    for name, rs in res.items():
        if not rs:
            continue
        u = np.array([r["U"] for r in rs], float)
        t = np.array([r["s"] for r in rs], float)
        summary.append((name, int(np.sum(b >= np.nan_to_num(u, nan=-np.inf) - 1e-9)),
                        float(np.nanmean(u)), sum(bool(r["ok"]) for r in rs),
                        float(np.mean([r["len"] for r in rs])), 1e3 * t.mean(),
                        1e3 * np.median(t), f"{t.mean() / t_beam.mean():.0f}x",
                        f"{np.min(t / t_beam):.0f}x"))
    print(f"\nSummary over the {len(test)} problems (beam >=: problems where the beam's "
          "utility is at least this planner's; ok: plans applicable in the Problem)")
    print(format_table(["planner", "beam >=", "mean U", "ok", "mean len", "mean ms",
                        "median ms", "time / beam's", "min ratio"], summary, "{:.2f}"))
    g = res["greedy (paper)"]
    own = np.array([r["own_U"] for r in g])
    print(f"greedy (paper), by its own nearest-example predictions: U >= beam's on "
          f"{int(np.sum(own >= b - 1e-9))} of {len(b)}; expansions: "
          f"{statistics.mean(r['expansions'] for r in g):.0f} on average")

    print(f"\nBeam search (width {BEAM_WIDTH}) vs exhaustive search, best utility, the "
          f"{len(test)} problems:")
    brows = []
    for depth in tqdm((1, 2, 3, 4, 5), desc="beam vs exhaustive", unit="depth", leave=False,
                      disable=quiet):
        eq, t_ex, t_bm, n_ex, n_bm = 0, 0.0, 0.0, 0, 0
        for v in test:
            sp = FluentSpace.from_operators(ops, table.values[table.rows_of(v)[0]])
            ex, te = timed(lambda sp=sp, depth=depth: search_plans(sp, view, "exhaustive",
                                                             max_depth=depth), 1)
            bm, tb = timed(lambda sp=sp, depth=depth: search_plans(sp, view, max_depth=depth), 1)
            eq += abs(ex.utility[ex.best] - bm.utility[bm.best]) <= 1e-9
            t_ex, t_bm, n_ex, n_bm = t_ex + te, t_bm + tb, n_ex + ex.n_nodes, n_bm + bm.n_nodes
        brows.append((depth, f"{eq}/{len(test)}", n_ex, n_bm, 1e3 * t_ex, 1e3 * t_bm))
    print(format_table(["depth", "equal", "exhaustive nodes", "beam nodes", "exhaustive ms",
                        "beam ms"], brows, "{:.1f}"))

    print(f"\nThe {len(test)} test videos: plan's final utility vs the demonstrated final "
          "state's")
    print(format_table(["video", "demonstrated U", "plan U", "plan - demo", "steps",
                        "demo steps"],
                       [(v, r[1], r[2], r[2] - r[1], r[3], len(table.rows_of(v)) - 1)
                        for v, r in zip(test, rows)], "{:+.3f}"))
    print(f"plan >= demonstration on {sum(r[2] >= r[1] - 1e-3 for r in rows)} of {len(rows)}")


if __name__ == "__main__":
    main()

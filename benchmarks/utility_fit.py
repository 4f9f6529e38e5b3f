"""Time the utility fit (paper eq. 2), ranking pursuit, and the fast solver's agreement
with the cvxpy reference. Prints tables; targets from issue 2:
dense bundled fit <= 0.05 s, pursuit <= 1 s, 10^5 pairs <= 10 s.

    python benchmarks/utility_fit.py [--repeat 5] [--skip-large]
"""

import argparse
import time

import numpy as np
from tqdm.auto import tqdm

from deductive_fold.datasets import load_table, paper_split
from deductive_fold.utility import UtilityModel
from deductive_fold.utility.synthetic import synthetic_table


def best_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def table(headers, rows):
    widths = [max(len(h), *(len(str(r[i])) for r in rows)) for i, h in enumerate(headers)]
    print("  ".join(h.rjust(w) for h, w in zip(headers, widths)))
    print("  ".join("-" * w for w in widths))
    for r in rows:
        print("  ".join(str(c).rjust(w) for c, w in zip(r, widths)))
    print()


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--skip-large", action="store_true", help="skip the 10^5-pair rows")
    ap.add_argument("--no-progress", action="store_true",
                    help="no progress bars (they show on a terminal only, on stderr)")
    args = ap.parse_args()

    data = load_table()
    train, _ = paper_split(data)
    rows = []
    for label, kw, target in [
        ("bundled sparse fit", dict(ranking="sparse", pursuit=False), None),
        ("bundled dense fit", dict(ranking="dense", pursuit=False), 0.05),
        ("bundled dense fit, cvxpy", dict(ranking="dense", solver="cvxpy", pursuit=False), None),
        ("bundled dense pursuit (default)", dict(), 1.0),
        ("bundled sparse pursuit", dict(ranking="sparse"), 1.0),
    ]:
        t, m = best_time(lambda kw=kw: UtilityModel(**kw).fit(data, train), args.repeat)
        ok = "" if target is None else ("yes" if t <= target else "NO")
        rows.append((label, m.n_pairs_, len(m.fluent_names_), f"{t:.4f}",
                     "" if target is None else f"{target:g}", ok, f"{m.objective_:.4f}"))
    print("Bundled data (30 training videos, 6 knots, C=1), best of", args.repeat)
    table(["case", "pairs", "fluents", "seconds", "target", "met", "objective"], rows)

    rows = []
    sizes = [1_000, 10_000] + ([] if args.skip_large else [100_000])
    for n_pairs in tqdm(sizes, desc="synthetic sizes", unit="size", leave=False,
                        disable=True if args.no_progress else None):
        for n_fluents in (12, 50):
            videos = int(np.ceil(n_pairs / 15))  # 6 frames a video -> 15 dense pairs
            tab = synthetic_table(videos, 6, n_fluents, seed=1)
            rep = 1 if n_pairs >= 100_000 else min(args.repeat, 3)
            t, m = best_time(lambda tab=tab: UtilityModel(pursuit=False).fit(tab), rep)
            target = 10.0 if n_pairs >= 100_000 else None
            ok = "" if target is None else ("yes" if t <= target else "NO")
            rows.append((m.n_pairs_, n_fluents, m.n_pairs_ and len(m.knots_[0]) - 1,
                         f"{t:.3f}", "" if target is None else f"{target:g}", ok,
                         "yes" if m.solver_info_["converged"] else "no",
                         f"{m.train_violations_ / m.n_pairs_:.3f}"))
    print("Synthetic dense tables (liblinear solver)")
    table(["pairs", "fluents", "ramps/fluent", "seconds", "target", "met", "converged",
           "violated share"], rows)

    rows = []
    for n_videos, n_fluents, C in [(10, 5, 1.0), (20, 12, 1.0), (30, 12, 10.0), (60, 12, 0.1)]:
        tab = synthetic_table(n_videos, 6, n_fluents, noise=0.2, seed=2)
        ref = UtilityModel(solver="cvxpy", C=C, pursuit=False).fit(tab)
        fast = UtilityModel(solver="liblinear", C=C, tol=1e-8, pursuit=False).fit(tab)
        gap = (fast.objective_ - ref.objective_) / ref.objective_
        du = np.max(np.abs(fast.utility(tab) - ref.utility(tab)))
        rows.append((ref.n_pairs_, n_fluents, C, f"{ref.objective_:.6f}", f"{fast.objective_:.6f}",
                     f"{gap:+.2e}", f"{du:.1e}"))
    print("Fast solver against the cvxpy (CLARABEL) optimum of the same objective")
    table(["pairs", "fluents", "C", "cvxpy objective", "liblinear objective", "relative gap",
           "max |dU|"], rows)


if __name__ == "__main__":
    main()

"""Large corpora on Dask (issue 15): serial against a local cluster of 2 workers.

Makes (or reuses, ``--corpus DIR``) a corpus of N simulated t-shirt recordings with
``simulate_batch`` (random recipes, 8 frames at rest per state and 2 in motion, as
``deductive-fold simulate`` writes by default), then times

- ``extract`` of the N recordings (settled key frames), in this process and on a
  LocalCluster of ``--workers`` single-threaded processes;
- ``simulate --batch`` of ``--simulate`` demonstrations (render + extract), both ways
  (``--simulate 0`` skips it);

and checks that both ways give the identical table. The cluster is started and its
workers have imported the pipeline before the clock starts (a cluster serves many runs);
its start-up is printed apart. Memory: the peak resident set of each worker process
(``ru_maxrss``), of this process in the serial run, and what the results weigh on the way
back (frames never travel: a worker reads its recordings itself).

    python benchmarks/scale.py                 # 20 recordings, 2 workers
    python benchmarks/scale.py --n 40 --workers 2 --simulate 8
    python benchmarks/scale.py --corpus /tmp/corpus   # keep the corpus for reruns

Target: >= 1.7x on 2 cores for >= 20 recordings. The load average is printed: other
processes on the machine take cores from both runs, and more from the parallel one.
"""

import argparse
import os
import pickle
import resource
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from deductive_fold.parallel import Runner
from deductive_fold.perception.extract import extract_table
from deductive_fold.text import format_table
from deductive_fold.world.batch import simulate_batch


def peak_rss_mib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def warm_up():
    """Import what a unit needs (on a worker: once, before the clock starts): the
    pipeline's modules and the libraries they load when first used (open3d, OpenCV)."""
    import cv2  # noqa: F401
    import open3d  # noqa: F401

    import deductive_fold.perception.extract  # noqa: F401
    import deductive_fold.perception.segment  # noqa: F401
    import deductive_fold.world.batch  # noqa: F401
    return os.getpid()


def same(a, b):
    return (a.fluent_names == b.fluent_names and np.array_equal(a.videos, b.videos)
            and np.array_equal(a.frames, b.frames) and np.array_equal(a.values, b.values))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=20, help="recordings to extract (default 20)")
    ap.add_argument("--workers", type=int, default=2, help="local Dask workers (default 2)")
    ap.add_argument("--simulate", type=int, default=8,
                    help="demonstrations of the simulate --batch timing (default 8; 0: skip)")
    ap.add_argument("--corpus", help="folder of the corpus, made if missing and kept "
                                     "(default: a temporary folder, removed)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    load0 = os.getloadavg()
    tmp = tempfile.mkdtemp(prefix="deductive-fold-scale-")
    corpus = Path(args.corpus) if args.corpus else Path(tmp) / "corpus"
    try:
        t = time.perf_counter()
        if not (corpus / "batch.json").exists():
            with Runner(workers=args.workers) as run:
                simulate_batch(args.n, corpus, seed=args.seed, runner=run, progress=False)
            print(f"made {args.n} recordings in {time.perf_counter() - t:.0f} s "
                  f"({args.workers} workers) -> {corpus}")
        recs = sorted(corpus.glob("demo_*"))[: args.n]
        n_frames = sum(len(list(r.glob("frame_*_depth.png"))) for r in recs)
        mib = sum(f.stat().st_size for r in recs for f in r.iterdir()) / 2 ** 20
        rows = []

        warm_up()                       # the same imports as the workers', off the clock
        t = time.perf_counter()
        serial = extract_table(recs, progress=False)
        t_serial = time.perf_counter() - t
        rss_serial = peak_rss_mib()
        if args.simulate:
            t = time.perf_counter()
            sim_serial = simulate_batch(args.simulate, Path(tmp) / "sim_serial",
                                        seed=args.seed + 1, progress=False).table
            t_sim_serial = time.perf_counter() - t

        t = time.perf_counter()
        with Runner(workers=args.workers) as run:
            t_start = time.perf_counter() - t
            t = time.perf_counter()
            pids = run.client.run(warm_up)
            t_warm = time.perf_counter() - t
            t = time.perf_counter()
            dist = extract_table(recs, progress=False, runner=run)
            t_dist = time.perf_counter() - t
            rss_extract = run.client.run(peak_rss_mib)
            if args.simulate:
                t = time.perf_counter()
                sim_dist = simulate_batch(args.simulate, Path(tmp) / "sim_dist",
                                          seed=args.seed + 1, progress=False,
                                          runner=run).table
                t_sim_dist = time.perf_counter() - t
            rss_workers = run.client.run(peak_rss_mib)
        load1 = os.getloadavg()

        back = len(pickle.dumps([(r.values, r.frame) for r in dist[2]])) / 2 ** 10
        rows.append([f"extract {len(recs)} recordings ({n_frames} frames, {mib:.0f} MiB)",
                     t_serial, t_dist, t_serial / t_dist,
                     "yes" if same(serial[0], dist[0]) else "NO"])
        if args.simulate:
            rows.append([f"simulate --batch {args.simulate} (render + extract)",
                         t_sim_serial, t_sim_dist, t_sim_serial / t_sim_dist,
                         "yes" if same(sim_serial, sim_dist) else "NO"])
        print(f"\n{len(serial[0])} key frames; cluster of {args.workers} workers "
              f"(pids {', '.join(map(str, pids.values()))}): started in {t_start:.1f} s, "
              f"pipeline imported in {t_warm:.1f} s (not in the times below)")
        print(format_table(["work", "serial s", f"{args.workers} workers s", "speed-up",
                            "identical"], rows, "{:.2f}"))
        mem = [["this process, serial run (peak RSS)", rss_serial]]
        mem += [[f"worker {i + 1} after extract (peak RSS)", v]
                for i, v in enumerate(rss_extract.values())]
        if args.simulate:
            mem += [[f"worker {i + 1} after simulate too (peak RSS)", v]
                    for i, v in enumerate(rss_workers.values())]
        print("\nmemory, MiB")
        print(format_table(["process", "MiB"], mem, "{:.0f}"))
        print(f"results sent back for the table: {back:.0f} KiB for {len(dist[2])} rows "
              f"(frames stay on the workers; {mib:.0f} MiB of recordings)")
        print(f"\nload average before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, after "
              f"{load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f} on {os.cpu_count()} cores "
              f"(target: >= 1.7x on 2 cores for >= 20 recordings)")
    finally:
        shutil.rmtree(Path(tmp), ignore_errors=True)   # a corpus named by --corpus is kept


if __name__ == "__main__":
    main()

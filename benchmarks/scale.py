"""Large corpora on Dask (issue 15): serial against a local cluster of 2 workers.

Times, in this process (serial) and on a LocalCluster of ``--workers`` single-threaded
processes (``--workers N`` of the CLI):

- ``simulate --batch N``: N seeded random-recipe t-shirt demonstrations, each rendered
  (8 frames at rest per state, 2 in motion, as ``deductive-fold simulate`` writes) and its
  key frames measured where it was written; the serial run's folder is the corpus below;
- ``extract`` of those N recordings (every frame measured, settled key frames chosen),

and checks that both ways give the identical table. The cluster is started and its
workers have imported the pipeline before the clock starts (a cluster serves many runs);
its start-up is printed apart.

What a wall-clock ratio means depends on what else runs on the machine, so the benchmark
also prints the CPU time (user + system, ``getrusage``) of the serial process and of each
worker over the same work: CPU / wall of the serial run says how many cores it used (1.0:
one; the serial path is not itself parallel), the CPU per unit says whether a worker
does more work per unit than the serial run, and "CPU speed-up" = serial CPU / (the
workers' CPU / the number of workers) is the speed-up when each worker has a core to
itself, but for the wait on the last unit (on a shared machine a starved worker does fewer
units and the other more; on free cores they spread evenly). On a machine with exactly
one core per worker the scheduler (this process) takes its CPU from the workers' cores:
"with scheduler's CPU" counts it in, serial CPU / ((workers' + this process's CPU) / the
number of workers), the speed-up to expect there. Minor
page faults per unit show allocation costs (see ``parallel.WORKER_ENVIRON``; the
workers are configured by ``parallel.LOCAL_CLUSTER_CONFIG``). Memory:
the peak resident set (``ru_maxrss``) of the serial process and of each worker, and what
the results weigh on the way back (frames never travel: a worker reads its recordings).

    python benchmarks/scale.py                  # 20 demonstrations, 2 workers (~2-3 min)
    python benchmarks/scale.py --n 40 --workers 2
    python benchmarks/scale.py --corpus /tmp/corpus   # keep the corpus; reruns extract it
                                                      # (add --no-simulate to skip simulate)

Target: >= 1.7x on 2 cores for >= 20 recordings. The load average is printed: other
processes on the machine take cores from both runs, and more from the parallel one. Where
the kernel groups CPU shares by session (``sched_autogroup``, on by default on many Linux
desktops and VMs), a busy other session leaves this one the same share whether it runs one
process or three: the serial run and the workers together then get the same CPU per second
(serial CPU/wall against the workers' sum / wall shows it) and the wall ratio is ~1 whatever
the cluster does; the CPU speed-up still says what the cluster does with its cores.
"""

import argparse
import os
import pickle
import resource
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from deductive_fold.parallel import Runner
from deductive_fold.perception.extract import extract_table
from deductive_fold.text import format_table
from deductive_fold.world.batch import BATCH_NAME, simulate_batch


def usage():
    """(CPU s = user + system, minor page faults, peak RSS MiB) of the calling process."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime, r.ru_minflt, r.ru_maxrss / 1024.0


def autogroup():
    """Whether Linux groups the CPU share by session (``sched_autogroup``)."""
    try:
        return Path("/proc/sys/kernel/sched_autogroup_enabled").read_text().strip() == "1"
    except OSError:
        return False


def warm_up():
    """Import what a unit needs (on a worker: once, before the clock starts): the
    pipeline's modules and the libraries they load when first used (open3d, OpenCV)."""
    import cv2  # noqa: F401
    import open3d  # noqa: F401

    import deductive_fold.perception.extract  # noqa: F401
    import deductive_fold.perception.segment  # noqa: F401
    import deductive_fold.world.batch  # noqa: F401
    import deductive_fold.world.camera  # noqa: F401
    return os.getpid()


def same(a, b):
    return (a.fluent_names == b.fluent_names and np.array_equal(a.videos, b.videos)
            and np.array_equal(a.frames, b.frames) and np.array_equal(a.values, b.values))


class Measure:
    """Wall, CPU and page faults of this process (and of the workers, given a client)
    over a ``with`` block."""

    def __init__(self, client=None):
        self.client = client

    def __enter__(self):
        self.u0 = usage()
        self.w0 = self.client.run(usage) if self.client else {}
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self.t0
        u1 = usage()
        self.cpu, self.faults = u1[0] - self.u0[0], u1[1] - self.u0[1]
        w1 = self.client.run(usage) if self.client else {}
        # a worker restarted in between (none should) has no "before": count all of it
        self.workers = [(w1[a][0] - self.w0.get(a, (0, 0))[0],
                         w1[a][1] - self.w0.get(a, (0, 0))[1], w1[a][2]) for a in sorted(w1)]
        return False


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=20,
                    help="demonstrations to simulate and recordings to extract (default 20)")
    ap.add_argument("--workers", type=int, default=2, help="local Dask workers (default 2)")
    ap.add_argument("--corpus", help="folder of the corpus to extract: made (by the serial "
                                     "simulate run) if missing, and kept (default: a "
                                     "temporary folder, removed)")
    ap.add_argument("--no-simulate", action="store_true",
                    help="time extract only (needs an existing --corpus)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if args.n < 1 or args.workers < 1:
        ap.error("--n and --workers must be at least 1")

    load0 = os.getloadavg()
    tmp = Path(tempfile.mkdtemp(prefix="deductive-fold-scale-"))
    corpus = Path(args.corpus) if args.corpus else tmp / "corpus"
    have_corpus = (corpus / BATCH_NAME).exists()
    if args.no_simulate and not have_corpus:
        ap.error("--no-simulate needs --corpus DIR of an existing corpus")
    try:
        print(f"{args.n} demonstrations / recordings, {args.workers} workers, "
              f"{os.cpu_count()} cores", flush=True)
        warm_up()                       # the same imports as the workers', off the clock
        serial = {}
        if not args.no_simulate:
            with Measure() as m:
                table = simulate_batch(args.n, tmp / "sim" if have_corpus else corpus,
                                       seed=args.seed, progress=False).table
            serial["simulate"] = (m, table)
            print(f"serial simulate --batch {args.n}: {m.wall:.1f} s", flush=True)
        recs = sorted(corpus.glob("demo_*"))[: args.n]
        n_frames = sum(len(list(r.glob("frame_*_depth.png"))) for r in recs)
        mib = sum(f.stat().st_size for r in recs for f in r.iterdir()) / 2 ** 20
        with Measure() as m:
            ex = extract_table(recs, progress=False)
        serial["extract"] = (m, ex[0])
        rss_serial = usage()[2]
        print(f"serial extract of {len(recs)}: {m.wall:.1f} s", flush=True)

        dist = {}
        t = time.perf_counter()
        with Runner(workers=args.workers) as run:
            t_start = time.perf_counter() - t
            t = time.perf_counter()
            pids = run.client.run(warm_up)
            t_warm = time.perf_counter() - t
            if not args.no_simulate:
                with Measure(run.client) as m:
                    table = simulate_batch(args.n, tmp / "sim_dist", seed=args.seed,
                                           progress=False, runner=run).table
                dist["simulate"] = (m, table)
                print(f"{args.workers} workers simulate --batch {args.n}: {m.wall:.1f} s",
                      flush=True)
            with Measure(run.client) as m:
                dex = extract_table(recs, progress=False, runner=run)
            dist["extract"] = (m, dex[0])
        load1 = os.getloadavg()

        names = {"simulate": f"simulate --batch {args.n} (render + extract)",
                 "extract": f"extract {len(recs)} recordings ({n_frames} frames, "
                            f"{mib:.0f} MiB)"}
        rows, cpu_rows = [], []
        for key in ("simulate", "extract"):
            if key not in dist:
                continue
            (s, ts), (d, td) = serial[key], dist[key]
            work_cpu = sum(c for c, _, _ in d.workers)
            n = args.n if key == "simulate" else len(recs)
            rows.append([names[key], f"{s.wall:.1f}", f"{d.wall:.1f}",
                         f"{s.wall / d.wall:.2f}x", f"{s.cpu * len(d.workers) / work_cpu:.2f}x",
                         f"{s.cpu * len(d.workers) / (work_cpu + d.cpu):.2f}x",
                         "yes" if same(ts, td) else "NO"])
            cpu_rows.append([key, f"{s.cpu:.1f}", f"{s.cpu / s.wall:.2f}",
                             " + ".join(f"{c:.1f}" for c, _, _ in d.workers),
                             f"{d.cpu:.1f}", f"{s.cpu / n:.2f}", f"{work_cpu / n:.2f}",
                             f"{s.faults / n:,.0f}",
                             f"{sum(f for _, f, _ in d.workers) / n:,.0f}"])
        print(f"\ncluster of {args.workers} workers (pids "
              f"{', '.join(map(str, pids.values()))}): started in {t_start:.1f} s, pipeline "
              f"imported in {t_warm:.1f} s (not in the times below)")
        print(format_table(["work", "serial s", f"{args.workers} workers s", "speed-up",
                            "CPU speed-up", "with scheduler's CPU", "identical"], rows))
        print("\nCPU time (user + system), s; page faults (minor) per unit")
        print(format_table(["work", "serial CPU", "serial CPU/wall", "worker CPU (each)",
                            "this process (scheduler)", "CPU/unit serial",
                            "CPU/unit workers", "faults/unit serial", "faults/unit workers"],
                           cpu_rows))
        mem = [["this process, serial runs", f"{rss_serial:.0f}"]]
        mem += [[f"worker {i + 1}", f"{rss:.0f}"]
                for i, (_, _, rss) in enumerate(dist["extract"][0].workers)]
        print("\npeak resident memory, MiB")
        print(format_table(["process", "MiB"], mem))
        back = len(pickle.dumps([(r.values, r.frame) for r in dex[2]])) / 2 ** 10
        print(f"results sent back for the table: {back:.0f} KiB for {len(dex[2])} rows "
              f"(frames stay on the workers; {mib:.0f} MiB of recordings)")
        print(f"\nload average before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, after "
              f"{load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f} on {os.cpu_count()} cores "
              f"(target: >= 1.7x on 2 cores for >= 20 recordings; a load above ~0.5 "
              f"before the run means other work shares the cores: read the CPU speed-up)")
        if autogroup() and load0[0] > 0.5:
            print("the kernel shares the CPU between sessions (sched_autogroup), not between "
                  "processes: while other sessions are busy, this session's serial process "
                  "and its workers together get one session's share, and the wall ratio says "
                  "little of the cluster (compare serial CPU/wall with the workers' sum)")
        if not all(r[-1] == "yes" for r in rows):
            print("the tables differ", file=sys.stderr)
            return 1
        return 0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)   # a corpus named by --corpus is kept


if __name__ == "__main__":
    sys.exit(main())

"""Where independent units of work run: in this process, on a local Dask cluster, or on a
running Dask cluster (``dask.distributed``).

A unit is one recording to extract, one seeded demonstration to simulate, one fold of a
cross-validation. ``map_units(fn, units)`` calls ``fn(unit)`` for each and returns the
results in the order of ``units`` whatever order they finish in, so a run on a cluster
gives the same output as a serial one. Units carry paths and parameters, never frames:
a worker reads its recording itself, and only the (small) results travel back.

- neither ``workers`` nor ``scheduler``: in this process, one unit after the other (Dask
  is not even imported, so the one-machine path costs nothing);
- ``workers=N``: a ``LocalCluster`` of N single-threaded worker processes on this machine,
  closed when the call (or the :class:`Runner` block) ends;
- ``scheduler="tcp://HOST:PORT"``: a ``Client`` of a running scheduler, whose workers must
  have this package installed and see the same paths (a shared file system).

A unit that raises one of ``catch`` (the project's expected failures: a malformed
recording, a fold that cannot be made) is a :class:`Failure` named after the unit, and the
other units still finish; with ``strict`` the first failure is raised instead and the
rest is cancelled. A worker lost mid-run is Dask's business: its tasks are run again on
another worker, so the results are the same; a unit that kills a worker every time it runs
(Dask gives up after ``distributed.scheduler.allowed-failures`` tries, and it is run once
more alone, since Dask also blames the bystanders on a dying worker) is a Failure too.
Any other exception is a bug and propagates.

Progress is shown as results come back (a tqdm bar on a terminal, see ``progress.py``).
"""

import contextlib
import time
import uuid
from dataclasses import dataclass, field

from .errors import DeductiveFoldError

# The extra that brings Dask (pyproject.toml); named in the error when it is missing.
EXTRA = "cluster"
MAX_WORKERS = 256            # a local cluster is a process per worker; more is a typo
CONNECT_TIMEOUT_S = 30       # how long to wait for a --scheduler before giving up
NO_WORKER_TIMEOUT_S = 120    # how long a map waits on a cluster without any worker
POLL_S = 0.02                # how often a map waiting for results looks for them
WORKERS_POLL_S = 2           # and how often at the cluster's workers


# What a local cluster's worker processes are started with, on top of Dask's defaults.
# Dask's nanny sets MALLOC_TRIM_THRESHOLD_=65536 in a worker's environment (so that freed
# memory goes back to the system at once); setting it switches off glibc's adaptive mmap
# threshold, so every array over 128 KiB (a 640x480 depth frame, its cloud) is a fresh
# mmap whose pages fault in zeroed: on extract that is ~9x the page faults, 4x the system
# time and ~50% more CPU per recording than the same code in this process
# (benchmarks/scale.py prints the CPU per recording both ways). None unsets it (Dask's
# documented way). OMP_NUM_THREADS=1 etc. stay: a worker is one thread.
WORKER_ENVIRON = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}

# The worker's event loop wakes 100 times a second to sample the running task's stack
# (the statistical profiler, shown only on the dashboard, which a local cluster of ours
# has not) and 50 times a second to measure its own latency (tick); each wake-up takes the
# GIL from the unit. On extract of 20 recordings on 2 workers that was 2-4 s of CPU
# outside the units (~10% of theirs) and ~4x the involuntary context switches; with these
# (the values Dask's own test clusters use) ~0.9 s. A tick of 500 ms still reports an event
# loop blocked for over distributed.admin.tick.limit (3 s).
WORKER_QUIET = {"distributed.worker.profile.enabled": False,
                "distributed.admin.tick.interval": "500ms"}

# The scheduler sends a worker a new unit only when its thread is free (Dask's default,
# 1.1, sends a single-threaded worker two: the second can wait behind a long unit while
# the other worker has nothing left), so units are handed out largest first
# (``cost``) and the cluster finishes as one would by hand.
SCHEDULER_CONFIG = {"distributed.scheduler.worker-saturation": 1.0}

LOCAL_CLUSTER_CONFIG = {**WORKER_ENVIRON, **WORKER_QUIET, **SCHEDULER_CONFIG}


class ClusterError(DeductiveFoldError):
    """The cluster cannot be used as asked (Dask missing, scheduler unreachable)."""


@dataclass(frozen=True)
class Failure:
    """A unit that failed: its index in the units, its name, and why (one line)."""

    index: int
    name: str
    error: str
    kind: str          # the exception's class name
    exception: BaseException = field(default=None, compare=False, repr=False)

    def to_dict(self):
        return {"index": self.index, "name": self.name, "error": self.error, "kind": self.kind}

    def __str__(self):
        return f"{self.name}: {self.error}"


@dataclass
class UnitResults:
    """``results[i]`` is ``fn(units[i])``, or None where unit i failed (see ``failures``,
    in the order of the units)."""

    results: list
    failures: list

    @property
    def succeeded(self):
        """Indices of the units that succeeded, in order."""
        failed = {f.index for f in self.failures}
        return [i for i in range(len(self.results)) if i not in failed]


class _Failed:
    """What a unit returns instead of raising an expected error, so the scheduler sees a
    finished task (not an erred one) and the exception object stays whole."""

    def __init__(self, exc):
        self.exc = exc


_NOTHING = object()


def _call(fn, unit, catch, shared=None, with_shared=False):
    # BLAS single-threaded: a unit's matrices are small (threads add overhead), and a
    # threaded BLAS sums in an order that depends on its thread count, which would make a
    # worker's last digits differ from this process's
    from threadpoolctl import threadpool_limits

    try:
        with threadpool_limits(1, user_api="blas"):
            return fn(shared, unit) if with_shared else fn(unit)
    except catch as exc:
        return _Failed(exc)


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise ClusterError("--workers and --scheduler need Dask: pip install "
                           f"'deductive-fold[{EXTRA}]' (or 'dask[distributed]')") from None
    return distributed


def check_workers(workers, scheduler):
    """The pair of options as given, or a ClusterError saying what is wrong."""
    if workers is not None and scheduler is not None:
        raise ClusterError("give --workers or --scheduler, not both")
    if workers is not None and not 1 <= int(workers) <= MAX_WORKERS:
        raise ClusterError(f"--workers must be 1 to {MAX_WORKERS}, not {workers}")
    if scheduler is not None and not str(scheduler).strip():
        raise ClusterError("--scheduler needs an address such as tcp://HOST:8786")
    return workers, scheduler


class Runner:
    """Runs units where ``workers`` / ``scheduler`` say (see the module docstring). Use it
    as a context manager to run several maps on one cluster; the cluster it started is
    closed at the end of the block (a client of a running scheduler only disconnects)."""

    def __init__(self, workers=None, scheduler=None, memory_limit="auto",
                 no_worker_timeout=NO_WORKER_TIMEOUT_S):
        self.workers, self.scheduler = check_workers(workers, scheduler)
        self.memory_limit = memory_limit
        self.no_worker_timeout = float(no_worker_timeout)
        self.client = None
        self._stack = None

    @property
    def distributed(self):
        return self.workers is not None or self.scheduler is not None

    def describe(self):
        if self.scheduler is not None:
            return f"Dask scheduler {self.scheduler}"
        if self.workers is not None:
            return f"local Dask cluster of {self.workers} worker(s)"
        return "in-process"

    def __enter__(self):
        if not self.distributed:
            return self
        distributed = _import_distributed()
        import logging

        self._stack = contextlib.ExitStack()
        try:
            if self.scheduler is not None:
                try:
                    self.client = self._stack.enter_context(distributed.Client(
                        self.scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False))
                except (OSError, TimeoutError, ValueError) as exc:
                    raise ClusterError(f"cannot reach the Dask scheduler at {self.scheduler}: "
                                       f"{' '.join(str(exc).split()) or type(exc).__name__}"
                                       ) from None
            else:
                import dask

                # glibc's own malloc tuning, quiet event loops, a unit per free worker
                self._stack.enter_context(dask.config.set(LOCAL_CLUSTER_CONFIG))
                cluster = self._stack.enter_context(distributed.LocalCluster(
                    n_workers=int(self.workers), threads_per_worker=1, processes=True,
                    # no dashboard; its HTTP server (always started) on a free local port
                    dashboard_address=None, scheduler_kwargs={"dashboard_address":
                                                              "127.0.0.1:0"},
                    silence_logs=logging.ERROR,
                    memory_limit=self.memory_limit))
                self.client = self._stack.enter_context(
                    distributed.Client(cluster, set_as_default=False))
        except BaseException:
            self._stack.close()
            self._stack = None
            raise
        return self

    def __exit__(self, *exc):
        if self._stack is not None:
            self._stack.close()
            self._stack = None
            self.client = None
        return False

    def map(self, fn, units, names=None, desc="units", unit="unit", progress=True,
            strict=False, catch=(DeductiveFoldError,), shared=_NOTHING, cost=None):
        """``fn`` over ``units`` here or on the cluster; a :class:`UnitResults`.

        ``fn`` must be a module-level function (it is pickled by reference for the
        workers) of one argument, or of two, ``fn(shared, unit)``, when ``shared`` is
        given: an object all units read (a FluentTable), sent to each worker once.
        ``names[i]`` names unit i in failures (default its index). ``desc``/``unit`` label
        the progress bar; ``progress=False`` hides it. ``cost[i]`` estimates unit i's work
        (the frames of a recording): a cluster starts the largest first, so that no worker
        is left with a long unit when the others are done; the results keep the order of
        the units either way (in this process the order of the work is theirs too)."""
        from .progress import progress as progress_bar

        units = list(units)
        names = [str(n) for n in names] if names is not None else [str(i) for i in
                                                                    range(len(units))]
        if len(names) != len(units):
            raise ValueError(f"{len(names)} names for {len(units)} units")
        if cost is not None and len(cost) != len(units):
            raise ValueError(f"{len(cost)} costs for {len(units)} units")
        catch = tuple(catch)
        results, failures = [None] * len(units), []

        def failed(i, exc):
            if strict:
                raise exc
            failures.append(Failure(i, names[i], " ".join(str(exc).split()),
                                    type(exc).__name__, exc))

        with progress_bar(total=len(units), desc=desc, unit=unit,
                          enabled=progress and len(units) > 1) as bar:
            if self.client is None:
                for i, u in enumerate(units):
                    out = _call(fn, u, catch, shared, shared is not _NOTHING)
                    if isinstance(out, _Failed):
                        failed(i, out.exc)
                    else:
                        results[i] = out
                    bar.update(1)
            else:
                self._map_on_cluster(fn, units, catch, shared, results, failed, bar, cost)
        failures.sort(key=lambda f: f.index)
        return UnitResults(results, failures)

    def _wait_all(self, futures, collect):
        """``collect(f)`` for each future as it finishes. A ClusterError when the cluster
        has had no worker for ``no_worker_timeout`` seconds: a nanny that failed to
        restart its worker (it can, on a loaded machine) would leave the tasks waiting
        for ever."""
        from distributed import as_completed

        ready = as_completed(futures, loop=self.client.loop)
        workerless_since, looked = None, time.monotonic()
        while not ready.is_empty():
            done = ready.next_batch(block=False)
            for fut in sorted(done, key=lambda f: str(f.key)):
                collect(fut)
            if not done:
                time.sleep(POLL_S)
            if time.monotonic() - looked < WORKERS_POLL_S:
                continue
            looked = time.monotonic()
            pending = sum(not f.done() for f in futures)
            if pending == 0 or self.client.nthreads():
                workerless_since = None
            elif workerless_since is None:
                workerless_since = time.monotonic()
            elif time.monotonic() - workerless_since > self.no_worker_timeout:
                raise ClusterError(
                    f"the Dask cluster has had no worker for {self.no_worker_timeout:g} s with "
                    f"{pending} unit(s) unfinished (its workers died and were not "
                    "restarted, or none joined)")

    def _map_on_cluster(self, fn, units, catch, shared, results, failed, bar, cost=None):
        if self.client is None:
            raise RuntimeError("Runner.map on a cluster outside its `with` block")
        from distributed.scheduler import KilledWorker

        run = uuid.uuid4().hex[:12]
        with_shared = shared is not _NOTHING
        shared = (self.client.scatter(shared, broadcast=True, hash=False) if with_shared
                  else None)
        # largest first (a stable sort: equal costs, or none, keep the units' order); Dask
        # runs the higher priority first, and the earlier submitted among equals
        order = (sorted(range(len(units)), key=lambda i: -cost[i]) if cost is not None
                 else range(len(units)))
        futures, index = [], {}
        for rank, i in enumerate(order):
            fut = self.client.submit(_call, fn, units[i], catch, shared, with_shared,
                                     pure=False, priority=len(units) - rank,
                                     key=f"{getattr(fn, '__name__', 'unit')}-{run}-{i}")
            futures.append(fut)
            index[fut.key] = i
        suspects = []            # units whose worker died while they ran: killers or bystanders

        def collect(fut, last_try=False):
            i = index[fut.key]
            try:
                out = fut.result()
            except KilledWorker as exc:
                if not last_try:
                    suspects.append(i)
                    fut.release()
                    return
                out = _Failed(ClusterError(f"its worker died every time it ran it ({exc})"))
            if isinstance(out, _Failed):
                failed(i, out.exc)
            else:
                results[i] = out
            fut.release()
            bar.update(1)

        try:
            self._wait_all(futures, collect)
            # Dask blames every task that was on a dying worker, so a bystander of a unit
            # that kills its worker can reach allowed-failures too. Run each suspect again
            # alone: only a unit that kills its worker on its own is a failure
            for i in sorted(suspects):
                fut = self.client.submit(_call, fn, units[i], catch, shared, with_shared,
                                         pure=False, key=f"{getattr(fn, '__name__', 'unit')}"
                                                         f"-{run}-{i}-alone")
                futures.append(fut)
                index[fut.key] = i
                self._wait_all([fut], lambda f: collect(f, last_try=True))
        finally:
            self.client.cancel([f for f in futures if not f.done()])


def map_units(fn, units, workers=None, scheduler=None, **kwargs):
    """``Runner(workers, scheduler).map(fn, units, **kwargs)`` in one call (a local
    cluster is started and closed for it)."""
    with Runner(workers, scheduler) as runner:
        return runner.map(fn, units, **kwargs)


__all__ = ["ClusterError", "Failure", "Runner", "UnitResults", "check_workers", "map_units",
           "EXTRA", "LOCAL_CLUSTER_CONFIG", "WORKER_ENVIRON", "WORKER_QUIET"]

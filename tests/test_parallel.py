"""Units of work on a Dask cluster (issue 15): the same results in the same order as in
this process, failures named while the others finish, a worker killed mid-run changes
nothing, and the one-machine path never imports Dask.

One LocalCluster of 2 single-threaded worker processes serves the module (the test that
kills a worker runs last; its nanny starts a new one)."""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from deductive_fold.errors import DataError
from deductive_fold.parallel import ClusterError, Runner, map_units
from deductive_fold.perception.extract import (
    assemble_table,
    extract_table,
    extract_video,
    video_jobs,
)
from deductive_fold.world.batch import BATCH_NAME, TABLE_NAME, simulate_batch

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    """The address of the local cluster ``--workers 2`` starts (a task that killed its
    worker twice is given up: allowed-failures 1, so the test of a unit that kills its
    worker every time takes two worker restarts, not four)."""
    import dask

    with dask.config.set({"distributed.scheduler.allowed-failures": 1}), \
            Runner(workers=2) as runner:
        yield runner.client.scheduler.address


@pytest.fixture
def dying_cluster():
    """A cluster of its own for a test that kills workers: every death is a nanny
    restarting its worker, and the fewer restarts one cluster sees, the less a loaded
    machine can make one fail."""
    import dask

    with dask.config.set({"distributed.scheduler.allowed-failures": 1}), \
            Runner(workers=2) as runner:
        yield runner.client.scheduler.address


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    """Four small simulated recordings (one frame per state), made in this process."""
    root = tmp_path_factory.mktemp("corpus")
    batch = simulate_batch(4, root / "batch", garment="towel", seed=2, still_frames=1,
                           motion_frames=0, progress=False)
    return batch, sorted((root / "batch").glob("demo_*"))


def square_or_fail(x):
    if x % 3 == 2:
        raise DataError("cannot square this one", f"unit{x}")
    return x * x


def test_in_process_map_does_not_import_dask(corpus):
    _, recs = corpus
    code = ("import sys\n"
            "from deductive_fold.parallel import map_units\n"
            "from deductive_fold.perception.extract import extract_table\n"
            "r = map_units(abs, [-1, 2, -3])\n"
            "assert r.results == [1, 2, 3] and not r.failures\n"
            f"extract_table([{str(recs[0])!r}], keyframes='all', progress=False)\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('dask', 'distributed')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"


def test_cluster_results_in_unit_order_and_failures_named(cluster):
    units = list(range(10))
    names = [f"unit{i}" for i in units]
    serial = map_units(square_or_fail, units, names=names, progress=False)
    with Runner(scheduler=cluster) as runner:
        assert runner.distributed
        on_cluster = runner.map(square_or_fail, units, names=names, progress=False)
        with pytest.raises(DataError, match="unit2: cannot square"):
            runner.map(square_or_fail, units, names=names, progress=False, strict=True)
    assert on_cluster.results == serial.results
    assert on_cluster.results == [None if i % 3 == 2 else i * i for i in units]
    assert [f.name for f in on_cluster.failures] == ["unit2", "unit5", "unit8"]
    assert on_cluster.failures == serial.failures
    assert on_cluster.succeeded == [0, 1, 3, 4, 6, 7, 9]


def test_local_workers_keep_glibc_malloc_tuning(cluster):
    # Dask's nanny would set MALLOC_TRIM_THRESHOLD_, which makes every large array a
    # fresh mmap (~50% more CPU per recording on a worker than in this process)
    client = distributed.Client(cluster, set_as_default=False)
    try:
        env = client.run(lambda: (os.environ.get("MALLOC_TRIM_THRESHOLD_"),
                                  os.environ.get("OMP_NUM_THREADS")))
        # nor do they wake 150 times a second to profile the unit and time their loop
        loops = client.run(lambda dask_worker: (sorted(dask_worker.periodic_callbacks),
                                                dask_worker._tick_interval))
        saturation = client.run_on_scheduler(
            lambda dask_scheduler: dask_scheduler.WORKER_SATURATION)
    finally:
        client.close()
    assert list(env.values()) == [(None, "1")] * 2
    for names, tick in loops.values():
        assert "heartbeat" in names and "profile" not in names and tick == 0.5
    assert saturation == 1.0


def sleep_and_log(log, x):
    with open(log, "a") as f:          # one short line per unit as it starts
        f.write(f"{x}\n")
    time.sleep(0.3)
    return -x


def test_cluster_starts_the_largest_units_first(cluster, tmp_path):
    # a long unit started last keeps one worker busy while the others have finished
    log = tmp_path / "started"
    units = [1, 5, 2, 6, 3, 4]
    with Runner(scheduler=cluster) as runner:
        done = runner.map(sleep_and_log, units, shared=str(log), cost=units,
                          progress=False)
    assert done.results == [-x for x in units]          # in the order of the units
    started = [int(line) for line in log.read_text().split()]
    assert sorted(started) == sorted(units)
    # (the last two in either order: Dask hands the first few units out before it queues)
    assert set(started[:2]) == {6, 5} and set(started[-2:]) == {1, 2}, started
    with pytest.raises(ValueError, match="2 costs for 6 units"):
        runner.map(sleep_and_log, units, shared=str(log), cost=[1, 2])


def exit_on_two(x):
    if x == 2:
        os._exit(3)              # the worker process dies, every time it runs this unit
    return x + 10


def test_unit_that_kills_its_worker_every_time_is_a_named_failure(dying_cluster):
    with Runner(scheduler=dying_cluster) as runner:
        done = runner.map(exit_on_two, range(5), names=[f"u{i}" for i in range(5)],
                          progress=False)
        assert done.results == [10, 11, None, 13, 14]
        assert [(f.name, f.kind) for f in done.failures] == [("u2", "ClusterError")]
        assert "its worker died every time it ran it" in done.failures[0].error
        with pytest.raises(ClusterError, match="worker died every time"):
            runner.map(exit_on_two, range(5), progress=False, strict=True)


def exit_on_first_two_runs(marker):
    runs = len(marker.read_text()) if marker.exists() else 0
    marker.write_text("x" * (runs + 1))
    if runs < 2:
        os._exit(3)              # kills its worker twice, as a bystander can be blamed twice
    return runs


def test_unit_blamed_for_its_workers_death_is_run_again_alone(dying_cluster, tmp_path):
    # Dask gives up on a task after its worker died twice while it was there (allowed-
    # failures 1 here); a bystander of a killer can be so blamed. Run alone once more,
    # it succeeds: a result, not a failure
    marker = tmp_path / "runs"
    with Runner(scheduler=dying_cluster) as runner:
        done = runner.map(exit_on_first_two_runs, [marker], progress=False)
    assert done.failures == []
    assert done.results == [2]
    assert marker.read_text() == "xxx"


def test_a_cluster_without_workers_is_an_error_not_a_wait_for_ever():
    with distributed.LocalCluster(n_workers=0, dashboard_address=None,
                                  scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as lc, \
            Runner(scheduler=lc.scheduler_address, no_worker_timeout=1) as runner:
        with pytest.raises(ClusterError, match=r"no worker for 1 s with 3 unit\(s\) unfinished"):
            runner.map(exit_on_two, [0, 1, 3], progress=False)


def test_cloud_dbscan_on_a_worker_is_the_same_as_here(cluster):
    # open3d's cluster_dbscan (unorganised clouds) searches neighbours on OpenMP threads; a
    # worker runs it on one (OMP_NUM_THREADS=1), this process on its default: touching
    # noisy blobs (many border points) must give the same largest cluster bit for bit
    from deductive_fold.perception.segment import largest_cluster

    rng = np.random.default_rng(0)
    centres = rng.uniform(0, 0.3, (12, 3)) * [1, 1, 0.05]
    pts = np.vstack([c + rng.normal(0, 0.012, (300, 3)) for c in centres])
    here = [largest_cluster(pts, eps, 3, "dbscan") for eps in (0.01, 0.02)]
    client = distributed.Client(cluster, set_as_default=False)
    try:
        there = client.gather([client.submit(largest_cluster, pts, eps, 3, "dbscan",
                                             pure=False) for eps in (0.01, 0.02)])
    finally:
        client.close()
    assert 0 < here[0].sum() < here[1].sum() < len(pts)     # two different clusters
    assert all(np.array_equal(a, b) for a, b in zip(here, there))


def test_options_checked():
    with pytest.raises(ClusterError, match="not both"):
        Runner(workers=2, scheduler="tcp://127.0.0.1:1")
    with pytest.raises(ClusterError, match="--workers must be 1 to"):
        Runner(workers=0)


def test_unreachable_scheduler_is_one_line(monkeypatch):
    import deductive_fold.parallel as parallel

    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT_S", 1)
    with pytest.raises(ClusterError, match="cannot reach the Dask scheduler at "
                                           "tcp://127.0.0.1:9") as err:
        with Runner(scheduler="tcp://127.0.0.1:9"):
            pass
    assert "\n" not in str(err.value)


def _same_tables(a, b):
    assert a.fluent_names == b.fluent_names
    assert np.array_equal(a.videos, b.videos) and np.array_equal(a.frames, b.frames)
    assert np.array_equal(a.values, b.values)       # bit for bit, not approximately


def test_extract_on_cluster_is_identical_to_serial(cluster, corpus, tmp_path):
    batch, recs = corpus
    bad = tmp_path / "no_intrinsics"
    bad.mkdir()
    (bad / "frame_000000_depth.png").write_bytes(b"not a png")
    inputs = [recs[0], recs[1], bad, recs[2], recs[3]]
    serial = extract_table(inputs, keyframes="all", progress=False, strict=False)
    with Runner(scheduler=cluster) as runner:
        dist = extract_table(inputs, keyframes="all", progress=False, strict=False,
                             runner=runner)
        with pytest.raises(DataError, match="no_intrinsics"):
            extract_table(inputs, keyframes="all", progress=False, runner=runner)
    _same_tables(serial[0], dist[0])
    assert serial[1] == dist[1]
    assert [np.array_equal(a, b) for a, b in zip(serial[3], dist[3])] == [True] * len(serial[3])
    failed = [e for e in dist[1] if "failed" in e]
    assert [(e["video"], e["source"]) for e in failed] == [(3, str(bad))]
    assert "intrinsics.json" in failed[0]["failed"]
    assert sorted(set(dist[0].videos)) == [1, 2, 4, 5]
    # the batch's own table measured the same key frames of the same recordings
    good = extract_table(recs, keyframes="all", progress=False)[0]
    _same_tables(good, batch.table)


def test_simulate_batch_on_cluster_writes_the_same_folder(cluster, corpus, tmp_path):
    with Runner(scheduler=cluster) as runner:
        simulate_batch(4, tmp_path / "b", garment="towel", seed=2, still_frames=1,
                       motion_frames=0, progress=False, runner=runner)
    serial_dir = corpus[1][0].parent
    for name in (TABLE_NAME, BATCH_NAME, "demo_0003/simulation.json",
                 "demo_0004/frame_000001_depth.png"):
        assert (tmp_path / "b" / name).read_bytes() == (serial_dir / name).read_bytes(), name
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_simulate_batch_failures(tmp_path):
    # a line fold that misses the garment fails; every demonstration of the batch fails the
    # same way, so the batch says so and writes nothing
    with pytest.raises(DataError, match="no demonstration could be made: demo_0001"):
        simulate_batch(2, tmp_path / "b", garment="towel", folds=["line:5,5,6,5"],
                       still_frames=1, motion_frames=0, progress=False)
    assert not (tmp_path / "b").exists()
    assert not list(tmp_path.iterdir())


# -- the CLI ------------------------------------------------------------------------------
def test_cli_extract_names_a_failed_recording_and_keeps_the_others(cluster, corpus, run_cli,
                                                                   tmp_path):
    _, recs = corpus
    bad = tmp_path / "broken"
    bad.mkdir()
    (bad / "frame_000000_depth.png").write_bytes(b"not a png")
    inputs = [recs[0], bad, recs[1]]
    out = tmp_path / "t.dat"
    rc, text, err = run_cli("extract", *inputs, "-o", out, "--keyframes", "all",
                            "--scheduler", cluster)
    assert rc == 5, err
    assert f"video 2 ({bad})" in text and "1 of 3 video(s) failed" in text
    serial = tmp_path / "serial.dat"
    assert run_cli("extract", recs[0], recs[1], "-o", serial, "--keyframes", "all",
                   "--first-video", 1)[0] == 0
    from deductive_fold.table import FluentTable

    written, alone = FluentTable.read(out), FluentTable.read(serial)
    # the rows of the good recordings alone, the second one numbered video 3
    assert np.array_equal(written.values, alone.values)
    assert sorted(set(written.videos)) == [1, 3]
    strict = tmp_path / "strict.dat"
    rc, text, err = run_cli("extract", *inputs, "-o", strict, "--keyframes", "all",
                            "--scheduler", cluster, "--strict")
    assert rc == 2 and str(bad) in err and len(err.strip().splitlines()) == 1
    assert not strict.exists()


def test_cli_batch_and_kfold_on_cluster_match_serial(cluster, run_cli, tmp_path):
    common = ("simulate", "--garment", "towel", "--folds", "fold_half_h_from_top",
              "--jitter", "--batch", 3, "--still-frames", 1, "--motion-frames", 0, "--json")
    rc, serial, err = run_cli(*common, "--out-dir", tmp_path / "a")
    assert rc == 0, err
    rc, dist, err = run_cli(*common, "--out-dir", tmp_path / "b", "--scheduler",
                            cluster)
    assert rc == 0, err
    assert (tmp_path / "a" / TABLE_NAME).read_bytes() == (tmp_path / "b" / TABLE_NAME).read_bytes()
    assert len((tmp_path / "a" / TABLE_NAME).read_text().splitlines()) > 3
    import json

    assert json.loads(serial)["demonstrations"] == json.loads(dist)["demonstrations"]
    model = tmp_path / "u.json"
    assert run_cli("learn", "-o", model, "--no-progress")[0] == 0
    kfold = ("evaluate", model, "--kfold", 3, "--json")
    rc, a, err = run_cli(*kfold)
    assert rc == 0, err
    rc, b, err = run_cli(*kfold, "--scheduler", cluster)
    assert rc == 0, err
    assert json.loads(a)["cross_validation"] == json.loads(b)["cross_validation"]
    rc, _, err = run_cli("evaluate", model, "--scheduler", cluster)
    assert rc == 2 and "give --kfold too" in err


def test_agreement_curve_on_cluster_is_identical_to_serial(cluster, table, split, tmp_path):
    # the refits of evaluate-preferences --curve: the model and table are shared (sent to
    # each worker once), the subsets drawn here; the same agreements in the same places
    import csv

    from deductive_fold.utility import UtilityModel
    from deductive_fold.utility import preferences as prefs

    path = tmp_path / "d.csv"
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(prefs.HEADER)
        w.writerows([["d1", "31:27", "31:0", 9, 1], ["d2", "35:0", "35:27", 1, 9],
                     ["d3", "32:0", "32:26", 3, 7]])
    decisions = prefs.read_decisions(path, table)
    model = UtilityModel(pursuit=True).fit(table, split[0])
    serial = prefs.agreement_curve(model, table, decisions, 2, draws=2, progress=False)
    with Runner(scheduler=cluster) as runner:
        dist = prefs.agreement_curve(model, table, decisions, 2, draws=2, progress=False,
                                     runner=runner)
    assert dist == serial
    assert [len(r["sparse"]["agree"]) for r in dist["curve"]] == [2, 2]


# -- a worker lost mid-run ----------------------------------------------------------------
def paused_extract(args):
    """``extract_video`` that, the first time it runs video 2, says which process it is in
    and waits for a go (the test kills that process instead); a re-run goes straight on."""
    job, flags = args
    started = Path(flags) / "started"
    if job.video == 2 and not started.exists():
        (Path(flags) / "pid").write_text(str(os.getpid()))
        os.replace(Path(flags) / "pid", started)       # seen whole or not at all
        deadline = time.monotonic() + 300
        while not (Path(flags) / "go").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
    return extract_video(job)


def test_worker_killed_mid_run_gives_the_identical_table(cluster, corpus, tmp_path):
    _, recs = corpus
    jobs = video_jobs(recs, keyframes="all")
    serial = assemble_table(jobs, map_units(extract_video, jobs, progress=False))
    with Runner(scheduler=cluster) as runner:
        client = runner.client
        before = set(client.run(os.getpid).values())
        out = {}
        t = threading.Thread(target=lambda: out.update(done=runner.map(
            paused_extract, [(j, str(tmp_path)) for j in jobs], progress=False)))
        t.start()
        started = tmp_path / "started"
        deadline = time.monotonic() + 300
        while not started.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        pid = int(started.read_text())
        assert pid in before and pid != os.getpid()
        os.kill(pid, signal.SIGKILL)
        (tmp_path / "go").write_text("")
        t.join(300)
        assert not t.is_alive()
        assert pid not in set(client.run(os.getpid).values())
    dist = assemble_table(jobs, out["done"])
    _same_tables(serial[0], dist[0])
    assert serial[1] == dist[1]

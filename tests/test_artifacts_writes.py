"""The artifact writer and reader (issue 13): temp files of the project's naming, stale
ones swept, folder outputs exchanged in one step, interrupts and signals leaving the
previous output as it was, JSON numbers and nesting checked."""

import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from deductive_fold import artifacts
from deductive_fold.artifacts import (
    atomic_directory,
    atomic_write_text,
    parse_json,
    read_json,
    sweep_stale,
)
from deductive_fold.errors import DataError, SchemaError

DEAD_PID = 4194305     # above Linux's largest pid_max: never a live process


def test_temp_names_carry_the_pid_and_are_swept_when_their_process_is_gone(tmp_path):
    target = tmp_path / "u.json"
    dead = tmp_path / f".u.json.{DEAD_PID}.k1ll3d00.tmp"
    mine = tmp_path / f".u.json.{os.getpid()}.w0rk1ng0.tmp"
    old_legacy = tmp_path / ".u.json.abcdefgh.tmp"
    young_legacy = tmp_path / ".u.json.ijklmnop.tmp"
    other = tmp_path / f".v.json.{DEAD_PID}.k1ll3d00.tmp"
    dead_dir = tmp_path / f".u.json.{DEAD_PID}.d1rect0r.tmp"
    for p in (dead, mine, old_legacy, young_legacy, other):
        p.write_text("half")
    dead_dir.mkdir()
    (dead_dir / "frame_000000_depth.png").write_bytes(b"x")
    long_ago = time.time() - 2 * artifacts.STALE_TEMP_AGE_S
    os.utime(old_legacy, (long_ago, long_ago))
    atomic_write_text(target, "new\n")
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == sorted([mine.name, young_legacy.name, other.name, "u.json"])
    assert sweep_stale(tmp_path / "v.json") == [other.name]


def test_a_failed_write_leaves_the_target_and_no_temp_file(tmp_path, monkeypatch):
    target = tmp_path / "u.json"
    target.write_text("previous\n")

    def interrupted(fd):
        raise KeyboardInterrupt
    monkeypatch.setattr(artifacts.os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(target, "new\n")
    assert target.read_text() == "previous\n"
    assert [p.name for p in tmp_path.iterdir()] == ["u.json"]


def test_a_failed_folder_build_leaves_the_old_folder(tmp_path):
    out = tmp_path / "rec"
    out.mkdir()
    (out / "a.txt").write_text("old\n")
    with pytest.raises(KeyboardInterrupt):
        with atomic_directory(out) as tmp:
            (tmp / "b.txt").write_text("new\n")
            raise KeyboardInterrupt
    assert [p.name for p in tmp_path.iterdir()] == ["rec"]
    assert [p.name for p in out.iterdir()] == ["a.txt"]


def test_overwriting_a_recording_never_leaves_it_missing(tmp_path, monkeypatch):
    from deductive_fold.world.camera import NoiseModel, VirtualCamera, write_recording
    from deductive_fold.world.demos import demonstrate

    camera = VirtualCamera(noise=NoiseModel.none())
    rec = write_recording(tmp_path / "rec", demonstrate("towel", []).frames(1, 0), camera)
    seen, exchanged = [], []
    real_replace, real_rmtree, real_exchange = os.replace, shutil.rmtree, artifacts._exchange

    def watch(fn):
        def inner(*a, **k):
            out = fn(*a, **k)
            seen.append((rec / "intrinsics.json").exists() and (rec / "simulation.json").exists())
            return out
        return inner

    def exchange(a, b):
        ok = real_exchange(a, b)
        exchanged.append(ok)
        return ok
    monkeypatch.setattr(artifacts.os, "replace", watch(real_replace))
    monkeypatch.setattr(artifacts.shutil, "rmtree", watch(real_rmtree))
    monkeypatch.setattr(artifacts, "_exchange", watch(exchange))
    frames = demonstrate("towel", ["fold_half_h_from_top"]).frames(1, 0)
    write_recording(rec, frames, camera, overwrite=True)
    if exchanged != [True]:
        pytest.skip("this file system cannot exchange two folders in one step")
    assert seen and all(seen)
    assert len([p for p in rec.iterdir() if p.name.endswith("_depth.png")]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec"]


@pytest.mark.parametrize("text, words", [
    ('{"a": NaN}', "non-finite number NaN"),
    ('{"a": -Infinity}', "non-finite number -Infinity"),
    ('{"a": 1e999}', "non-finite number 1e999"),
    ('{"a": ' + "9" * 5000 + "}", "not valid JSON"),
    ("[" * 65 + "]" * 65, "nested more than 64 levels deep"),
    ("[" * 100_000, "nested more than 64 levels deep"),
    ('{"a": [1, 2', "not valid JSON"),
])
def test_json_numbers_and_nesting(tmp_path, text, words):
    with pytest.raises(SchemaError, match=words) as exc:
        parse_json(text, tmp_path / "x.json")
    assert str(tmp_path / "x.json") in str(exc.value) and "\n" not in str(exc.value)
    assert parse_json("[" * 64 + "]" * 64, "ok.json") is not None


def test_a_non_finite_number_is_never_written(tmp_path):
    from deductive_fold.artifacts import write_json

    out = tmp_path / "m.json"
    out.write_text("previous\n")
    with pytest.raises(DataError, match=r"m.json: non-finite number nan at \$.a\[1\]"):
        write_json(out, {"a": [1.0, float("nan")]}, "s", 1)
    assert out.read_text() == "previous\n" and [p.name for p in tmp_path.iterdir()] == ["m.json"]


def test_json_artifacts_larger_than_the_limit(tmp_path, monkeypatch):
    p = tmp_path / "big.json"
    p.write_text('{"schema": "s", "version": 1, "pad": "' + "x" * 2000 + '"}')
    monkeypatch.setattr(artifacts, "MAX_JSON_BYTES", 1000)
    with pytest.raises(SchemaError, match="larger than the limit"):
        read_json(p, "s")


def test_reading_a_directory_says_so(tmp_path):
    with pytest.raises(SchemaError, match="is a directory, not a file"):
        read_json(tmp_path, "s")


def test_a_signal_at_the_rename_is_handled_after_it(tmp_path, monkeypatch):
    """Ctrl-C while the file is being renamed into place: the rename completes first."""
    got = []
    real = os.replace

    def replace(a, b):
        os.kill(os.getpid(), signal.SIGINT)          # arrives in the middle of the rename
        real(a, b)
    monkeypatch.setattr(artifacts.os, "replace", replace)
    old = signal.signal(signal.SIGINT, lambda *a: got.append((tmp_path / "x.txt").read_text()))
    try:
        atomic_write_text(tmp_path / "x.txt", "whole\n")
    finally:
        signal.signal(signal.SIGINT, old)
    assert got == ["whole\n"]
    assert [p.name for p in tmp_path.iterdir()] == ["x.txt"]


# -- signals, in a subprocess ------------------------------------------------------------
def _default_sigint():
    # A job started in the background (`make test &`, some CI runners) inherits SIGINT
    # ignored, and Python then keeps ignoring it: give the child Ctrl-C's usual disposition.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _cli(*args, cwd):
    return subprocess.Popen([sys.executable, "-m", "deductive_fold", *map(str, args)], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)


def _wait_for_temp(proc, folder, prefix, limit=120):
    t0 = time.monotonic()
    while time.monotonic() - t0 < limit:
        if any(p.name.startswith(prefix) and ".tmp" in p.name for p in folder.iterdir()):
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.005)
    return False


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    d = tmp_path_factory.mktemp("signals")
    r = subprocess.run([sys.executable, "-m", "deductive_fold", "simulate", "--garment", "towel",
                        "--folds", "fold_half_h_from_top", "--still-frames", "1",
                        "--motion-frames", "0", "--noise", "none", "--out-dir", str(d / "rec")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return d / "rec"


@pytest.mark.slow
@pytest.mark.parametrize("sig, rc", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_during_simulate_overwrite_keeps_the_old_recording(recording, tmp_path, sig,
                                                                  rc):
    rec = tmp_path / "rec"
    shutil.copytree(recording, rec)
    before = _snapshot(rec)
    proc = _cli("simulate", "--garment", "t-shirt", "--folds", "fold_sleeves",
                "--still-frames", "8", "--out-dir", rec, "--overwrite", cwd=tmp_path)
    assert _wait_for_temp(proc, tmp_path, ".rec."), proc.communicate()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == rc, err
    assert err.strip().splitlines()[-1] == ("deductive-fold simulate: interrupted; nothing "
                                            "half-written was kept")
    assert _snapshot(rec) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec"]


@pytest.mark.slow
def test_sigterm_during_learn_keeps_the_old_model(tmp_path):
    out = tmp_path / "u.json"
    out.write_text("the previous model\n")
    # pursuit inside 5-fold cross-validation: ~18 s on one quiet core, so still running at
    # 3 s even on a fast machine, and the CLI's handlers are installed after ~1 s
    proc = _cli("learn", "--pursuit", "-C", "10000", "--kfold", "5", "-o", out, cwd=tmp_path)
    time.sleep(3.0)
    assert proc.poll() is None, "learn ended before it could be signalled"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "interrupted; nothing half-written was kept" in err
    assert out.read_text() == "the previous model\n"
    assert [p.name for p in tmp_path.iterdir()] == ["u.json"]


@pytest.mark.slow
def test_a_killed_simulate_leaves_a_temp_folder_that_the_next_run_sweeps(recording, tmp_path):
    rec = tmp_path / "rec"
    shutil.copytree(recording, rec)
    before = _snapshot(rec)
    proc = _cli("simulate", "--garment", "t-shirt", "--folds", "fold_sleeves", "--out-dir", rec,
                "--overwrite", cwd=tmp_path)
    assert _wait_for_temp(proc, tmp_path, ".rec.")
    proc.send_signal(signal.SIGKILL)           # no handler can run: the temp folder stays
    proc.communicate(timeout=60)
    assert _snapshot(rec) == before
    assert [p.name for p in tmp_path.iterdir() if p.name != "rec"]
    again = _cli("simulate", "--garment", "towel", "--folds", "fold_half_h_from_top",
                 "--still-frames", "1", "--motion-frames", "0", "--out-dir", rec, "--overwrite",
                 cwd=tmp_path)
    _, err = again.communicate(timeout=120)
    assert again.returncode == 0, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec"]

"""Hostile input through the CLI: named cases (issue 13) and N generated bad inputs.

Each case runs ``python -m deductive_fold ...`` in a subprocess in a scratch folder holding
valid artifacts (a utility model, an operator model, a plan, a fluent table, decisions, a
cloud, a recording, a garment outline), with a time limit, and is judged by what happened:

    clean error      exit 2, one line on stderr (argparse: the line and a hint)
    ok               an expected success
    accepted         a generated input the CLI accepted (no oracle says it is wrong)
    crash            a traceback, or an exit code other than 0, 2, 130, 143
    hang             still running at the time limit
    partial write    a protected file changed, or temp files (.NAME.*.tmp/.old) were left
    silent accept    exit 0 on input that must be refused
    noisy error      refused, but with more than one line (e.g. the whole usage)
    replaced         -o replaced a symlink, FIFO or device with a regular file
    wrong mode       a new file ignores the umask
    window           simulate --overwrite had a moment without the recording
    rejected valid   valid input refused

    .venv/bin/python benchmarks/fuzz_cli.py                 # named cases + 60 generated
    .venv/bin/python benchmarks/fuzz_cli.py --n 200 --seed 1 --timeout 60
    .venv/bin/python benchmarks/fuzz_cli.py --source /path/to/other/checkout   # e.g. old main
    .venv/bin/python benchmarks/fuzz_cli.py --only crash,hang --markdown

``--source`` puts another checkout first on PYTHONPATH, to compare before and after.
"""

import argparse
import json
import os
import random
import re
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import textwrap
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEMP_NAME = re.compile(r"^\..+\.(tmp|old)(\.[a-z0-9]+)?$")
PROTECTED = ("u.json", "ops.json", "plan.json", "table.dat", "rec")


# -- the scratch folder ------------------------------------------------------------------
def make_base(base, python, env):
    """Valid artifacts every case starts from (made once, copied per case)."""
    base.mkdir(parents=True, exist_ok=True)

    def cli(*args):
        r = subprocess.run([python, "-m", "deductive_fold", *args], cwd=base, env=env,
                           capture_output=True, text=True, timeout=600)
        if r.returncode != 0:
            sys.exit(f"setting up: {' '.join(args)} failed:\n{r.stderr}")

    cli("learn", "-o", "u.json")
    cli("operators", "learn", "-o", "ops.json")
    cli("plan", "--from", "31:0", "--utility", "u.json", "--operators", "ops.json",
        "-o", "plan.json")
    cli("simulate", "--garment", "towel", "--folds", "fold_half_h_from_top", "--still-frames",
        "1", "--motion-frames", "0", "--noise", "none", "--out-dir", "rec")
    script = textwrap.dedent("""
        import shutil
        from deductive_fold.datasets import bundled_path
        from deductive_fold.world.garments import make_garment
        shutil.copy(bundled_path("fluents.dat"), "table.dat")
        shutil.copy(bundled_path("kinect_cloth.pcd"), "cloud.pcd")
        make_garment("towel").save("outline.json")
    """)
    r = subprocess.run([python, "-c", script], cwd=base, env=env, capture_output=True,
                       text=True)
    if r.returncode:
        sys.exit(r.stderr)
    (base / "decisions.csv").write_text("decision,option_a,option_b,votes_a,votes_b\n"
                                        "q1,31:27,31:0,9,1\nq2,32:0>32:9,32:9>32:14,4,6\n")


# -- cases -------------------------------------------------------------------------------
@dataclass
class Case:
    klass: str                       # the class of the case
    name: str
    argv: list
    setup: object = None             # callable(dir) before the run
    expect: str = "error"            # error | ok | any
    check: object = None             # callable(dir, result) -> outcome or None
    protect: tuple = PROTECTED
    kill: object = None              # (signal, callable(dir) -> bool: when to send it)
    umask: int = None
    wrapper: str = None              # python code run before the CLI (instrumentation)
    timeout: float = None
    cleanup: object = None           # callable(dir) after the run (before removing it)


def _edit_json(name, fn):
    def setup(d):
        p = d / name
        doc = json.loads(p.read_text())
        fn(doc)
        p.write_text(json.dumps(doc))
    return setup


def _write(name, text):
    def setup(d):
        (d / name).write_text(text(d) if callable(text) else text)
    return setup


def _table_all(value):
    def text(d):
        out = []
        for line in (d / "table.dat").read_text().splitlines():
            if line.startswith("#") or not line.strip():
                out.append(line)
                continue
            tok = line.split()
            out.append(" ".join(tok[:2] + [f"{t.split(':')[0]}:{value}" for t in tok[2:]]))
        return "\n".join(out) + "\n"
    return text


def _big_table(d):
    """About 100 MB of fluent table: one video of many key frames."""
    rng = random.Random(0)
    with open(d / "big.dat", "w") as fh:
        for f in range(420_000):
            fh.write(f"{f} qid:{1 + f // 10_000} " + " ".join(
                f"{k}:{rng.random():.6f}" for k in range(1, 13)) + "\n")


def _cloud_variant(kind):
    def setup(d):
        lines = (d / "cloud.pcd").read_text().splitlines()
        head = lines[:11]
        body = lines[11:]
        if kind == "half":
            body = body[: len(body) // 2]
        elif kind == "claims10x":
            head = [re.sub(r"^(POINTS|WIDTH) (\d+)", lambda m: f"{m[1]} {10 * int(m[2])}", h)
                    for h in head]
        elif kind == "abc":
            body[len(body) // 3] = "abc 0.1 abc 0"
        (d / "bad.pcd").write_text("\n".join(head + body) + "\n")
    return setup


def _nested(n):
    return "[" * n + "]" * n


def _mkdir(name, mode=None):
    def setup(d):
        (d / name).mkdir()
        if mode is not None:
            os.chmod(d / name, mode)
    return setup


def _unwritable(name):
    """A folder nobody may write in: mode 0555, and immutable when run as root (root
    ignores modes)."""
    def setup(d):
        (d / name).mkdir()
        os.chmod(d / name, 0o555)
        if os.geteuid() == 0:
            subprocess.run(["chattr", "+i", str(d / name)], check=True)
    return setup


def _writable(name):
    def cleanup(d):
        if os.geteuid() == 0:
            subprocess.run(["chattr", "-i", str(d / name)], check=False)
        os.chmod(d / name, 0o755)
    return cleanup


def _special(kind):
    def setup(d):
        (d / "target.json").write_text("keep me\n")
        if kind == "symlink":
            os.symlink("target.json", d / "out.json")
        elif kind == "fifo":
            os.mkfifo(d / "out.json")
        elif kind == "device":
            os.mknod(d / "out.json", 0o666 | stat.S_IFCHR, os.makedev(1, 3))

    def check(d, res):
        st = os.lstat(d / "out.json") if os.path.lexists(d / "out.json") else None
        want = {"symlink": stat.S_ISLNK, "fifo": stat.S_ISFIFO, "device": stat.S_ISCHR}[kind]
        if st is None or not want(st.st_mode) or (d / "target.json").read_text() != "keep me\n":
            return "replaced"
        return None
    return setup, check


def _mode_check(name, want):
    def check(d, res):
        p = d / name
        if res.returncode != 0 or not p.exists():
            return None
        mode = stat.S_IMODE(p.stat().st_mode)
        return None if mode == want else f"wrong mode ({mode:o}, want {want:o})"
    return check


def _unchanged(name, marker="keep me\n"):
    def setup(d):
        (d / name).write_text(marker)

    def check(d, res):
        return None if (d / name).read_text() == marker else "partial write"
    return setup, check


def _temp_appears(prefix):
    def ready(d):
        return any(p.name.startswith(prefix) and p.name.endswith(".tmp") for p in d.iterdir())
    return ready


def _after(seconds):
    t0 = []

    def ready(d):
        if not t0:
            t0.append(time.monotonic())
        return time.monotonic() - t0[0] >= seconds
    return ready


def _stale_then(kind):
    """A temp file or folder of the project's naming, left by a run killed with SIGKILL."""
    def setup(d):
        if kind == "file":
            (d / ".u.json.4194305.k1ll3d00.tmp").write_text("half a mod")
            (d / ".u.json.k1ll3d00.tmp").write_text("half a mod")
            old = time.time() - 7200
            os.utime(d / ".u.json.k1ll3d00.tmp", (old, old))
        else:
            (d / ".rec.4194305.k1ll3d00.tmp").mkdir()
            (d / ".rec.4194305.k1ll3d00.tmp" / "frame_000000_depth.png").write_bytes(b"x")
    return setup


WINDOW_WRAPPER = textwrap.dedent("""
    import os, shutil, sys
    target = os.path.abspath("rec")
    def watch(fn):
        def inner(*a, **k):
            out = fn(*a, **k)
            if not os.path.exists(os.path.join(target, "intrinsics.json")):
                sys.stderr.write("WINDOW: recording missing after " + fn.__name__ + "\\n")
            return out
        return inner
    for mod, name in ((os, "replace"), (os, "rename"), (shutil, "rmtree"), (shutil, "move")):
        setattr(mod, name, watch(getattr(mod, name)))
""")


def named_cases():
    C = []
    add = C.append
    # -- crashes
    add(Case("crash", "table of 1e300 (learn)", ["learn", "--data", "t.dat", "-o", "n.json"],
             _write("t.dat", _table_all("1e300"))))
    for what, name in (("utility", "u.json"), ("operator", "ops.json"), ("plan", "plan.json")):
        verb = {"utility": ["utility", name, "31:0"], "operator": ["operators", "show", name],
                "plan": ["why", name]}[what]
        add(Case("crash", f"100000 nested [ in a {what} JSON", verb,
                 _write(name, _nested(100_000))))
    add(Case("crash", "utility normalisation.hi = 10**40", ["utility", "u.json", "31:0"],
             _edit_json("u.json", lambda d: d["normalisation"].__setitem__("hi", 10 ** 40))))
    add(Case("crash", "utility training = 10**40", ["utility", "u.json", "31:0"],
             _edit_json("u.json", lambda d: d.__setitem__("training", 10 ** 40))))
    add(Case("crash", "utility lambda values = -0.0", ["utility", "u.json", "31:0"],
             _edit_json("u.json", lambda d: d["lambdas"][0].__setitem__("values", -0.0))))
    add(Case("crash", "operator units[0] = NaN (plan)",
             ["plan", "--from", "31:0", "--utility", "u.json", "--operators", "ops.json",
              "-o", "p2.json"],
             _edit_json("ops.json", lambda d: d["units"].__setitem__(0, float("nan")))))
    add(Case("crash", "plan sources = Infinity", ["why", "plan.json"],
             _edit_json("plan.json", lambda d: d.__setitem__("sources", float("inf")))))
    add(Case("crash", "plan models.utility.training = 3", ["why", "plan.json"],
             _edit_json("plan.json", lambda d: d["models"]["utility"].__setitem__("training", 3))))
    add(Case("crash", "learn -o DIR", ["learn", "-o", "adir"], _mkdir("adir")))
    add(Case("crash", "extract -o DIR", ["extract", "cloud.pcd", "-o", "adir"], _mkdir("adir")))
    add(Case("crash", "evaluate-preferences --plot DIR",
             ["evaluate-preferences", "u.json", "decisions.csv", "--curve", "1", "-o",
              "adir"], _mkdir("adir")))
    add(Case("crash", "learn -o FILE/o.json", ["learn", "-o", "table.dat/o.json"]))
    add(Case("crash", "learn -o unwritable/o.json", ["learn", "-o", "ro/o.json"],
             _unwritable("ro"), cleanup=_writable("ro")))
    for argv in (["learn", "--pursuit-tol", "nan"], ["learn", "--train-videos", "5-1"],
                 ["learn", "--seed", "-1"], ["learn", "--seed", "18446744073709551616"],
                 ["simulate", "--garment", "towel", "--folds", "fold_half_h_from_top",
                  "--seed", "-1", "--out-dir", "r2"]):
        add(Case("crash", " ".join(argv[:1] + argv[-2:]), argv + (["-o", "n.json"]
                                                                   if argv[0] == "learn" else [])))
    # -- hangs
    add(Case("hang", "learn on a 100 MB table", ["learn", "--data", "big.dat", "-o", "n.json"],
             _big_table))
    add(Case("hang", "learn --knots 1000000", ["learn", "--knots", "1000000", "-o", "n.json"]))
    add(Case("hang", "learn -C 1e308", ["learn", "-C", "1e308", "-o", "n.json"]))
    add(Case("hang", "simulate --still-frames 100000",
             ["simulate", "--garment", "towel", "--folds", "fold_half_h_from_top",
              "--still-frames", "100000", "--out-dir", "r2"]))
    # -- partial writes
    for k in ("1", "-1", "1000"):
        setup, check = _unchanged("existing.json")
        add(Case("partial write", f"learn --kfold {k} -o existing.json",
                 ["learn", "--kfold", k, "-o", "existing.json"], setup, check=check))
    add(Case("partial write", "SIGTERM during simulate --overwrite",
             ["simulate", "--garment", "t-shirt", "--folds", "fold_sleeves", "--still-frames",
              "8", "--out-dir", "rec", "--overwrite"], expect="any",
             kill=(signal.SIGTERM, _temp_appears(".rec."))))
    add(Case("partial write", "SIGINT during simulate --overwrite",
             ["simulate", "--garment", "t-shirt", "--folds", "fold_sleeves", "--still-frames",
              "8", "--out-dir", "rec", "--overwrite"], expect="any",
             kill=(signal.SIGINT, _temp_appears(".rec."))))
    add(Case("partial write", "SIGTERM during learn -o u.json",
             ["learn", "--pursuit", "-C", "10000", "-o", "u.json"], expect="any",
             kill=(signal.SIGTERM, _after(5.0))))
    add(Case("partial write", "SIGTERM during extract -o table.dat",
             ["extract", "rec", "-o", "table.dat", "--keyframes", "all"], expect="any",
             kill=(signal.SIGTERM, _after(1.0))))   # extract takes ~2-3 s
    add(Case("partial write", "stale .u.json.*.tmp of a killed run swept",
             ["learn", "-o", "u.json"], _stale_then("file"), expect="ok"))
    add(Case("partial write", "stale .rec.*.tmp/ of a killed simulate swept",
             ["simulate", "--garment", "towel", "--folds", "fold_half_h_from_top",
              "--still-frames", "1", "--motion-frames", "0", "--out-dir", "rec", "--overwrite"],
             _stale_then("dir"), expect="ok", protect=("u.json", "ops.json", "plan.json")))
    add(Case("partial write", "simulate --overwrite: window without the recording",
             ["simulate", "--garment", "towel", "--folds", "fold_half_h_from_top",
              "--still-frames", "1", "--motion-frames", "0", "--out-dir", "rec", "--overwrite"],
             expect="ok", wrapper=WINDOW_WRAPPER, protect=("u.json", "ops.json", "plan.json"),
             check=lambda d, r: "window" if "WINDOW" in r.stderr else None))
    # -- accepted silently
    add(Case("silent", "utility normalisation with NaN", ["utility", "u.json", "31:0"],
             _edit_json("u.json", lambda d: d["normalisation"]["hi"].__setitem__(0, float("nan")))))
    add(Case("silent", "utility normalisation with 1e999", ["utility", "u.json", "31:0"],
             lambda d: (d / "u.json").write_text(
                 re.sub(r'("hi": \[\s*)([-0-9.e]+)', r"\g<1>1e999", (d / "u.json").read_text(),
                        count=1))))
    for kind in ("half", "claims10x", "abc"):
        add(Case("silent", f"cloud: {kind}", ["extract", "bad.pcd", "-o", "t2.dat"],
                 _cloud_variant(kind)))
    add(Case("silent", "learn --train-videos 1-45",
             ["learn", "--train-videos", "1-45", "-o", "n.json"]))
    add(Case("silent", "learn --max-fluents 0", ["learn", "--max-fluents", "0", "-o", "n.json"]))
    add(Case("silent", "learn --pursuit-tol -1", ["learn", "--pursuit-tol", "-1", "-o", "n.json"]))
    add(Case("silent", "utility model kind: quadratic", ["utility", "u.json", "31:0"],
             _edit_json("u.json", lambda d: d.__setitem__("kind", "quadratic"))))
    add(Case("silent", "utility model fluent_names reversed", ["utility", "u.json", "31:0"],
             _edit_json("u.json", lambda d: d["fluent_names"].reverse())))
    # -- other
    for kind in ("symlink", "fifo", "device"):
        if kind == "device" and os.geteuid() != 0:
            continue
        setup, check = _special(kind)
        add(Case("other", f"learn -o onto a {kind}", ["learn", "-o", "out.json"], setup,
                 check=check))
    add(Case("other", "umask 022: new model is 0644", ["learn", "-o", "new.json"], expect="ok",
             umask=0o022, check=_mode_check("new.json", 0o644)))
    add(Case("other", "umask 022: new table is 0644", ["extract", "cloud.pcd", "-o", "t.dat"],
             expect="ok", umask=0o022, check=_mode_check("t.dat", 0o644)))
    add(Case("other", "umask 022: new recording folder is 0755",
             ["simulate", "--garment", "towel", "--folds", "fold_half_h_from_top",
              "--still-frames", "1", "--motion-frames", "0", "--out-dir", "r3"], expect="ok",
             umask=0o022, check=_mode_check("r3", 0o755)))
    add(Case("other", "argparse error: unknown option", ["learn", "--no-such-option"]))
    add(Case("other", "argparse error: bad choice", ["learn", "--kind", "cubic"]))
    add(Case("other", "argparse error: not an int", ["learn", "--knots", "six"]))
    add(Case("ok", "learn (valid)", ["learn", "-o", "v.json"], expect="ok"))
    add(Case("ok", "why plan.json (valid)", ["why", "plan.json"], expect="ok"))
    return C


# -- generated inputs --------------------------------------------------------------------
NASTY_NUMBERS = ["nan", "inf", "-inf", "-1", "0", "1e308", "-1e308", "1e-320", "1e999",
                 "18446744073709551616", "abc", "", " ", "0x10", "1_0", "--", "١٢"]
NUMERIC_OPTIONS = [
    (["learn", "-o", "n.json"], ["--knots", "-C", "--pursuit-tol", "--max-fluents", "--seed",
                                 "--kfold", "--n-train"]),
    (["operators", "learn", "-o", "o2.json"], ["-k", "--k-min", "--k-max", "--start-weight",
                                               "--agree-tol", "--change-tol", "--epsilon",
                                               "--coverage", "--seed"]),
    (["plan", "--from", "31:0", "--utility", "u.json", "--operators", "ops.json", "-o",
      "p2.json"], ["--beam-width", "--max-depth", "--step-cost", "--max-cost", "--epsilon",
                   "--tolerance", "--timeout", "--seed"]),
    (["evaluate", "u.json"], ["--kfold", "--seed"]),
    (["plot", "u.json", "--out-dir", "figs"], ["--seed"]),
    (["extract", "cloud.pcd", "-o", "t2.dat"], ["--height-threshold", "--plane-threshold",
                                                "--cluster-eps", "--settle-frames",
                                                "--change-threshold", "--first-video",
                                                "--seed"]),
    (["simulate", "--garment", "towel", "--folds", "fold_half_h_from_top", "--out-dir", "r2"],
     ["--seed", "--camera-distance", "--camera-tilt", "--still-frames", "--motion-frames"]),
    (["why", "plan.json"], ["--step"]),
]
JSON_TARGETS = {"u.json": ["utility", "u.json", "31:0"],
                "ops.json": ["operators", "show", "ops.json", "--state", "31:0"],
                "plan.json": ["how", "plan.json"],
                "outline.json": ["simulate", "--garment", "outline.json", "--folds",
                                 "fold_half_h_from_top", "--still-frames", "1",
                                 "--motion-frames", "0", "--out-dir", "r2"]}
BAD_VALUES = [float("nan"), float("inf"), -0.0, 10 ** 40, -(10 ** 40), "x", "", [], {}, None,
              True, [[[[]]]], 1e300, -1e300, 0, -1, [1e300] * 3]


def _json_paths(doc, path=()):
    yield path
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _json_paths(v, path + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:4]):
            yield from _json_paths(v, path + (i,))


def _set(doc, path, value):
    for k in path[:-1]:
        doc = doc[k]
    if value is _DELETE:
        del doc[path[-1]]
    else:
        doc[path[-1]] = value


_DELETE = object()


def _mutate_json(rng, name):
    def setup(d):
        p = d / name
        text = p.read_text()
        op = rng.random()
        if op < 0.15:
            p.write_text(text[: rng.randrange(len(text))])            # cut short
            return
        if op < 0.2:
            i = rng.randrange(len(text))
            p.write_text(text[:i] + rng.choice(["\x00", "}", "]", ",", "\ufffd", "NaN"])
                         + text[i:])
            return
        doc = json.loads(text)
        paths = [q for q in _json_paths(doc) if q]
        q = rng.choice(paths)
        _set(doc, q, _DELETE if rng.random() < 0.15 else rng.choice(BAD_VALUES))
        p.write_text(json.dumps(doc))
    return setup


def _mutate_table(rng):
    def setup(d):
        lines = (d / "table.dat").read_text().splitlines()
        body = [i for i, s in enumerate(lines) if s and not s.startswith("#")]
        for _ in range(rng.randint(1, 3)):
            i = rng.choice(body)
            tok = lines[i].split()
            op = rng.random()
            if op < 0.5:
                j = rng.randrange(len(tok))
                bad = rng.choice(["nan", "inf", "1e300", "-1e300", "abc", "", "1e999", "0x1",
                                  "5:0.1", "qid:", "qid:-1", "99999999999999999999"])
                k, sep, _ = tok[j].partition(":")
                tok[j] = (k + ":" + bad) if sep and rng.random() < 0.7 else bad
            elif op < 0.7:
                del tok[rng.randrange(len(tok))]
            elif op < 0.8:
                lines.insert(i, lines[i])
            elif op < 0.9:
                j = rng.choice(body)
                lines[i], lines[j] = lines[j], lines[i]
                continue
            else:
                lines[i] = "#" + lines[i] if rng.random() < 0.5 else "\x00\xff" + lines[i]
                continue
            lines[i] = " ".join(tok)
        (d / "t.dat").write_text("\n".join(lines) + "\n")
    return setup


def _mutate_decisions(rng):
    def setup(d):
        rows = ["decision,option_a,option_b,votes_a,votes_b", "q1,31:27,31:0,9,1",
                "q2,32:0>32:9,32:9>32:14,4,6"]
        r = rng.randrange(len(rows))
        cells = rows[r].split(",")
        j = rng.randrange(len(cells))
        cells[j] = rng.choice(["nan", "-1", "1e999", "99:0", "31:0>", ">", "a,b", '"', "",
                               "31:0>31:1>31:2", "0", "inf", "\x00", "31:-1", "x" * 10000])
        rows[r] = ",".join(cells)
        if rng.random() < 0.2:
            rows = rows[: rng.randrange(1, len(rows) + 1)]
        (d / "dec.csv").write_text("\n".join(rows) + "\n")
    return setup


def _mutate_cloud(rng):
    def setup(d):
        data = (d / "cloud.pcd").read_bytes()
        op = rng.random()
        if op < 0.3:
            data = data[: rng.randrange(len(data))]
        elif op < 0.6:
            lines = data.split(b"\n")
            i = rng.randrange(min(11, len(lines)))
            lines[i] = rng.choice([b"POINTS -5", b"POINTS 1e9", b"DATA binary", b"FIELDS x",
                                   b"WIDTH 0", b"TYPE U U U U", b"SIZE 8 8 8 8", b""])
            data = b"\n".join(lines)
        else:
            i = rng.randrange(len(data))
            data = data[:i] + bytes(rng.randrange(256) for _ in range(8)) + data[i + 8:]
        (d / "bad.pcd").write_bytes(data)
    return setup


def _mutate_recording(rng):
    def setup(d):
        rec = d / "rec"
        files = sorted(rec.iterdir())
        f = rng.choice(files)
        op = rng.random()
        if op < 0.3:
            f.unlink()
        elif op < 0.6:
            data = f.read_bytes()
            f.write_bytes(data[: rng.randrange(max(1, len(data)))])
        elif op < 0.8 and f.suffix == ".json":
            doc = json.loads(f.read_text())
            k = rng.choice(list(doc))
            doc[k] = rng.choice(BAD_VALUES)
            f.write_text(json.dumps(doc))
        else:
            (rec / rng.choice(["frame_1_depth.png", "frame_000000.pcd", "frame_9_color.png"])
             ).write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(rng.randrange(256) for _ in range(64)))
    return setup


def generated_cases(n, seed):
    rng = random.Random(seed)
    kinds = ["json", "table", "decisions", "cloud", "recording", "option"]
    out = []
    for i in range(n):
        kind = kinds[i % len(kinds)]
        if kind == "json":
            name = rng.choice(list(JSON_TARGETS))
            out.append(Case("generated", f"{name} mutated #{i}", JSON_TARGETS[name],
                            _mutate_json(random.Random(rng.random()), name), expect="any"))
        elif kind == "table":
            out.append(Case("generated", f"table mutated #{i}",
                            ["learn", "--data", "t.dat", "-o", "n.json"],
                            _mutate_table(random.Random(rng.random())), expect="any"))
        elif kind == "decisions":
            out.append(Case("generated", f"decisions mutated #{i}",
                            ["evaluate-preferences", "u.json", "dec.csv"],
                            _mutate_decisions(random.Random(rng.random())), expect="any"))
        elif kind == "cloud":
            out.append(Case("generated", f"cloud mutated #{i}",
                            ["extract", "bad.pcd", "-o", "t2.dat"],
                            _mutate_cloud(random.Random(rng.random())), expect="any"))
        elif kind == "recording":
            out.append(Case("generated", f"recording mutated #{i}",
                            ["extract", "rec", "-o", "t2.dat", "--keyframes", "all"],
                            _mutate_recording(random.Random(rng.random())), expect="any",
                            protect=("u.json", "ops.json", "plan.json", "table.dat")))
        else:
            base, opts = rng.choice(NUMERIC_OPTIONS)
            opt, val = rng.choice(opts), rng.choice(NASTY_NUMBERS)
            out.append(Case("generated", f"{base[0]} {opt} {val!r}",
                            base + [f"{opt}={val}"], expect="any"))
    return out


# -- running -----------------------------------------------------------------------------
@dataclass
class Result:
    returncode: int = None
    stdout: str = ""
    stderr: str = ""
    seconds: float = 0.0
    timed_out: bool = False
    outcome: str = ""
    detail: str = ""
    extra: dict = field(default_factory=dict)


def _snapshot(d, names):
    out = {}
    for name in names:
        p = d / name
        if p.is_dir():
            out[name] = {q.name: q.read_bytes() for q in sorted(p.iterdir()) if q.is_file()}
        elif p.exists():
            out[name] = p.read_bytes()
    return out


def _mutation(base, d):
    """Where a generated case's input differs from the valid one: file, line, new text."""
    pairs = {"t.dat": "table.dat", "dec.csv": "decisions.csv", "bad.pcd": "cloud.pcd"}
    for p in sorted(d.rglob("*")):
        rel = p.relative_to(d)
        ref = base / pairs.get(str(rel), str(rel))
        if not p.is_file():
            continue
        new = p.read_bytes()
        old = ref.read_bytes() if ref.is_file() else b""
        if new == old:
            continue
        a, b = old.decode("latin-1").splitlines(), new.decode("latin-1").splitlines()
        for i, (x, y) in enumerate(zip(a, b)):
            if x != y:
                return f"{rel}:{i + 1}: {y[:70]!r}"
        return f"{rel}: {len(b)} lines instead of {len(a)}"
    gone = [str(p.relative_to(base)) for p in base.rglob("*")
            if not (d / p.relative_to(base)).exists()]
    return f"deleted {gone[0]}" if gone else "no change"


def _temps(d):
    return [str(p.relative_to(d)) for p in d.rglob(".*") if TEMP_NAME.match(p.name)]


def run_case(case, base, python, env, timeout):
    d = Path(tempfile.mkdtemp(prefix="fuzz_", dir=base.parent))
    os.chmod(d, 0o755)
    res = Result()
    try:
        for p in base.iterdir():
            (shutil.copytree if p.is_dir() else shutil.copy2)(p, d / p.name)
        if case.setup:
            case.setup(d)
        if case.klass == "generated":
            res.extra["mutation"] = _mutation(base, d)
        before = _snapshot(d, case.protect)
        stale = set(_temps(d))
        cmd = [python, "-m", "deductive_fold", *case.argv]
        if case.wrapper:
            cmd = [python, "-c", case.wrapper + "\nimport sys\nfrom deductive_fold.cli.main "
                   "import main\nsys.exit(main(sys.argv[1:]))", *case.argv]

        def pre():
            # a background job inherits SIGINT ignored; the SIGINT cases need Ctrl-C's default
            signal.signal(signal.SIGINT, signal.SIG_DFL)
            if case.umask is not None:
                os.umask(case.umask)
        t0 = time.monotonic()
        proc = subprocess.Popen(cmd, cwd=d, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, preexec_fn=pre,
                                start_new_session=True)
        limit = case.timeout or timeout
        if case.kill:
            sig, ready = case.kill
            while proc.poll() is None and time.monotonic() - t0 < limit:
                if ready(d):
                    proc.send_signal(sig)
                    res.extra["signalled"] = True
                    break
                time.sleep(0.005)
        try:
            res.stdout, res.stderr = proc.communicate(timeout=max(1.0, limit -
                                                                  (time.monotonic() - t0)))
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            res.stdout, res.stderr = proc.communicate()
            res.timed_out = True
        res.seconds = time.monotonic() - t0
        res.returncode = proc.returncode
        res.outcome, res.detail = judge(case, res, d, before, stale)
    except Exception as exc:   # the driver's own failure: report, do not hide
        res.outcome, res.detail = "driver error", f"{type(exc).__name__}: {exc}"
    finally:
        if case.cleanup:
            case.cleanup(d)
        shutil.rmtree(d, ignore_errors=True)
    return res


def _error_lines(stderr):
    return [s for s in stderr.splitlines() if s.strip() and not s.startswith("WINDOW")]


def judge(case, res, d, before, stale):
    lines = _error_lines(res.stderr)
    said = [s for s in lines if not s.startswith("hint:")]
    last = said[-1][:160] if said else ""
    if res.timed_out:
        return "hang", f"still running after {res.seconds:.0f} s"
    if case.kill and res.returncode is not None and res.returncode < 0:
        left = [t for t in _temps(d) if t not in stale]
        if left:
            return "partial write", f"killed by signal {-res.returncode}; left {left[0]}"
        return "died", f"killed by signal {-res.returncode}: no handler, no message"
    if "Traceback" in res.stderr or res.returncode not in (0, 2, 130, 143):
        exc = next((s for s in reversed(lines) if re.match(r"^\w+(\.\w+)*(Error|Exception)", s)),
                   last)
        return "crash", f"rc {res.returncode}: {exc[:160]}"
    left = [t for t in _temps(d) if t not in stale] + [t for t in stale if (d / t).exists()]
    if left:
        return "partial write", f"left {', '.join(sorted(left)[:3])}"
    if case.kill and not res.extra.get("signalled"):
        # ended before the signal could be sent: a finished run may replace its output
        return "not signalled", f"rc {res.returncode} before the signal"
    after = _snapshot(d, case.protect)
    changed = [k for k in before if after.get(k) != before[k]]
    if changed and not (case.expect == "ok" or res.returncode == 0 and case.expect == "any"
                        and not case.kill):
        return "partial write", f"changed {', '.join(changed)}"
    if case.check:
        out = case.check(d, res)
        if out:
            return out, last
    if case.kill:
        return "clean stop", f"rc {res.returncode}: {last}"
    if case.expect == "ok":
        return ("ok", "") if res.returncode == 0 else ("rejected valid", last)
    if res.returncode == 0:
        return ("silent accept" if case.expect == "error" else "accepted"), \
            res.extra.get("mutation", "")
    if len(lines) == 1 or (len(lines) == 2 and lines[1].lstrip().startswith("hint:")):
        return "clean error", last
    return "noisy error", f"{len(lines)} lines: {last}"


GOOD = {"clean error", "ok", "accepted", "clean stop"}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=60, help="generated cases (default 60)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds per case")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--source", help="checkout to test (put first on PYTHONPATH)")
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--only", help="comma-separated classes to run (crash, hang, ...)")
    ap.add_argument("--grep", help="run only cases whose name contains this")
    ap.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    ap.add_argument("--verbose", action="store_true", help="print each case's stderr")
    args = ap.parse_args(argv)

    env = dict(os.environ)
    if args.source:
        env["PYTHONPATH"] = str(Path(args.source).resolve()) + os.pathsep + env.get(
            "PYTHONPATH", "")
    work = Path(tempfile.mkdtemp(prefix="deductive-fold-fuzz-"))
    os.chmod(work, 0o755)
    env["MPLCONFIGDIR"] = str(work / "mpl")
    (work / "mpl").mkdir()
    os.chmod(work / "mpl", 0o777)
    cases = named_cases() + generated_cases(args.n, args.seed)
    if args.only:
        keep = set(args.only.split(","))
        cases = [c for c in cases if c.klass in keep]
    if args.grep:
        cases = [c for c in cases if args.grep in c.name]
    try:
        t0 = time.monotonic()
        make_base(work / "base", args.python, env)
        print(f"{len(cases)} cases, base made in {time.monotonic() - t0:.0f} s", file=sys.stderr)
        with ThreadPoolExecutor(args.jobs) as pool:
            results = list(pool.map(lambda c: run_case(c, work / "base", args.python, env,
                                                       args.timeout), cases))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    rows = [(c.klass, c.name, r.outcome, f"{r.seconds:.1f}", r.detail)
            for c, r in zip(cases, results)]
    if args.verbose:
        for c, r in zip(cases, results):
            print(f"== {c.name}: rc {r.returncode}\n{r.stderr[-2000:]}")
    print_table(rows, args.markdown)
    tally = {}
    for _, _, o, _, _ in rows:
        tally[o] = tally.get(o, 0) + 1
    print("\n" + ", ".join(f"{v} {k}" for k, v in sorted(tally.items(), key=lambda x: -x[1])))
    if args.json:
        Path(args.json).write_text(json.dumps([dict(zip(
            ["class", "case", "outcome", "seconds", "detail"], r)) for r in rows], indent=1))
    return 0 if all(r.outcome in GOOD for r in results) else 1


def print_table(rows, markdown):
    head = ("class", "case", "outcome", "s", "detail")
    if markdown:
        print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
        for r in rows:
            print("| " + " | ".join(str(x).replace("|", "\\|") for x in r) + " |")
        return
    w = [max(len(str(r[i])) for r in rows + [head]) for i in range(4)]
    for r in [head] + rows:
        print("  ".join(str(x).ljust(w[i]) for i, x in enumerate(r[:4])) + "  " + str(r[4]))


if __name__ == "__main__":
    sys.exit(main())

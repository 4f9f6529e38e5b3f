"""The main job (``make demo`` / ``deductive-fold demo``): run every stage on the bundled
data, write the artifacts and figures under one output directory, print a summary.

Each stage is a function ``stage(ctx) -> (lines, data)``; ``ctx`` carries what earlier
stages made (the table, the split, models) and the output directory.
"""

from pathlib import Path

from sklearn.base import clone
from tqdm import tqdm

from .artifacts import write_json
from .datasets import load_segments, load_table, paper_split
from .utility import UtilityModel
from .utility import evaluate as ev

SUMMARY_SCHEMA = "deductive-fold/demo-summary"


def stage_utility(ctx):
    """WHY: dense utility with ranking pursuit on the paper's 30/15 split, baselines, CV."""
    table, train, test, out = ctx["table"], ctx["train"], ctx["test"], ctx["out"]
    model = UtilityModel(ranking="dense", pursuit=True, seed=ctx["seed"]).fit(table, train)
    model.save(out / "utility.json")
    ctx["utility"] = model
    rows = {}
    variants = {
        "piecewise, dense, pursuit": model,
        "piecewise, sparse, pursuit": clone(model).set_params(ranking="sparse"),
        "piecewise, dense, all fluents": clone(model).set_params(pursuit=False),
        "linear rankSVM, dense": clone(model).set_params(kind="linear", pursuit=False),
        "linear rankSVM, sparse": clone(model).set_params(kind="linear", ranking="sparse",
                                                          pursuit=False),
    }
    for name, m in variants.items():
        if m is not model:
            m.fit(table, train)
        r = ev.evaluate(m, table, test)
        rows[name] = {"first_last_violations": r["first_last_violations"],
                      "dense_pairwise_accuracy": r["dense_pairwise_accuracy"],
                      "kendall_tau": r["kendall_tau_mean"], "fluents": list(m.selected_)}
    cv = ev.cross_validate(model, table, None, k=5, seed=ctx["seed"])
    from .cli.utility import make_figures
    figs = make_figures(model, table, out / "figures", seed=ctx["seed"])
    trace = ", ".join(f"{t['fluent']} ({t['violations']})" for t in model.pursuit_trace_)
    lines = [f"WHY  utility learned on videos {train[0]}-{train[-1]}, tested on "
             f"{test[0]}-{test[-1]}  -> {out / 'utility.json'}",
             f"     ranking pursuit (violated training pairs of {model.n_pairs_}): {trace}"]
    for name, r in rows.items():
        lines.append(f"     {name:<30} test: {r['first_last_violations']} first<last violations, "
                     f"{100 * r['dense_pairwise_accuracy']:.1f}% pairs, tau "
                     f"{r['kendall_tau']:.3f}")
    lines.append(f"     5-fold CV over 45 videos: {100 * cv['dense_pairwise_accuracy_mean']:.1f}% "
                 f"pairs (sd {100 * cv['dense_pairwise_accuracy_std']:.1f}), "
                 f"{cv['first_last_violations_total']} first<last violations")
    lines.append(f"     figures -> {out / 'figures'}")
    cv.pop("folds")
    return lines, {"model": str(out / "utility.json"), "variants": rows, "cross_validation": cv,
                   "pursuit_trace": model.pursuit_trace_, "figures": figs}


def stage_perception(ctx):
    """SEE: the 12 paper fluents of the bundled real Kinect cloud, ranked by the utility."""
    import numpy as np

    from .datasets import bundled_path
    from .perception import FluentExtractor, read_cloud
    from .perception.debug import write_debug

    cloud = read_cloud(bundled_path("kinect_cloth.pcd"))
    state = FluentExtractor("paper").measure(cloud)
    table, model = ctx["table"], ctx["utility"]
    x = np.array([state.fluents[n] for n in model.fluent_names_])
    u = model.utility(x)
    u_all = np.atleast_1d(model.utility(table))
    share = float(np.mean(u_all < u))
    pngs = write_debug(state, ctx["out"] / "perception", "kinect")
    shown = ", ".join(f"{n} {state.fluents[n]:.3f}" for n in ("thickness", "width", "height",
                                                             "x_symmetry", "y_symmetry", "hu1"))
    lines = [f"SEE  the real Kinect cloud ({len(cloud.points)} points): {shown} ...",
             f"     its utility {u:.3f} is above {100 * share:.0f}% of the demonstrations' "
             f"key frames; debug PNGs -> {ctx['out'] / 'perception'}"]
    return lines, {"fluents": {k: float(v) for k, v in state.fluents.items()}, "utility": u,
                   "share_of_key_frames_below": share, "debug_pngs": [str(p) for p in pngs]}


def stage_world(ctx):
    """WORLD: simulated demonstrations of t-shirts and of garments never seen in the real
    data, rendered by the virtual Kinect, measured by the extractor, ranked by the utility
    learned from the real t-shirts."""
    import numpy as np

    from .world.camera import VirtualCamera, write_recording
    from .world.consistency import range_comparison, ranking_agreement, simulate_table
    from .world.demos import random_demonstration
    from .world.plots import plot_demonstration

    model, seed, out = ctx["utility"], ctx["seed"], ctx["out"]
    lines, data = [], {}
    sim, _ = simulate_table(ctx.get("n_simulated", 8), "t-shirt", seed)
    rows = range_comparison(ctx["table"], sim)
    inside = {t: float(np.mean([r[t]["inside"] for r in rows])) for t in ("initial", "final")}
    rank = ranking_agreement(model, sim)
    lines.append(f"WORLD {rank['n']} simulated t-shirt demonstrations: "
                 f"{100 * inside['initial']:.0f}% of initial and {100 * inside['final']:.0f}% "
                 f"of final fluent values inside the real data's ranges; the utility ranks "
                 f"final above initial in {100 * rank['agreement']:.0f}%")
    data["t-shirt"] = {"ranges": rows, "ranking": rank}
    for kind in ("long-sleeve-shirt", "shorts", "pants", "towel", "skirt"):
        t, demos = simulate_table(2, kind, seed)
        r = ranking_agreement(model, t)
        data[kind] = {"ranking": r, "recipes": [d.labels for d in demos]}
        lines.append(f"      unseen {kind:<18} recipe {' > '.join(demos[0].labels)}: "
                     "utility gain " + ", ".join(f"{g:+.2f}" for g in r["gains"]))
    demo = random_demonstration("t-shirt", seed=seed)
    rec = write_recording(out / "sim" / "t-shirt", demo.frames(), VirtualCamera(), seed=seed,
                          metadata={"demonstration": demo.to_dict()}, overwrite=True)
    pics = plot_demonstration(demo, out / "sim" / "pictures")
    lines.append(f"      a recording (read it with `deductive-fold extract`) -> "
                 f"{out / 'sim' / 't-shirt'}; fold pictures -> {out / 'sim' / 'pictures'}")
    data["recording"] = str(rec) if rec is not None else str(out / "sim" / "t-shirt")
    data["pictures"] = [str(p) for p in pics] if pics else []
    return lines, data


def _stages():
    from .operators.demo import demo_stage as stage_operators
    from .planner.demo import demo_stage as stage_plan
    return [("utility", stage_utility), ("perception", stage_perception),
            ("world", stage_world), ("operators", stage_operators), ("plan", stage_plan)]


STAGES = _stages()


def run_demo(out_dir="outputs", seed=0, progress=True):
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = load_table()
    train, test = paper_split(table)
    ctx = {"table": table, "segments": load_segments(), "train": train, "test": test,
           "out": out, "seed": seed}
    lines, data = [f"deductive-fold demo on the bundled data: {len(table.video_ids())} videos, "
                   f"{len(table)} key frames, {table.n_fluents} fluents"], {}
    for name, stage in tqdm(STAGES, desc="demo", disable=not progress, leave=False):
        stage_lines, stage_data = stage(ctx)
        lines += stage_lines
        data[name] = stage_data
    summary = write_json(out / "summary.json", {"seed": seed, "stages": data}, SUMMARY_SCHEMA, 1)
    lines.append(f"summary -> {summary}")
    return lines, data

"""The demo's WORLD stage: simulated demonstrations rendered, measured and ranked."""

import numpy as np

from ..world.camera import (
    RECORDING_MOTION_FRAMES,
    RECORDING_STILL_FRAMES,
    VirtualCamera,
    write_recording,
)
from ..world.consistency import range_comparison, ranking_agreement, simulate_table
from ..world.demos import random_demonstration
from ..world.plots import plot_demonstration


def _recipe(demo):
    return " > ".join(x.replace("fold_", "") for x in demo.labels)


def stage(ctx):
    """WORLD: simulated demonstrations of t-shirts and of garments never seen in the real
    data, rendered by the virtual Kinect, measured by the extractor, ranked by the utility
    learned from the real t-shirts."""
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
        lines.append(f"      unseen {kind:<18} {len(demos)} demonstrations, utility gain "
                     + ", ".join(f"{g:+.2f} ({_recipe(d)})" for g, d in zip(r["gains"], demos)))
    demo = random_demonstration("t-shirt", seed=seed)
    # each state at rest as long as `simulate` holds it, so that `extract` finds every state
    frames = demo.frames(RECORDING_STILL_FRAMES, RECORDING_MOTION_FRAMES)
    rec = write_recording(out / "sim" / "t-shirt", frames, VirtualCamera(), seed=seed,
                          metadata={"demonstration": demo.to_dict()}, overwrite=True)
    pics = plot_demonstration(demo, out / "sim" / "pictures")
    lines.append(f"      a recording (read it with `deductive-fold extract`) -> "
                 f"{out / 'sim' / 't-shirt'}; fold pictures -> {out / 'sim' / 'pictures'}")
    data["recording"] = str(rec) if rec is not None else str(out / "sim" / "t-shirt")
    data["pictures"] = [str(p) for p in pics] if pics else []
    return lines, data

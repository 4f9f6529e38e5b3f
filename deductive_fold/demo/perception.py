"""The demo's SEE stage: the paper fluents of the bundled real Kinect cloud."""

import numpy as np

from ..datasets import bundled_path
from ..perception import FluentExtractor, read_cloud
from ..perception.debug import write_debug


def stage(ctx):
    """SEE: the 12 paper fluents of the bundled real Kinect cloud, ranked by the utility."""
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

"""PNG pictures of the robot scene with pybullet's TinyRenderer (no GPU, no window).

Each picture has two views, oblique from the front-left and straight from above, with
the cloth drawn on the table as flat sheets at its stack heights (darker where more
layers lie), the held cloth points as red spheres, and drawn over the rendering: the
outlines of the cloth's layers, the fold line (dashed) and, per arm, where it pinches
(circle) and where it puts the point down (cross).
"""

from pathlib import Path

import numpy as np

from ..plotting import save_png
from .scene import ARMS, overview_eye

ARM_COLOURS = {"left": "#1f77b4", "right": "#ff7f0e"}


def views(layout):
    """The two standard views: (eye, target, up, label)."""
    t = layout.table.centre
    return [dict(eye=overview_eye(layout), target=(t[0], t[1] + 0.1, 0.15), up=(0, 0, 1),
                 label="oblique, from the front-left"),
            dict(eye=(t[0], t[1] + 0.05, 2.7), target=(t[0], t[1] + 0.1, 0.0), up=(0, 1, 0),
                 label="from above")]


def _matrices(p, view, width, height, fov_deg):
    v = p.computeViewMatrix(list(map(float, view["eye"])), list(map(float, view["target"])),
                            list(map(float, view.get("up", (0, 0, 1)))))
    proj = p.computeProjectionMatrixFOV(fov_deg, width / height, 0.05, 10.0)
    return v, proj


def project(view_matrix, proj_matrix, xyz, width, height):
    """Pixel (u, v) of table-frame points under pybullet's (column-major) matrices."""
    V = np.asarray(view_matrix, float).reshape(4, 4).T
    P = np.asarray(proj_matrix, float).reshape(4, 4).T
    pts = np.atleast_2d(np.asarray(xyz, float))
    h = np.column_stack([pts, np.ones(len(pts))]) @ (P @ V).T
    ndc = h[:, :3] / h[:, 3:4]
    return np.column_stack([(ndc[:, 0] + 1) / 2 * width, (1 - ndc[:, 1]) / 2 * height])


def render_rgb(scene, view, width=560, height=420, fov_deg=42.0):
    """(RGB image, view matrix, projection matrix) of ``scene`` from ``view``."""
    p, kw = scene.p, scene._kw
    v, proj = _matrices(p, view, width, height, fov_deg)
    _, _, rgba, _, _ = p.getCameraImage(width, height, v, proj, renderer=p.ER_TINY_RENDERER,
                                        lightDirection=[0.4, -0.6, 1.0], shadow=0,
                                        lightAmbientCoeff=0.6, lightDiffuseCoeff=0.45,
                                        lightSpecularCoeff=0.05, **kw)
    img = np.asarray(rgba, np.uint8).reshape(height, width, 4)[..., :3]
    return np.ascontiguousarray(img), v, proj


def save_scene_png(path, scene, title=None, cloth=None, fold=None, marks=None,
                   width=560, height=420):
    """Write a PNG of the two views of ``scene``. ``cloth``: outline its layers; ``fold``:
    draw its line; ``marks``: [(arm, grasp xy, place xy)] to mark."""
    import matplotlib.pyplot as plt
    import shapely

    vs = views(scene.layout)
    fig, axes = plt.subplots(1, len(vs), figsize=(width / 100 * len(vs), height / 100 + 0.5),
                             squeeze=False)
    for ax, view in zip(axes[0], vs):
        img, v, proj = render_rgb(scene, view, width, height)
        ax.imshow(img)

        def line(xyz, ax=ax, v=v, proj=proj, **style):
            uv = project(v, proj, xyz, width, height)
            ax.plot(uv[:, 0], uv[:, 1], **style)

        if cloth is not None:
            for poly, _, h in cloth.regions():
                for ring in [poly.exterior, *poly.interiors]:
                    xy = np.asarray(ring.coords)
                    line(np.column_stack([xy, np.full(len(xy), h)]), color="k", lw=0.5,
                         alpha=0.6)
        if fold is not None and cloth is not None:
            seg = fold.segment(cloth.outline.bounds, margin=0.08)
            if not seg.is_empty:
                xy = np.asarray(shapely.get_coordinates(seg))
                line(np.column_stack([xy, np.full(len(xy), 0.02)]), color="yellow", lw=1.5,
                     ls="--")
        for arm, grasp, place in marks or []:
            c = ARM_COLOURS.get(arm, "m")
            for xy, m in ((grasp, "o"), (place, "x")):
                if xy is None:
                    continue
                uv = project(v, proj, [xy[0], xy[1], 0.02], width, height)
                ax.plot(uv[:, 0], uv[:, 1], m, color=c, ms=8, mew=2, mfc="none")
        ax.set_xlim(0, width)
        ax.set_ylim(height, 0)
        ax.set_axis_off()
        ax.set_title(view["label"], fontsize=9)
    if marks:
        from matplotlib.lines import Line2D
        handles = [Line2D([], [], color=ARM_COLOURS[a], marker="o", ls="", mfc="none",
                          label=f"{a} arm: pinch (o), put down (x)")
                   for a in ARMS if any(m[0] == a for m in marks)]
        fig.legend(handles=handles, loc="lower center", ncol=2, fontsize=8, frameon=False)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return save_png(fig, path)


class StepPictures:
    """An ``Executor.execute`` event hook that writes a PNG at each grasp and place:
    ``<prefix>move<k>_grasp.png`` / ``_place.png`` in ``directory``. At the place the
    cloth is drawn folded as the hands laid it down."""

    def __init__(self, directory, prefix="", title="", width=560, height=420):
        self.directory = Path(directory)
        self.prefix = prefix
        self.title = title
        self.size = (width, height)
        self.written = []

    def __call__(self, event, executor, executed_move):
        from ..world.folding import FoldError

        scene = executor.scene
        cloth = executed_move.before
        fold = executed_move.fold_made() if event == "place" else executed_move.move.fold
        if event == "place" and fold is not None:
            try:
                cloth = cloth.fold(fold)
            except FoldError:
                pass
        scene.show_cloth(cloth)
        marks = [(h.arm, h.cloth_point or h.planned_point,
                  h.released_at if event == "place" else h.planned_place)
                 for h in executed_move.hands]
        k = executed_move.move.fold_index
        relay = executed_move.move.handover
        if relay is not None:        # one arm at a time: A takes, hands over, B puts down
            taker = next(h for h in executed_move.hands if h.arm == relay["to"])
            acting = [relay["to"] if event == "place" or (event == "grasp" and taker.event)
                      else relay["from"]]
        else:
            acting = list(executed_move.move.arms)
        arms = " and ".join(f"the {a} arm" for a in acting)
        many = len(acting) > 1
        what = {"grasp": "pinch" if many else "pinches",
                "hand-over": "hands the cloth over",
                "place": "have put the cloth down" if many else "has put the cloth down"}[event]
        title = f"{self.title}: {arms} {what}".strip(": ")
        name = f"{self.prefix}move{k}_{event}"
        n = sum(1 for p in self.written if p.stem.startswith(name))
        path = self.directory / (f"{name}.png" if n == 0 else f"{name}_{n + 1}.png")
        save_scene_png(path, scene, title, cloth, fold, marks, *self.size)
        self.written.append(path)

"""Pictures of a demonstration: the garment before and after each fold, seen from above,
layers shaded by how many lie over each point, the fold line, and grasp -> place arrows.
PNG through matplotlib's Agg backend, written atomically."""

from pathlib import Path

import numpy as np
import shapely
from matplotlib.patches import PathPatch
from matplotlib.path import Path as MplPath

from ..plotting import plt, save_png


def _save(fig, path):
    return save_png(fig, path, dpi=110)


def _patch(poly, **kw):
    rings = [poly.exterior, *poly.interiors]
    verts = np.concatenate([np.asarray(r.coords)[:, :2] for r in rings])
    codes = np.concatenate([[MplPath.MOVETO] + [MplPath.LINETO] * (len(r.coords) - 2)
                            + [MplPath.CLOSEPOLY] for r in rings])
    return PathPatch(MplPath(verts, codes), **kw)


def draw_cloth(ax, cloth, action=None, title=None, max_layers=None, limits=None):
    """Draw ``cloth`` (top view, table frame) on ``ax``; with ``action``, its fold line(s)
    and grasp -> place arrows."""
    regions = cloth.regions()
    top = max_layers or max((c for _, c, _ in regions), default=1)
    cmap = plt.get_cmap("YlGnBu")
    for poly, count, _ in regions:
        for part in shapely.get_parts(poly):
            ax.add_patch(_patch(part, facecolor=cmap(0.15 + 0.8 * (count - 1) / max(top - 1, 1)),
                                edgecolor="none"))
    for layer in cloth.layers:
        for part in shapely.get_parts(layer.shape):
            x, y = part.exterior.xy
            ax.plot(x, y, color="0.25", lw=0.6)
    x0, y0, x1, y1 = limits or cloth.outline.bounds
    if action is not None:
        for f in action.folds:
            seg = f.segment((x0, y0, x1, y1), margin=0.04)
            if not seg.is_empty:
                sx, sy = seg.xy
                ax.plot(sx, sy, color="crimson", lw=1.4, ls="--")
        for g in action.grasps:
            ax.annotate("", xy=g.place, xytext=g.point,
                        arrowprops=dict(arrowstyle="->", color="darkorange", lw=1.4))
            ax.plot(*g.point, "o", color="darkorange", ms=5)
            ax.text(g.point[0], g.point[1], f" {g.hand[0].upper()}", fontsize=7,
                    color="darkorange", va="bottom")
    for px, py in cloth.landmarks.values():
        ax.plot(px, py, ".", color="0.35", ms=2.5)
    pad = 0.05
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=7)
    ax.set_xlabel("x (m)", fontsize=7)
    ax.set_ylabel("y (m)", fontsize=7)
    s = cloth.summary()
    ax.set_title((title + "\n" if title else "") +
                 f"{s['extent_m'][0]:.2f} x {s['extent_m'][1]:.2f} m\nup to "
                 f"{s['max_layers']} layers, {1000 * s['max_height_m']:.0f} mm", fontsize=8)


def plot_demonstration(demo, directory):
    """One PNG per fold (before | after) plus ``overview.png``; returns the paths."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    first = demo.states[0].outline.bounds
    limits = first
    top = max(s.max_layers for s in demo.states)
    paths = []
    for i, (action, before, after) in enumerate(zip(demo.actions, demo.states,
                                                    demo.states[1:]), start=1):
        fig, axes = plt.subplots(1, 2, figsize=(8.5, 4.2))
        draw_cloth(axes[0], before, action, f"before {i}: {action.label}", top, limits)
        draw_cloth(axes[1], after, None, f"after {i}", top, limits)
        two = "two hands" if action.two_hands else "one hand"
        fig.suptitle(f"{demo.garment.kind}: fold {i} of {len(demo.actions)} ({two})",
                     fontsize=9, y=1.04)      # above the panels' three-line titles
        paths.append(_save(fig, directory / f"fold_{i:02d}_{action.label}.png"))
    n = len(demo.states)
    fig, axes = plt.subplots(1, n, figsize=(2.6 * n, 3.4), squeeze=False)
    for i, (ax, st) in enumerate(zip(axes[0], demo.states)):
        label = "initial" if i == 0 else demo.actions[i - 1].label.replace("fold_", "")
        draw_cloth(ax, st, demo.actions[i] if i < len(demo.actions) else None, label, top,
                   limits)
        if i:
            ax.set_ylabel("")      # the panels share the table's frame: one label is enough
    paths.append(_save(fig, directory / "overview.png"))
    return paths


def save_frame_preview(frame, path):
    """Colour and depth of one rendered frame side by side (for eyeballing the camera)."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    axes[0].imshow(frame.color[..., ::-1])
    axes[0].set_title("colour", fontsize=8)
    d = np.where(frame.depth > 0, frame.depth, np.nan)
    im = axes[1].imshow(d, cmap="viridis")
    axes[1].set_title("depth (m)", fontsize=8)
    fig.colorbar(im, ax=axes[1], fraction=0.04)
    for ax in axes:
        ax.set_axis_off()
    return _save(fig, path)

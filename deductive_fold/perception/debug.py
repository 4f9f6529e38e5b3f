"""Debug pictures of one measured state (matplotlib, Agg backend, PNG written atomically).

For each state three files, ``<stem>_cloth.png`` (what was segmented as cloth),
``<stem>_mask.png`` (the aligned 100x100 mask with its symmetries and Hu moment 1) and
``<stem>_axes.png`` (the cloth on the table plane with its principal axes and box).
"""

from pathlib import Path

import numpy as np


def _figure(figsize):
    # matplotlib is imported on the first picture: ``extract`` imports this module always
    from ..plotting import plt

    return plt.figure(figsize=figsize)


def _save(fig, path):
    from ..plotting import save_png

    return save_png(fig, path, dpi=100)


def _plane_coords(points, plane):
    e1, e2 = plane.basis()
    return points @ e1, points @ e2


def plot_cloth(state, path):
    seg, obs = state.segmentation, state.observation
    fig = _figure((7, 5))
    ax = fig.add_subplot(1, 1, 1)
    if obs is not None and obs.organised and seg.pixels is not None:
        depth = obs.depth
        ax.imshow(depth, cmap="gray", interpolation="nearest")
        over = np.full(depth.shape, np.nan)
        over.reshape(-1)[seg.pixels] = seg.heights
        im = ax.imshow(over, cmap="viridis", interpolation="nearest", alpha=0.9)
        ax.set_xlabel("pixel u")
        ax.set_ylabel("pixel v")
    else:
        if obs is not None and obs.points is not None and len(obs.points) != len(seg.points):
            allp = obs.points[:: max(1, len(obs.points) // 20000)]
            au, av = _plane_coords(allp, seg.plane)
            ax.scatter(au, av, s=1, c="0.75", linewidths=0, label="not cloth")
        step = max(1, len(seg.points) // 20000)
        u, v = _plane_coords(seg.points[::step], seg.plane)
        im = ax.scatter(u, v, s=2, c=seg.heights[::step], cmap="viridis", linewidths=0)
        ax.set_aspect("equal")
        ax.set_xlabel("on the table plane (m)")
    # about as tall as the plot (a cloth seen on the plane is wide and short)
    fig.colorbar(im, ax=ax, label="height above the table (m)", fraction=0.046, pad=0.04,
                 shrink=0.7)
    mode = seg.info.get("mode", "")
    ax.set_title(f"cloth: {len(seg.points)} points, {mode}, thickness "
                 f"{state.fluents['thickness'] * 1000:.1f} mm\n"
                 f"({seg.info.get('reason', '')})", fontsize=9)
    return _save(fig, path)


def plot_mask(state, path):
    f = state.fluents
    fig = _figure((4.5, 4.8))
    ax = fig.add_subplot(1, 1, 1)
    ax.imshow(state.mask.mask, cmap="gray", interpolation="nearest", vmin=0, vmax=255)
    ax.axhline(49.5, color="tab:red", lw=0.8)
    ax.axvline(49.5, color="tab:blue", lw=0.8)
    ax.set_title(f"aligned {state.mask.mask.shape[0]}x{state.mask.mask.shape[1]} mask "
                 f"({'stretched' if state.mask.stretched else 'aspect kept'})\n"
                 f"x-sym {f['x_symmetry']:.3f} (red)  y-sym {f['y_symmetry']:.3f} (blue)  "
                 f"hu1 {f['hu1']:.3f}", fontsize=8)
    ax.set_xlabel(f"first axis: {f['width']:.3f} m")
    ax.set_ylabel(f"second axis: {f['height']:.3f} m")
    return _save(fig, path)


def plot_axes(state, path):
    seg, al = state.segmentation, state.alignment
    step = max(1, len(seg.points) // 20000)
    u, v = _plane_coords(seg.points[::step], seg.plane)
    e1, e2 = seg.plane.basis()
    cu, cv = al.origin @ e1, al.origin @ e2
    fig = _figure((6, 5))
    ax = fig.add_subplot(1, 1, 1)
    ax.scatter(u, v, s=1, c="0.6", linewidths=0)
    xs, ys = al.x, al.y
    corners = np.array([[xs.min(), ys.min()], [xs.max(), ys.min()], [xs.max(), ys.max()],
                        [xs.min(), ys.max()], [xs.min(), ys.min()]])
    A = np.array([[al.axes[0] @ e1, al.axes[1] @ e1], [al.axes[0] @ e2, al.axes[1] @ e2]])
    box = corners @ A.T + [cu, cv]
    ax.plot(box[:, 0], box[:, 1], color="k", lw=0.8)
    for k, (colour, name) in enumerate([("tab:red", "x (width)"), ("tab:blue", "y (height)")]):
        half = 0.5 * (al.width if k == 0 else al.height)
        ax.annotate("", xy=(cu + A[0, k] * half, cv + A[1, k] * half), xytext=(cu, cv),
                    arrowprops=dict(arrowstyle="->", color=colour, lw=1.5))
        ax.text(cu + A[0, k] * half, cv + A[1, k] * half, name, color=colour, fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("on the table plane (m)")
    ax.set_title(f"principal axes: width {al.width:.3f} m, height {al.height:.3f} m",
                 fontsize=9)
    return _save(fig, path)


def write_debug(state, directory, stem):
    """Write the three PNGs; returns their paths."""
    d = Path(directory)
    return [plot_cloth(state, d / f"{stem}_cloth.png"),
            plot_mask(state, d / f"{stem}_mask.png"),
            plot_axes(state, d / f"{stem}_axes.png")]

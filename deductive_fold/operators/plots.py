"""Figure 4 of the paper: per operator, the matrices of F_start and dF of its members.

Rows are member transitions, columns fluents. F_start is shown standardised by the training
start states' mean and spread, dF by the spread of all training changes (0 = no change),
so one colour scale serves all fluents. Relevant fluents (W) are marked with a dot above
their column, the medoid's row (pg_u) with an arrow.
"""

import numpy as np

from ..errors import DataError
from ..plotting import plt, save_png


def member_matrices(model, table, op):
    """(F_start, dF) of an operator's members, (n_members, n_fluents) each."""
    sub = table.select_fluents(model.fluent_names)
    S, D = [], []
    for ref in op.members:
        a, _, b = ref.partition("-")
        try:
            s, e = sub.state(a), sub.state(b)
        except (DataError, ValueError) as exc:
            raise DataError(f"operator {op.name!r}: member {ref}: {exc}", table.source) from None
        S.append(s)
        D.append(e - s)
    return np.array(S), np.array(D)


def plot_operators(model, table, path, max_members=60):
    """Write the Figure-4 PNG; at most ``max_members`` rows per operator (evenly spaced)."""
    f = model.features
    names = model.fluent_names
    mats = []
    for op in model:
        S, D = member_matrices(model, table, op)
        keep = np.arange(len(S))
        if len(keep) > max_members:
            keep = np.unique(np.linspace(0, len(S) - 1, max_members).round().astype(int))
        zs = (S[keep] - f["start_mean"]) / f["start_scale"]
        zd = D[keep] / model.scales.nonzero("delta_std")
        medoid = [i for i, k in enumerate(keep) if op.members[k] == op.example_ref]
        mats.append((op, zs, zd, medoid[0] if medoid else None))
    heights = [max(len(zs), 3) + 2 for _, zs, _, _ in mats]
    fig = plt.figure(figsize=(11, 1.0 + 0.09 * sum(heights) + 0.35 * len(mats)),
                     layout="constrained")
    grid = fig.add_gridspec(len(mats), 2, height_ratios=heights)
    lim_s, lim_d = 3.0, 3.0
    im_s = im_d = None
    for i, (op, zs, zd, medoid) in enumerate(mats):
        for col, (z, lim, cmap, what) in enumerate(((zs, lim_s, "viridis", "F_start"),
                                                   (zd, lim_d, "RdBu_r", "dF"))):
            ax = fig.add_subplot(grid[i, col])
            im = ax.imshow(z, aspect="auto", cmap=cmap, vmin=-lim, vmax=lim,
                           interpolation="nearest")
            if col == 0:
                im_s = im
            else:
                im_d = im
            w = op.relevant
            ax.scatter(np.flatnonzero(w), np.full(w.sum(), -1.2), marker="o", s=12,
                       color="k", clip_on=False)
            ax.set_ylim(len(z) - 0.5, -1.8)
            if medoid is not None:
                ax.annotate("", xy=(-0.5, medoid), xytext=(-2.0, medoid),
                            arrowprops=dict(arrowstyle="->", lw=1), annotation_clip=False)
            ax.set_yticks([])
            ax.set_xticks(range(len(names)))
            ax.set_xticklabels(names if i == len(mats) - 1 else [], rotation=60, ha="right",
                               fontsize=7)
            ax.set_title(f"{op.name} ({op.n_members} members): {what}", fontsize=8, loc="left")
    fig.colorbar(im_s, ax=fig.axes[0::2], shrink=0.3, label="F_start (standardised)",
                 location="left")
    fig.colorbar(im_d, ax=fig.axes[1::2], shrink=0.3, label="dF / spread of all changes")
    fig.suptitle(f"Operators learned from {model.training['n_transitions']} transitions "
                 f"(k = {len(model)}; dots: relevant fluents W; arrow: example pg_u)",
                 fontsize=10)
    return save_png(fig, path)

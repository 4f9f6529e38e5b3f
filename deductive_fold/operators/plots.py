"""Figure 4 of the paper: per operator, the matrices of F_start and dF of its members.

Rows are member transitions, columns fluents. F_start is shown standardised by the training
start states' mean and spread, dF by the spread of all training changes (0 = no change),
so one colour scale serves all fluents. Relevant fluents (W) are marked with a dot above
their column, the medoid's row (pg_u) with a box.
"""

import numpy as np
from matplotlib.patches import Rectangle

from ..errors import DataError
from ..plotting import DPI, plt, save_figure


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


def plot_operators(model, table, path, max_members=60, fmt=None, dpi=DPI, per_band=6):
    """Write the Figure-4 figure (PNG, PDF or SVG by ``fmt`` or the suffix), sized for a
    16:9 slide: one column per operator (F_start above, dF below), at most ``per_band``
    operators side by side, and at most ``max_members`` rows per operator (evenly spaced)."""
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
    bands = int(np.ceil(len(mats) / per_band))
    cols = int(np.ceil(len(mats) / bands))
    fig = plt.figure(figsize=(13.33, 7.5), layout="constrained")
    grid = fig.add_gridspec(2 * bands, cols)
    lim = 3.0
    images = {}
    for i, (op, zs, zd, medoid) in enumerate(mats):
        band, col = divmod(i, cols)
        for r, (z, cmap, what) in enumerate(((zs, "viridis", "F_start"), (zd, "RdBu_r", "dF"))):
            ax = fig.add_subplot(grid[2 * band + r, col])
            images[what] = ax.imshow(z, aspect="auto", cmap=cmap, vmin=-lim, vmax=lim,
                                     interpolation="nearest")
            w = op.relevant
            ax.scatter(np.flatnonzero(w), np.full(w.sum(), 1.03), marker="o", s=9, color="k",
                       clip_on=False, transform=ax.get_xaxis_transform())
            if medoid is not None:
                ax.add_patch(Rectangle((-0.5, medoid - 0.5), len(names), 1.0, fill=False,
                                       ec="magenta", lw=1.4))
            ax.set_yticks([])
            ax.set_xticks(range(len(names)))
            last_row = r == 1 and (band == bands - 1 or i + cols >= len(mats))
            ax.set_xticklabels(names if last_row else [], rotation=90, fontsize=6.5)
            ax.tick_params(axis="x", length=2, pad=1)
            ax.set_title(f"{op.name} ({op.n_members}): {what}", fontsize=8.5, loc="left",
                         pad=12)
    fig.colorbar(images["F_start"], ax=fig.axes[0::2], shrink=0.6, aspect=30, pad=0.01,
                 label="F_start (standardised)")
    fig.colorbar(images["dF"], ax=fig.axes[1::2], shrink=0.6, aspect=30, pad=0.01,
                 label="dF / spread of all changes")
    fig.suptitle(f"Operators learned from {model.training['n_transitions']} transitions "
                 f"(k = {len(model)}, members in brackets; rows: member transitions; "
                 "dots: relevant fluents W; magenta box: example pg_u)", fontsize=10)
    return save_figure(fig, path, fmt, dpi)

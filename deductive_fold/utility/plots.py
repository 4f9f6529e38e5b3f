"""Figures of the learned utility: lambda curves (paper Fig. 2a), ranking pursuit (2b),
the utility landscape in 2-D by MDS (Fig. 1), and the human-agreement curve (Fig. 3).
``make_figures`` writes the first three into one directory."""

from pathlib import Path

import numpy as np

from ..plotting import plt, save_png
from . import basis


def plot_lambdas(model, table, path, videos=None):
    """One panel per fluent: lambda over the fluent's value, demonstrations' initial (o)
    and final (x) values marked. Selected fluents first, in pursuit order."""
    names = list(model.selected_) + [n for n in model.fluent_names_ if n not in model.selected_]
    sub = table.subset(videos if videos is not None else model.train_videos_)
    sub = sub.select_fluents(model.fluent_names_)
    init, final = sub.values[sub.initial_rows()], sub.values[sub.final_rows()]
    cols = 4
    rows = int(np.ceil(len(names) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False,
                             layout="constrained")
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    for ax, name in zip(axes.ravel(), names):
        j = model.fluent_names_.index(name)
        lo, hi = model.lo_[j], model.hi_[j]
        span = hi - lo
        x = np.linspace(lo - 0.1 * span, hi + 0.1 * span, 200)
        z = basis.normalise(x, lo, hi)
        y = basis.evaluate_lambda(z, model.knots_[j], model.values_[j], model.extrapolate_)
        ax.plot(x, y, color="k", lw=1.5)
        kx = lo + model.knots_[j] * span
        ax.plot(kx, model.values_[j], "k.", ms=4)
        yi = basis.evaluate_lambda(basis.normalise(init[:, j], lo, hi), model.knots_[j],
                                   model.values_[j], model.extrapolate_)
        yf = basis.evaluate_lambda(basis.normalise(final[:, j], lo, hi), model.knots_[j],
                                   model.values_[j], model.extrapolate_)
        ax.plot(init[:, j], yi, "o", mfc="none", color="tab:red", ms=5, label="initial")
        ax.plot(final[:, j], yf, "x", color="tab:green", ms=5, label="final")
        unit = f" [{model.units_[j]}]" if model.units_[j] else ""
        tag = f" (#{model.selected_.index(name) + 1})" if name in model.selected_ else " (unused)"
        ax.set_title(name + tag, fontsize=9)
        ax.set_xlabel(name + unit, fontsize=8)
        ax.tick_params(labelsize=7)
    axes.ravel()[0].set_ylabel("lambda", fontsize=8)
    axes.ravel()[0].legend(fontsize=7, loc="best")
    fig.suptitle(f"Utility per fluent ({model.kind}, {model.ranking} ranking)")
    return save_png(fig, path)


def plot_pursuit(trace, path):
    """Violated training pairs after each pursuit step."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    if trace:
        n = trace[0]["n_pairs"]
        steps = [0] + [t["step"] for t in trace]
        viol = [n] + [t["violations"] for t in trace]
        ax.plot(steps, viol, "o-", color="tab:blue")
        for t in trace:
            ax.annotate(t["fluent"], (t["step"], t["violations"]), textcoords="offset points",
                        xytext=(4, 6), fontsize=8)
        ax.set_xticks(steps)
        ax.set_ylim(bottom=0)
    ax.set_xlabel("fluents chosen")
    ax.set_ylabel("violated training pairs")
    ax.set_title("Ranking pursuit")
    return save_png(fig, path)


def plot_landscape(model, table, path, seed=0):
    """States embedded in 2-D by metric MDS of their normalised fluents, coloured by U;
    each demonstration drawn as a path from its initial (o) to its final (*) state."""
    from sklearn.manifold import MDS

    sub = table.select_fluents(model.fluent_names_)
    z = basis.normalise(sub.values, model.lo_, model.hi_)
    xy = MDS(n_components=2, random_state=seed, n_init=4, metric_mds=True,
             init="random", normalized_stress="auto").fit_transform(z)
    u = np.atleast_1d(model.utility(sub))
    fig, ax = plt.subplots(figsize=(7, 5.5))
    try:
        cf = ax.tricontourf(xy[:, 0], xy[:, 1], u, levels=14, cmap="viridis", alpha=0.55)
    except (ValueError, RuntimeError):  # too few or collinear points for a triangulation
        cf = None
    for v in table.video_ids():
        rows = table.rows_of(v)
        ax.plot(xy[rows, 0], xy[rows, 1], "-", color="0.3", lw=0.6, alpha=0.6)
    sc = ax.scatter(xy[:, 0], xy[:, 1], c=u, cmap="viridis", s=14, edgecolors="k", linewidths=0.3)
    ax.scatter(xy[table.initial_rows(), 0], xy[table.initial_rows(), 1], marker="o",
               facecolors="none", edgecolors="tab:red", s=50, label="initial states")
    ax.scatter(xy[table.final_rows(), 0], xy[table.final_rows(), 1], marker="*",
               color="tab:orange", s=70, label="final states")
    fig.colorbar(cf if cf is not None else sc, ax=ax, label="utility U")
    ax.set_title("Utility landscape (MDS of fluent states)")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.legend(fontsize=8, loc="best")
    return save_png(fig, path)


def plot_agreement_curve(curve, path):
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ns = [r["n_videos"] for r in curve["curve"]]
    for ranking in curve["rankings"]:
        ax.plot(ns, [r[ranking] for r in curve["curve"]], "o-", label=f"{ranking} ranking")
    ax.axhline(curve["n_decisions"], color="0.5", ls=":", lw=1, label="all decisions")
    ax.set_xlabel("training videos")
    ax.set_ylabel("decisions agreeing with humans")
    ax.set_ylim(0, curve["n_decisions"] + 0.5)
    ax.legend(fontsize=8)
    ax.set_title("Agreement with human preferences")
    return save_png(fig, path)


def make_figures(model, table, out_dir, seed=0):
    """Figures 2a, 2b and 1 of ``model`` on ``table`` as PNG in ``out_dir``:
    {"lambdas", "pursuit", "landscape"} -> path. A model fitted without pursuit has no
    trace to chart: pursuit is run on its training videos for the chart alone."""
    from sklearn.base import clone

    out_dir = Path(out_dir)
    trace = model.pursuit_trace_
    if not trace:
        trace = clone(model).set_params(pursuit=True).fit(table, model.train_videos_).pursuit_trace_
    return {"lambdas": str(plot_lambdas(model, table, out_dir / "utility_lambdas.png")),
            "pursuit": str(plot_pursuit(trace, out_dir / "ranking_pursuit.png")),
            "landscape": str(plot_landscape(model, table, out_dir / "utility_landscape.png", seed))}

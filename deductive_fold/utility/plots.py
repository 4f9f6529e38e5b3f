"""Figures of the learned utility: lambda curves (paper Fig. 2a), ranking pursuit (2b),
the utility landscape in 2-D by MDS (Fig. 1), and the human-agreement curve (Fig. 3).
``make_figures`` writes the first three into one directory. Each figure is PNG, PDF or
SVG (``plotting.save_figure``: by ``fmt`` or the file's suffix), at ``dpi``."""

from pathlib import Path

import numpy as np
from matplotlib.ticker import MaxNLocator

from ..plotting import DPI, plt, save_figure
from . import basis


def _spread(model, name):
    """Range of a fluent's lambda over its knots: how much utility the fluent can move."""
    return float(np.ptp(model.values_[model.fluent_names_.index(name)]))


def _used_fluents(model):
    """The fluents the utility uses (a non-zero lambda), in pursuit order or, without
    pursuit, by the spread of their lambda; and the rest."""
    used = [n for n in model.selected_ if _spread(model, n) > 0]
    if not model.pursuit_trace_:
        used.sort(key=lambda n: -_spread(model, n))
    return used, [n for n in model.fluent_names_ if n not in used]


def plot_lambdas(model, table, path, videos=None, fmt=None, dpi=DPI):
    """One panel per fluent the utility uses (pursuit order, else by the spread of its
    lambda), on one shared utility axis:
    lambda over the fluent's value, its knots, the demonstrations' initial (o) and final
    (x) values; the unused fluents are listed under the panels."""
    used, unused = _used_fluents(model)
    sub = table.subset(videos if videos is not None else model.train_videos_)
    sub = sub.select_fluents(model.fluent_names_)
    init, final = sub.values[sub.initial_rows()], sub.values[sub.final_rows()]
    cols = min(max(len(used), 1), 4)
    rows = int(np.ceil(max(len(used), 1) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols + 0.6, 2.7 * rows + 0.6),
                             squeeze=False, sharey=True, layout="constrained")
    for ax in axes.ravel()[len(used):]:
        ax.axis("off")
    for i, (ax, name) in enumerate(zip(axes.ravel(), used)):
        j = model.fluent_names_.index(name)
        lo, hi, t, v = model.lo_[j], model.hi_[j], model.knots_[j], model.values_[j]
        span = hi - lo
        def lam(x, lo=lo, hi=hi, t=t, v=v):
            return basis.evaluate_lambda(basis.normalise(x, lo, hi), t, v, model.extrapolate_)

        x = np.linspace(lo - 0.08 * span, hi + 0.08 * span, 200)
        ax.plot(x, lam(x), color="k", lw=1.5)
        ax.plot(lo + t * span, v, "k.", ms=4)
        ax.plot(init[:, j], lam(init[:, j]), "o", mfc="none", color="tab:red", ms=5,
                label="initial states")
        ax.plot(final[:, j], lam(final[:, j]), "x", color="tab:green", ms=5,
                label="final states")
        unit = f" [{model.units_[j]}]" if model.units_[j] else ""
        ax.set_title((f"#{i + 1} {name}" if model.pursuit_trace_ else name)
                     + f"  (spread {_spread(model, name):.2f})", fontsize=9)
        ax.set_xlabel(name + unit, fontsize=8)
        ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-2, 3), useOffset=False)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.25, lw=0.5)
    for r in range(rows):
        axes[r, 0].set_ylabel("lambda (utility)", fontsize=8)
    if used:
        axes[0, 0].legend(fontsize=7, loc="best")
    fig.suptitle(f"Utility per fluent ({model.kind}, {model.ranking} ranking, "
                 f"{len(model.train_videos_)} training videos)", fontsize=10)
    if unused:
        fig.supxlabel("not used by the utility (lambda = 0): " + ", ".join(unused),
                      fontsize=7, color="0.35")
    return save_figure(fig, path, fmt, dpi)


def plot_pursuit(trace, path, stop=None, fmt=None, dpi=DPI, runners_up=3):
    """Violated training pairs after each pursuit step (the chosen fluent), the best
    ``runners_up`` other candidates of each step, and the stop rule: the candidate it
    refused, short of the ``need`` violations a step must remove."""
    fig, ax = plt.subplots(figsize=(6.4, 3.8), layout="constrained")
    if trace:
        n = trace[0]["n_pairs"]
        steps = [0] + [t["step"] for t in trace]
        viol = [n] + [t["violations"] for t in trace]
        ax.plot(steps, viol, "o-", color="tab:blue", label="chosen fluent", zorder=3)
        for t in trace:
            ax.annotate(t["fluent"], (t["step"], t["violations"]), textcoords="offset points",
                        xytext=(-6, -4), ha="right", va="top", fontsize=8, color="tab:blue")
        labelled = False
        for t in trace:
            others = [c for c in t.get("candidates", []) if c["fluent"] != t["fluent"]]
            for k, c in enumerate(others[:runners_up]):
                ax.plot(t["step"] + 0.08, c["violations"], "o", ms=4, color="0.55",
                        mfc="none", label=None if labelled else "runners-up")
                labelled = True
                # staggered upwards in rank order, so near-equal runners-up stay legible
                ax.annotate(c["fluent"], (t["step"] + 0.08, c["violations"]),
                            textcoords="offset points", xytext=(5, -7 + 6 * k), fontsize=6,
                            color="0.4")
        last = trace[-1]["violations"]
        if stop and "fluent" in stop:
            k = trace[-1]["step"] + 1
            ax.plot(k, stop["violations"], "s", ms=6, mfc="none", color="tab:red",
                    label="refused: removes too few")
            ax.annotate(f"{stop['fluent']} removes {stop['removed']} < {stop['need']}",
                        (k, stop["violations"]), textcoords="offset points", xytext=(-4, 8),
                        ha="center", fontsize=8, color="tab:red")
            steps.append(k)
        if stop:
            share = 100 * stop["need"] / n
            if last - stop["need"] >= 0:
                ax.hlines(last - stop["need"], trace[-1]["step"], steps[-1] + 0.3,
                          colors="tab:red", linestyles=":", lw=1)
            ax.plot([], [], ":", color="tab:red", lw=1,
                    label=f"stop rule: a step must remove >= {stop['need']} ({share:.1f}%)")
        ax.set_xticks(steps)
        ax.set_xlim(-0.3, steps[-1] + 0.9)
        ax.set_yscale("symlog", linthresh=10)
        ax.set_ylim(bottom=0, top=n * 1.6)
        ax.legend(fontsize=7, loc="upper right")
        ax.set_title(f"Ranking pursuit over {n} training pairs", fontsize=10)
    else:
        ax.set_title("Ranking pursuit (no trace)", fontsize=10)
    ax.set_xlabel("fluents chosen")
    ax.set_ylabel("violated training pairs")
    ax.grid(alpha=0.25, lw=0.5)
    return save_figure(fig, path, fmt, dpi)


def plot_landscape(model, table, path, seed=0, fmt=None, dpi=DPI):
    """States embedded in 2-D by metric MDS of their normalised fluents, coloured by U;
    each demonstration drawn as a path from its initial (o) to its final (*) state."""
    from sklearn.manifold import MDS

    sub = table.select_fluents(model.fluent_names_)
    z = basis.normalise(sub.values, model.lo_, model.hi_)
    xy = MDS(n_components=2, random_state=seed, n_init=4, metric_mds=True,
             init="random", normalized_stress="auto").fit_transform(z)
    u = np.atleast_1d(model.utility(sub))
    fig, ax = plt.subplots(figsize=(7, 5.5), layout="constrained")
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
    ax.set_title(f"Utility landscape: {len(u)} states, MDS of {len(model.fluent_names_)} "
                 "normalised fluents", fontsize=10)
    ax.set_xlabel("MDS dimension 1 (normalised fluent units)")
    ax.set_ylabel("MDS dimension 2 (normalised fluent units)")
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    pad = 0.07 * (hi - lo).max()               # the largest markers stay inside the frame
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="box")   # MDS distances are the same on both axes
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2)
    return save_figure(fig, path, fmt, dpi)


def plot_agreement_curve(curve, path, fmt=None, dpi=DPI):
    """Decisions agreeing with the judges against training-set size: per ranking the
    median over the random subsets of each size, and their range as a band."""
    fig, ax = plt.subplots(figsize=(6.4, 3.8), layout="constrained")
    ns = np.array([r["n_videos"] for r in curve["curve"]])
    colours = {"sparse": "tab:orange", "dense": "tab:blue"}
    for ranking in curve["rankings"]:
        rows = [r[ranking] for r in curve["curve"]]
        c = colours.get(ranking)
        ax.fill_between(ns, [r["min"] for r in rows], [r["max"] for r in rows], color=c,
                        alpha=0.2, lw=0, label=f"{ranking}: range")
        ax.plot(ns, [r["median"] for r in rows], "o-", ms=3.5, color=c,
                label=f"{ranking}: median")
    ax.axhline(curve["n_decisions"], color="0.5", ls=":", lw=1, label="all decisions")
    ax.set_xlabel("training videos (random subsets of the model's)")
    ax.set_ylabel(f"decisions agreeing (of {curve['n_decisions']})")
    low = min(r[k]["min"] for r in curve["curve"] for k in curve["rankings"])
    ax.set_ylim(max(0.0, low - 0.1 * curve["n_decisions"]), curve["n_decisions"] * 1.02 + 0.5)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.grid(alpha=0.25, lw=0.5)
    ax.legend(fontsize=7, loc="lower right", ncol=2)
    ax.set_title(f"Agreement with {curve['n_decisions']} judgements ({curve['draws']} random "
                 "subsets per size; ties never count)", fontsize=9)
    return save_figure(fig, path, fmt, dpi)


def make_figures(model, table, out_dir, seed=0, fmt="png", dpi=DPI):
    """Figures 2a, 2b and 1 of ``model`` on ``table`` in ``out_dir`` (``fmt``: png, pdf or
    svg): {"lambdas", "pursuit", "landscape"} -> path. A model fitted without pursuit has
    no trace to chart: pursuit is run on its training videos for the chart alone."""
    from sklearn.base import clone

    out_dir = Path(out_dir)
    fmt = fmt or "png"
    trace, stop = model.pursuit_trace_, getattr(model, "pursuit_stop_", None)
    if not trace:
        pursued = clone(model).set_params(pursuit=True).fit(table, model.train_videos_)
        trace, stop = pursued.pursuit_trace_, pursued.pursuit_stop_
    return {"lambdas": str(plot_lambdas(model, table, out_dir / f"utility_lambdas.{fmt}",
                                        fmt=fmt, dpi=dpi)),
            "pursuit": str(plot_pursuit(trace, out_dir / f"ranking_pursuit.{fmt}", stop,
                                        fmt=fmt, dpi=dpi)),
            "landscape": str(plot_landscape(model, table, out_dir / f"utility_landscape.{fmt}",
                                            seed, fmt=fmt, dpi=dpi))}

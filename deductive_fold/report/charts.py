"""The report's charts, as PNG data URIs (matplotlib, Agg): the utility along the plan and
each fluent's share of every step's gain; predicted against actual gain of an execution."""

import base64
import io

import numpy as np

from ..plotting import plt


def data_uri(fig, dpi=110):
    """The figure as a ``data:image/png;base64,...`` URI (the figure is closed)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _step_labels(operators):
    return ["start"] + [f"{i}. {op}" for i, op in enumerate(operators, start=1)]


def utility_chart(plan):
    """U after each step (the start first), the goal's best demonstrated utility dashed."""
    u = [plan.totals["utility_initial"]] + [s["utility_after"] for s in plan.steps]
    fig, ax = plt.subplots(figsize=(6.4, 3.0))
    x = np.arange(len(u))
    ax.plot(x, u, "o-", color="#1f6fb2", lw=2, ms=6)
    for xi, ui in zip(x, u):
        ax.annotate(f"{ui:.2f}", (xi, ui), textcoords="offset points", xytext=(0, 7),
                    ha="center", fontsize=8)
    bd = plan.goal.get("best_demonstrated")
    if bd:
        ax.axhline(bd["utility"], color="0.45", ls="--", lw=1)
        ax.text(x[0], bd["utility"], f" best demonstrated final state {bd['ref']}",
                ha="left", va="bottom", fontsize=7, color="0.35")
    ax.set_xticks(x, _step_labels(plan.operators), rotation=25, ha="right", fontsize=8)
    ax.set_ylabel("utility U", fontsize=9)
    ax.set_title("utility after each step", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    pad = 0.12 * (max(u) - min(u) or 1.0)
    ax.set_ylim(min(u) - pad, max(u) + 2 * pad)
    return data_uri(fig)


def contributions_chart(plan):
    """Per step, the utility each fluent's part gains, stacked (gains above zero,
    losses below), the step's net gain marked."""
    names = sorted({n for s in plan.steps for n, v in s["contributions"].items() if v != 0})
    fig, ax = plt.subplots(figsize=(6.4, 3.2))
    x = np.arange(1, len(plan.steps) + 1)
    colours = plt.get_cmap("tab20")      # 20 distinct colours: one per fluent (12 at most)
    up, down = np.zeros(len(x)), np.zeros(len(x))
    for k, n in enumerate(names):
        v = np.array([s["contributions"].get(n, 0.0) for s in plan.steps])
        base = np.where(v >= 0, up, down)
        ax.bar(x, v, bottom=base, color=colours(k % 20), label=n, width=0.6)
        up, down = up + np.maximum(v, 0), down + np.minimum(v, 0)
    gains = [s["gain"] for s in plan.steps]
    ax.plot(x, gains, "D", color="black", ms=5, label="net gain")
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_xticks(x, [f"{i}. {op}" for i, op in zip(x, plan.operators)], rotation=25,
                  ha="right", fontsize=8)
    ax.set_ylabel("utility gained (its fluent's part)", fontsize=9)
    ax.set_title("what each fluent contributes to each step's gain", fontsize=10)
    ax.legend(fontsize=7, ncol=1 if len(names) < 8 else 2, loc="upper left",
              bbox_to_anchor=(1.01, 1.0), frameon=False)     # beside the bars, never on them
    ax.grid(axis="y", alpha=0.3)
    return data_uri(fig)


def gain_chart(steps):
    """Predicted against actual utility gain per executed step (an execution's steps)."""
    done = [s for s in steps if s["status"] == "done"]
    fig, ax = plt.subplots(figsize=(6.4, 3.0))
    x = np.arange(1, len(done) + 1)
    pred = [s["predicted"]["gain"] for s in done]
    act = [s["observed"]["gain"] for s in done]
    ax.bar(x - 0.18, pred, width=0.36, color="#9ecae1", label="predicted by the plan")
    ax.bar(x + 0.18, act, width=0.36, color="#1f6fb2", label="actual (observed)")
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_xticks(x, [f"{s['index']}. {s['operator']}" for s in done], rotation=25,
                  ha="right", fontsize=8)
    ax.set_ylabel("utility gain", fontsize=9)
    ax.set_title("predicted against actual gain of each step", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    return data_uri(fig)

"""The demo's WHY stage: the utility on the paper's split, its baselines, k-fold CV and
Figures 1, 2a and 2b."""

from sklearn.base import clone

from ..domain.bundled import default_utility
from ..utility import evaluate as ev
from ..utility.plots import make_figures


def _label(model):
    """"piecewise, dense, all fluents, s=10", "linear rankSVM, sparse", ... from its
    parameters."""
    parts = ["linear rankSVM" if model.kind == "linear" else "piecewise", model.ranking]
    if model.kind != "linear" or model.pursuit:
        parts.append("pursuit" if model.pursuit else "all fluents")
    if model.kind != "linear":
        parts.append(f"s={model.smoothness:g}")
    return ", ".join(parts)


def stage(ctx):
    """WHY: the default utility (dense ranking, the defaults chosen by
    benchmarks/utility_selection.py) on the paper's 30/15 split, baselines that change one
    setting of it, k-fold CV."""
    table, train, test, out = ctx["table"], ctx["train"], ctx["test"], ctx["out"]
    model = default_utility(table, train, ctx["seed"])
    model.save(out / "utility.json")
    ctx["utility"] = model
    rows = {}
    variants = [model, clone(model).set_params(ranking="sparse"),
                clone(model).set_params(pursuit=not model.pursuit),
                clone(model).set_params(kind="linear", pursuit=False),
                clone(model).set_params(kind="linear", ranking="sparse", pursuit=False)]
    for m in variants:
        name = _label(m)
        if m is not model:
            m.fit(table, train)
        r = ev.evaluate(m, table, test)
        rows[name] = {"first_last_violations": r["first_last_violations"],
                      "dense_pairwise_accuracy": r["dense_pairwise_accuracy"],
                      "kendall_tau": r["kendall_tau_mean"], "fluents": list(m.selected_)}
    cv = ev.cross_validate(model, table, None, seed=ctx["seed"])
    figs = make_figures(model, table, out / "figures", seed=ctx["seed"])
    trace = ", ".join(f"{t['fluent']} ({t['violations']})" for t in model.pursuit_trace_)
    lines = [f"WHY  utility learned on videos {train[0]}-{train[-1]}, tested on "
             f"{test[0]}-{test[-1]}  -> {out / 'utility.json'}",
             f"     ranking pursuit (violated training pairs of {model.n_pairs_}): {trace}"
             if trace else f"     all {len(model.selected_)} fluents (no pursuit), "
             f"{model.n_pairs_} training pairs, {model.train_violations_} violated"]
    for name, r in rows.items():
        lines.append(f"     {name:<30} test: {r['first_last_violations']} first<last violations, "
                     f"{100 * r['dense_pairwise_accuracy']:.1f}% pairs, tau "
                     f"{r['kendall_tau']:.3f}")
    n_cv = sum(f["n_videos"] for f in cv["folds"])
    lines.append(f"     {cv['k']}-fold CV over {n_cv} videos: "
                 f"{100 * cv['dense_pairwise_accuracy_mean']:.1f}% "
                 f"pairs (sd {100 * cv['dense_pairwise_accuracy_std']:.1f}), "
                 f"{cv['first_last_violations_total']} first<last violations")
    lines.append(f"     figures -> {out / 'figures'}")
    cv.pop("folds")
    return lines, {"model": str(out / "utility.json"), "variants": rows, "cross_validation": cv,
                   "pursuit_trace": model.pursuit_trace_, "figures": figs}

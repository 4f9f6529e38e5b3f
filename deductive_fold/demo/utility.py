"""The demo's WHY stage: the utility on the paper's split, its baselines, k-fold CV and
Figures 1, 2a and 2b."""

from sklearn.base import clone

from ..utility import UtilityModel
from ..utility import evaluate as ev
from ..utility.plots import make_figures


def stage(ctx):
    """WHY: dense utility with ranking pursuit on the paper's 30/15 split, baselines, CV."""
    table, train, test, out = ctx["table"], ctx["train"], ctx["test"], ctx["out"]
    model = UtilityModel(ranking="dense", pursuit=True, seed=ctx["seed"]).fit(table, train)
    model.save(out / "utility.json")
    ctx["utility"] = model
    rows = {}
    variants = {
        "piecewise, dense, pursuit": model,
        "piecewise, sparse, pursuit": clone(model).set_params(ranking="sparse"),
        "piecewise, dense, all fluents": clone(model).set_params(pursuit=False),
        "linear rankSVM, dense": clone(model).set_params(kind="linear", pursuit=False),
        "linear rankSVM, sparse": clone(model).set_params(kind="linear", ranking="sparse",
                                                          pursuit=False),
    }
    for name, m in variants.items():
        if m is not model:
            m.fit(table, train)
        r = ev.evaluate(m, table, test)
        rows[name] = {"first_last_violations": r["first_last_violations"],
                      "dense_pairwise_accuracy": r["dense_pairwise_accuracy"],
                      "kendall_tau": r["kendall_tau_mean"], "fluents": list(m.selected_)}
    cv = ev.cross_validate(model, table, None, k=5, seed=ctx["seed"])
    figs = make_figures(model, table, out / "figures", seed=ctx["seed"])
    trace = ", ".join(f"{t['fluent']} ({t['violations']})" for t in model.pursuit_trace_)
    lines = [f"WHY  utility learned on videos {train[0]}-{train[-1]}, tested on "
             f"{test[0]}-{test[-1]}  -> {out / 'utility.json'}",
             f"     ranking pursuit (violated training pairs of {model.n_pairs_}): {trace}"]
    for name, r in rows.items():
        lines.append(f"     {name:<30} test: {r['first_last_violations']} first<last violations, "
                     f"{100 * r['dense_pairwise_accuracy']:.1f}% pairs, tau "
                     f"{r['kendall_tau']:.3f}")
    lines.append(f"     5-fold CV over 45 videos: {100 * cv['dense_pairwise_accuracy_mean']:.1f}% "
                 f"pairs (sd {100 * cv['dense_pairwise_accuracy_std']:.1f}), "
                 f"{cv['first_last_violations_total']} first<last violations")
    lines.append(f"     figures -> {out / 'figures'}")
    cv.pop("folds")
    return lines, {"model": str(out / "utility.json"), "variants": rows, "cross_validation": cv,
                   "pursuit_trace": model.pursuit_trace_, "figures": figs}

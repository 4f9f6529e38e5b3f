"""WHY verbs: learn, utility, evaluate, evaluate-preferences, plot."""

import argparse

import numpy as np

from ..datasets import kfold_videos
from ..errors import DataError
from ..table import parse_fluent_vector, parse_state_ref
from ..text import format_table
from ..utility.basis import MAX_KNOTS, PLACEMENTS
from ..utility.params import DEFAULTS, KINDS, MAX_C, RANKINGS, SOLVERS
from .common import (
    OUTPUTS,
    UTILITY_FILE,
    add_cluster_flags,
    add_figure_args,
    add_json_flag,
    add_verb,
    default_outputs_free,
    emit,
    figure_kwargs,
    output_path,
    progress,
    runner,
)
from .data_args import add_data_args, held_out_videos, load_data, split_from_args
from .options import integer, number, output_dir, output_file, seed

MODEL_HELP = f"a utility model (deductive-fold learn; usually {UTILITY_FILE})"
CURVE_FILE = OUTPUTS / "figures" / "agreement_curve.png"
FIGURES_DIR = OUTPUTS / "figures"
FIGURE_STEMS = ("utility_lambdas", "ranking_pursuit", "utility_landscape")


def register(sub):
    d = DEFAULTS     # UtilityModel's (utility/params.py: --help loads no scikit-learn)
    p = add_verb(sub, "learn",
                 "Fit U = sum of one piecewise-linear lambda per fluent to the ranked key "
                 "frames of the training videos (later frames preferred) by the max-margin "
                 "ranking problem with slack of the paper (eq. 2), the fluents chosen by "
                 "ranking pursuit; write the model and evaluate it on the held-out videos.",
                 ["deductive-fold learn -o outputs/utility.json",
                  "deductive-fold learn --kind linear -o outputs/ranksvm.json",
                  "deductive-fold learn --train-videos 1-20 --kfold 5 -o outputs/u20.json"])
    add_data_args(p)
    p.add_argument("--kind", choices=list(KINDS), default=d["kind"],
                   help="piecewise-linear lambdas (paper) or the linear rankSVM baseline "
                        "(default %(default)s)")
    p.add_argument("--ranking", choices=list(RANKINGS), default=d["ranking"],
                   help="dense: all ordered pairs per video; sparse: first < last (default "
                        "%(default)s)")
    p.add_argument("--knots", type=integer(2, MAX_KNOTS), default=d["n_knots"],
                   help=f"knots per lambda, 2 to {MAX_KNOTS} (default %(default)s)")
    p.add_argument("--knot-placement", choices=list(PLACEMENTS), default=d["knots"],
                   help="knots uniform on the normalised range or at quantiles (default "
                        "%(default)s)")
    p.add_argument("-C", type=number(0, MAX_C, lo_open=True), default=d["C"],
                   help=f"slack weight, > 0 and at most {MAX_C:g} (default %(default)g)")
    p.add_argument("--smoothness", type=number(0), default=d["smoothness"],
                   help="weight of the penalty on second differences of each lambda's knot "
                        "values (default %(default)g; 0: none)")
    p.add_argument("--pursuit", action=argparse.BooleanOptionalAction, default=d["pursuit"],
                   help="choose fluents by ranking pursuit (--no-pursuit: use all fluents)")
    p.add_argument("--pursuit-tol", type=number(0, 1, hi_open=True), default=d["pursuit_tol"],
                   help="stop when the next fluent removes fewer than this share of the "
                        "training pairs' violations, in [0, 1) (default %(default)g)")
    p.add_argument("--max-fluents", type=integer(1), default=d["max_fluents"],
                   help="at most this many fluents chosen by pursuit")
    p.add_argument("--use-fluents", nargs="+", metavar="NAME",
                   help="consider only these fluents (names; pursuit chooses among them)")
    p.add_argument("--solver", choices=list(SOLVERS), default=d["solver"],
                   help="liblinear (fast) or cvxpy (CLARABEL, the literal eq. 2; default "
                        "%(default)s)")
    p.add_argument("--seed", type=seed, default=d["seed"],
                   help="seed of the solver and of --kfold")
    p.add_argument("--kfold", type=integer(2), metavar="K",
                   help="also k-fold cross-validation over all videos with these settings")
    p.add_argument("-o", "--out", metavar="FILE", type=output_file,
                   help=f"model file to write (default: {UTILITY_FILE}, which `plan` and "
                        "`domain` read; replaced only when named)")
    add_cluster_flags(p, "folds of --kfold")
    add_json_flag(p)
    p.set_defaults(func=cmd_learn)

    p = add_verb(sub, "utility",
                 "The utility of a state of the data (V:F) or of a fluent vector, with each "
                 "fluent's lambda; of a transition (V:F>V:F), the utility gain and each "
                 "fluent's share of it.",
                 ["deductive-fold utility outputs/utility.json 31:0",
                  "deductive-fold utility outputs/utility.json \"31:0>31:27\""])
    p.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    p.add_argument("state", nargs="?", metavar="V:F",
                   help="a state of the data set, or V:F>V:F for a transition's gain")
    p.add_argument("--fluents", nargs="+", metavar="X",
                   help="a fluent vector: values in the model's fluent order, or NAME=VALUE")
    add_data_args(p, split=False)
    add_json_flag(p)
    p.set_defaults(func=cmd_utility)

    p = add_verb(sub, "evaluate",
                 "Judge a utility model on videos it was not trained on: videos whose final "
                 "state does not beat the first, the share of correctly ordered key-frame "
                 "pairs, Kendall's tau; --kfold refits it by cross-validation.",
                 ["deductive-fold evaluate outputs/utility.json",
                  "deductive-fold evaluate outputs/utility.json --kfold 5"])
    p.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    add_data_args(p, split=False)
    p.add_argument("--test-videos", metavar="LIST",
                   help="videos to evaluate on (default: those the model was not trained on)")
    p.add_argument("--kfold", type=integer(2), metavar="K",
                   help="also k-fold cross-validation over the data's videos with the "
                        "model's hyper-parameters")
    p.add_argument("--seed", type=seed, default=0, help="seed of the k-fold split")
    add_cluster_flags(p, "folds of --kfold")
    add_json_flag(p)
    p.set_defaults(func=cmd_evaluate)

    p = add_verb(sub, "evaluate-preferences",
                 "For each decision of a CSV of human votes between two states or "
                 "transitions, the model's choice and strength (Gibbs probabilities) against "
                 "the human majority; a difference within the model's tie tolerance is a tie, "
                 "counted apart. --curve refits on random subsets of 1..N training videos "
                 "(paper Fig. 3).",
                 ["deductive-fold evaluate-preferences outputs/utility.json "
                  "examples/decisions.csv",
                  "deductive-fold evaluate-preferences outputs/utility.json "
                  "examples/decisions.csv --curve 5 -o outputs/figures/agreement.pdf"])
    p.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    p.add_argument("decisions", metavar="DECISIONS.csv",
                   help="CSV: decision,option_a,option_b,votes_a,votes_b")
    add_data_args(p, split=False)
    p.add_argument("--curve", type=integer(1), metavar="N",
                   help="refit on random subsets of n training videos, n = 1..N, sparse and "
                        "dense; draw the median and range (Fig. 3)")
    p.add_argument("--draws", type=integer(1), default=10, metavar="R",
                   help="random subsets per size for --curve (default %(default)s)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the --curve subsets")
    p.add_argument("-o", "--out", metavar="FILE", type=output_file,
                   help=f"the figure --curve writes, .png, .pdf or .svg (default: {CURVE_FILE}; "
                        "replaced only when named)")
    add_figure_args(p)
    add_cluster_flags(p, "refits of --curve")
    add_json_flag(p)
    p.set_defaults(func=cmd_preferences)

    p = add_verb(sub, "plot",
                 "Draw the paper's figures of a utility model: one lambda per fluent it uses "
                 "(Fig. 2a), the violations after each ranking-pursuit step with its "
                 "runners-up and stop rule (Fig. 2b) and the utility over all states embedded "
                 "in 2-D by MDS (Fig. 1); PNG, PDF or SVG.",
                 ["deductive-fold plot outputs/utility.json --out-dir outputs/figures",
                  "deductive-fold plot outputs/utility.json --out-dir outputs/figures "
                  "--format svg"])
    p.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    add_data_args(p, split=False)
    p.add_argument("--out-dir", metavar="DIR", type=output_dir,
                   help=f"folder of the figures (default: {FIGURES_DIR}; figures there are "
                        "replaced only when it is named)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the MDS embedding")
    add_figure_args(p)
    add_json_flag(p)
    p.set_defaults(func=cmd_plot)


# -- learn ------------------------------------------------------------------------------
def learn_from_args(args, table, train):
    from ..utility import UtilityModel
    return UtilityModel(kind=args.kind, ranking=args.ranking, n_knots=args.knots,
                        knots=args.knot_placement, C=args.C, smoothness=args.smoothness,
                        pursuit=args.pursuit,
                        pursuit_tol=args.pursuit_tol, max_fluents=args.max_fluents,
                        fluents=args.use_fluents, solver=args.solver, seed=args.seed
                        ).fit(table, train)


def pursuit_lines(model):
    if not model.pursuit_trace_:
        return [f"fluents: all {len(model.selected_)} (no pursuit)"]
    n = model.pursuit_trace_[0]["n_pairs"]
    out = [f"ranking pursuit over {n} training pairs (violations after each step):"]
    for t in model.pursuit_trace_:
        out.append(f"  {t['step']}. {t['fluent']:<12} {t['violations']:>4} violated "
                   f"({100 * t['violations'] / n:.1f}%)")
    return out


def eval_lines(result, title):
    return [f"{title}: {result['n_videos']} videos, first<last violations "
            f"{result['first_last_violations']}, dense pairwise accuracy "
            f"{100 * result['dense_pairwise_accuracy']:.1f}% of {result['n_dense_pairs']} pairs, "
            f"Kendall tau {result['kendall_tau_mean']:.3f}"]


def cmd_learn(args):
    from ..utility import evaluate as ev
    out = output_path(args.out, UTILITY_FILE)
    table = load_data(args)
    train, test = split_from_args(args, table)
    if not test:
        raise DataError(f"no videos left to test on: the training videos are all "
                        f"{len(train)} of the table (leave some out)", table.source)
    if args.kfold:     # before anything is fitted or written
        kfold_videos(table.video_ids(), args.kfold, args.seed)
    _cluster_needs(args, "kfold")
    model = learn_from_args(args, table, train)
    res = ev.evaluate(model, table, test) if test else None
    cv_lines, cv = (cross_validation(model, table, args.kfold, args.seed, args)
                    if args.kfold else ([], None))
    path = model.save(out)     # last: an interrupted run (fit or CV) leaves the old model
    lines = [f"learned a {model.kind} utility ({model.ranking} ranking) on {len(train)} videos "
             f"-> {path}"] + pursuit_lines(model)
    if res:
        lines += eval_lines(res, "held-out")
    data = {"model": str(path), "selected_fluents": model.selected_,
            "pursuit_trace": model.pursuit_trace_, "train_videos": train, "test": res}
    if args.kfold:
        data["cross_validation"] = cv
        lines += cv_lines
    emit(args, "\n".join(lines), data)


# -- utility ----------------------------------------------------------------------------
def cmd_utility(args):
    from ..utility import load_utility
    model = load_utility(args.model)
    names = model.fluent_names_
    if (args.state is None) == (args.fluents is None):
        raise DataError("give exactly one of a state V:F (or V:F>V:F) and --fluents")
    if args.fluents is not None:
        x, label, before = parse_fluent_vector(args.fluents, names, "--fluents"), \
            "given fluents", None
    else:
        table = load_data(args).select_fluents(names)
        refs = [parse_state_ref(p) for p in args.state.split(">")]
        if len(refs) > 2:
            raise DataError(f"{args.state!r} is neither V:F nor V:F>V:F")
        before = table.state(refs[0]) if len(refs) == 2 else None
        x, label = table.state(refs[-1]), args.state
    contrib = model.contributions(x)
    rows, data = [], {"state": label, "fluents": dict(zip(names, x.tolist()))}
    if before is None:
        u = float(contrib.sum())
        order = np.argsort(-np.abs(contrib))
        rows = [(names[j], x[j], contrib[j]) for j in order if names[j] in model.selected_]
        text = [f"U({label}) = {u:.4f}", format_table(["fluent", "value", "lambda"], rows,
                                                       "{:.4f}")]
        data.update(utility=u, contributions=dict(zip(names, contrib.tolist())))
    else:
        gain, delta = model.gain(before, x)
        order = np.argsort(-np.abs(delta))
        rows = [(names[j], before[j], x[j], delta[j]) for j in order if names[j] in model.selected_]
        text = [f"utility gain of {label} = {gain:+.4f}  (U {model.utility(before):.4f} -> "
                f"{model.utility(x):.4f})",
                format_table(["fluent", "before", "after", "gain"], rows, "{:.4f}")]
        data.update(gain=gain, utility_before=model.utility(before), utility_after=model.utility(x),
                    contributions=dict(zip(names, delta.tolist())))
    emit(args, "\n".join(text), data)


# -- evaluate ---------------------------------------------------------------------------
def cmd_evaluate(args):
    from ..utility import evaluate as ev
    from ..utility import load_utility
    _cluster_needs(args, "kfold")
    model = load_utility(args.model)
    table = load_data(args)
    test = held_out_videos(args, table, model.train_videos_)
    res = ev.evaluate(model, table, test)
    lines = eval_lines(res, "held-out")
    if res["violating_videos"]:
        lines.append(f"videos whose final state does not beat the first: {res['violating_videos']}")
    data = {"held_out": res}
    if args.kfold:
        cv_lines, data["cross_validation"] = cross_validation(model, table, args.kfold, args.seed,
                                                              args)
        lines += cv_lines
    emit(args, "\n".join(lines), data)


def _cluster_needs(args, option):
    """--workers / --scheduler distribute the units of ``option``; alone they are a slip."""
    if (args.workers is not None or args.scheduler is not None) and not getattr(args, option):
        given = "--workers" if args.workers is not None else "--scheduler"
        raise DataError(f"{given} runs the units of --{option} on a cluster; give --{option} "
                        "too")


def cross_validation(model, table, k, seed, args):
    """k-fold cross-validation over all videos of ``table``, its folds where --workers /
    --scheduler say: (printed lines, results)."""
    from ..utility import evaluate as ev
    with runner(args) as run:
        cv = ev.cross_validate(model, table, None, k, seed, progress=progress(args), runner=run)
    rows = [(f["fold"], f["n_videos"], f["first_last_violations"],
             100 * f["dense_pairwise_accuracy"], f["kendall_tau_mean"],
             ",".join(f["selected_fluents"][:4])) for f in cv["folds"]]
    lines = [f"{k}-fold cross-validation over all {len(table.video_ids())} videos (seed {seed}):",
             format_table(["fold", "videos", "first<last viol.", "pair acc. %", "tau",
                           "fluents"], rows, "{:.3f}"),
             f"mean pairwise accuracy {100 * cv['dense_pairwise_accuracy_mean']:.1f}% "
             f"(sd {100 * cv['dense_pairwise_accuracy_std']:.1f}), first<last violations "
             f"{cv['first_last_violations_total']}"]
    return lines, cv


# -- evaluate-preferences ---------------------------------------------------------------
def cmd_preferences(args):
    from ..utility import load_utility
    from ..utility import preferences as prefs
    _cluster_needs(args, "curve")
    curve_out = output_path(args.out, CURVE_FILE) if args.curve else None
    model = load_utility(args.model)
    table = load_data(args)
    decisions = prefs.read_decisions(args.decisions, table)
    res = prefs.compare(model, table, decisions)
    rows = [(r["decision"], r["option_a"], r["option_b"], r["model_choice"], r["human_majority"],
             {True: "yes", False: "no", None: "tie"}[r["agree"]], r["model_strength"],
             f"{r['tie_tolerance']:.2g}", r["human_strength"]) for r in res["decisions"]]
    lines = [format_table(["decision", "option a", "option b", "model", "humans", "agree",
                           "model str.", "tie tol.", "human str."], rows, "{:+.3g}"),
             f"{res['n_agree']} of {res['n_decisions']} decisions agree with the human majority, "
             f"{res['n_disagree']} disagree, {res['n_model_ties']} are model ties"
             + (f" ({res['n_human_ties']} human ties)" if res["n_human_ties"] else "")]
    if args.curve:
        from ..utility.plots import plot_agreement_curve
        with runner(args) as run:
            curve = prefs.agreement_curve(model, table, decisions, args.curve, args.draws,
                                          args.seed, progress=progress(args), runner=run)
        fig = plot_agreement_curve(curve, curve_out, **figure_kwargs(args))
        crow = [(r["n_videos"], *[f"{r[k]['median']:g} [{r[k]['min']}-{r[k]['max']}]"
                                  for k in curve["rankings"]]) for r in curve["curve"]]
        lines += [f"agreement (of {res['n_decisions']}), median [range] over {args.draws} random "
                  "subsets of n training videos:",
                  format_table(["n"] + curve["rankings"], crow), f"curve -> {fig}"]
        res["curve"] = curve
        res["curve_figure"] = str(fig)
    emit(args, "\n".join(lines), res)


# -- plot -------------------------------------------------------------------------------
def cmd_plot(args):
    from ..utility import load_utility
    from ..utility.plots import make_figures

    out_dir = args.out_dir
    if out_dir is None:
        out_dir = FIGURES_DIR
        default_outputs_free([out_dir / f"{f}.{args.format or 'png'}" for f in FIGURE_STEMS],
                             "--out-dir")
    model = load_utility(args.model)
    figs = make_figures(model, load_data(args), out_dir, args.seed,
                        fmt=args.format or "png", dpi=args.dpi)
    emit(args, "\n".join(f"{k:<10} -> {v}" for k, v in figs.items()), figs)

"""HOW verbs: ``deductive-fold operators learn|show|evaluate|plot``."""

import argparse

from ..datasets import load_segments
from ..operators.model import MAX_EPSILON
from ..operators.params import (
    CLUSTER_ON,
    CRITERION_NAMES,
    DEFAULTS,
    FLUENT_WEIGHTS,
    MAX_OPERATORS,
    MAX_START_WEIGHT,
    METHODS,
)
from ..operators.report import evaluation_lines, law_choice_lines, model_lines
from ..text import format_table
from .common import (
    OPERATORS_FILE,
    OUTPUTS,
    add_figure_args,
    add_json_flag,
    add_verb,
    emit,
    figure_kwargs,
    output_path,
)
from .data_args import (
    add_data_args,
    add_model_args,
    held_out_videos,
    load_data,
    models_from_args,
    split_from_args,
)
from .options import integer, number, output_file, seed


def _epsilon(text):
    if text == "auto":
        return "auto"
    try:
        float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is neither 'auto' nor a number") from None
    return number(0, MAX_EPSILON)(text)


def add_label_args(p):
    p.add_argument("--actions", metavar="ACTIONS.txt",
                   help="labelled segments, only to name and judge the operators (default: the "
                        "bundled actions.txt with the bundled data, none with --data)")
    p.add_argument("--no-labels", action="store_true",
                   help="use no labels at all: operators are named by their fluent changes")


def labels_from_args(args):
    if getattr(args, "no_labels", False):
        return None
    if getattr(args, "actions", None):
        return load_segments(args.actions)
    if getattr(args, "data", None):
        return None
    return load_segments()


REFINED_FILE = OUTPUTS / "operators_refined.json"
MODEL_HELP = f"an operator model (deductive-fold operators learn; usually {OPERATORS_FILE})"
FIGURE_FILE = OUTPUTS / "figures" / "operators.png"


def register(sub):
    p = add_verb(sub, "operators",
                 "Operators are clusters of the demonstrations' fluent changes between key "
                 "frames, each with a relevant-fluent mask W, an example pg_u, a precondition "
                 "region and an effect. Labels never drive the clustering; they only name and "
                 "judge the operators.",
                 ["deductive-fold operators learn -o outputs/operators.json",
                  "deductive-fold operators show outputs/operators.json --from 31:0"])
    verbs = p.add_subparsers(dest="verb", metavar="VERB")
    verbs.required = True

    d = DEFAULTS   # OperatorLearner's (operators/params.py: --help loads no scikit-learn)
    q = add_verb(verbs, "learn",
                 "Cut each training demonstration into transitions between key frames, "
                 "cluster [dF, w * F_start] (standardised, decorrelation-weighted) with k "
                 "chosen by --criterion, and write the operator model; evaluate it on the "
                 "held-out videos.",
                 ["deductive-fold operators learn -o outputs/operators.json",
                  "deductive-fold operators learn -k 6 --no-labels -o outputs/ops6.json"],
                 short="cluster the training transitions into operators")
    add_data_args(q)
    add_label_args(q)
    q.add_argument("-k", "--n-operators", type=integer(1, MAX_OPERATORS), metavar="K",
                   default=d["n_operators"],
                   help=f"fixed number of operators, at most {MAX_OPERATORS} (default: chosen "
                        "by --criterion)")
    q.add_argument("--k-min", type=integer(2, MAX_OPERATORS), default=d["k_min"],
                   help="smallest k the criterion tries (default %(default)s)")
    q.add_argument("--k-max", type=integer(2, MAX_OPERATORS), default=d["k_max"],
                   help="largest k the criterion tries (default %(default)s)")
    q.add_argument("--criterion", choices=list(CRITERION_NAMES), default=d["criterion"],
                   help="how k is chosen (default %(default)s)")
    q.add_argument("--method", choices=list(METHODS), default=d["method"],
                   help="clustering method (default %(default)s)")
    q.add_argument("--cluster-on", choices=list(CLUSTER_ON), default=d["cluster_on"],
                   help="what the clustering sees: the fluents' changes and start values "
                        "(default %(default)s), or what a fold keeps of the garment's box "
                        "(log ratios of width, height and area: extent_ratios)")
    q.add_argument("--start-weight", type=number(0, MAX_START_WEIGHT),
                   default=d["start_weight"],
                   help="weight of F_start next to dF in the features (0: dF only; default "
                        "%(default)g)")
    q.add_argument("--paired", dest="paired_effects", action="store_true",
                   default=d["paired_effects"],
                   help="let a fold's law of width read height too (and of height width, of "
                        "one symmetry the other) where that predicts held-out videos better "
                        "than its own law; not the sleeve folds (default: each fluent's own "
                        "value only)")
    q.add_argument("--fluent-weights", choices=list(FLUENT_WEIGHTS), default=d["fluent_weights"],
                   help="weights of the fluents in the features (default %(default)s)")
    q.add_argument("--agree-tol", type=number(0), default=d["agree_tol"],
                   help="W: start values agree if their std <= this x the fluent's std "
                        "(default %(default)g)")
    q.add_argument("--change-tol", type=number(0), default=d["change_tol"],
                   help="W: a change defines the operator if |mean dF| >= this x std of dF "
                        "(default %(default)g)")
    q.add_argument("--epsilon", type=_epsilon, default=d["epsilon"],
                   help="widening of the precondition boxes, share of each fluent's range, or "
                        "'auto' (calibrated to --coverage; default %(default)s)")
    q.add_argument("--coverage", type=number(0, 1, lo_open=True), default=d["coverage"],
                   help="share of held-out transitions the auto epsilon keeps inside their "
                        "box (default %(default)g)")
    q.add_argument("--seed", type=seed, default=d["seed"], help="k-means seed")
    q.add_argument("-o", "--out", metavar="FILE", type=output_file,
                   help=f"model file to write (default: {OPERATORS_FILE}, which `plan` and "
                        "`domain` read; replaced only when named)")
    add_json_flag(q)
    q.set_defaults(func=cmd_learn)

    q = add_verb(verbs, "show",
                 "List the operators of a model (members, relevant fluents W, mean effect, "
                 "labels); with --from or --fluents, each operator's precondition cost, "
                 "probability and whether it applies at that state.",
                 ["deductive-fold operators show outputs/operators.json",
                  "deductive-fold operators show outputs/operators.json --from 31:0"],
                 short="the operators of a model; with a state, what applies")
    q.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    q.add_argument("--from", dest="start", metavar="V:F", help="a state of the data set")
    q.add_argument("--fluents", nargs="+", metavar="X",
                   help="a fluent vector: values in the model's fluent order, or NAME=VALUE")
    add_data_args(q, split=False)
    add_json_flag(q)
    q.set_defaults(func=cmd_show)

    q = add_verb(verbs, "evaluate",
                 "Judge an operator model: agreement of its clusters with the labelled "
                 "segments (ARI, NMI; raw and mirror-merged labels), the share of held-out "
                 "transitions inside their operator's precondition region, and the error of "
                 "its predicted effects.",
                 ["deductive-fold operators evaluate outputs/operators.json"],
                 short="ARI/NMI against the labels, precondition recall and effect error on "
                       "held-out videos")
    q.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    add_data_args(q, split=False)
    add_label_args(q)
    q.add_argument("--test-videos", metavar="LIST",
                   help="videos to evaluate on (default: those the model was not trained on)")
    add_json_flag(q)
    q.set_defaults(func=cmd_evaluate)

    q = add_verb(verbs, "refine",
                 "An extension of the paper's model, labelled as such: refit each operator's "
                 "effect (dF = intercept + slope * F per fluent, and + c * F of its partner "
                 "axis, or + c_k * F_k of every fluent k, where that predicts better; ridge "
                 "with cross-validation over whole garments) on the folds the robot made "
                 "itself in the cloth world "
                 "-- the done steps of execution files, or of the closed loop run now on 35 "
                 "training garments (seeds 1000 and up: not those the benchmarks judge on). "
                 "Operators, members, precondition regions and limits stay the videos'; an "
                 "operator with too few folds keeps the videos' effect. The default models "
                 "stay the videos-only ones.",
                 ["deductive-fold operators refine --executions outputs/execution*.json "
                  "-o outputs/operators_refined.json",
                  "deductive-fold operators refine --gather --operators bundled "
                  "--utility bundled -o outputs/operators_refined.json"],
                 short="refit the effects on the robot's own folds (an explicit extension)")
    src = q.add_mutually_exclusive_group(required=True)
    src.add_argument("--executions", nargs="+", metavar="EXECUTION.json",
                     help="execution files (deductive-fold execute -o) whose folds to learn "
                          "from; use garments other than those you judge the model on")
    src.add_argument("--gather", action="store_true",
                     help="run the closed loop with the models on the 35 training garments "
                          "now (a few minutes per round) and learn from its folds")
    q.add_argument("--rounds", type=integer(1, 10), default=2,
                   help="with --gather: rounds of the closed loop, the first with the given "
                        "models, each later one with the round before's refined model, "
                        "refitted on the folds of all rounds (default %(default)s)")
    add_model_args(q)
    add_data_args(q)
    add_label_args(q)
    q.add_argument("--min-transitions", type=integer(2, 10_000), default=8,
                   help="fewest folds of an operator to refit its effect (default "
                        "%(default)s)")
    q.add_argument("--min-garments", type=integer(2, 10_000), default=4,
                   help="fewest garments those folds come from (default %(default)s)")
    q.add_argument("--training-scale", type=integer(1, 20), default=1, metavar="K",
                   help="with --gather: K times the 35 training garments (20 K t-shirts, 3 K "
                        "of each other kind, seeds 1000 and up; default %(default)s)")
    q.add_argument("--no-regimes", dest="regimes", action="store_false",
                   help="one law per operator: do not split an operator's effect in two parts "
                        "of the state (by default it splits, e.g. height against a multiple "
                        "of width, a linear law each, where cross-validation over garments "
                        "beats one law and the paired law does not beat it; each part is "
                        "its own PDDL action, <operator>__lo and "
                        "<operator>__hi)")
    q.add_argument("--no-paired", dest="paired", action="store_false",
                   help="each fluent's law reads its own start value only: by default a "
                        "fold's law of width may read height too (and of height width, of "
                        "one symmetry the other) where cross-validation over garments beats "
                        "its own law, as a fold that turns the cloth makes one extent of what "
                        "the other was; the PDDL effect then reads both (never for the "
                        "sleeve folds, nor for an operator whose split in regimes it does "
                        "not beat held out)")
    q.add_argument("--no-all-fluents", dest="all_fluents", action="store_false",
                   help="a fluent's law reads at most its own and its partner's start "
                        "value: by default it may read every fluent's (a PDDL assignment "
                        "affine in all of them) where, with whole garments held out, that "
                        "predicts better than the law it has otherwise (never for the "
                        "sleeve folds; it takes the paired law's place against a split)")
    q.add_argument("-o", "--out", metavar="FILE", type=output_file,
                   help=f"model file to write (default: {REFINED_FILE}; replaced only when "
                        "named)")
    add_json_flag(q)
    q.set_defaults(func=cmd_refine)

    q = add_verb(verbs, "plot",
                 "Draw the paper's Figure 4: for each operator, the start fluents and the "
                 "fluent changes of its member transitions, sized for a 16:9 slide.",
                 ["deductive-fold operators plot outputs/operators.json "
                  "-o outputs/figures/operators.png",
                  "deductive-fold operators plot outputs/operators.json "
                  "-o outputs/figures/operators.svg"],
                 short="Figure 4: F_start and dF of each operator's members (PNG, PDF or SVG)")
    q.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    add_data_args(q, split=False)
    q.add_argument("-o", "--out", metavar="FILE", type=output_file,
                   help=f"figure to write; its suffix (.png, .pdf, .svg) sets the format "
                        f"(default: {FIGURE_FILE}; replaced only when named)")
    add_figure_args(q)
    add_json_flag(q)
    q.set_defaults(func=cmd_plot)


# -- verbs -------------------------------------------------------------------------------
def learner_from_args(args):
    from ..operators import OperatorLearner
    return OperatorLearner(n_operators=args.n_operators, k_min=args.k_min, k_max=args.k_max,
                           criterion=args.criterion, method=args.method,
                           cluster_on=args.cluster_on, start_weight=args.start_weight,
                           fluent_weights=args.fluent_weights,
                           agree_tol=args.agree_tol, change_tol=args.change_tol,
                           epsilon=args.epsilon, coverage=args.coverage, seed=args.seed,
                           paired_effects=args.paired_effects)


def cmd_learn(args):
    from ..operators import evaluate as ev
    out = output_path(args.out, OPERATORS_FILE)
    table = load_data(args)
    train, test = split_from_args(args, table)
    segments = labels_from_args(args)
    model = learner_from_args(args).fit(table, train, segments).model_
    path = model.save(out)
    res = ev.evaluate(model, table, test, segments) if test else None
    lines = [f"learned operators from {model.training['n_transitions']} transitions of "
             f"{len(train)} videos -> {path}"] + model_lines(model)
    if res:
        lines += evaluation_lines(res)
    emit(args, "\n".join(lines), {"model": str(path), "selection": model.selection,
                                  "epsilon": model.epsilon, "operators": model.names,
                                  "notes": model.notes, "train_videos": train, "test": res})


def _state_from_args(args, model):
    from ..domain.task import garment_of_start, start_state

    if args.start is None and args.fluents is None:
        return None, None, None
    table = load_data(args) if args.start is not None else None
    start = start_state(table, model, args.start, args.fluents, ("--from", "--fluents"))
    return start.fluents, start.label, garment_of_start(table, start)


def cmd_show(args):
    from ..operators import load_operators
    model = load_operators(args.model)
    x, label, garment = _state_from_args(args, model)
    lines = model_lines(model)
    data = {"model": args.model, "fluent_names": model.fluent_names, "epsilon": model.epsilon,
            "selection": model.selection, "notes": model.notes,
            "operators": [{"name": op.name, "members": op.n_members,
                           "relevant_fluents": op.relevant_fluents,
                           "example": op.example_ref,
                           "effect_mean": dict(zip(model.fluent_names, op.effect_mean.tolist())),
                           "effect_std": dict(zip(model.fluent_names, op.effect_std.tolist())),
                           "notes": op.notes} for op in model]}
    if x is not None:
        rows, per = [], []
        flat = garment if garment is not None else dict(zip(model.fluent_names, x.tolist()))
        for op in model:
            c, p, ok = (float(op.precondition_cost(x, flat)),
                        float(op.precondition_probability(x, flat)),
                        bool(op.in_region(x, flat=flat)))
            rows.append((op.name, c, p, "yes" if ok else "no"))
            per.append({"operator": op.name, "precondition_cost": c,
                        "precondition_probability": p, "in_region": ok,
                        "next_state": dict(zip(model.fluent_names,
                                               op.apply(x, flat).tolist()))})
        lines += [f"at {label}:", format_table(["operator", "precondition cost",
                                                "P(X = pg | u)", "applicable"], rows)]
        data["state"] = {"label": label, "fluents": dict(zip(model.fluent_names, x.tolist())),
                         "operators": per}
    emit(args, "\n".join(lines), data)


def cmd_evaluate(args):
    from ..operators import evaluate as ev
    from ..operators import load_operators
    model = load_operators(args.model)
    table = load_data(args)
    test = held_out_videos(args, table, model.training["videos"])
    res = ev.evaluate(model, table, test, labels_from_args(args))
    emit(args, "\n".join(evaluation_lines(res)), res)


def cmd_plot(args):
    from ..operators import load_operators
    from ..operators.plots import plot_operators

    out = output_path(args.out, FIGURE_FILE)
    model = load_operators(args.model)
    fig = plot_operators(model, load_data(args), out, **figure_kwargs(args))
    emit(args, f"Figure 4 (operators' F_start and dF) -> {fig}", {"figure": str(fig)})


def cmd_refine(args):
    from ..execute.experience import from_executions, refine_by_experience, training_garments
    from ..execute.record import load_execution
    from ..operators.refine import refine_effects

    out = output_path(args.out, REFINED_FILE)
    table = load_data(args)
    utility, ops, _ = models_from_args(args, table, labels_from_args(args),
                                       utility=bool(args.gather or args.regimes))
    if args.gather:
        refined, _, _ = refine_by_experience(
            utility, ops, args.rounds,
            demonstrations=(table, getattr(utility, "train_videos_", None) or []),
            progress=not getattr(args, "no_progress", False),
            min_members=args.min_transitions, min_garments=args.min_garments,
            regimes=args.regimes, garments=training_garments(args.training_scale),
            partners=args.paired, dense=args.all_fluents)
        source = refined.training["effects"]["source"]
    else:
        docs = [load_execution(p).to_dict() for p in args.executions]
        source = f"{len(docs)} execution file(s)"
        refined = refine_effects(ops, from_executions(docs, ops), args.min_transitions,
                                 args.min_garments, source, regimes=args.regimes,
                                 utility=utility.evaluator(list(ops.fluent_names))
                                 if args.regimes else None, partners=args.paired,
                                 dense=args.all_fluents)
    path = refined.save(out)
    eff = refined.training["effects"]
    lines = [f"refined the effects of {', '.join(eff['refined']) or 'no operator'} on "
             f"{eff['transitions']} folds of {eff['garments']} garments ({source}) -> {path}"]
    if eff["kept_from_videos"]:
        lines.append("kept the videos' effect: " + ", ".join(eff["kept_from_videos"]))
    lines += [f"  {op.name}: {op.describe_effect()}" for op in refined
              if op.name in eff["refined"]]
    if eff.get("paired") is not None:
        lines.append("laws that read the partner axis too: "
                     + (", ".join(eff["paired"]) or "none (no fluent's held-out error fell)"))
    if eff.get("all_fluents") is not None:
        lines.append("laws that read every fluent: "
                     + (", ".join(eff["all_fluents"]) or "none (no fluent's held-out error "
                                                         "fell)"))
    choices = law_choice_lines(refined)
    if choices:
        lines += ["a split in regimes, or a law that reads other fluents:"] + choices
    emit(args, "\n".join(lines), {"model": str(path), **eff})


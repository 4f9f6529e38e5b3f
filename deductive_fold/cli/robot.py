"""WHAT verbs of the two-arm robot: ``ground`` a plan, narrate the motion (``what``), and
draw predicted against actual gain (``gains``, the paper's Figure 5).

    deductive-fold ground outputs/plan.json --garment t-shirt -o outputs/grounded.json
    deductive-fold what outputs/execution_robot.json --step 2
    deductive-fold gains outputs/execution_robot.json outputs/towel.json -o outputs/figure5.png
"""

from ..errors import DataError
from .common import (
    OUTPUTS,
    add_figure_args,
    add_json_flag,
    add_verb,
    emit,
    figure_kwargs,
    output_path,
)
from .narrate import _step
from .options import output_file, seed

GROUNDED_FILE = OUTPUTS / "grounded.json"
FIGURE5_FILE = OUTPUTS / "figures" / "figure5.png"


def register(sub):
    p = add_verb(
        sub, "ground",
        "Ground every step of a plan on the simulated two-arm robot: each step's operator "
        "is mapped to a fold primitive on the garment as the plan's earlier folds leave it, "
        "its grasps given to the arms, the carriages placed, IK solved for every pose "
        "(pinocchio) and every leg planned (OMPL RRTConnect, pybullet collision checks) and "
        "time-parameterised. Writes grounded.json (poses, trajectories, IK and OMPL "
        "statistics). A fold the cloth world cannot make at that point is skipped and "
        "listed; a step the robot cannot ground is one line saying why (unreachable grasp, "
        "IK failure, no collision-free path: exit 3; time-out: exit 4), and nothing is "
        "written. --execute also executes each step in pybullet.",
        ["deductive-fold ground outputs/plan.json -o outputs/grounded.json",
         "deductive-fold ground outputs/plan.json --garment towel --execute "
         "--pictures-dir outputs/robot -o outputs/grounded_towel.json"])
    p.add_argument("plan", metavar="PLAN", help="a plan.json (deductive-fold plan)")
    p.add_argument("--garment", metavar="KIND|OUTLINE.json", default="t-shirt",
                   help="the garment to ground it on (default %(default)s)")
    p.add_argument("--seed", type=seed, default=0,
                   help="seed of the garment's sizes, IK restarts and OMPL (default 0)")
    p.add_argument("--execute", action="store_true",
                   help="also execute each step in pybullet (the cloth then folds where the "
                        "grippers went)")
    p.add_argument("--pictures-dir", metavar="DIR",
                   help="with --execute: a PNG of the robot at each grasp and place")
    p.add_argument("-o", "--out", metavar="FILE", type=output_file,
                   help=f"grounded plan to write (default: {GROUNDED_FILE}; replaced only "
                        "when named)")
    add_json_flag(p)
    p.set_defaults(func=cmd_ground)

    p = add_verb(
        sub, "what",
        "Narrate the motion of a plan's steps on the robot: which arm pinches the cloth "
        "where, how far it carries it and how high, where its carriage stands; for an "
        "execution made with execute --robot also how near the plan each hand pinched and "
        "let go, what went wrong, what the camera then saw change and whether the step was "
        "flagged as a fault. Reads an execution.json, a grounded.json, or a plan.json (which "
        "it grounds on --garment first).",
        ["deductive-fold what outputs/execution_robot.json",
         "deductive-fold what outputs/grounded.json --step 2",
         "deductive-fold what outputs/plan.json --garment t-shirt"])
    p.add_argument("source", metavar="PLAN|EXECUTION|GROUNDED",
                   help="a plan.json, an execution.json (execute --robot) or a grounded.json")
    p.add_argument("--step", metavar="I", help="only step I (1-based)")
    p.add_argument("--garment", metavar="KIND|OUTLINE.json", default="t-shirt",
                   help="for a plan: the garment to ground it on (default %(default)s)")
    p.add_argument("--seed", type=seed, default=0, help="for a plan: as ground's (default 0)")
    add_json_flag(p)
    p.set_defaults(func=cmd_what)

    p = add_verb(
        sub, "gains",
        "Predicted against actual utility gain of every step made in one or more "
        "executions (the paper's Figure 5): one marker per garment kind, the line y = x, "
        "steps flagged as faults outlined in red; prints Pearson r and the mean absolute "
        "error per kind and over all.",
        ["deductive-fold gains outputs/execution.json -o outputs/figures/figure5.png",
         "deductive-fold gains outputs/exec_*.json --against expected -o fig5_expected.png"])
    p.add_argument("executions", metavar="EXECUTION", nargs="+",
                   help="execution.json files (deductive-fold execute)")
    from ..execute.figures import AGAINST

    p.add_argument("--against", choices=list(AGAINST), default="plan",
                   help="the predicted gain: the step's, as recorded before its fold (default; "
                        "closed loop it is made from the state seen just before), the plan's "
                        "own (plan-own, made at its last plan), one step from the observed "
                        "state, or what the executed fold should have made (robot runs)")
    p.add_argument("-o", "--out", metavar="FILE", type=output_file,
                   help=f"figure to write (default: {FIGURE5_FILE}; replaced only when named)")
    add_figure_args(p)
    add_json_flag(p)
    p.set_defaults(func=cmd_gains)


def _ground(plan_path, garment, seed_, execute=False, pictures=None):
    from ..execute import lay_out
    from ..execute.robot import ground_plan
    from ..planner.plan import load_plan

    plan = load_plan(plan_path)
    cloth, _ = lay_out(garment, seed_)
    records, skipped, layout = ground_plan(plan, cloth, seed=seed_, execute=execute,
                                           pictures=pictures)
    settings = {"plan": str(plan_path), "garment": garment, "seed": seed_,
                "executed": bool(execute)}
    return records, skipped, layout, settings


def cmd_ground(args):
    from ..robot.artifact import read_grounded_plan, write_grounded_plan

    out = output_path(args.out, GROUNDED_FILE)
    if args.pictures_dir and not args.execute:
        raise DataError("--pictures-dir needs --execute (the pictures are taken as the robot "
                        "moves)")
    records, skipped, layout, settings = _ground(args.plan, args.garment, args.seed,
                                                 args.execute, args.pictures_dir)
    path = write_grounded_plan(out, records, layout, settings, source=str(args.plan),
                               skipped=skipped)
    doc = read_grounded_plan(path)
    lines = []
    for r in records:
        st = r["statistics"]
        arms = " + ".join("/".join(m["arms"]) for m in r["moves"])
        lines.append(f"step {r['index']}: {r['operator']} -> {r['primitive']['label']}: "
                     f"{len(r['moves'])} move(s) ({arms}), {st['ik_solves']} IK solves "
                     f"(median {st['ik_median_ms']:.2f} ms), {st['ompl_legs']} OMPL legs, "
                     f"{st['motion_seconds']:.1f} s of motion"
                     + (", executed" if r["execution"] is not None else ""))
    for sk in skipped:
        lines.append(f"step {sk['index']}: {sk['operator']} skipped: {sk['reason']}")
    lines.append(f"-> {path}")
    emit(args, "\n".join(lines), {"grounded": str(path), "statistics": doc["statistics"],
                                  "steps": [{"index": r["index"], "operator": r["operator"],
                                             "primitive": r["primitive"]["label"],
                                             "statistics": r["statistics"]} for r in records],
                                  "skipped": skipped})


def _schema(path):
    from ..artifacts import MAX_JSON_BYTES, parse_json, read_text
    from ..errors import SchemaError

    doc = parse_json(read_text(path, "file", SchemaError, max_bytes=MAX_JSON_BYTES), path)
    if not isinstance(doc, dict) or not isinstance(doc.get("schema"), str):
        raise SchemaError("not an artifact of deductive-fold (no 'schema' field)", path)
    return doc["schema"]


def cmd_what(args):
    from ..narrator import what

    step = _step(args.step)
    schema = _schema(args.source)
    if schema == "deductive-fold/plan":
        from ..robot.artifact import check_grounded_plan, grounded_payload

        records, skipped, layout, settings = _ground(args.source, args.garment, args.seed)
        doc = check_grounded_plan(grounded_payload(records, layout, settings,
                                                   str(args.source), skipped),
                                  str(args.source))
        n = what(doc, step)
    elif schema == "deductive-fold/execution":
        from ..execute import load_execution

        n = what(load_execution(args.source), step)
    elif schema == "deductive-fold/grounded-plan":
        from ..robot import read_grounded_plan

        n = what(read_grounded_plan(args.source), step)
    else:
        raise DataError(f"{args.source}: a {schema} file; what reads a plan, an execution "
                        "or a grounded plan")
    emit(args, n.text, n.to_dict())


def cmd_gains(args):
    from ..execute import load_execution
    from ..execute.figures import agreement, gain_figure, kind_label, step_gains
    from ..text import format_table

    out = output_path(args.out, FIGURE5_FILE)
    exs = [load_execution(p) for p in args.executions]
    gains = step_gains(exs, args.against, names=[str(p) for p in args.executions])
    path = gain_figure(gains, out, args.against, **figure_kwargs(args))
    kinds = list(dict.fromkeys(g.kind for g in gains))
    stats = {k: agreement([g for g in gains if g.kind == k]) for k in kinds}
    stats["all"] = agreement(gains)

    def r(v):
        return "-" if v is None else f"{v:.3f}"
    rows = [[k if k == "all" else kind_label(k), s["n"], r(s["pearson_r"]), r(s["mae"])]
            for k, s in stats.items()]
    text = format_table(["garment", "steps", "Pearson r", "MAE"], rows) + f"\n-> {path}"
    emit(args, text, {"figure": str(path), "against": args.against, "agreement": stats,
                      "steps": [g.to_dict() for g in gains]})

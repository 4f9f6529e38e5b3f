"""``deductive-fold execute``: carry a plan out in the cloth world (or with the two-arm
robot, ``--robot``), closed loop.

    deductive-fold execute --garment t-shirt --seed 3 -o outputs/execution.json
    deductive-fold execute --garment towel --seed 1 --jitter --open-loop -o open.json
    deductive-fold execute --plan plan.json --garment t-shirt --seed 0 -o execution.json
    deductive-fold execute --garment t-shirt --robot --faults 0.3 -o execution_robot.json
"""

from ..errors import EXIT_NO_PLAN, DataError, ModelError
from ..operators.groups import GROUPS
from ..planner.plan import PlannerSettings
from ..planner.search import MAX_SEARCH_DEPTH
from ..planner.space import APPLICABILITY
from ..text import format_table
from .common import OUTPUTS, add_json_flag, add_verb, emit, output_path
from .data_args import add_data_args, add_model_args, load_data, models_from_args
from .operators import add_label_args, labels_from_args
from .options import integer, number, output_file, seed
from .plan import ANY_ORDER_HELP, MIN_EXTENT_HELP

EXECUTION_FILE = OUTPUTS / "execution.json"


def register(sub):
    from ..execute.settings import PREDICT, REPLAN, ExecuteSettings

    d, e = PlannerSettings(), ExecuteSettings()
    p = add_verb(
        sub, "execute",
        "Carry out a plan in the cloth world: each step's operator is mapped to "
                    "a fold primitive on the cloth as it lies, made, rendered by the virtual "
                    "Kinect and measured by the perception pipeline; its actual utility gain "
                    "is set against the predicted one. When an observation leaves the "
                    "predicted region, or the world rejects a fold, the loop plans again "
                    "from what it saw (--open-loop: never). With --garment alone it plans "
                    "from the garment's flat state as the camera sees it. With --robot "
                    "the two-arm robot makes each fold (grounded, executed in pybullet) and a "
                    "step whose gain is off what its fold should have made is flagged as a "
                    "fault and planned again from. Writes "
                    "execution.json. Exit codes: 0 done, 2 bad input, "
                    f"{EXIT_NO_PLAN} no plan exists from the observed state (execution.json "
                    "is still written).",
        ["deductive-fold execute --garment t-shirt --seed 3 -o outputs/execution.json",
         "deductive-fold execute --plan outputs/plan.json --garment t-shirt "
         "-o outputs/execution_31.json",
         "deductive-fold execute --garment towel --seed 1 --jitter --open-loop "
         "-o outputs/open.json",
         "deductive-fold execute --garment t-shirt --robot --grounded outputs/grounded.json "
         "-o outputs/execution_robot.json",
         "deductive-fold execute --garment towel --robot --faults 0.5 --fault-seed 2 "
         "-o outputs/execution_faults.json"])
    p.add_argument("--plan", metavar="PLAN.json",
                   help="a plan to carry out (deductive-fold plan); its own models are used")
    p.add_argument("--garment", metavar="KIND|OUTLINE.json",
                   help="the garment to fold: a kind (deductive-fold garments) or a JSON "
                        "outline; without --plan the loop plans for it (default with --plan: "
                        "t-shirt)")
    p.add_argument("--seed", type=seed, default=0,
                   help="seed of the garment's sizes, its placement, the folds' imprecision "
                        "and the camera's noise (default 0)")
    p.add_argument("--jitter", action="store_true",
                   help="lay the garment off-centre and turned, and fold with a person's "
                        "imprecision")
    p.add_argument("--open-loop", action="store_true",
                   help="carry the first plan out as it is: never plan again")
    p.add_argument("--replan", choices=list(REPLAN), default=e.replan,
                   help="closed loop: plan again when an observation leaves the predicted "
                        "region (region), or from every observation, as model-predictive "
                        "control does (every) (default %(default)s)")
    p.add_argument("--predict", choices=list(PREDICT), default=e.predict,
                   help="closed loop: predict each step from the state the camera saw just "
                        "before it (observed), or take the prediction of the plan made at "
                        "the last re-plan (plan) (default %(default)s)")
    p.add_argument("--tolerance", type=number(0, lo_open=True), default=e.tolerance,
                   help="half-width of the predicted region, in spreads of the operator's "
                        "effects (default %(default)g)")
    p.add_argument("--max-steps", type=integer(1, MAX_SEARCH_DEPTH), default=None,
                   help="folds made at most (default: --max-depth)")
    add_model_args(p)
    add_data_args(p)
    add_label_args(p)
    p.add_argument("--max-depth", type=integer(1, MAX_SEARCH_DEPTH), default=None,
                   help=f"longest plan searched, in steps (default: the plan's, else "
                        f"{d.max_depth})")
    p.add_argument("--applicability", choices=list(APPLICABILITY), default=d.applicability,
                   help="operator applicability of the plans made here (default %(default)s)")
    p.add_argument("--min-extent", type=number(0), default=None, metavar="METRES",
                   help=MIN_EXTENT_HELP + "; of every plan made here (default: the plan's, "
                        "else none)")
    p.add_argument("--any-order", action="store_true",
                   help=ANY_ORDER_HELP + "; of the plans made here without --plan (a "
                        "--plan's own setting holds)")
    p.add_argument("--max-cost", type=number(0), default=d.max_cost,
                   help="precondition-cost threshold of --applicability cost (default "
                        "%(default)g)")
    p.add_argument("--allow", nargs="+", metavar="OP",
                   help=f"plan only with these operators: names, patterns or groups "
                        f"({', '.join(GROUPS)})")
    p.add_argument("--forbid", nargs="+", metavar="OP",
                   help="plan without these operators (names, patterns or groups)")
    p.add_argument("--no-validate", action="store_true",
                   help="skip unified-planning's check of each plan made (faster)")
    p.add_argument("-o", "--out", metavar="FILE", type=output_file,
                   help=f"execution file to write (default: {EXECUTION_FILE}; replaced only "
                        "when named)")
    add_robot_args(p)
    add_json_flag(p)
    p.set_defaults(func=cmd_execute)


def add_robot_args(p):
    """execute's --robot and its fault-injection options."""
    from ..robot.faults import FAULT_KINDS, SHORTFALL_THRESHOLD

    g = p.add_argument_group("the robot")
    g.add_argument("--robot", action="store_true",
                   help="make each fold with the simulated two-arm robot: grounded (arms, "
                        "rails, IK, OMPL legs) and executed in pybullet, the cloth folding "
                        "where the grippers went; a step whose actual gain is off what its "
                        "fold should have made (either way) is flagged as a fault and, closed "
                        "loop, planned again from")
    g.add_argument("--faults", metavar="RATE", type=number(0, 1), default=0.0,
                   help="with --robot: inject a fault into this share of the steps (default 0)")
    g.add_argument("--fault-kinds", nargs="+", metavar="KIND", type=_fault_kind,
                   help="with --faults: the kinds drawn from (default all: "
                        f"{', '.join(k.replace(' ', '-') for k in FAULT_KINDS)})")
    g.add_argument("--fault-seed", type=seed, default=0,
                   help="seed of the injected faults (default 0)")
    g.add_argument("--fault-threshold", type=number(0), default=None,
                   help="with --robot: how far the utility may be off the expected one, "
                        "fluent by fluent, before the step is flagged "
                        f"(default {SHORTFALL_THRESHOLD:g}, calibrated on fault-free runs)")
    g.add_argument("--grounded", metavar="FILE", type=output_file,
                   help="with --robot: also write every step as grounded and executed "
                        "(grounded.json: poses, trajectories, traces)")
    g.add_argument("--pictures-dir", metavar="DIR",
                   help="with --robot: a PNG of the robot at each grasp and place")


def _fault_kind(text):
    import argparse

    from ..robot.faults import FAULT_KINDS

    kind = str(text).strip().lower().replace("-", " ").replace("_", " ")
    if kind not in FAULT_KINDS:
        raise argparse.ArgumentTypeError(
            f"unknown fault {text!r} (known: "
            f"{', '.join(k.replace(' ', '-') for k in FAULT_KINDS)})")
    return kind


def check_robot_args(args):
    """The --robot options make sense together (before anything is loaded)."""
    used = [f for f, v in (("--faults", args.faults), ("--fault-kinds", args.fault_kinds),
                           ("--fault-threshold", args.fault_threshold is not None),
                           ("--grounded", args.grounded),
                           ("--pictures-dir", args.pictures_dir)) if v]
    if not args.robot and used:
        raise DataError(f"{', '.join(used)} need --robot")
    if args.fault_kinds and not args.faults:
        raise DataError("--fault-kinds needs --faults RATE")


def robot_actuator(args):
    """The RobotActuator of execute's --robot options (None without --robot)."""
    if not args.robot:
        return None
    from ..execute.robot import RobotActuator
    from ..robot.faults import FAULT_KINDS, SHORTFALL_THRESHOLD, FaultInjector

    faults = None
    if args.faults > 0:
        faults = FaultInjector(rate=args.faults, kinds=tuple(args.fault_kinds or FAULT_KINDS),
                               seed=args.fault_seed)
    threshold = SHORTFALL_THRESHOLD if args.fault_threshold is None else args.fault_threshold
    return RobotActuator(faults=faults, seed=args.seed, pictures=args.pictures_dir,
                         shortfall_threshold=threshold)


def _models(args, table):
    from ..planner.plan import load_plan

    if args.plan:
        if args.utility or args.operators:
            raise DataError("--plan carries its own models; give --utility/--operators only "
                            "without --plan")
        plan = load_plan(args.plan)
        return plan, plan.utility_model(), plan.operator_model(), {"plan": args.plan}
    if not args.garment:
        raise DataError("give --plan PLAN.json or --garment KIND|OUTLINE.json (or both)")
    utility, operators, sources = models_from_args(args, table, labels_from_args(args),
                                                   args.seed)
    return None, utility, operators, sources


def execution_lines(ex, out=None):
    g, t = ex.garment, ex.totals
    jitter = ", jitter" if g.get("jitter") else ""
    lines = [f"{g.get('kind')} (seed {g.get('seed')}{jitter}), {ex.mode} loop: {t['done']} "
             f"fold(s) made, {t['rejected']} rejected, {t['replans']} re-plan(s); utility "
             f"{t['utility_initial']:.3f} -> {t['utility_final']:.3f} (predicted gain "
             f"{t['predicted_gain']:+.3f}, actual {t['actual_gain']:+.3f})"]
    rows = []
    for s in ex.steps:
        if s["status"] == "done":
            r = s["region"]
            rows.append((s["index"], s["operator"], s["primitive"]["primitive"],
                         f"{s['predicted']['gain']:+.3f}", f"{s['one_step']['gain']:+.3f}",
                         f"{s['observed']['gain']:+.3f}", "yes" if r["inside"] else "no",
                         s["cloth"]["max_layers"]))
        else:
            rows.append((s["index"], s["operator"], "REJECTED", f"{s['predicted']['gain']:+.3f}",
                         "", "", "", ""))
    if rows:
        lines.append(format_table(["step", "operator", "primitive", "predicted gain",
                                   "one-step gain", "actual gain", "in region", "layers"],
                                  rows))
    for f in ex.faults:
        lines.append(f"step {f['step']}: {f['operator']} rejected: {f['fault']}")
    for s in ex.done:
        det, fault = s.get("detection"), (s.get("actuator") or {}).get("fault_injected")
        if fault:
            lines.append(f"step {s['index']}: fault injected: {fault['kind']}"
                         + ("" if det is None else " (flagged)" if det["flagged"]
                            else " (not flagged)"))
        if det and det["flagged"] and not fault:
            lines.append(f"step {s['index']}: flagged as a fault without one injected")
        if det and det["flagged"]:
            off = det["shortfall"]
            lines.append(f"step {s['index']}: its gain was {abs(off):.3f} "
                         f"{'below' if off > 0 else 'above'} what its fold should have made, "
                         f"fluent by fluent {det.get('deviation', abs(off)):.3f} off "
                         f"(threshold {det['threshold']:.3f})")
    for p in ex.plans[1:]:
        lines.append(f"re-planned after step {p['at_step']} ({p['reason']}): "
                     f"{' '.join(p['operators']) or '(no steps)'}")
    lines.append(f"ended: {ex.end['reason']} ({ex.end['detail']})")
    if out:
        lines.append(f"-> {out}")
    return lines


def cmd_execute(args):
    import sys
    from dataclasses import replace

    from ..execute import (
        CameraObserver,
        ClothWorldActuator,
        ExecuteSettings,
        execute,
        lay_out,
    )

    check_robot_args(args)
    out = output_path(args.out, EXECUTION_FILE)
    table = load_data(args)
    plan, utility, operators, sources = _models(args, table)
    settings = ExecuteSettings(closed_loop=not args.open_loop, tolerance=args.tolerance,
                               replan=args.replan, predict=args.predict,
                               max_steps=args.max_steps, validate=not args.no_validate)
    try:
        settings.check()
    except ModelError as exc:
        raise DataError(f"--tolerance: {exc}") from None
    if plan is not None:
        planner = plan.planner_settings()
    else:
        planner = PlannerSettings(applicability=args.applicability, max_cost=args.max_cost,
                                  allow=args.allow, forbid=args.forbid,
                                  sleeves_first=not args.any_order)
    if args.max_depth is not None:
        planner = replace(planner, max_depth=args.max_depth)
    if args.min_extent is not None:
        planner = replace(planner, min_extent=args.min_extent)
    robot = robot_actuator(args)
    cloth, garment = lay_out(args.garment or "t-shirt", args.seed, args.jitter)
    videos = [v for v in utility.train_videos_ if v in set(table.video_ids())]
    actuator = robot or ClothWorldActuator(jitter=args.jitter, seed=args.seed)
    try:
        ex = execute(utility, operators, cloth, plan=plan, planner=planner, settings=settings,
                     actuator=actuator, observer=CameraObserver(seed=args.seed),
                     demonstrations=(table, videos) if videos else None, garment=garment,
                     sources=sources)
        path = ex.save(out)
        grounded = robot.write_grounded(args.grounded, source=str(path)) \
            if robot is not None and args.grounded else None
    finally:
        if robot is not None:
            robot.close()
    data = {"execution": str(path), "mode": ex.mode, "totals": ex.totals, "end": ex.end,
            "plans": [p["operators"] for p in ex.plans],
            "steps": [{"operator": s["operator"], "status": s["status"],
                       "primitive": (s["primitive"] or {}).get("primitive"),
                       "predicted_gain": s["predicted"]["gain"],
                       "actual_gain": (s["observed"].get("gain"))} for s in ex.steps]}
    if robot is not None:
        data["flagged"] = [s["index"] for s in ex.done if s["detection"]["flagged"]]
        data["grounded"] = None if grounded is None else str(grounded)
    lines = execution_lines(ex, path)
    if grounded is not None:
        lines.append(f"-> {grounded}")
    emit(args, "\n".join(lines), data)
    if ex.end["reason"] == "no plan":
        print(f"deductive-fold execute: no plan: {ex.end['detail']}", file=sys.stderr)
        return EXIT_NO_PLAN
    return 0

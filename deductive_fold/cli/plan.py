"""``deductive-fold plan``: the plan of highest utility from a state, as plan.json, with
the domain, problem and plan text it validates in (``<plan>_pddl/``).

    deductive-fold plan --from 31:0 -o outputs/plan.json
    deductive-fold plan --from 36:0 --forbid sleeve -o outputs/no_sleeves.json
    deductive-fold plan --from 36:0 --allow half --exhaustive --max-depth 6 -o outputs/half.json
"""

from pathlib import Path

from ..domain.problem import GOAL_TOLERANCE
from ..errors import CheckFailed, TimeLimitError
from ..operators.groups import GROUPS
from ..operators.model import MAX_EPSILON
from ..planner.goals import standing
from ..planner.plan import PlannerSettings
from ..planner.search import MAX_SEARCH_DEPTH
from ..planner.space import APPLICABILITY
from ..text import format_table
from .common import OUTPUTS, add_json_flag, add_verb, emit, note, output_path
from .data_args import add_data_args, add_model_args, load_data, models_from_args, split_from_args
from .domain import goal_from_args, start_from_args
from .operators import add_label_args, labels_from_args
from .options import integer, number, output_file, seed

PLAN_FILE = OUTPUTS / "plan.json"
MIN_EXTENT_HELP = ("no state of a plan narrower or shorter than this, in metres (a floor "
                   "on width and height, above the data's: the narrowest training key "
                   "frame, 0.146 m wide, 0.121 m high; plan.json's settings.support_floor "
                   "says whose floor holds, goal.min_extent_limited what it cost)")

ANY_ORDER_HELP = ("let other folds start while a sleeve is out (by default a plan folds "
                  "every sleeve first, as the training demonstrations do, unless no plan "
                  "that does so folds every sleeve; plan.json's goal.order_relaxed says when)")


def register(sub):
    d = PlannerSettings()      # the planner owns its defaults
    p = add_verb(
        sub, "plan",
        "Search for the operator sequence that maximises the learned utility from an "
        "initial state (beam search with dynamic programming over the operators' fluent "
        "space; --exhaustive enumerates every sequence). The goal is the top-ranked of the "
        "reachable states and the demonstrations' final states; with --goal, the best state "
        "inside that box. The plan is checked with unified-planning's plan validator and "
        "written as plan.json, and beside it, in PLAN_pddl/, the domain.pddl, problem.pddl "
        "and plan.pddl it validates in. The models are read from --utility/--operators "
        "(default: the files `learn` and `operators learn` write).",
        ["deductive-fold plan --from 31:0 -o outputs/plan.json",
         "deductive-fold plan --from 36:0 --forbid sleeve -o outputs/no_sleeves.json",
         "deductive-fold plan --from 31:0 --allow half --applicability cost --max-cost 5 "
         "-o outputs/halves.json",
         "deductive-fold plan --garment pants --seed 2 -o outputs/pants.json"])
    p.add_argument("--from", dest="start", metavar="SOURCE",
                   help="initial state: V:F of the data, TABLE.dat:V:F of another table, a "
                        "recording directory (its first frame) or a point cloud (.pcd, .ply), "
                        "measured by the perception pipeline (default: the first held-out "
                        "video's initial state)")
    p.add_argument("--fluents", nargs="+", metavar="X",
                   help="initial state as a fluent vector: values in order, or NAME=VALUE "
                        "for (at least) the fluents the models read; a missing one is named")
    p.add_argument("--garment", metavar="KIND|OUTLINE.json",
                   help="the garment the task folds: a cloth-world kind (deductive-fold "
                        "garments) or a garment outline JSON; its sleeves and flat extents "
                        "are facts the plan keeps (no sleeve folds for pants). Without "
                        "--from/--fluents the plan starts from it lying flat, as the virtual "
                        "camera sees it, with the extents seen there (default: a V:F "
                        "start's video's first key frame is the flat garment, with two "
                        "sleeves)")
    p.add_argument("--goal", nargs="+", metavar="GOAL",
                   help="an explicit goal: a state V:F (a box around it), or NAME=LO:HI "
                        "bounds and NAME=VALUE targets; default: the highest utility")
    p.add_argument("--goal-fluents", nargs="+", metavar="NAME", default=["agreeing"],
                   help="fluents a V:F goal constrains (agreeing, all, or names)")
    p.add_argument("--tolerance", type=number(0), default=GOAL_TOLERANCE,
                   help="half-width of a V:F goal box in std of the demonstrations' final "
                        "states (default %(default)g)")
    p.add_argument("--allow", nargs="+", metavar="OP",
                   help="use only these operators: names, patterns (fold_half_*) or groups "
                        f"({', '.join(GROUPS)})")
    p.add_argument("--forbid", nargs="+", metavar="OP",
                   help="never use these operators (names, patterns or groups), e.g. "
                        "--forbid sleeve for 'no sleeve folds'")
    add_model_args(p)
    add_data_args(p)
    add_label_args(p)
    p.add_argument("--beam-width", type=integer(1), default=d.beam_width,
                   help="beam width (default %(default)s)")
    p.add_argument("--max-depth", type=integer(1, MAX_SEARCH_DEPTH), default=d.max_depth,
                   help=f"longest plan searched, in steps, at most {MAX_SEARCH_DEPTH} "
                        "(default %(default)s)")
    p.add_argument("--exhaustive", action="store_true",
                   help="enumerate every applicable sequence instead of the beam (small "
                        "depths only)")
    p.add_argument("--step-cost", type=number(0), default=d.step_cost,
                   help="utility charged per step (default %(default)g)")
    p.add_argument("--applicability", choices=list(APPLICABILITY), default=d.applicability,
                   help="region: an operator applies inside its precondition region; cost: "
                        "where its precondition cost is at most --max-cost (default "
                        "%(default)s)")
    p.add_argument("--max-cost", type=number(0), default=d.max_cost,
                   help="precondition-cost threshold of --applicability cost (default "
                        "%(default)g)")
    p.add_argument("--epsilon", type=number(0, MAX_EPSILON), default=d.epsilon,
                   help="widening of the precondition regions (default: the operator "
                        "model's calibrated epsilon)")
    p.add_argument("--bounds", choices=["physical", "none"], default=d.bounds,
                   help="state bounds: physical (sizes stay >= 0) or none (default "
                        "%(default)s)")
    p.add_argument("--min-extent", type=number(0), default=d.min_extent, metavar="METRES",
                   help=MIN_EXTENT_HELP)
    p.add_argument("--any-order", action="store_true",
                   help=ANY_ORDER_HELP)
    p.add_argument("--timeout", type=number(0, lo_open=True), default=d.timeout,
                   help="search time limit, s")
    p.add_argument("--seed", type=seed, default=0,
                   help="seed of the learned models and of a --garment kind's sizes")
    p.add_argument("--no-validate", action="store_true",
                   help="skip the check with unified-planning's validator")
    p.add_argument("-o", "--out", metavar="FILE", type=output_file,
                   help=f"plan file to write (default: {PLAN_FILE}; replaced only when "
                        "named); its PDDL goes to FILE's stem + _pddl/")
    add_json_flag(p)
    p.set_defaults(func=cmd_plan)


def pddl_dir(plan_path):
    """Where the PDDL of ``plan_path`` goes: ``outputs/plan.json`` -> ``outputs/plan_pddl/``."""
    plan_path = Path(plan_path)
    return plan_path.with_name(plan_path.stem + "_pddl")


def body_line(flat, sleeves=None):
    """What a plan's garment body changes (``FluentScales.references``), in a line; "" when
    the plan measures every fold against the flat extents. ``sleeves``: how many the
    garment has out (0: it has no sleeve folds to come)."""
    from ..operators.params import BODY_PREFIX, EXTRA_PREFIX

    names = [n for n in flat if not n.startswith((BODY_PREFIX, EXTRA_PREFIX))]
    ref = [n for n in names if BODY_PREFIX + n in flat]
    if not ref:
        return ""
    folds = "its folds" if sleeves == 0 else "the folds after the sleeves"
    line = (f"the garment's body is known: {folds} measure " +
            " and ".join(f"{n} against {flat[BODY_PREFIX + n]:.3f} m" for n in ref) +
            ", the flat extents of a demonstrated t-shirt with its body (its own flat extents: " +
            " and ".join(f"{flat[n]:.3f} m" for n in ref) + ")")
    extra = [n for n in names if EXTRA_PREFIX + n in flat]
    if extra:
        line += ("; each sleeve fold changes " +
                 " and ".join(f"{n} by {flat[EXTRA_PREFIX + n]:+.3f} m" for n in extra) +
                 " besides its learned change, so the sleeves lead to the body")
    return line


def reached_phrase(goal, tolerance):
    """'goal reached: ...' of a reached max-utility goal, saying where the plan's end
    stands (``planner.goals.standing``): the highest utility reachable or the shortest plan
    within the tolerance of it, at or above the best demonstrated state or within the
    tolerance of it."""
    st = standing(goal)
    out = ("goal reached: the highest utility reachable" if st["highest"] else
           f"goal reached: the shortest plan within the tolerance ({tolerance:.3f}) of the "
           f"highest utility reachable ({st['top']['utility']:.3f} in {st['top']['steps']} "
           "steps)")
    if not st["above_demonstrated"]:
        out += (f", below the best demonstrated final state by less than the tolerance "
                f"({tolerance:.3f})")
    return out


def plan_lines(plan, out=None):
    t, g, s = plan.totals, plan.goal, plan.settings
    mode = ("exhaustive search" if s["mode"] == "exhaustive"
            else f"beam search, width {s['beam_width']}")
    lines = [f"plan from {plan.initial['label']} (utility {t['utility_initial']:.3f}) with "
             f"{', '.join(plan.operators_allowed)} ({mode}, at most {s['max_depth']} steps, "
             f"{s['applicability']} preconditions): {t['length']} step(s)"]
    body = body_line(plan.flat or {}, s.get("sleeves"))
    if body:
        lines.append(body)
    if plan.steps:
        rows = [(st["index"], st["operator"], st["precondition"]["cost"],
                 st["precondition"]["probability"], st["utility_before"], st["utility_after"],
                 f"{st['gain']:+.3f}") for st in plan.steps]
        lines.append(format_table(["step", "operator", "pre. cost", "pre. prob.",
                                   "U before", "U after", "gain"], rows))
    bd = g.get("best_demonstrated")
    demo = (f"best demonstrated final state {bd['ref']}: {bd['utility']:.3f}"
            if bd else "no demonstrated final states compared")
    if g["kind"] == "box":
        goal = ("the goal box is reached" if g["reached"]
                else "the goal box CANNOT be reached; this is the best reachable plan")
    else:
        goal = ("the search stopped at its time limit; this is the best plan it found so "
                "far" if plan.search.get("timed_out") else
                reached_phrase(g, plan.search.get("min_gain") or 0.0) if g["reached"] else
                "the best demonstrated final state cannot be reached; this is the best "
                "reachable plan")
    lines.append(f"final utility {t['utility_final']:.3f} (gain {t['gain']:+.3f}); {goal} "
                 f"({demo})")
    order = g.get("order_relaxed")
    if order:
        how_far = ("the other folds wait only for the sleeves it folds"
                   if order.get("sleeves_out_allowed") else "it is lifted")
        kept_plan = " ".join(order["plan_with_order"])
        lines.append("the order of the demonstrations (every sleeve first) is relaxed: "
                     + (f"the best plan that keeps it ({kept_plan}) leaves "
                        f"{order['sleeves_left']} sleeve(s) out" if kept_plan else
                        f"the best plan that keeps it is empty ({order['sleeves_left']} "
                        "sleeve(s) out)") + f", so {how_far}")
    kept = g.get("order_limited")
    if kept:
        lines.append(f"folding every sleeve first, as the demonstrations do, kept the plan from "
                     f"utility {kept['utility_without_order']:.3f} "
                     f"({' '.join(kept['plan_without_order'])}; --any-order lifts it)")
    held = g.get("support_limited")
    if held and held.get("beyond_tolerance"):
        lines.append(f"the limits on where plans go (the demonstrated range and the narrowest "
                     f"cloth people folded) kept the plan from utility "
                     f"{held['utility_without_support']:.3f} "
                     f"({' '.join(held['plan_without_support'])})")
    floor = g.get("min_extent_limited")
    if floor:
        lines.append(f"the floor of {s['min_extent']:g} m on width and height (--min-extent) "
                     f"kept the plan from utility {floor['utility_without_min_extent']:.3f} "
                     f"({' '.join(floor['plan_without_min_extent'])})")
    v = plan.validation
    if v.get("status") != "SKIPPED":
        lines.append(f"checked with unified-planning ({v['validator']} on problem "
                     f"{v['problem']}, goal {v['goal_kind']}): {v['status']}; simulated "
                     f"states {'match' if v['states_match'] else 'DIFFER'}")
    if out:
        lines.append(f"-> {out}")
    return lines


def _start_and_garment(args, table, operators, utility):
    """The Start and the GarmentFacts of the task: ``--garment``'s facts (and, without
    ``--from``/``--fluents``, its flat state as the camera sees it, whose extents are then
    the flat extents, as in ``execute``), else a V:F start's
    video's first key frame as the flat garment, else None (the start is the flat
    garment)."""
    from ..domain.garment import GarmentFacts
    from ..domain.task import Start, garment_of_start

    if args.garment is None:
        start = start_from_args(args, table, operators, utility)
        return start, garment_of_start(start.table or table, start)
    facts = GarmentFacts.from_description(args.garment, seed=args.seed)
    if args.start is not None or args.fluents is not None:
        return start_from_args(args, table, operators, utility), facts
    from ..execute import CameraObserver, lay_out

    cloth, _ = lay_out(args.garment, args.seed)
    seen = CameraObserver(seed=args.seed).observe(cloth, 0)
    # the flat extents the plan measures the relative fluents in are the ones the camera
    # saw, as ``execute`` takes them: the same garment and seed give the same first plan
    facts = GarmentFacts.from_state(seen.fluents, facts.sleeves, facts.kind,
                                    "observed flat state", like=facts)
    return Start(operators.as_state(seen.fluents),
                 f"flat {facts.kind} (seed {args.seed}) as the camera sees it"), facts


def cmd_plan(args):
    from ..planner.errors import GoalUnreachable
    from ..planner.plan import make_plan

    out = output_path(args.out, PLAN_FILE)
    table = load_data(args)
    utility, operators, sources = models_from_args(args, table, labels_from_args(args),
                                                   args.seed)
    start, garment = _start_and_garment(args, table, operators, utility)
    x0, label = start.fluents, start.label
    goal, goal_label = None, None
    if args.goal:
        box, goal_label = goal_from_args(args, operators, table, start.ref)
        goal = box.bounds
    demo_videos = [v for v in utility.train_videos_ if v in set(table.video_ids())]
    if not demo_videos:
        demo_videos, _ = split_from_args(args, table)
    settings = PlannerSettings(
        mode="exhaustive" if args.exhaustive else "beam", beam_width=args.beam_width,
        max_depth=args.max_depth, step_cost=args.step_cost, applicability=args.applicability,
        max_cost=args.max_cost, epsilon=args.epsilon, bounds=args.bounds,
        allow=args.allow, forbid=args.forbid, timeout=args.timeout,
        min_extent=args.min_extent, sleeves_first=not args.any_order)
    plan = make_plan(utility, operators, x0, label, demonstrations=(table, demo_videos),
                     goal=goal, goal_label=goal_label, settings=settings,
                     validate_plan=not args.no_validate, sources=sources, garment=garment)
    path = plan.save(out)
    if plan.validation.get("valid") is False or plan.validation.get("states_match") is False:
        raise CheckFailed(f"the plan did not validate against the problem "
                          f"({plan.validation.get('status')}: "
                          f"{'; '.join(plan.validation.get('mismatches') or [])}); kept in "
                          f"{path}")
    written = [str(path)]
    from ..planner.plan import pddl_unavailable, write_plan_pddl
    why_no_pddl = pddl_unavailable(plan)
    if why_no_pddl:
        note(args, f"no PDDL files: {why_no_pddl}")
    else:
        written += [str(p) for p in write_plan_pddl(plan, pddl_dir(path))]
    data = {"plan": str(path), "written": written, "operators": plan.operators,
            "totals": plan.totals, "goal": {k: plan.goal[k] for k in
                                            ("kind", "reached", "box", "label")},
            "validation": plan.validation, "search": plan.search, "sources": sources}
    failure = None
    if plan.goal["kind"] == "box" and not plan.goal["reached"]:
        failure = GoalUnreachable(
            f"the goal box cannot be reached with {', '.join(plan.operators_allowed)} in at "
            f"most {settings.max_depth} steps; the best reachable plan ({len(plan)} steps, "
            f"utility {plan.totals['utility_final']:.3f}) was written to {path}", plan)
    elif plan.search.get("timed_out"):
        failure = TimeLimitError(
            f"the search stopped at its time limit ({settings.timeout:g} s, depth "
            f"{plan.search['depth_reached']}); the best plan found so far ({len(plan)} steps, "
            f"utility {plan.totals['utility_final']:.3f}) was written to {path}")
    emit(args, "\n".join(plan_lines(plan, ", ".join(written))), data)
    if failure is not None:
        raise failure

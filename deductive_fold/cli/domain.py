"""``deductive-fold domain``: write the numeric PDDL domain and a problem; solve it with ENHSP.

    deductive-fold domain --operators bundled --out-dir domains/cloth_folding   # bundled task
    deductive-fold domain --from 40:0 --goal 40:31 --out-dir outputs/domain --solve
    deductive-fold domain --from 40:0 --goal width=0.15:0.3 height=0.1:0.25
"""

from pathlib import Path

from ..domain.problem import GOAL_TOLERANCE
from ..errors import DataError, NoPlanError, TimeLimitError
from ..text import format_table
from .common import OUTPUTS, add_json_flag, add_verb, default_outputs_free, emit
from .data_args import add_data_args, add_model_args, load_data, models_from_args
from .operators import add_label_args, labels_from_args
from .options import number, output_dir, output_file

DOMAIN_DIR = OUTPUTS / "domain"
PLAN_FILE = "plan.pddl"        # the ENHSP plan, beside domain.pddl and problem.pddl


def register(sub):
    p = add_verb(
        sub, "domain",
        "Build the unified-planning problem of folding from an operator model, write it as "
        "PDDL with UP's PDDLWriter (read back and checked), and optionally solve it with "
        "ENHSP and write its plan as plan.pddl beside them. Without --from the problem "
        "starts at the first test video's initial state, and without --goal it ends in a "
        "box around that video's final state.",
        ["deductive-fold domain --out-dir outputs/domain",
         "deductive-fold domain --from 31:0 --goal 31:27 --out-dir outputs/domain --solve",
         "deductive-fold domain --operators bundled --out-dir domains/cloth_folding"])
    add_model_args(p, utility=False)
    add_data_args(p)
    add_label_args(p)
    p.add_argument("--from", dest="start", metavar="SOURCE",
                   help="initial state: V:F of the data, TABLE.dat:V:F, a recording directory "
                        "(its first frame) or a point cloud (.pcd, .ply)")
    p.add_argument("--fluents", nargs="+", metavar="X",
                   help="initial state as a fluent vector: values in order, or NAME=VALUE "
                        "for the fluents the operators read")
    p.add_argument("--goal", nargs="+", metavar="GOAL",
                   help="a target state V:F, or NAME=LO:HI bounds and NAME=VALUE targets")
    p.add_argument("--goal-fluents", nargs="+", metavar="NAME", default=["agreeing"],
                   help="fluents a V:F goal constrains: 'agreeing' (those the demonstrations' "
                        "final states agree on; default), 'all', or names")
    p.add_argument("--tolerance", type=number(0), default=GOAL_TOLERANCE,
                   help="half-width of the goal box in std of the demonstrations' final states "
                        "(default %(default)g)")
    p.add_argument("--digits", type=int, default=4, choices=[1, 2, 3, 4],
                   help="decimal places of the problem's exact numbers (default 4)")
    p.add_argument("--name", default="cloth_folding", help="problem name (default cloth_folding)")
    p.add_argument("--out-dir", metavar="DIR", type=output_dir,
                   help=f"folder of domain.pddl, problem.pddl (and {PLAN_FILE}) (default: "
                        f"{DOMAIN_DIR}; files there are replaced only when it is named)")
    p.add_argument("--save-operators", metavar="FILE", type=output_file,
                   help="also save the operator model used (when it was learned here)")
    p.add_argument("--solve", action="store_true",
                   help=f"solve the problem with ENHSP and write its plan as {PLAN_FILE}")
    p.add_argument("--timeout", type=number(0, lo_open=True), default=30.0,
                   help="ENHSP time limit, s (default 30)")
    p.add_argument("--engine", choices=["enhsp", "enhsp-opt"], default="enhsp",
                   help="ENHSP satisficing (gbfs + hadd) or optimal (default %(default)s)")
    add_json_flag(p)
    p.set_defaults(func=cmd_domain)


def model_from_args(args, table):
    """(operator model, its source): the file named, the default file, or learned."""
    _, model, sources = models_from_args(args, table, labels_from_args(args), utility=False)
    return model, sources["operators"]


def start_from_args(args, table, operators, utility=None):
    """The Start of ``--from`` or ``--fluents`` (default: the first held-out video's
    initial state): fluents, label, (video, frame) or None, and the table of that frame."""
    from ..domain.task import start_state

    return start_state(table, operators, args.start, args.fluents, ("--from", "--fluents"),
                       utility)


def goal_from_args(args, operators, table, start_ref):
    """(GoalBox, label) of ``--goal`` (default: around the start video's final state)."""
    from ..domain.task import parse_goal

    fluents = args.goal_fluents
    fluents = fluents[0] if len(fluents) == 1 and fluents[0] in ("agreeing", "all") else fluents
    return parse_goal(args.goal, operators, table, start_ref, args.tolerance, fluents, "--goal")


def cmd_domain(args):
    from ..domain import build_problem, check_enhsp, solve, write_pddl

    if args.start and args.fluents:
        raise DataError("give at most one of --from V:F and --fluents")
    if args.solve:           # say what to install before anything is learned or written
        check_enhsp(args.engine)
    out_dir = Path(args.out_dir) if args.out_dir else None
    if out_dir is None:
        out_dir = DOMAIN_DIR
        default_outputs_free([out_dir / n for n in ("domain.pddl", "problem.pddl", PLAN_FILE)],
                             "--out-dir")
    table = load_data(args)
    model, source = model_from_args(args, table)
    start = start_from_args(args, table, model)
    x0, start_label = start.fluents, start.label
    # a V:F goal names a frame of --data; the default goal ends the start's own video
    goal, goal_label = goal_from_args(args, model, table if args.goal else
                                      (start.table or table), start.ref)
    fp = build_problem(model, x0, goal, name=args.name, digits=args.digits)
    domain_path, problem_path = write_pddl(fp.problem, out_dir)
    saved = str(model.save(args.save_operators)) if args.save_operators else None
    bounds = ", ".join(f"{n} in [{float(lo):g}, {float(hi):g}]"
                       for n, (lo, hi) in fp.goal.bounds.items())
    lines = [f"{len(fp.action_of)} actions ({', '.join(a.name for a in fp.action_of.values())}), "
             f"{len(fp.fluent_of)} fluents, from {start_label} to a box around {goal_label}: "
             f"{bounds}",
             f"PDDL (written by UP, read back and checked) -> {domain_path}, {problem_path}"]
    if saved:
        lines.append(f"operators -> {saved}")
    data = {"domain": str(domain_path), "problem": str(problem_path), "operators": saved,
            "operators_source": source, "actions": {op: a.name for op, a in fp.action_of.items()},
            "initial": {"state": start_label,
                        "fluents": {n: float(v) for n, v in fp.initial.items()}},
            "goal": {"around": goal_label, **fp.goal.to_dict()}, "digits": fp.digits,
            "epsilon": fp.epsilon}
    if args.solve:
        res = solve(fp, timeout=args.timeout, engine=args.engine)
        data["solve"] = res.to_dict()
        if not res.solved:
            if args.json:   # the result still goes to stdout; the error to stderr
                emit(args, "", data)
            why = {"unsolvable": "the goal box is unreachable with these operators",
                   "timeout": res.message}.get(res.status, res.message)
            error = {"unsolvable": NoPlanError, "timeout": TimeLimitError}.get(res.status,
                                                                              DataError)
            raise error(f"ENHSP found no plan ({res.status}, {res.seconds:.2f} s): {why}")
        rows = []
        names = list(fp.goal.bounds)
        for i, (step, state) in enumerate(zip(["(initial)"] + res.plan, res.states)):
            rows.append((i, step, *[float(state[n]) for n in names]))
        plan_path = write_plan_text(fp, res, out_dir / PLAN_FILE)
        data["solve"]["plan_file"] = str(plan_path)
        lines += [f"ENHSP ({res.engine}) plan of {len(res.plan)} steps in {res.seconds:.2f} s "
                  f"-> {plan_path}:",
                  format_table(["step", "operator", *names], rows, "{:.4f}")]
    emit(args, "\n".join(lines), data)


def write_plan_text(fp, res, path):
    """ENHSP's plan as PDDL plan text (UP's PDDLWriter), checkable with the domain and
    problem beside it by any PDDL plan validator."""
    from unified_planning.io import PDDLWriter
    from unified_planning.plans import SequentialPlan

    from ..artifacts import atomic_write_text

    plan = SequentialPlan(fp.action_instances(res.plan))
    return atomic_write_text(path, PDDLWriter(fp.problem).get_plan(plan))

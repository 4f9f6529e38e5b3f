"""``deductive-fold domain``: write the numeric PDDL domain and a problem; solve it with ENHSP.

    deductive-fold domain --out domains/cloth_folding            # the bundled task
    deductive-fold domain --operators ops.json --from 40:0 --goal 40:31 --out out/ --solve
    deductive-fold domain --from 40:0 --goal width=0.15:0.3 height=0.1:0.25 --out out/
"""

from ..domain.problem import GOAL_TOLERANCE
from ..errors import DataError
from ..text import format_table
from .common import add_json_flag, emit
from .data_args import add_data_args, load_data, split_from_args
from .operators import add_label_args, labels_from_args
from .options import number, output_dir, output_file


def register(sub):
    p = sub.add_parser(
        "domain", help="write domain.pddl/problem.pddl from operators (and solve with ENHSP)",
        description="Build the unified-planning problem of folding from an operator model, "
                    "write it as PDDL with UP's PDDLWriter (read back and checked), and "
                    "optionally solve it with ENHSP. Without --operators the operators are "
                    "learned with default settings on the training videos; without --from "
                    "the problem starts at the first test video's initial state, and without "
                    "--goal it ends in a box around that video's final state.")
    p.add_argument("--operators", metavar="FILE", help="an operator model (operators learn)")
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
    p.add_argument("--out", required=True, metavar="DIR", type=output_dir,
                   help="directory for the PDDL pair")
    p.add_argument("--save-operators", metavar="FILE", type=output_file,
                   help="also save the operator model used (when it was learned here)")
    p.add_argument("--solve", action="store_true", help="solve the problem with ENHSP")
    p.add_argument("--timeout", type=number(0, lo_open=True), default=30.0,
                   help="ENHSP time limit, s (default 30)")
    p.add_argument("--engine", choices=["enhsp", "enhsp-opt"], default="enhsp",
                   help="ENHSP satisficing (gbfs + hadd) or optimal (default %(default)s)")
    add_json_flag(p)
    p.set_defaults(func=cmd_domain)


def model_from_args(args, table):
    from ..domain.bundled import default_operators
    from ..operators import load_operators

    if args.operators:
        return load_operators(args.operators), False
    # the defaults (bundled data, paper split, bundled labels) give domains/cloth_folding
    train, _ = split_from_args(args, table)
    return default_operators(table, train, labels_from_args(args)), True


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
    table = load_data(args)
    model, learned = model_from_args(args, table)
    start = start_from_args(args, table, model)
    x0, start_label = start.fluents, start.label
    # a V:F goal names a frame of --data; the default goal ends the start's own video
    goal, goal_label = goal_from_args(args, model, table if args.goal else
                                      (start.table or table), start.ref)
    fp = build_problem(model, x0, goal, name=args.name, digits=args.digits)
    domain_path, problem_path = write_pddl(fp.problem, args.out)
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
            "operators_learned": learned, "actions": {op: a.name for op, a in fp.action_of.items()},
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
            raise DataError(f"ENHSP found no plan ({res.status}, {res.seconds:.2f} s): {why}")
        rows = []
        names = list(fp.goal.bounds)
        for i, (step, state) in enumerate(zip(["(initial)"] + res.plan, res.states)):
            rows.append((i, step, *[float(state[n]) for n in names]))
        lines += [f"ENHSP ({res.engine}) plan of {len(res.plan)} steps in {res.seconds:.2f} s:",
                  format_table(["step", "operator", *names], rows, "{:.4f}")]
    emit(args, "\n".join(lines), data)

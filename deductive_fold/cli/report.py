"""``deductive-fold report``: a plan or an execution as one self-contained HTML page."""

from .common import OUTPUTS, add_json_flag, add_verb, emit, output_path, progress

REPORT_FILE = OUTPUTS / "report.html"


def register(sub):
    p = add_verb(
        sub, "report",
        "Write one self-contained HTML page (pictures embedded) about a plan or an "
        "execution: the garment and each step as a picture from the cloth world, the "
        "utility per step and each fluent's share of every step's gain as charts, the why "
        "and how of the narrator, the plan in PDDL with the domain and problem it validates "
        "in (also written beside the page, in REPORT_pddl/, for an external validator) and, "
        "for an execution, the predicted against the actual gain of every step and the "
        "robot's pictures of each fold it made (execute --robot --pictures-dir). Open it "
        "in a browser.",
        ["deductive-fold report outputs/plan.json -o outputs/report.html",
         "deductive-fold report outputs/execution.json -o outputs/execution.html"])
    p.add_argument("artifact", metavar="PLAN|EXECUTION",
                   help="a plan.json (deductive-fold plan) or an execution.json")
    p.add_argument("-o", "--out", metavar="FILE",
                   help=f"the HTML page to write (default: {REPORT_FILE}; replaced only when "
                        "named); its PDDL goes to FILE's stem + _pddl/")
    p.add_argument("--garment", default="t-shirt", metavar="KIND|OUTLINE.json",
                   help="the garment a plan's steps are pictured on (default t-shirt; an "
                        "execution pictures its own garment)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the pictured garment's size variation (default 0)")
    add_json_flag(p)
    p.set_defaults(func=cmd_report)


def cmd_report(args):
    from ..report import write_report

    out = output_path(args.out, REPORT_FILE)
    res = write_report(args.artifact, out, garment=args.garment, seed=args.seed,
                       progress=progress(args))
    lines = [f"report of {res['kind']} {args.artifact} ({', '.join(res['sections'])}) -> "
             f"{res['html']}"]
    if res.get("pddl"):
        lines.append(f"PDDL it validates in -> {', '.join(res['pddl'])}")
    lines += [f"note: {n}" for n in res.get("notes", [])]
    emit(args, "\n".join(lines), res)

"""Narration verbs: ``why``, ``how``, ``why-not`` about a plan.json.

    deductive-fold why outputs/plan.json --step 2
    deductive-fold how outputs/plan.json
    deductive-fold why-not outputs/plan.json --step 2 --instead fold_half_v
"""

from ..errors import DataError
from .common import add_json_flag, add_verb, emit


def _step(text, required=False):
    if text is None:
        if required:
            raise DataError("--step is required")
        return None
    try:
        return int(str(text).strip())
    except ValueError:
        raise DataError(f"--step: {text!r} is not a step number") from None


def register(sub):
    p = add_verb(sub, "why",
                 "Explain a plan (plan.json) in sentences: how much each step raises or "
                 "lowers the utility and which fluents contribute most; with --step, every "
                 "fluent of one step.",
                 ["deductive-fold why outputs/plan.json",
                  "deductive-fold why outputs/plan.json --step 2"])
    p.add_argument("plan", metavar="PLAN", help="a plan.json (deductive-fold plan)")
    p.add_argument("--step", metavar="I", help="explain only step I (1-based)")
    add_json_flag(p)
    p.set_defaults(func=cmd_why)

    p = add_verb(sub, "how",
                 "Walk through a plan: per step the operator, why its precondition holds "
                 "(its relevant fluents, the distance to its example) and what it changes.",
                 ["deductive-fold how outputs/plan.json"])
    p.add_argument("plan", metavar="PLAN", help="a plan.json (deductive-fold plan)")
    add_json_flag(p)
    p.set_defaults(func=cmd_how)

    p = add_verb(sub, "why-not",
                 "Contrast a plan's step with another operator: either it was not available "
                 "or not applicable there (and why), or what it would have given, continuing "
                 "from there.",
                 ["deductive-fold why-not outputs/plan.json --step 1 --instead fold_half_h"])
    p.add_argument("plan", metavar="PLAN", help="a plan.json (deductive-fold plan)")
    p.add_argument("--step", metavar="I", required=True, help="the step (1-based)")
    p.add_argument("--instead", metavar="OPERATOR", required=True,
                   help="the operator to contrast with")
    add_json_flag(p)
    p.set_defaults(func=cmd_why_not)


def cmd_why(args):
    from ..narrator import why
    from ..planner.plan import load_plan

    n = why(load_plan(args.plan), _step(args.step))
    emit(args, n.text, n.to_dict())


def cmd_how(args):
    from ..narrator import how
    from ..planner.plan import load_plan

    n = how(load_plan(args.plan))
    emit(args, n.text, n.to_dict())


def cmd_why_not(args):
    from ..narrator import why_not
    from ..planner.plan import load_plan

    n = why_not(load_plan(args.plan), _step(args.step, True), args.instead.strip())
    emit(args, n.text, n.to_dict())

"""The demo's PLAN stage: a plan for every test video, checked with unified-planning,
against what the person did; one plan narrated; and "no sleeve folds". It runs after the
operators stage (it uses ``ctx["utility"]`` and ``ctx["operators"]``, and learns the
operators if that stage did not run)."""

from ..artifacts import atomic_write_text
from ..domain.bundled import default_operators
from ..narrator import how, why
from ..planner import NotApplicableError, make_plan
from ..report import write_report
from ..text import format_table, indent


def stage(ctx):
    """PLAN: beam search for the highest utility from each test video's initial state;
    plans saved as JSON (with PDDL and the UP check), why/how of the first one, and the
    first test video that can still be folded without sleeve folds."""
    table, train, test, out = ctx["table"], ctx["train"], ctx["test"], ctx["out"]
    utility = ctx["utility"]
    operators = ctx.get("operators")
    if operators is None:
        operators = default_operators(table, train, ctx["segments"], ctx["seed"])
    plans_dir = out / "plans"
    sources = {"utility": str(out / "utility.json"), "operators": str(out / "operators.json")}
    rows, records, plans = [], [], {}
    sub = table.select_fluents(operators.fluent_names)
    for v in test:
        r = sub.rows_of(v)
        ref = f"{v}:{int(sub.frames[r[0]])}"
        plan = make_plan(utility, operators, sub.values[r[0]], ref,
                         demonstrations=(table, train), sources=sources)
        path = plan.save(plans_dir / f"plan_{v}.json")
        plans[v] = plan
        demo_u = float(utility.utility(table.values[table.rows_of(v)[-1]]))
        t = plan.totals
        ok = plan.validation["valid"] and plan.validation["states_match"]
        rows.append((v, demo_u, t["utility_final"], t["length"], len(r) - 1,
                     "yes" if ok else "NO", " > ".join(plan.operators)))
        records.append({"video": int(v), "plan": str(path), "demonstrated_utility": demo_u,
                        "plan_utility": t["utility_final"], "plan_length": t["length"],
                        "demonstrated_length": len(r) - 1, "valid": bool(ok),
                        "goal_reached": bool(plan.goal["reached"]), "operators": plan.operators,
                        "support_limited": plan.goal.get("support_limited") is not None,
                        "order_limited": plan.goal.get("order_limited") is not None,
                        "shorter_tied": plan.goal.get("shorter_tied") is not None})
    beats = sum(x["plan_utility"] >= x["demonstrated_utility"] - 1e-3 for x in records)
    short = [x for x in records if x["plan_utility"] < x["demonstrated_utility"] - 1e-3]
    limited = sum(x["support_limited"] for x in short)
    ordered = sum(x["order_limited"] and not x["support_limited"] for x in short)
    tied = sum(x["shorter_tied"] and not (x["support_limited"] or x["order_limited"])
               for x in short)
    first = plans[test[0]]
    why_text, how_text = why(first).text, how(first).text
    atomic_write_text(plans_dir / f"plan_{test[0]}_why.txt", why_text + "\n")
    atomic_write_text(plans_dir / f"plan_{test[0]}_how.txt", how_text + "\n")
    s = first.settings
    lines = [f"PLAN {s['mode']} search (width {s['beam_width']}, at most {s['max_depth']} "
             f"steps) from each test video's initial state -> {plans_dir}",
             f"     plan's utility >= the demonstration's on {beats} of {len(records)} "
             f"({limited} short of it because the demonstrated support limits the plan, "
             f"{ordered} because the demonstrations fold every sleeve first, {tied} "
             f"because a shorter plan within the minimum step gain of a better one wins); every "
             f"plan checked with UP's SequentialPlanValidator and simulator: "
             f"{sum(x['valid'] for x in records)} valid"]
    lines += indent([format_table(
        ["video", "demo U", "plan U", "steps", "demo steps", "valid", "plan"], rows, "{:.3f}")])
    lines.append(f"     why plan {test[0]} (all of it in {plans_dir / f'plan_{test[0]}_why.txt'}):")
    lines += ["       " + x for x in why_text.split("\n")[:4]]
    report = write_report(plans_dir / f"plan_{test[0]}.json", ctx["out"] / "report.html")
    lines.append(f"     report of plan {test[0]} to open in a browser -> {report['html']}")
    no_sleeve = None
    for v in test:
        r = sub.rows_of(v)
        try:
            plan = make_plan(utility, operators, sub.values[r[0]], f"{v}:{int(sub.frames[r[0]])}",
                             demonstrations=(table, train), forbid=["sleeve"], sources=sources,
                             applicability="cost", max_cost=5.0)
        except NotApplicableError:
            continue
        path = plan.save(plans_dir / "plan_no_sleeves.json")
        no_sleeve = {"video": int(v), "plan": str(path), "operators": plan.operators,
                     "utility": plan.totals["utility_final"],
                     "goal_reached": bool(plan.goal["reached"])}
        lines.append(f"     no sleeve folds, from {v}:{int(sub.frames[r[0]])} -> {path}:")
        lines += ["       " + x for x in why(plan).text.split("\n")[:3]]
        break
    if no_sleeve is None:
        lines.append("     no sleeve folds: no test video's initial state admits another fold")
    return lines, {"plans": records, "beats_demonstration": beats, "support_limited": limited,
                   "order_limited": ordered, "shorter_tied": tied,
                   "no_sleeve_folds": no_sleeve,
                   "why": why_text, "how": how_text}

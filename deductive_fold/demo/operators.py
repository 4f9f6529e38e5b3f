"""The demo's HOW stage: operators on the paper's split, Figure 4, the PDDL of the bundled
task, and ENHSP on every test video's task."""

from ..domain import write_pddl
from ..domain.bundled import bundled_task, default_operators
from ..domain.enhsp import PlannerUnavailable, solve_videos
from ..domain.problem import GOAL_TOLERANCE
from ..operators.evaluate import evaluate
from ..operators.plots import plot_operators
from ..operators.report import evaluation_lines, model_lines
from ..text import indent


def stage(ctx):
    """HOW: learn operators (no labels; labels name and judge them), evaluate on the test
    videos, draw Figure 4, write the domain, solve each test video's task with ENHSP."""
    table, train, test, out = ctx["table"], ctx["train"], ctx["test"], ctx["out"]
    model = default_operators(table, train, ctx["segments"], ctx["seed"])
    path = model.save(out / "operators.json")
    ctx["operators"] = model
    res = evaluate(model, table, test, ctx["segments"])
    fig = plot_operators(model, table, out / "figures" / "operators.png")
    fp = bundled_task(model, table)
    domain, problem = write_pddl(fp.problem, out / "domain")
    lines = [f"HOW  operators learned on videos {train[0]}-{train[-1]} -> {path}"]
    lines += indent(model_lines(model) + evaluation_lines(res))
    lines += [f"     Figure 4 -> {fig}", f"     PDDL (UP, read back and checked) -> {domain}, "
                                             f"{problem}"]
    data = {"model": str(path), "figure": str(fig), "domain": str(domain),
            "problem": str(problem), "n_operators": len(model), "selection": model.selection,
            "epsilon": model.epsilon, "evaluation": res}
    try:
        tolerance = GOAL_TOLERANCE
        rows = solve_videos(model, table, test, tolerance=tolerance)
    except PlannerUnavailable as exc:
        lines.append(f"     ENHSP skipped: {exc}")
        data["enhsp"] = {"skipped": str(exc)}
        return lines, data
    solved = [r for r in rows if r["status"] == "solved"]
    lines.append(f"     ENHSP solved {len(solved)} of {len(rows)} test tasks (from the initial "
                 f"state to +-{tolerance:g} std of the final states around the video's final "
                 f"state), "
                 f"{sum(r['seconds'] for r in rows):.1f} s in all")
    for r in rows:
        lines.append(f"       video {r['video']}: {r['status']:<10} {r['seconds']:.2f} s  "
                     f"{' > '.join(r['plan'])}")
    data["enhsp"] = {"solved": len(solved), "tasks": rows}
    return lines, data

"""The sections of a report, each from what its artifact holds: a plan gives the summary,
the pictures, the utility and contribution charts, the narrator's why and how, and the
PDDL; an execution adds predicted against actual gain, pictures of the folds it made and,
when the robot made them, the robot's own pictures. What an artifact cannot show (a plan's
actual gains, the robot's pictures of a run without them) is listed, not drawn."""

import html

from ..narrator import how, why
from ..planner.goals import standing
from . import charts, pictures


def _esc(x):
    return html.escape(str(x))


def _fact(value, label):
    return f'<div class="fact"><b>{_esc(value)}</b><span>{_esc(label)}</span></div>'


def _table(head, rows):
    h = "".join(f"<th>{_esc(c)}</th>" for c in head)
    body = "".join("<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


def _paragraphs(text):
    return '<div class="narration">' + "".join(f"<p>{_esc(line)}</p>"
                                               for line in text.splitlines() if line) + "</div>"


def _top_contributors(step, k=2):
    c = sorted(step["contributions"].items(), key=lambda kv: -abs(kv[1]))[:k]
    return ", ".join(f"{n} {v:+.2f}" for n, v in c if v)


def _goal_text(plan):
    g = plan.goal
    if g["kind"] == "box":
        return "the goal box is reached" if g["reached"] else "the goal box CANNOT be reached"
    if not g["reached"]:
        return "below the best demonstrated final state, which cannot be reached"
    st = standing(g)
    out = ("the highest utility reachable" if st["highest"] else
           "the shortest plan within the planner's tolerance of the highest utility "
           "reachable")
    return out + ("" if st["above_demonstrated"] else
                  ", below the best demonstrated final state by less than the planner's "
                  "tolerance")


def summary(plan, title):
    t, v = plan.totals, plan.validation
    valid = v.get("status")
    verdict = (f'<span class="ok">{_esc(valid)}</span>' if valid == "VALID" else
               f'<span class="bad">{_esc(valid)}</span>')
    src = plan.sources
    facts = "".join([_fact(len(plan), "steps"),
                     _fact(f"{t['utility_initial']:.2f} → {t['utility_final']:.2f}", "utility"),
                     _fact(f"{t['gain']:+.2f}", "utility gain"),
                     _fact(plan.initial["label"], "initial state")])
    lead = (f"From {_esc(plan.initial['label'])} the planner folds "
            f"{_esc(' > '.join(plan.operators) or 'nothing')}: {_esc(_goal_text(plan))}. "
            f"Checked with unified-planning's {_esc(v.get('validator', 'validator'))}: "
            f"{verdict}.")
    models = (f"<p>Models: utility from {_esc(src.get('utility', 'the plan'))}; operators "
              f"from {_esc(src.get('operators', 'the plan'))}.</p>")
    return ("summary", None, f"<h1>{_esc(title)}</h1><p class=\"lead\">{lead}</p>"
                             f'<div class="facts">{facts}</div>{models}')


def steps_table(plan):
    rows = [(s["index"], s["operator"], f"{s['precondition']['cost']:.2f}",
             f"{s['precondition']['probability']:.2f}", f"{s['utility_before']:.3f}",
             f"{s['utility_after']:.3f}", f"{s['gain']:+.3f}", _top_contributors(s))
            for s in plan.steps]
    return _table(["step", "operator", "pre. cost", "pre. prob.", "U before", "U after",
                   "gain", "top contributors"], rows)


def pddl_section(plan, pddl_dir, page_dir):
    """The domain, problem and plan text, written to ``pddl_dir`` and shown inline."""
    from ..planner.plan import pddl_unavailable, write_plan_pddl

    why_not = pddl_unavailable(plan)
    if why_not:
        return ("pddl", "The plan in PDDL", f"<p class=\"note\">No PDDL: {_esc(why_not)}.</p>"
                f"<pre>{_esc(plan.pddl)}</pre>"), []
    paths = write_plan_pddl(plan, pddl_dir)
    rel = [p.relative_to(page_dir).as_posix() if p.is_relative_to(page_dir) else str(p)
           for p in paths]
    links = ", ".join(f'<a href="{_esc(r)}">{_esc(r)}</a>' for r in rel)
    blocks = "".join(f"<details{' open' if p.name == 'plan.pddl' else ''}><summary>"
                     f"{_esc(p.name)}</summary><pre>{_esc(p.read_text())}</pre></details>"
                     for p in (paths[2], paths[0], paths[1]))
    inner = (f"<p>The plan as PDDL, with the domain and problem it validates in ({links}; "
             f"any PDDL 2.1 numeric plan validator can check them, e.g. "
             f"<code>Validate {_esc(rel[0])} {_esc(rel[1])} {_esc(rel[2])}</code>). "
             f"Before they were written the plan was checked against these files, as read "
             f"back, with unified-planning's SequentialPlanValidator: VALID.</p>{blocks}")
    return ("pddl", "The plan in PDDL", inner), [str(p) for p in paths]


def absent(kind, robot=None):
    """What this report cannot show, and which artifact would show it (``robot``: how an
    execution's folds were made, "robot" with pictures, "robot, no pictures" or None)."""
    items = []
    if kind == "plan":
        items += ["<li>Actual gains: a plan only predicts; the report of an execution.json "
                  "sets predicted against actual gain per step.</li>",
                  "<li>Robot pictures: a plan is not executed; <code>deductive-fold execute "
                  "--plan PLAN --robot --pictures-dir DIR</code> makes its folds with the "
                  "two-arm robot, and that execution's report shows them.</li>"]
    elif robot is None:
        items.append("<li>Robot pictures: this execution folded in the cloth world alone; "
                     "<code>execute --robot --pictures-dir DIR</code> makes each fold with "
                     "the two-arm robot and pictures it.</li>")
    elif robot == "robot, no pictures":
        items.append("<li>Robot pictures: the robot made these folds but was given no "
                     "<code>--pictures-dir</code>.</li>")
    if not items:
        return None
    return ("absent", "Not in this report", "<ul>" + "".join(items) + "</ul>")


def robot_section(ex):
    """The robot's pictures of each fold it made (None if it made none), and notes."""
    shots, notes = pictures.robot_pictures(ex)
    if not shots and not notes:
        return None, notes
    steps = "".join(
        f"<h3>Step {i}: {_esc(op)}</h3><div class=\"shots\">"
        + "".join(f"<figure><img alt=\"step {i}: {_esc(c)}\" src=\"{uri}\"><figcaption>"
                  f"{_esc(c)}</figcaption></figure>" for c, uri in pics) + "</div>"
        for i, op, pics in shots)
    inner = ("<p>The two-arm robot at each pinch and put-down of the folds it made, seen "
             "obliquely and from above (circles: where each hand pinched; crosses: where it "
             "put the cloth down), as the execution recorded them.</p>" + steps
             + "".join(f'<p class="note">{_esc(n)}</p>' for n in notes))
    return ("robot", "The robot, fold by fold", inner), notes


def plan_sections(plan, garment, seed, pddl_dir, page_dir):
    """(title, sections, info) of a plan's report."""
    title = (f"Plan from {plan.initial['label']}: {len(plan)} folds, utility "
             f"{plan.totals['utility_initial']:.2f} → {plan.totals['utility_final']:.2f}")
    pic, chosen, notes = pictures.plan_pictures(plan, garment, seed)
    mapped = "".join(f"<li>step {i}: {_esc(plan.steps[i - 1]['operator'])} → "
                     f"{_esc(label)}</li>" for i, label in chosen)
    pic_html = (f"<p>The garment ({_esc(garment)}) laid flat, then after each step, each "
                "operator made the fold primitive of the cloth world it stands for on the "
                "cloth as it lies (fold line dashed red, grasp → place arrows orange, darker "
                f"blue: more layers).</p><img alt=\"the garment step by step\" src=\"{pic}\">"
                + (f"<ul>{mapped}</ul>" if mapped else "")
                + "".join(f'<p class="note">{_esc(n)}</p>' for n in notes))
    parts = [summary(plan, title),
             ("pictures", "The garment, step by step", pic_html),
             ("utility", "Utility per step",
              f"<img alt=\"utility after each step\" src=\"{charts.utility_chart(plan)}\">"
              + steps_table(plan))]
    if plan.steps:
        parts.append(("contributions", "What each fluent contributes",
                      "<p>Each step's utility gain split by fluent (the learned lambda of "
                      "each fluent after the step minus before).</p><img alt=\"per-fluent "
                      f"contributions\" src=\"{charts.contributions_chart(plan)}\">"))
    parts += [("why", "Why: the utility", _paragraphs(why(plan).text)),
              ("how", "How: preconditions and effects", _paragraphs(how(plan).text))]
    pddl, files = pddl_section(plan, pddl_dir, page_dir)
    parts += [pddl, absent("plan")]
    return title, parts, {"pddl": files, "notes": notes,
                          "pictured_steps": [label for _, label in chosen]}


def execution_sections(ex, pddl_dir, page_dir):
    """(title, sections, info) of an execution's report: its steps, predicted against
    actual gain, and the folds it made pictured on its own garment."""
    t = ex.totals
    title = (f"Execution: {t['done']} folds done, utility {t['utility_initial']:.2f} → "
             f"{t['utility_final']:.2f}")
    predicted = sum(s["predicted"]["gain"] for s in ex.done)
    facts = "".join([_fact(t["done"], "folds done"), _fact(t["rejected"], "folds rejected"),
                     _fact(t["replans"], "re-plans"),
                     _fact(f"{predicted:+.2f}", "predicted gain of the folds done"),
                     _fact(f"{t['utility_final'] - t['utility_initial']:+.2f}",
                           "actual utility gain")])
    end = ex.end
    lead = f"Ended ({end['reason']})" + (f": {end['detail']}" if end.get("detail") else ".")
    rows = [(s["index"], s["operator"], (s.get("primitive") or {}).get("primitive", "-"),
             f"{s['predicted']['gain']:+.3f}",
             f"{s['observed']['gain']:+.3f}" if s["status"] == "done" else "-",
             s["status"] if s["status"] == "done" else f"rejected: {s.get('fault')}")
            for s in ex.steps]
    pic, notes = pictures.execution_pictures(ex)
    pic_html = ((f"<p>The {_esc(ex.garment['kind'])} as it lay, then after each fold the "
                 "execution made, as it made it (fold line dashed red, grasp → place arrows "
                 "orange, darker blue: more layers).</p><img alt=\"the folds it made\" "
                 f"src=\"{pic}\">" if pic else "")
                + "".join(f'<p class="note">{_esc(n)}</p>' for n in notes))
    parts = [("summary", None, f"<h1>{_esc(title)}</h1><p class=\"lead\">"
                               f"{_esc(lead)}</p><div class=\"facts\">{facts}</div>"),
             ("pictures", "The folds it made", pic_html),
             ("gains", "Predicted against actual gain",
              f"<img alt=\"predicted against actual gain\" src=\"{charts.gain_chart(ex.steps)}\">"
              + _table(["step", "operator", "fold", "predicted gain", "actual gain", "status"],
                       rows)),
             ]
    robot, robot_notes = robot_section(ex)
    if robot is not None:
        parts.insert(2, robot)
    kind = (ex.actuator or {}).get("kind")
    gone = absent("execution", None if kind != "robot" else
                  "robot" if robot is not None else "robot, no pictures")
    parts += [gone] if gone else []
    return title, parts, {"pddl": [], "notes": notes + robot_notes}

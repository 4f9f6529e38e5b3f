"""Assemble the report page: one HTML file, every picture a data URI, no script, no
request to anywhere; the PDDL the plan validates in written beside it."""

import html
import json

from ..artifacts import (
    atomic_write_text,
    check_output_dir,
    check_output_file,
    json_error,
    read_text,
)
from ..errors import SchemaError
from . import sections

CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;color:#1d2733;
background:#f5f7fa;line-height:1.45}
main{max-width:1040px;margin:0 auto;padding:24px 28px 48px;background:#fff;
box-shadow:0 0 12px rgba(0,0,0,.06)}
h1{font-size:1.6em;margin:.2em 0 .1em}h2{font-size:1.2em;margin:1.6em 0 .4em;
border-bottom:2px solid #e3e8ef;padding-bottom:.2em}
.lead{font-size:1.05em;color:#39475a;margin:.3em 0 1em}
.facts{display:flex;flex-wrap:wrap;gap:10px;margin:12px 0}
.fact{background:#eef4fb;border-radius:8px;padding:8px 14px;min-width:120px}
.fact b{display:block;font-size:1.35em;color:#1f6fb2}.fact span{font-size:.85em;color:#4a5a6e}
.ok{color:#217a3c;font-weight:600}.bad{color:#b3261e;font-weight:600}
img{max-width:100%;height:auto;display:block;margin:8px 0}
table{border-collapse:collapse;font-size:.9em;margin:8px 0}
th,td{border-bottom:1px solid #e3e8ef;padding:4px 10px;text-align:right}
th:nth-child(2),td:nth-child(2){text-align:left}th{background:#f0f3f7}
pre{background:#f6f8fa;border:1px solid #e3e8ef;border-radius:6px;padding:10px;overflow:auto;
font-size:.8em;max-height:360px}
.narration p{margin:.35em 0}.note{color:#6b5b00;background:#fff8d6;padding:6px 10px;
border-radius:6px;font-size:.9em}
h3{font-size:1em;margin:1.1em 0 .2em}figure{margin:0}
.shots{display:grid;grid-template-columns:1fr 1fr;gap:10px}
figcaption{font-size:.85em;color:#4a5a6e}
footer{margin-top:2em;font-size:.8em;color:#6a7685}
"""


def _kind(doc, path):
    schema = doc.get("schema") if isinstance(doc, dict) else None
    if schema == "deductive-fold/plan":
        return "plan"
    if schema == "deductive-fold/execution":
        return "execution"
    raise SchemaError(f"expected a plan (deductive-fold/plan) or an execution "
                      f"(deductive-fold/execution), found {schema!r}", path)


def read_artifact(path):
    """("plan", Plan) or ("execution", Execution) of ``path`` (SchemaError otherwise)."""
    text = read_text(path, "file", SchemaError)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SchemaError(f"not valid JSON: {json_error(exc)}", path, exc.lineno) from None
    kind = _kind(doc, path)
    if kind == "plan":
        from ..planner.plan import load_plan
        return kind, load_plan(path)
    from ..execute import load_execution
    return kind, load_execution(path)


def render(title, parts):
    """The page: ``parts`` are (section id, heading, inner HTML)."""
    body = "\n".join(f'<section id="{sid}">' + (f"<h2>{html.escape(h)}</h2>" if h else "")
                     + inner + "</section>" for sid, h, inner in parts)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{html.escape(title)}</title><style>{CSS}</style></head>"
            f"<body><main>\n{body}\n<footer>Written by deductive-fold report. Pictures "
            "and charts are embedded; the PDDL files are beside this page.</footer>"
            "</main></body></html>\n")


def write_report(artifact, out, garment="t-shirt", seed=0, progress=False):
    """Write the report of ``artifact`` (a plan.json or execution.json) to ``out`` and
    the PDDL it validates in to ``<out stem>_pddl/``; returns what was written."""
    out = check_output_file(out)          # before anything is written (the PDDL first)
    kind, obj = read_artifact(artifact)
    pddl_dir = check_output_dir(out.with_name(out.stem + "_pddl"))
    if kind == "plan":
        title, parts, info = sections.plan_sections(obj, garment, seed, pddl_dir, out.parent)
    else:
        title, parts, info = sections.execution_sections(obj, pddl_dir, out.parent)
    atomic_write_text(out, render(title, parts))
    return {"kind": kind, "artifact": str(artifact), "html": str(out),
            "sections": [sid for sid, _, _ in parts], **info}

"""The report: a plan or an execution as one self-contained HTML page a person opens.

    from deductive_fold.report import write_report
    write_report("outputs/plan.json", "outputs/report.html")

Its sections come from what the artifact holds (``sections.py``); pictures and charts are
embedded as data URIs (``charts.py``, ``pictures.py``), so the page needs nothing else.
Beside the page, ``<stem>_pddl/`` holds the domain, problem and plan it validates in.
"""

from .page import write_report  # noqa: F401

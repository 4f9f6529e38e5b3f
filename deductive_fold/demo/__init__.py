"""The main job (``make demo`` / ``deductive-fold demo``): every stage on the bundled data.

    from deductive_fold.demo import run_demo
    lines, data = run_demo("outputs", seed=0)

Each stage is a module of this package with ``stage(ctx) -> (lines, data)``; ``ctx``
carries what earlier stages made (the table, the split, models) and the output directory.
The demo sits above the stages it runs, so they never import it.
"""

from .run import STAGES, SUMMARY_SCHEMA, run_demo  # noqa: F401

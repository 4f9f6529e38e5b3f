"""What every verb shares: the list of verbs, their help layout (a description and
examples), the --json and --no-progress flags, JSON output, and the rules for outputs and
model files.

Conventions (README, "Conventions"):

- ``-o/--out FILE`` names every output file, ``--out-dir DIR`` every output folder, and
  ``--X-dir DIR`` a further folder of a verb (``--debug-dir``, ``--pictures-dir``);
- a state is ``--from REF`` (a state V:F of the data) or ``--fluents`` (its fluent values);
  fluent names are ``--X-fluents NAME ...``;
- outputs go under ``outputs/`` unless the user names another place, and a default output
  that already exists is replaced only when the user names it;
- verbs that need a model take it by path, by default the file its learning verb writes.
"""

import argparse
import json
import sys
import textwrap
from pathlib import Path

from ..errors import EXIT_CODES, DataError

OUTPUTS = Path("outputs")
UTILITY_FILE = OUTPUTS / "utility.json"        # what `learn` writes by default
OPERATORS_FILE = OUTPUTS / "operators.json"    # what `operators learn` writes by default

# (group, [(verb, module of deductive_fold.cli that registers it, one-line help)]), in the
# order a user meets them; `deductive-fold --help` lists them so.
VERBS = [
    ("the main job", [
        ("demo", "demo", "run every stage on the bundled data (what `make demo` runs)")]),
    ("WHY: the utility, learned from ranked demonstrations", [
        ("learn", "utility", "learn the utility from ranked demonstrations"),
        ("utility", "utility", "the utility of a state (V:F, V:F>V:F, or --fluents)"),
        ("evaluate", "utility", "held-out violations, pairwise accuracy, Kendall tau"),
        ("evaluate-preferences", "utility", "compare the utility with human judgements"),
        ("plot", "utility", "figures of a utility: lambdas, pursuit, MDS landscape")]),
    ("HOW: operators from fluent changes, the numeric PDDL domain", [
        ("operators", "operators", "operators: learn, show, evaluate, plot"),
        ("domain", "domain", "write domain.pddl/problem.pddl (and solve with ENHSP)")]),
    ("SEE and WORLD: perception, the simulated cloth world", [
        ("extract", "extract", "fluents of point clouds, RGB-D frames and recordings"),
        ("simulate", "simulate", "fold a simulated garment and render its RGB-D recording"),
        ("garments", "simulate", "the simulated garment kinds and fold primitives")]),
    ("PLAN and EXPLAIN", [
        ("plan", "plan", "the folds of highest utility from a state (plan.json)"),
        ("execute", "execute", "carry out a plan in the cloth world, closed loop "
                               "(execution.json)"),
        ("why", "narrate", "why the plan: utility gains and their top contributors"),
        ("how", "narrate", "how the plan: each step's precondition and effect"),
        ("why-not", "narrate", "why not another operator at a step: the contrast"),
        ("report", "report", "a plan or execution as one HTML page to open in a browser")]),
    ("WHAT: the simulated two-arm robot", [
        ("ground", "robot", "ground a plan's steps on the robot: IK, OMPL legs "
                            "(grounded.json)"),
        ("what", "robot", "what the robot does at each step: arms, grasps, motion, outcome"),
        ("gains", "robot", "predicted vs actual utility gain per step (the paper's Fig. 5)")]),
]
SHORT_HELP = {name: short for _, verbs in VERBS for name, _, short in verbs}


def exit_code_lines():
    return [f"  {code:<3} {what}" for code, what in EXIT_CODES.items()]


class HelpFormatter(argparse.HelpFormatter):
    """Fills prose paragraphs to the terminal; keeps indented lines (examples) as written."""

    def _fill_text(self, text, width, indent):
        out = []
        for para in text.split("\n\n"):
            if para.startswith(" ") or "\n " in para:
                out.append("\n".join(indent + line for line in para.splitlines()))
            else:
                out.append(textwrap.fill(" ".join(para.split()), width, break_on_hyphens=False,
                                         initial_indent=indent, subsequent_indent=indent))
        return "\n\n".join(out)


# The exit codes a verb can return besides 0 and 2 (errors.EXIT_CODES): 3 where it plans or
# grounds (no plan, no motion), 4 where a time limit can run out, 5 where some inputs of a
# batch can fail while the rest are written.
VERB_CODES = {"plan": (3, 4), "domain": (3, 4), "execute": (3,), "ground": (3, 4),
              "what": (3, 4), "extract": (5,), "simulate": (5,)}


def add_verb(sub, name, description, examples, short=None):
    """A verb's parser: its one-line help (from VERBS unless ``short``), its description,
    and an epilog of examples (each a command line, a comment after two spaces and #) and
    of the exit codes it can return (``VERB_CODES``)."""
    lines = "\n".join(f"  {e}" for e in examples)
    mine = (0, 2, *VERB_CODES.get(name, ()))
    codes = ", ".join(f"{c} {w.split(':')[0].split(' (')[0]}" for c, w in EXIT_CODES.items()
                      if c in mine)
    return sub.add_parser(name, help=short or SHORT_HELP[name], description=description,
                          epilog=f"examples:\n{lines}\n\nexit codes: {codes} "
                                 "(`deductive-fold --help` lists them all)",
                          formatter_class=HelpFormatter)



def add_json_flag(parser):
    """--json and --no-progress: every verb has both."""
    parser.add_argument("--json", action="store_true", help="print machine-readable JSON")
    parser.add_argument("--no-progress", action="store_true",
                        help="show no progress bars (they go to stderr; --json hides them too)")


def add_cluster_flags(parser, units, strict=None):
    """--workers N and --scheduler ADDRESS (where the verb's ``units`` run; README "Large
    corpora"), and --strict with its help when the verb's units may fail one by one."""
    from ..parallel import MAX_WORKERS
    from .options import integer

    g = parser.add_argument_group("Dask cluster (the optional extra deductive-fold[cluster])")
    where = g.add_mutually_exclusive_group()
    where.add_argument("--workers", type=integer(1, MAX_WORKERS), metavar="N",
                       help=f"run the {units} on a local Dask cluster of N worker processes "
                            "(default: one after the other in this process)")
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help=f"run the {units} on the workers of a running Dask scheduler "
                            "(they need this package and the same paths)")
    if strict:
        g.add_argument("--strict", action="store_true", help=strict)


def runner(args):
    """The :class:`deductive_fold.parallel.Runner` of --workers / --scheduler (a context
    manager: the local cluster it starts is closed at the end)."""
    from ..parallel import Runner

    return Runner(getattr(args, "workers", None), getattr(args, "scheduler", None))


def progress(args):
    """True if the verb may show progress bars."""
    return not (getattr(args, "no_progress", False) or getattr(args, "json", False))


def note(args, text):
    """One line for the user that is not the verb's result: on stderr, so that stdout
    (and --json) hold only the result."""
    print(f"deductive-fold {args.command}: note: {text}", file=sys.stderr)


def output_path(value, default, flag="-o"):
    """The path an output goes to: ``value`` if the user named one, else ``default``,
    which must not exist yet (a file the user did not name is never replaced)."""
    if value is not None:
        return Path(value)
    default = Path(default)
    if default.exists():
        raise DataError(f"{default} exists from an earlier run and was not named; give "
                        f"{flag} {default} to replace it, or {flag} with another path")
    return default


def default_outputs_free(paths, flag):
    """A DataError if any of ``paths`` (the default outputs of a verb) exists."""
    taken = [str(p) for p in paths if Path(p).exists()]
    if taken:
        raise DataError(f"{', '.join(taken)} exist(s) from an earlier run and the folder "
                        f"was not named; give {flag} {Path(taken[0]).parent} to replace, or "
                        f"{flag} with another folder")


def _default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"cannot serialise {type(o).__name__}")


def emit(args, text, data):
    """Print ``data`` as JSON under ``--json``, otherwise the human ``text``."""
    if getattr(args, "json", False):
        json.dump(data, sys.stdout, indent=2, default=_default)
        sys.stdout.write("\n")
    else:
        print(text)


def add_figure_args(parser):
    """--format and --dpi of a verb that writes figures."""
    from ..figure_formats import DPI, DPI_RANGE, FORMATS
    from .options import number

    parser.add_argument("--format", choices=list(FORMATS),
                        help="figure format (default: from the file's suffix, else png)")
    parser.add_argument("--dpi", type=number(*DPI_RANGE), default=DPI,
                        help="resolution of raster output (default %(default)g)")


def figure_kwargs(args):
    return {"fmt": args.format, "dpi": args.dpi}

"""``deductive-fold demo``: the main job on the bundled data."""

from .common import add_json_flag, emit
from .options import output_dir, seed


def register(sub):
    p = sub.add_parser(
        "demo", help="run every stage on the bundled data (the main job)",
        description="The main job (what `make demo` runs): learn the utility and the "
                    "operators on the paper's 30/15 split of the bundled data, measure the "
                    "real Kinect cloud, simulate demonstrations, write the PDDL domain, solve "
                    "the test videos' tasks with ENHSP, plan and narrate; every artifact and "
                    "figure goes under --out and the printed summary into summary.json.")
    p.add_argument("--out", default="outputs", type=output_dir,
                   help="output directory (default: outputs)")
    p.add_argument("--seed", type=seed, default=0,
                   help="seed of the models, the simulation and the embeddings (default 0)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    add_json_flag(p)
    p.set_defaults(func=cmd_demo)


def cmd_demo(args):
    from ..demo import run_demo

    lines, data = run_demo(args.out, args.seed, progress=not (args.no_progress or args.json))
    emit(args, "\n".join(lines), data)

"""``deductive-fold demo``: the main job on the bundled data."""

from .common import OUTPUTS, add_json_flag, add_verb, default_outputs_free, emit, progress
from .options import output_dir, seed


def register(sub):
    p = add_verb(
        sub, "demo",
        "The main job (what `make demo` runs): learn the utility and the operators on the "
        "paper's 30/15 split of the bundled data, measure the real Kinect cloud, simulate "
        "demonstrations, write the PDDL domain, solve the test videos' tasks with ENHSP, "
        "plan, narrate and write a report; every artifact and figure goes under --out-dir "
        "and the printed summary into summary.json.",
        ["deductive-fold demo --out-dir outputs",
         "deductive-fold demo --out-dir outputs/seed1 --seed 1 --json"])
    p.add_argument("--out-dir", metavar="DIR", type=output_dir,
                   help=f"folder of every output (default: {OUTPUTS}; an earlier run's files "
                        "there are replaced only when it is named)")
    p.add_argument("--seed", type=seed, default=0,
                   help="seed of the models, the simulation and the embeddings (default 0)")
    add_json_flag(p)
    p.set_defaults(func=cmd_demo)


def cmd_demo(args):
    from ..demo import run_demo

    out = args.out_dir
    if out is None:
        out = OUTPUTS
        default_outputs_free([out / "summary.json"], "--out-dir")
    lines, data = run_demo(out, args.seed, progress=progress(args))
    emit(args, "\n".join(lines), data)

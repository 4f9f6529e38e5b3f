"""Run the demo's stages in order, collect their lines and data, write ``summary.json``."""

from pathlib import Path

from tqdm import tqdm

from ..artifacts import write_json
from ..datasets import load_segments, load_table, paper_split
from . import operators, perception, plan, utility, world

SUMMARY_SCHEMA = "deductive-fold/demo-summary"

STAGES = [("utility", utility.stage), ("perception", perception.stage), ("world", world.stage),
          ("operators", operators.stage), ("plan", plan.stage)]


def run_demo(out_dir="outputs", seed=0, progress=True):
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = load_table()
    train, test = paper_split(table)
    ctx = {"table": table, "segments": load_segments(), "train": train, "test": test,
           "out": out, "seed": seed}
    lines, data = [f"deductive-fold demo on the bundled data: {len(table.video_ids())} videos, "
                   f"{len(table)} key frames, {table.n_fluents} fluents"], {}
    for name, stage in tqdm(STAGES, desc="demo", disable=not progress, leave=False):
        stage_lines, stage_data = stage(ctx)
        lines += stage_lines
        data[name] = stage_data
    summary = write_json(out / "summary.json", {"seed": seed, "stages": data}, SUMMARY_SCHEMA, 1)
    lines.append(f"summary -> {summary}")
    return lines, data

"""Do simulated demonstrations look like the real ones?

Random t-shirt demonstrations are rendered by the virtual camera (one frame per state),
passed through the perception extractor exactly as a real recording would be, and the
fluents of their initial and final states are set against those of the real
``fluents.dat``: per fluent the real and simulated min/max and the share of simulated
values inside the real range. The utility learned from the real data should rank each
simulated final state above its initial state.
"""

import tempfile
from pathlib import Path

import numpy as np

from .camera import VirtualCamera, write_recording
from .demos import random_demonstrations


def simulate_table(n, garment="t-shirt", seed=0, camera=None, workdir=None, progress=False,
                   extractor=None):
    """Render ``n`` random demonstrations of ``garment`` and extract their fluents.

    Returns ``(table, demos)``: a FluentTable with videos 1..n (one row per state, in
    order) and the Demonstrations. Recordings go to ``workdir`` (kept) or a temporary
    directory (removed).
    """
    from ..perception.extract import FluentExtractor, extract_table

    camera = camera or VirtualCamera()
    demos = random_demonstrations(n, garment, seed)
    seeds = np.random.SeedSequence(seed).spawn(n)
    with tempfile.TemporaryDirectory(prefix="deductive-fold-sim-") as tmp:
        root = Path(workdir) if workdir is not None else Path(tmp)
        paths = []
        iterator = enumerate(demos)
        if progress:
            from tqdm.auto import tqdm
            iterator = tqdm(iterator, total=n, desc="simulate", unit="demo", leave=False)
        for i, demo in iterator:
            path = root / f"demo_{i + 1:03d}"
            write_recording(path, demo.states, camera,
                            seed=int(seeds[i].generate_state(1)[0]),
                            metadata={"demonstration": demo.to_dict()}, overwrite=True)
            paths.append(path)
        table, _, _, _ = extract_table(paths, extractor or FluentExtractor(), keyframes="all",
                                       progress=progress)
    return table, demos


def _ends(table):
    return table.values[table.initial_rows()], table.values[table.final_rows()]


def range_comparison(real, sim):
    """Per fluent: real and simulated (min, max) of initial and final states, and the
    share of simulated values inside the real range."""
    ri, rf = _ends(real)
    si, sf = _ends(sim.select_fluents(real.fluent_names))
    rows = []
    for j, name in enumerate(real.fluent_names):
        row = {"fluent": name}
        for tag, r, s in (("initial", ri[:, j], si[:, j]), ("final", rf[:, j], sf[:, j])):
            lo, hi = float(r.min()), float(r.max())
            row[tag] = {"real": [lo, hi], "simulated": [float(s.min()), float(s.max())],
                        "real_median": float(np.median(r)),
                        "simulated_median": float(np.median(s)),
                        "inside": float(np.mean((s >= lo) & (s <= hi)))}
        rows.append(row)
    return rows


def format_range_table(rows):
    """The comparison as a plain-text table."""
    from ..text import format_table

    def rng(v):
        return f"{v[0]:8.3f} {v[1]:8.3f}"

    body = [[r["fluent"], rng(r["initial"]["real"]), rng(r["initial"]["simulated"]),
             f"{100 * r['initial']['inside']:.0f}%", rng(r["final"]["real"]),
             rng(r["final"]["simulated"]), f"{100 * r['final']['inside']:.0f}%"]
            for r in rows]
    return format_table(["fluent", "real initial min max", "sim initial min max", "in",
                         "real final min max", "sim final min max", "in"], body)


def ranking_agreement(model, sim):
    """Share of simulated demonstrations whose final state the utility ranks above the
    initial one, and the utility gains."""
    si, sf = _ends(sim.select_fluents(model.fluent_names_))
    gain = model.utility(sf) - model.utility(si)
    return {"agreement": float(np.mean(gain > 0)), "n": int(len(gain)),
            "gains": [float(g) for g in gain]}

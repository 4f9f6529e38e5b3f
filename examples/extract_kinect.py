"""Measure the bundled real Kinect cloud and compare it with the real data's fluents.

    .venv/bin/python examples/extract_kinect.py [--debug-dir outputs/kinect]

The cloud is already segmented (cloth only), which the extractor detects: the table
plane is rebuilt from the cloth's lowest points. The 12 paper fluents are printed beside
the range of each column of fluents.dat, and the cloud's own principal extents beside
width and height.
"""

import argparse

import numpy as np

from deductive_fold.datasets import bundled_path, load_table
from deductive_fold.fluents import PAPER_FLUENT_NAMES
from deductive_fold.perception import FluentExtractor, read_cloud
from deductive_fold.text import format_table


def main():
    ap = argparse.ArgumentParser(description="fluents of the bundled Kinect cloud")
    ap.add_argument("--debug-dir", help="also write the debug PNGs here")
    args = ap.parse_args()

    cloud = read_cloud(bundled_path("kinect_cloth.pcd"))
    state = FluentExtractor("all").measure(cloud)
    seg = state.segmentation
    print(f"{len(cloud.points)} points; input taken as {seg.info['mode']} "
          f"({seg.info['reason']}); {seg.info.get('support_cells', '-')} grid cells under "
          "the cloth fitted the table plane")

    centred = cloud.points - cloud.points.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    extents = np.ptp(centred @ vt.T, axis=0)
    data = load_table()
    rows = []
    for i, name in enumerate(PAPER_FLUENT_NAMES):
        v = state.fluents[name]
        col = data.values[:, i]
        inside = "yes" if col.min() <= v <= col.max() else "NO"
        ref = {"width": f"{extents[0]:.4f}", "height": f"{extents[1]:.4f}"}.get(name, "")
        rows.append([name, v, float(col.min()), float(np.median(col)), float(col.max()),
                     inside, ref])
    print(format_table(["fluent", "kinect", "data min", "data median", "data max",
                        "in range", "3-D PCA extent"], rows, floatfmt="{:.4f}"))
    print()
    print("dictionary fluents:")
    print(format_table(["fluent", "value"],
                       [[k, v] for k, v in state.fluents.items()
                        if k not in PAPER_FLUENT_NAMES], floatfmt="{:.4f}"))
    if args.debug_dir:
        from deductive_fold.perception.debug import write_debug

        for p in write_debug(state, args.debug_dir, "kinect"):
            print("wrote", p)


if __name__ == "__main__":
    main()

"""The larger fluent dictionary for ranking pursuit (issue 5, step 5): 14 fluents beyond
the paper's 12, each registered with a name, unit and one-line description.

All are measured on the same segmentation, alignment and 100x100 mask as the paper's 12.
The mask is stretched (see ``mask.py``) but carries its pixel size, so areas, lengths and
the rotational symmetry are measured in metres, not in stretched pixels.
"""

import numpy as np

from ..fluents import PAPER_FLUENT_NAMES, register_fluent

LAYER_THICKNESS = 0.005   # m, one folded layer of t-shirt cotton including the air in it
ENTROPY_BIN = 0.005       # m, height bin of the wrinkle entropy
SYMMETRY_ANGLES = 36      # candidate mirror axes for best_symmetry, 5 degrees apart

DICTIONARY_FLUENTS = [
    register_fluent("area", "m^2", "area of the cloth's silhouette on the table"),
    register_fluent("aspect_ratio", "", "width over height of the aligned cloth"),
    register_fluent("squareness", "", "share of the aligned bounding box covered by cloth "
                    "(mask fill), in [0, 1]"),
    register_fluent("solidity", "", "silhouette area over the area of its convex hull, "
                    "in [0, 1]"),
    register_fluent("best_symmetry", "", "best mirror symmetry over axes through the "
                    "centroid at any angle: share of cloth whose mirror image is cloth"),
    register_fluent("outer_box_area", "m^2", "area of the aligned bounding box "
                    "(width x height)"),
    register_fluent("inner_box_area", "m^2", "area of the largest axis-aligned rectangle "
                    "inside the aligned silhouette"),
    register_fluent("layer_count", "layers", "estimated number of cloth layers: mean "
                    "height over a 5 mm layer, at least 1"),
    register_fluent("wrinkle_entropy", "bits", "Shannon entropy of the cloth's heights "
                    "in 5 mm bins; 0 for a flat cloth"),
    register_fluent("mean_height", "m", "mean height of the cloth surface above the table"),
    register_fluent("roughness", "m", "standard deviation of the cloth's heights"),
    register_fluent("perimeter", "m", "length of the silhouette's outline"),
    register_fluent("compactness", "", "4 pi area / perimeter^2 of the silhouette; 1 for "
                    "a disc"),
    register_fluent("elongation", "", "minor over major principal spread (sqrt of the "
                    "PCA variance ratio), in (0, 1]"),
]
DICTIONARY_FLUENT_NAMES = [s.name for s in DICTIONARY_FLUENTS]
ALL_FLUENT_NAMES = PAPER_FLUENT_NAMES + DICTIONARY_FLUENT_NAMES


def largest_inner_rectangle(binary):
    """(rows, cols) of the largest all-true axis-aligned rectangle of a boolean image.

    The classic histogram method, vectorised: ``run[r, c]`` is the number of true pixels
    ending at row r in column c; for each window width w the best rectangle with its
    bottom on row r is w * min(run over the window). The loop is over widths (<= 100),
    each step a whole-array operation.
    """
    b = np.asarray(binary, bool)
    if not b.any():
        return 0, 0
    c = np.cumsum(b, axis=0)
    reset = np.maximum.accumulate(np.where(b, 0, c), axis=0)
    run = c - reset
    best, best_shape = 0, (0, 0)
    window_min = run.copy()
    n_cols = b.shape[1]
    for w in range(1, n_cols + 1):
        if w > 1:
            window_min = np.minimum(window_min[:, :-1], run[:, w - 1:])
        top = int(window_min.max())
        if top * n_cols <= best:      # wider windows cannot be taller: nothing better left
            break
        if top * w > best:
            best, best_shape = top * w, (top, w)
    return best_shape


def best_mirror_symmetry(cloth_mask, n_angles=SYMMETRY_ANGLES, max_pixels=1500):
    """Max over mirror axes through the centroid of the share of cloth mapped onto cloth.

    Mirrors are taken in metres (the mask's pixel size undoes the stretch); at most
    ``max_pixels`` foreground pixels (every k-th) are mirrored, all angles at once.
    """
    _, _, x, y = cloth_mask.pixel_centres()
    if len(x) == 0:
        return 0.0
    if len(x) > max_pixels:
        step = int(np.ceil(len(x) / max_pixels))
        x, y = x[::step], y[::step]
    cx, cy = x.mean(), y.mean()
    dx, dy = (x - cx).astype(np.float32), (y - cy).astype(np.float32)
    theta = np.arange(n_angles) * (np.pi / n_angles)
    c2 = np.cos(2 * theta).astype(np.float32)[:, None]
    s2 = np.sin(2 * theta).astype(np.float32)[:, None]
    size = cloth_mask.mask.shape[0]
    fx, fy = np.float32(1 / cloth_mask.pixel[0]), np.float32(1 / cloth_mask.pixel[1])
    # reflection across the line at angle theta: (dx, dy) -> (c2 dx + s2 dy, s2 dx - c2 dy)
    col = (c2 * dx + s2 * dy) * fx + np.float32((cx - cloth_mask.origin[0]) * fx)
    row = np.float32((cloth_mask.origin[1] - cy) * fy) - (s2 * dx - c2 * dy) * fy
    inside = (col >= 0) & (col < size) & (row >= 0) & (row < size)
    flat = np.where(inside, row.astype(np.int32) * size + col.astype(np.int32), 0)
    hit = (cloth_mask.mask.reshape(-1) > 0)[flat] & inside
    return float(hit.mean(axis=1).max())


def inner_box_pixels(mask, max_side=50):
    """(rows, cols) of the largest inner rectangle, in pixels of ``mask``.

    Searched on a copy shrunk to at most ``max_side`` pixels a side where a coarse pixel
    counts only if fully covered, so the rectangle found is always inside the cloth.
    """

    h, w = mask.shape
    fy, fx = max(1, int(np.ceil(h / max_side))), max(1, int(np.ceil(w / max_side)))
    if fy == 1 and fx == 1:
        return largest_inner_rectangle(mask > 0)
    pad = np.zeros((fy * int(np.ceil(h / fy)), fx * int(np.ceil(w / fx))), np.uint8)
    pad[:h, :w] = (mask > 0)
    coarse = pad.reshape(pad.shape[0] // fy, fy, pad.shape[1] // fx, fx).min(axis=(1, 3))
    r, c = largest_inner_rectangle(coarse > 0)
    return r * fy, c * fx


def _outline(cloth_mask):
    import cv2

    contours, _ = cv2.findContours(cloth_mask.mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    return contours


def dictionary_fluents(heights, alignment, cloth_mask, segmented=False,
                       layer_thickness=LAYER_THICKNESS, entropy_bin=ENTROPY_BIN):
    """The 14 dictionary fluents as a dict name -> float.

    ``segmented``: heights were measured from the cloth's own lowest points (input
    without a table), so the bottom layer sits at height 0 and counts as one layer.
    """
    import cv2

    m = cloth_mask.binary
    px, py = cloth_mask.pixel
    n_pix = int(m.sum())
    area = n_pix * px * py
    width, height = alignment.width, alignment.height
    contours = _outline(cloth_mask)
    perimeter = 0.0
    hull_pixels = n_pix
    if contours:
        scale = np.array([px, py])
        perimeter = float(sum(cv2.arcLength((c.reshape(-1, 2) * scale).astype(np.float32)
                                            .reshape(-1, 1, 2), True) for c in contours))
        hull = cv2.convexHull(np.vstack(contours))
        hull_img = np.zeros_like(cloth_mask.mask)
        cv2.fillConvexPoly(hull_img, hull, 255)
        hull_pixels = max(int(np.count_nonzero(hull_img | cloth_mask.mask)), 1)
    rows, cols = inner_box_pixels(cloth_mask.mask)
    h = np.maximum(np.asarray(heights, float), 0.0)
    mean_h = float(h.mean())
    layers = (1.0 + mean_h / layer_thickness) if segmented else mean_h / layer_thickness
    n_bins = max(int(np.ceil((h.max() + 1e-12) / entropy_bin)), 1)
    counts = np.bincount(np.minimum((h / entropy_bin).astype(np.int64), n_bins - 1))
    p = counts[counts > 0] / len(h)
    entropy = float(-(p * np.log2(p)).sum()) + 0.0
    var = alignment.variances
    values = {
        "area": area,
        "aspect_ratio": width / height if height > 0 else 0.0,
        "squareness": n_pix / m.size,
        "solidity": min(n_pix / hull_pixels, 1.0),
        "best_symmetry": best_mirror_symmetry(cloth_mask),
        "outer_box_area": width * height,
        "inner_box_area": rows * cols * px * py,
        "layer_count": max(layers, 1.0),
        "wrinkle_entropy": entropy,
        "mean_height": mean_h,
        "roughness": float(h.std()),
        "perimeter": perimeter,
        "compactness": 4 * np.pi * area / perimeter ** 2 if perimeter > 0 else 0.0,
        "elongation": float(np.sqrt(max(var[1], 0.0) / var[0])) if var[0] > 0 else 0.0,
    }
    return {k: float(v) for k, v in values.items()}

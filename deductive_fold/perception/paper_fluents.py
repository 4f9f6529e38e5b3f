"""The 12 fluents of the real data (``data/cloth_folding/README.md``), exactly as defined.

- thickness: max height of a cloth point above the table plane (m);
- width, height: extents along the first and second principal axes of the aligned
  cloth (m);
- x_symmetry: pixels of the upper half (rows 0..49) of the 100x100 mask equal to their
  mirror across the horizontal axis (row 99 - r), divided by 100*100: in [0, 0.5];
- y_symmetry: likewise, left half (columns 0..49) against column 99 - c;
- hu1..hu4: -sign(h) * log10(abs(h)), h = ``cv2.HuMoments(cv2.moments(mask))``;
- hu5..hu7: log10(abs(h)).

"Equal" counts both cloth-cloth and background-background pairs, which is what puts a
real t-shirt at 0.35..0.49. The mask is 0/255 (OpenCV's 8-bit convention) and not
binarised by ``cv2.moments``; the Hu moments are therefore those of intensity 255, as in
the real data (hu1 of a square: -log10(1/(6*255)) = 3.185).

A Hu moment that is exactly zero has no logarithm: a perfectly symmetric mask (a
filled rectangle) has vanishing odd moments. Each magnitude is floored at ``HU_FLOOR``,
the size of that moment for one pixel of asymmetry in a filled 100x100 mask (a corner
pixel cleared: 4e-14, 7e-17, 7e-18, 2e-34, 1e-24 for moments 2-6; moment 7 takes
moment 5's, being of the same degree), i.e. the resolution of the mask. A perfect
rectangle thus reads hu2..hu7 = 14, 17, 18, -35, -25, -35; the real data's extremes
are 11.6, 14.9, 16.9, -31.9, -22.4, -31.7.
"""

import numpy as np

from ..fluents import PAPER_FLUENT_NAMES

HU_FLOOR = np.array([1e-6, 1e-14, 1e-17, 1e-18, 1e-35, 1e-25, 1e-35])


def hu_moments(mask):
    """OpenCV's 7 Hu moments of a 0/255 mask (raw, not log-scaled)."""
    import cv2

    return cv2.HuMoments(cv2.moments(np.ascontiguousarray(mask, dtype=np.uint8))).reshape(7)


def log_hu(h):
    """The real data's scaling: -sign(h) log10|h| for moments 1-4, log10|h| for 5-7."""
    h = np.asarray(h, float).reshape(7)
    mag = np.log10(np.maximum(np.abs(h), HU_FLOOR))
    out = np.empty(7)
    out[:4] = -np.where(h[:4] < 0, -1.0, 1.0) * mag[:4]
    out[4:] = mag[4:]
    return out


def mirror_symmetries(mask):
    """(x_symmetry, y_symmetry) of a square mask, as the real data defines them."""
    m = np.asarray(mask) > 0
    n_rows, n_cols = m.shape
    total = float(m.size)
    top = m[: n_rows // 2]
    x_sym = np.count_nonzero(top == m[::-1][: n_rows // 2]) / total
    left = m[:, : n_cols // 2]
    y_sym = np.count_nonzero(left == m[:, ::-1][:, : n_cols // 2]) / total
    return x_sym, y_sym


def paper_fluents(heights, alignment, cloth_mask):
    """The 12 fluents, in the order of ``fluents.dat``, as a dict name -> float."""
    x_sym, y_sym = mirror_symmetries(cloth_mask.mask)
    values = [float(np.max(heights)), alignment.width, alignment.height, x_sym, y_sym,
              *log_hu(hu_moments(cloth_mask.mask))]
    return dict(zip(PAPER_FLUENT_NAMES, (float(v) for v in values)))

"""The 100x100 mask of the aligned cloth (paper section 5, step 4).

How the mask is made
    The aligned cloth points (x along the first principal axis, y along the second) are
    binned into a 100x100 grid that spans their bounding box: columns cover
    [min x, max x], rows cover [max y, min y] (row 0 at the top, +y up). The mask is
    **stretched**: one pixel is width/100 by height/100 metres, so the cloth's box fills
    the image whatever its aspect ratio. Gaps between points are closed with a rectangle
    ``CLOSING_SPACINGS`` = 2.5 point spacings across (in metres, so in pixels it is anisotropic),
    then holes are filled (the camera sees the cloth from above: a hole is missing data,
    not a hole in the cloth) and specks of stray points (pieces under 2 % of the largest
    piece) are dropped. Pixels are 0 or 255, as an 8-bit OpenCV mask. The extractor then
    drops the stray points themselves and measures again, so that one stray point cannot
    stretch the box (width, height) or lift the thickness.

Why stretched
    It reproduces the real data. Hu moment 1 of a filled rectangle is
    -log10((a/b + b/a) / (12 * 255)): 3.185 for a square, 2.963 for a 3:1 rectangle if the
    aspect ratio were kept (2.77 for 5:1). In ``fluents.dat`` hu1 stays in 3.02..3.19
    although width/height reaches 5.7 (video 1, frame 23: 0.680 m x 0.227 m,
    hu1 = 3.175; the 34 key frames with aspect >= 3 have hu1 >= 3.167), which only a
    stretched mask gives; the factor 255 (intensity of the
    mask) is what puts hu1 near 3.1 rather than 0.78. ``stretch=False`` (square box of
    side max(width, height), cloth centred) is kept to show the difference.

The pixel size (metres per pixel along x and y) travels with the mask so that areas,
perimeters and metric symmetries can be measured on it.
"""

from dataclasses import dataclass

import numpy as np

MASK_SIZE = 100
SPECK_SHARE = 0.02
CLOSING_SPACINGS = 2.5   # closing rectangle, in point spacings (scan lines leave 2x gaps)


@dataclass
class ClothMask:
    mask: np.ndarray          # (size, size) uint8, 0 or 255
    pixel: tuple              # (metres per column, metres per row)
    origin: tuple             # (x of column 0's left edge, y of row 0's top edge), metres
    spacing: float            # estimated point spacing, metres
    stretched: bool
    point_kept: np.ndarray = None   # (N,) False for points that fell in a dropped speck

    @property
    def binary(self):
        return self.mask > 0

    def pixel_centres(self):
        """(rows, cols) of foreground pixels and their aligned (x, y) in metres."""
        r, c = np.nonzero(self.mask)
        x = self.origin[0] + (c + 0.5) * self.pixel[0]
        y = self.origin[1] - (r + 0.5) * self.pixel[1]
        return r, c, x, y


def point_spacing(x, y):
    """Typical distance between neighbouring points, from the area a coarse grid covers."""
    x0, y0 = x.min(), y.min()
    c0 = max(float(max(x.max() - x0, y.max() - y0)) / 64.0, 1e-9)
    gx = ((x - x0) / c0).astype(np.int64)
    gy = ((y - y0) / c0).astype(np.int64)
    grid = np.zeros((int(gx.max()) + 1, int(gy.max()) + 1), bool)
    grid[gx, gy] = True
    return float(np.sqrt(np.count_nonzero(grid) * c0 * c0 / len(x)))


def cloth_mask(x, y, size=MASK_SIZE, stretch=True, spacing=None) -> ClothMask:
    """Rasterise aligned cloth points into a ``size`` x ``size`` 0/255 mask (see module doc)."""
    import cv2

    x, y = np.asarray(x, float), np.asarray(y, float)
    lo = np.array([x.min(), y.min()])
    hi = np.array([x.max(), y.max()])
    ext = np.maximum(hi - lo, 1e-9)
    if not stretch:
        side = ext.max()
        mid = (lo + hi) / 2
        lo, ext = mid - side / 2, np.array([side, side])
    pix = ext / size
    if spacing is None:
        spacing = point_spacing(x, y)
    col = np.clip(((x - lo[0]) * (1.0 / pix[0])).astype(np.int64), 0, size - 1)
    row = np.clip(((lo[1] + ext[1] - y) * (1.0 / pix[1])).astype(np.int64), 0, size - 1)
    occ = np.zeros((size, size), np.uint8)
    occ[row, col] = 255
    kx, ky = (int(np.ceil(CLOSING_SPACINGS * spacing / p)) | 1 for p in pix)
    kx, ky = min(max(kx, 1), 2 * size + 1), min(max(ky, 1), 2 * size + 1)
    if kx > 1 or ky > 1:
        pad = max(kx, ky)
        big = cv2.copyMakeBorder(occ, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=0)
        kernel = np.ones((ky, kx), np.uint8)
        big = cv2.morphologyEx(big, cv2.MORPH_CLOSE, kernel)
        occ = np.ascontiguousarray(big[pad:-pad, pad:-pad])
    contours, _ = cv2.findContours(occ, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    filled = np.zeros_like(occ)
    cv2.drawContours(filled, contours, -1, 255, thickness=cv2.FILLED)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(filled, connectivity=8)
    if n > 2:   # drop specks (stray points) under SPECK_SHARE of the largest piece
        area = stats[1:, cv2.CC_STAT_AREA]
        keep = np.r_[False, area >= SPECK_SHARE * area.max()]
        filled = np.where(keep[labels], np.uint8(255), np.uint8(0))
    return ClothMask(filled, (float(pix[0]), float(pix[1])),
                     (float(lo[0]), float(lo[1] + ext[1])), float(spacing), bool(stretch),
                     filled[row, col] > 0)

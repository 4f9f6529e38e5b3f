"""Alignment (paper section 5, step 3): the cloth in its own principal axes on the table.

Cloth points are projected onto the table plane and a 2-D PCA of the projections gives
the axes: x along the first principal axis (the larger spread), y along the second.
Each point is weighted by the area it stands for (one over the number of points in its
cell of a 64-cell grid), so that the axes are those of the cloth's area: a tilted camera
samples the near side of the cloth more densely, which would turn the axes of a
nearly square garment. For a top-down view the weights are all about equal.
Width and height are the extents (max - min) along x and y, as the real data's
extractor measured them ("after aligning the cloth cloud to its principal axes").

Where the two spreads are nearly equal, the principal axes are not defined by the cloth:
a folded stack about as wide as it is high has its PCA turned by up to 10 degrees from
one camera frame to the next, and the extents along a square turned by 10 degrees are 17%
longer than its sides (its mirror symmetries fall with it). There the sides of the
cloth's minimum-area bounding rectangle (OpenCV's ``minAreaRect``) decide instead: the
axes turn from the PCA's towards the rectangle side nearest to them by a weight that rises
linearly from 0, at a ratio of the smaller spread to the larger of ``ISOTROPY[0]``, to 1
at ``ISOTROPY[1]`` and above. An elongated cloth keeps its principal axes (its PCA is
steady, and its rectangle hangs on the few points at its ends); the change is continuous
in the cloth's shape.

The sign of each axis is fixed so that the cloth's third moment along it is not negative
(its longer tail points to +x, +y): the same cloth gives the same aligned picture however
the camera or the PCA happened to orient it. Symmetries and (log-|.|) Hu moments do not
depend on this choice; the learned mask components and the debug pictures do.
"""

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import DataError


@dataclass
class Alignment:
    origin: np.ndarray        # (3,) cloth centroid projected on the plane (camera frame)
    axes: np.ndarray          # (2, 3) unit x and y axes in the camera frame, on the plane
    normal: np.ndarray        # (3,) table normal (up, towards the camera)
    x: np.ndarray             # (N,) aligned coordinate along the first principal axis, m
    y: np.ndarray             # (N,) along the second
    variances: np.ndarray     # (2,) principal spreads, larger first (PCA eigenvalues), m^2
    spacing: float = None     # typical distance between neighbouring points, m

    @property
    def xy(self):
        return np.column_stack([self.x, self.y])

    @property
    def width(self):
        return float(self.x.max() - self.x.min())

    @property
    def height(self):
        return float(self.y.max() - self.y.min())


AREA_GRID = 64   # cells along the longer side of the grid that equalises point density
# ratios of the smaller principal spread to the larger between which the axes turn from
# the PCA's to the minimum-area rectangle's sides (weight 0 below the first, 1 above the
# second)
ISOTROPY = (0.6, 0.8)


def rectangle_weight(ratio):
    """How far the axes turn to the bounding rectangle's sides, for a spread ratio."""
    lo, hi = ISOTROPY
    return float(np.clip((ratio - lo) / (hi - lo), 0.0, 1.0))


def _turned_to_rectangle(vec, u, v, weight):
    """The PCA axes ``vec`` (columns, in the plane's basis) turned by ``weight`` towards
    the side of the points' minimum-area rectangle nearest to the first axis."""
    if weight <= 0.0:
        return vec
    _, _, deg = cv2.minAreaRect(np.column_stack([u, v]).astype(np.float32))
    first = np.arctan2(vec[1, 0], vec[0, 0])
    # the rectangle's sides lie at deg and deg + 90: the one nearest to the first axis,
    # as a turn from it in [-45, 45] degrees
    turn = (np.radians(deg) - first + np.pi / 4) % (np.pi / 2) - np.pi / 4
    c, s = np.cos(first + weight * turn), np.sin(first + weight * turn)
    return np.array([[c, -s], [s, c]])


def align_to_plane(points, plane, source=None) -> Alignment:
    # 1-D coordinate arrays and BLAS products: numpy reductions over axis 0 of (N, 2)
    # arrays are an order of magnitude slower than these
    pts = np.asarray(points, float)
    e1, e2 = plane.basis()
    u, v = pts @ e1, pts @ e2
    n = len(u)
    # weight each point by the table area it stands for (1 / points in its grid cell), so
    # the PCA is of the cloth's area and not of the camera's sampling density, which
    # varies with distance on a tilted view
    u0, v0 = u.min(), v.min()
    c0 = max(float(max(u.max() - u0, v.max() - v0)) / AREA_GRID, 1e-9)
    gu = ((u - u0) / c0).astype(np.int64)
    gv = ((v - v0) / c0).astype(np.int64)
    cell = gu * (int(gv.max()) + 1) + gv
    counts = np.bincount(cell)
    occupied = int(np.count_nonzero(counts))
    wt = 1.0 / counts[cell]
    wt /= wt.sum()
    cu, cv = wt @ u, wt @ v
    u, v = u - cu, v - cv
    wu, wv = wt * u, wt * v
    cov = np.array([[wu @ u, wu @ v], [wu @ v, wv @ v]])
    w, vec = np.linalg.eigh(cov)            # ascending
    w, vec = w[::-1], vec[:, ::-1].copy()
    if not np.isfinite(w).all() or w[1] <= 1e-12:
        raise DataError("the cloth has no extent on the table (all points on a line)", source)
    vec = _turned_to_rectangle(vec, u, v, rectangle_weight(w[1] / w[0]))
    x = vec[0, 0] * u + vec[1, 0] * v
    y = vec[0, 1] * u + vec[1, 1] * v
    if wt @ (x * x * x) < 0:
        x, vec[:, 0] = -x, -vec[:, 0]
    if wt @ (y * y * y) < 0:
        y, vec[:, 1] = -y, -vec[:, 1]
    axes = np.stack([vec[0, k] * e1 + vec[1, k] * e2 for k in range(2)])
    origin3 = cu * e1 + cv * e2 - plane.offset * plane.normal
    spacing = float(np.sqrt(occupied * c0 * c0 / n))
    return Alignment(origin3, axes, plane.normal.copy(), x, y, w.copy(), spacing)

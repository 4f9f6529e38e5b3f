"""Segmentation (paper section 5, steps 1-2): the table plane, then the cloth on it.

Scene input (table and cloth)
    1. The table is the dominant plane, found by seeded RANSAC (``_ransac``: open3d's
       ``segment_plane`` is not reproducible on ties) on a fixed-size subsample of the
       points (the cost of RANSAC grows with the points scored, not with the answer),
       then refined by least squares on every point within the threshold.
    2. Cloth candidates are the points more than ``height_threshold`` above the table
       (default 5 mm for a cloud, 3 mm on a frame's median-filtered heights; and less
       than ``max_height``, which drops arms and the rest of the room). With
       ``colour=True`` a point also counts when its colour differs from the table's
       (CIE Lab distance from the median table colour > ``colour_threshold``) and it is not
       below the table: a single layer of cloth lies within the sensor noise of the table.
    3. The cloth is the largest cluster of candidates.
       * Unorganised clouds: DBSCAN (open3d ``cluster_dbscan``) with radius ``cluster_eps``.
         It runs on the centres of occupied voxels of edge ``cluster_eps / 2`` and each
         point takes its voxel's label: the same clusters up to half a voxel, at a
         fraction of the cost (all 9034 points of the Kinect cloud: 66 ms -> 3.3 ms).
         ``cluster="grid"`` uses connected components of occupied voxels instead.
       * RGB-D frames (organised): candidates are chosen on the height image after a 5x5
         median filter (sensor noise of a few millimetres would otherwise break a single
         layer of cloth, a few millimetres high, into specks and add specks of table);
         their connected components on the image grid (OpenCV, 8-connected), cut where
         the heights of neighbours jump by more than ``cluster_eps``, are DBSCAN's
         neighbourhood on the pixel grid, and what makes a full 512x424 frame cost
         milliseconds. Heights of the cloth points stay the raw ones.

Already segmented input (cloth only, e.g. the bundled ``kinect_cloth.pcd``)
    There is no table to find; its plane is rebuilt from the cloth's *lowest* points: the
    cloud is gridded on its dominant plane in cells of ``support_cell``, the low
    ``support_quantile`` height of each cell is taken (the cloth surface touching the
    table), and a plane is fitted to those by a RANSAC that penalises cloth below the
    plane (see ``support_plane``) and least squares. Heights are
    measured from it, so thickness is the height of the highest fold above the single
    layer lying on the table. All points (bar stray clusters) are cloth.

``segmented="auto"`` decides per input: the input is taken as a *scene* when the
dominant plane extends beyond ``max_cloth_extent`` (1 m: no garment is that big) or when
its inliers surround the raised cluster on all four sides (table visible around the
cloth, by at least 2 ``cluster_eps``); otherwise as *already segmented*. It errs towards
"segmented" for a small board with something on it; say ``segmented=False`` (CLI
``--scene``) or ``True`` (``--segmented``) when you know.
"""

from dataclasses import dataclass, field

import numpy as np
from sklearn.base import BaseEstimator

from ..errors import DataError
from .io import Observation, backproject, pixel_rays

SEGMENTED_MODES = ("auto", True, False)
# A 5x5 median cuts depth noise about five times, so a frame can be cut lower than a cloud:
# 3 mm keeps a single layer of cloth (the virtual camera's is 5 mm, wrinkles on top) whole
# where 5 mm loses a tenth of it, and the filtered table stays far below 3 mm.
FRAME_HEIGHT_THRESHOLD = 0.003
CLOUD_HEIGHT_THRESHOLD = 0.005
REFINE_POINTS = 20000     # points for the least-squares refit of a RANSAC plane
DECIDE_POINTS = 20000     # plane inliers looked at by the auto scene/segmented rule


@dataclass(frozen=True)
class Plane:
    """``height(p) = normal . p + offset``, positive on the camera's side."""

    normal: np.ndarray
    offset: float

    def height(self, points):
        return np.asarray(points) @ self.normal + self.offset

    def basis(self):
        """Two orthonormal in-plane directions (e1, e2) with e1 x e2 = normal."""
        n = self.normal
        helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e1 = np.cross(helper, n)
        e1 /= np.linalg.norm(e1)
        return e1, np.cross(n, e1)

    def to_list(self):
        return [float(x) for x in self.normal] + [float(self.offset)]


@dataclass
class Segmentation:
    """The cloth found in one observation."""

    points: np.ndarray               # (N, 3) cloth points, camera frame
    heights: np.ndarray              # (N,) height above the table plane, metres
    plane: Plane
    segmented: bool                  # True: input was cloth only, plane from lowest points
    source: str = None
    pixels: np.ndarray = None        # frames: flat pixel index of each cloth point
    candidates: int = 0              # points above the plane before clustering
    plane_inliers: float = 0.0       # share of (sampled) points on the plane
    info: dict = field(default_factory=dict)

    def subset(self, keep):
        """The same segmentation with only the points under ``keep``."""
        return Segmentation(self.points[keep], self.heights[keep], self.plane, self.segmented,
                            self.source, None if self.pixels is None else self.pixels[keep],
                            self.candidates, self.plane_inliers, dict(self.info))


# Column-wise helpers: numpy reductions over axis 0 of (N, 3) arrays are ~10x slower than
# per-column reductions or BLAS products, and these run on every frame.
def _colmin(a):
    return np.array([a[:, k].min() for k in range(a.shape[1])])


def _colmax(a):
    return np.array([a[:, k].max() for k in range(a.shape[1])])


def _colmean(a):
    return np.ones(len(a)) @ a / len(a)


def _some(points, mask, most=DECIDE_POINTS):
    """At most ``most`` of the points under ``mask``, evenly spread."""
    idx = np.flatnonzero(mask)
    return points[idx[:: len(idx) // most + 1]]


def _frame_heights(depth, intrinsics, plane):
    """Height above ``plane`` of every pixel of a depth image (float32, NaN: no reading)."""
    rx, ry = pixel_rays(intrinsics)
    n = plane.normal.astype(np.float32)
    return depth * (n[0] * rx + n[1] * ry + n[2]) + np.float32(plane.offset)


def _o3d():
    from .io import _quiet_open3d
    return _quiet_open3d()


def _orient(normal, offset):
    """Point the normal at the camera (the origin of the camera frame)."""
    normal = np.asarray(normal, float)
    norm = np.linalg.norm(normal)
    normal, offset = normal / norm, float(offset) / norm
    if offset < 0:
        normal, offset = -normal, -offset
    return Plane(normal, offset)


def _lsq_plane(points, like):
    """Least-squares plane through ``points``, oriented like the plane ``like``."""
    c = _colmean(points)
    d = points - c
    _, vec = np.linalg.eigh(d.T @ d)
    n = vec[:, 0]
    if n @ like.normal < 0:
        n = -n
    return Plane(n, float(-n @ c))


def _ransac(sample, threshold, iterations, rng):
    """The plane (a, b, c, d) through 3 of ``sample`` with the most points within
    ``threshold``, over ``iterations`` seeded draws; the first best on a tie. open3d's
    ``segment_plane`` is not used: it draws its candidates in parallel and, on a tie,
    returns a different plane from run to run whatever its seed (measured: a simulated
    frame measured 12 times in one process gave two planes and two sets of fluents)."""
    idx = rng.integers(0, len(sample), (int(iterations), 3))
    a, b, c = sample[idx[:, 0]], sample[idx[:, 1]], sample[idx[:, 2]]
    normals = np.cross(b - a, c - a)
    norm = np.linalg.norm(normals, axis=1)
    ok = norm > 1e-12
    if not ok.any():
        return None
    normals[ok] /= norm[ok, None]
    d = -np.einsum("ij,ij->i", normals, a)
    counts = (np.abs(sample @ normals.T + d) < threshold).sum(axis=0)
    counts[~ok] = -1
    best = int(np.argmax(counts))
    return np.r_[normals[best], d[best]]


def ransac_plane(points, threshold, iterations=100, max_points=500, seed=0, source=None,
                 min_inlier_fraction=0.1):
    """Dominant plane of ``points`` by seeded RANSAC on a subsample, refined by least
    squares.

    Returns (plane, inlier mask over ``points``). Raises DataError when no plane holds at
    least ``min_inlier_fraction`` of the points.
    """
    points = np.asarray(points, float)
    if len(points) < 3:
        raise DataError(f"no plane found: only {len(points)} point(s)", source)
    rng = np.random.default_rng(seed)
    if len(points) > max_points:      # with replacement: a repeat costs RANSAC nothing
        sample = points[np.sort(rng.integers(0, len(points), max_points))]
    else:
        sample = points
    model = _ransac(sample, float(threshold), iterations, rng)
    if model is None or not np.all(np.isfinite(model)) or np.linalg.norm(model[:3]) == 0:
        raise DataError("no plane found (RANSAC returned a degenerate model)", source)
    plane = _orient(model[:3], model[3])
    # refine by least squares on the points near the plane (among at most REFINE_POINTS
    # points drawn at random: more would not move the plane), then re-select
    fit = points if len(points) <= REFINE_POINTS else \
        points[np.sort(rng.integers(0, len(points), REFINE_POINTS))]
    for _ in range(2):
        near = fit[np.abs(plane.height(fit)) < threshold]
        if len(near) < 3:
            break
        plane = _lsq_plane(near, plane)
    on = np.abs(plane.height(points)) < threshold
    share = on.mean()
    if share < min_inlier_fraction or on.sum() < 3:
        raise DataError(f"no plane found: the best plane holds {share:.1%} of the points "
                        f"within {threshold * 1000:.0f} mm (need {min_inlier_fraction:.0%})",
                        source)
    return plane, on


def support_plane(points, first, threshold, cell=0.03, quantile=0.1, seed=0, source=None,
                  hypotheses=256, min_inlier_fraction=0.3):
    """The plane the cloth lies on, from its lowest points (input without a table).

    ``first`` orients the grid and the normal (e.g. the cloth's dominant plane). The low
    ``quantile`` height of each ``cell`` is the cloth surface nearest the table there. A
    RANSAC over those (numpy, all hypotheses at once) scores a plane by the cells within
    ``threshold`` of it minus twice the cells more than ``threshold / 2`` *below* it: the
    cloth rests on the table, so a plane tilted through a fold, with cloth under it, loses
    to the one the flat parts lie on. Least squares on the inliers refines it.

    Returns (plane, number of cells, share of cells on the plane).
    """
    e1, e2 = first.basis()
    u, v = points @ e1, points @ e2
    h = first.height(points)
    cu = ((u - u.min()) / cell).astype(np.int64)
    cv = ((v - v.min()) / cell).astype(np.int64)
    key = cu * (int(cv.max()) + 1) + cv
    # one float sort orders by cell, then by height within the cell
    h_lo, h_span = h.min(), max(float(h.max() - h.min()), 1e-12) * 1.001
    order = np.argsort(key + (h - h_lo) / h_span, kind="stable")
    key_sorted = key[order]
    starts = np.flatnonzero(np.r_[True, key_sorted[1:] != key_sorted[:-1]])
    counts = np.diff(np.r_[starts, len(order)])
    keep = counts >= 3
    pick = order[starts[keep] + np.floor(quantile * (counts[keep] - 1)).astype(int)]
    if len(pick) < 3:
        raise DataError(f"no plane found under the cloth: only {len(pick)} grid cell(s) of "
                        f"{cell * 100:.0f} cm hold 3 points", source)
    low = points[pick]
    rng = np.random.default_rng(seed)
    tri = rng.integers(0, len(low), (hypotheses, 3))
    a, b, c = low[tri[:, 0]], low[tri[:, 1]], low[tri[:, 2]]
    normal = np.cross(b - a, c - a)
    norm = np.linalg.norm(normal, axis=1)
    ok = norm > 1e-12
    if not ok.any():
        raise DataError("no plane found under the cloth: its lowest points are collinear",
                        source)
    normal = normal[ok] / norm[ok, None]
    normal *= np.where(normal @ first.normal < 0, -1.0, 1.0)[:, None]
    offset = -np.einsum("ij,ij->i", normal, a[ok])
    r = low @ normal.T + offset                       # (cells, hypotheses)
    score = (np.abs(r) < threshold).sum(axis=0) - 2 * (r < -threshold / 2).sum(axis=0)
    best = int(np.argmax(score))
    plane = Plane(normal[best], float(offset[best]))
    for _ in range(2):
        on = np.abs(plane.height(low)) < threshold
        if on.sum() < 3:
            break
        plane = _lsq_plane(low[on], plane)
    on = np.abs(plane.height(low)) < threshold
    share = float(on.mean())
    if share < min_inlier_fraction:
        raise DataError(f"no plane found under the cloth: {share:.0%} of its lowest points "
                        f"lie on one plane (need {min_inlier_fraction:.0%})", source)
    return plane, len(pick), share


# --- clustering ---------------------------------------------------------------------------

def _voxel_keys(points, voxel):
    g = ((points - _colmin(points)) * (1.0 / voxel)).astype(np.int64)
    dims = _colmax(g) + 1
    return g, dims, (g[:, 0] * dims[1] + g[:, 1]) * dims[2] + g[:, 2]


def largest_cluster(points, eps, min_points=3, method="dbscan", source=None):
    """Boolean mask of the largest cluster of ``points`` (see module doc for the methods)."""
    if len(points) == 0:
        return np.zeros(0, bool)
    voxel = eps / 2.0
    g, dims, key = _voxel_keys(points, voxel)
    uniq, inv, counts = np.unique(key, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    if method == "dbscan":
        o3d = _o3d()
        centres = np.column_stack([np.bincount(inv, points[:, k]) for k in range(3)]) \
            / counts[:, None]
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(centres))
        labels = np.asarray(pc.cluster_dbscan(float(eps), int(min_points), print_progress=False))
    elif method == "grid":
        from scipy import ndimage

        grid = np.zeros(tuple(dims), bool)
        gi = g[np.unique(inv, return_index=True)[1]]
        grid[gi[:, 0], gi[:, 1], gi[:, 2]] = True
        lab, _ = ndimage.label(grid, structure=np.ones((3, 3, 3), bool))
        labels = lab[gi[:, 0], gi[:, 1], gi[:, 2]] - 1
    else:
        raise ValueError(f"unknown cluster method {method!r} (dbscan or grid)")
    point_labels = labels[inv]
    good = point_labels >= 0
    if not good.any():
        raise DataError(f"no cloth cluster: no {min_points} neighbouring voxels within "
                        f"{eps * 100:.1f} cm", source)
    best = np.argmax(np.bincount(point_labels[good]))
    return point_labels == best


def largest_component_on_grid(candidate, height, eps):
    """Largest 8-connected component of candidate pixels, not crossing jumps > eps.

    A jump is a difference of *height above the table* between 4-neighbours: it separates
    a hand or arm from the cloth under it, and unlike a difference of depth it does not
    grow on a grazing view of the table (at the far side of a tilted Kinect view,
    neighbouring pixels of the flat table can be 2 cm apart in depth). Pixels cut only
    for a jump are given back where they touch the component.
    """
    import cv2

    cand = candidate.view(np.uint8) if candidate.dtype == bool else candidate.astype(np.uint8)
    h = np.nan_to_num(height, nan=0.0)
    jump_x = np.abs(h[:, 1:] - h[:, :-1]) > eps
    jump_y = np.abs(h[1:, :] - h[:-1, :]) > eps
    edge = np.zeros(cand.shape, bool)
    edge[:, 1:] |= jump_x
    edge[:, :-1] |= jump_x
    edge[1:, :] |= jump_y
    edge[:-1, :] |= jump_y
    core = np.where(edge, np.uint8(0), cand)
    # labels without OpenCV's stats, then a bincount: several times faster
    n, labels = cv2.connectedComponents(core, connectivity=8)
    if n <= 1:
        return np.zeros(cand.shape, bool)
    best = 1 + int(np.argmax(np.bincount(labels.reshape(-1), minlength=n)[1:]))
    comp = (labels == best).view(np.uint8)
    rim = cv2.dilate(comp, np.ones((3, 3), np.uint8)).view(bool) & edge & (cand > 0)
    return comp.view(bool) | rim


def median_above(height, threshold, ksize=5):
    """``median_ksize(height) >= threshold`` per pixel, NaN counted as the table (0).

    Computed on 8 bits, exactly: heights go through the monotone map
    q = floor(clip(64 h / threshold + 64, 0, 255)), which puts the threshold on 128, and
    a median commutes with a monotone map, so median(q) >= 128 exactly when the median
    height reaches the threshold. OpenCV's 8-bit median is about three times faster
    than its float one.
    """
    import cv2

    q = np.nan_to_num(height, nan=0.0) * np.float32(64.0 / threshold) + np.float32(64.0)
    q8 = np.clip(q, 0, 255).astype(np.uint8)          # truncation = floor for q >= 0
    return cv2.medianBlur(q8, ksize) >= 128


# --- colour -------------------------------------------------------------------------------
# 8-bit CIE Lab as OpenCV makes it (L scaled to 0..255, a and b offset by 128) and the
# distance computed with OpenCV's vector ops: a whole 512x424 frame in about 2 ms.

_LAB8_WEIGHTS = np.array([[(100.0 / 255.0) ** 2, 1.0, 1.0]], np.float32)


def lab8_from_bgr8(image):
    import cv2

    return cv2.cvtColor(np.ascontiguousarray(image, np.uint8), cv2.COLOR_BGR2Lab)


def lab8_from_rgb01(rgb):
    """(N, 3) RGB in [0, 1] -> (N, 1, 3) 8-bit Lab."""
    bgr = np.clip(np.round(np.asarray(rgb, float)[:, ::-1] * 255), 0, 255).astype(np.uint8)
    return lab8_from_bgr8(bgr.reshape(-1, 1, 3))


def colour_differs(lab8, table_lab8, threshold):
    """Pixels whose CIE Lab distance from ``table_lab8`` exceeds ``threshold`` (Delta E)."""
    import cv2

    ref = tuple(int(round(float(c))) for c in table_lab8) + (0,)
    d = cv2.absdiff(lab8, ref).astype(np.float32)
    d2 = cv2.transform(cv2.multiply(d, d), _LAB8_WEIGHTS)
    return d2.reshape(lab8.shape[:-1]) > np.float32(threshold) ** 2


# --- the segmenter ------------------------------------------------------------------------

class ClothSegmenter(BaseEstimator):
    """Table plane + cloth of one observation (scikit-learn style hyper-parameters).

    Parameters (metres unless said): ``segmented`` ("auto", True, False; see module doc),
    ``plane_threshold`` (RANSAC inlier distance), ``height_threshold`` (cloth is above the
    table by more than this; None: ``FRAME_HEIGHT_THRESHOLD`` on the median-filtered
    heights of a frame, ``CLOUD_HEIGHT_THRESHOLD`` on the raw heights of a cloud),
    ``max_height``, ``cluster`` ("auto", "dbscan", "grid"),
    ``cluster_eps``, ``min_cluster_points``, ``min_cloth_points``, ``colour`` (use colour
    too), ``colour_threshold`` (CIE Lab distance), ``max_cloth_extent``, ``support_cell``,
    ``support_quantile``, ``ransac_iterations``, ``ransac_points``, ``seed``.
    """

    def __init__(self, segmented="auto", plane_threshold=0.005, height_threshold=None,
                 max_height=0.3, cluster="auto", cluster_eps=0.02, min_cluster_points=3,
                 min_cloth_points=30, colour=False, colour_threshold=25.0,
                 max_cloth_extent=1.0, support_cell=0.03, support_quantile=0.1,
                 ransac_iterations=100, ransac_points=500, seed=0):
        self.segmented = segmented
        self.plane_threshold = plane_threshold
        self.height_threshold = height_threshold
        self.max_height = max_height
        self.cluster = cluster
        self.cluster_eps = cluster_eps
        self.min_cluster_points = min_cluster_points
        self.min_cloth_points = min_cloth_points
        self.colour = colour
        self.colour_threshold = colour_threshold
        self.max_cloth_extent = max_cloth_extent
        self.support_cell = support_cell
        self.support_quantile = support_quantile
        self.ransac_iterations = ransac_iterations
        self.ransac_points = ransac_points
        self.seed = seed

    # public ---------------------------------------------------------------------------
    def segment(self, obs: Observation) -> Segmentation:
        if self.segmented not in SEGMENTED_MODES:
            raise ValueError(f"segmented must be 'auto', True or False, not {self.segmented!r}")
        if obs.organised:
            return self._segment_frame(obs)
        return self._segment_cloud(obs)

    # helpers --------------------------------------------------------------------------
    def _plane(self, points, source, min_fraction=0.1):
        return ransac_plane(points, self.plane_threshold, self.ransac_iterations,
                            self.ransac_points, self.seed, source, min_fraction)

    def _plane_is_large(self, plane, inlier_points):
        """The first auto rule: the plane spans more than any garment (a table)."""
        e1, e2 = plane.basis()
        uv_in = inlier_points @ np.column_stack([e1, e2])
        d = uv_in - _colmean(uv_in)
        _, v = np.linalg.eigh(d.T @ d)
        along = d @ v[:, 1]
        return along.max() - along.min() > self.max_cloth_extent

    def _surrounds(self, plane, inlier_points, cluster_points):
        """The second auto rule: plane inliers on all four sides of the raised cluster."""
        e1, e2 = plane.basis()
        uv_in = inlier_points @ np.column_stack([e1, e2])
        uv_c = cluster_points @ np.column_stack([e1, e2])
        cc = _colmean(uv_c)
        dc = uv_c - cc
        _, vc = np.linalg.eigh(dc.T @ dc)
        a_c, a_in = dc @ vc, (uv_in - cc) @ vc
        margin = 2 * self.cluster_eps
        need = max(5, int(0.005 * len(uv_in)))
        lo, hi = _colmin(a_c) - margin, _colmax(a_c) + margin
        return all([(a_in[:, k] < lo[k]).sum() >= need for k in range(2)]
                   + [(a_in[:, k] > hi[k]).sum() >= need for k in range(2)])

    def _decide(self, plane, inlier_points, cluster_of, n_cand):
        """(scene?, reason) by the auto rule, or as told. ``cluster_of(method)`` gives the
        raised cluster (indices, points). The surround rule only needs the cluster's
        outline, so it uses the fast voxel or pixel grid; the cloth of a scene is then
        clustered with the configured method."""
        if self.segmented is False:
            return True, "--scene"
        if self.segmented is True:
            return False, "--segmented"
        if self._plane_is_large(plane, inlier_points):
            return True, "the plane is larger than any garment"
        if n_cand < self.min_cloth_points:
            return False, "nothing stands out above the plane"
        idx, probe = cluster_of("grid")
        if len(idx) >= self.min_cloth_points and self._surrounds(plane, inlier_points, probe):
            return True, "the plane surrounds the cloth"
        return False, "the plane does not surround the raised points"

    def _threshold(self, organised):
        if self.height_threshold is not None:
            return float(self.height_threshold)
        return FRAME_HEIGHT_THRESHOLD if organised else CLOUD_HEIGHT_THRESHOLD

    def _no_cloth(self, source, n, organised):
        return DataError(f"no cloth above the table plane: {n} point(s) more than "
                         f"{self._threshold(organised) * 1000:.0f} mm above it (need "
                         f"{self.min_cloth_points})", source)

    # unorganised clouds ----------------------------------------------------------------
    def _segment_cloud(self, obs):
        src = obs.source
        pts = obs.points
        method = "dbscan" if self.cluster == "auto" else self.cluster
        plane, on = self._plane(pts, src)
        h = plane.height(pts)
        cand = (h > self._threshold(False)) & (h < self.max_height)
        if self.colour and obs.colors is not None:
            lab = lab8_from_rgb01(obs.colors)
            table_lab = np.median(lab.reshape(-1, 3)[on], axis=0)
            cand |= colour_differs(lab, table_lab, self.colour_threshold).reshape(-1) \
                & (h > -self.plane_threshold) & (h < self.max_height)
        n_cand = int(cand.sum())
        cand_idx = np.flatnonzero(cand)

        found = {}

        def cluster_of(how):
            if how not in found:
                sub = largest_cluster(pts[cand_idx], self.cluster_eps,
                                      self.min_cluster_points, how, src)
                found[how] = (cand_idx[sub], pts[cand_idx[sub]])
            return found[how]

        scene, reason = self._decide(plane, _some(pts, on), cluster_of, n_cand)
        if scene:
            if n_cand < self.min_cloth_points:
                raise self._no_cloth(src, n_cand, False)
            cluster, _ = cluster_of(method)
            if len(cluster) < self.min_cloth_points:
                raise self._no_cloth(src, len(cluster), False)
            return Segmentation(pts[cluster], h[cluster], plane, False, src,
                                candidates=n_cand, plane_inliers=float(on.mean()),
                                info={"mode": "scene", "reason": reason, "cluster": method})
        support, n_cells, share = support_plane(pts, plane, self.plane_threshold,
                                                self.support_cell, self.support_quantile,
                                                self.seed, src)
        keep = largest_cluster(pts, self.cluster_eps, self.min_cluster_points, method, src)
        if keep.sum() < self.min_cloth_points:
            raise DataError(f"the largest cluster holds only {int(keep.sum())} point(s)", src)
        cloth = pts[keep]
        return Segmentation(cloth, support.height(cloth), support, True, src,
                            candidates=len(pts), plane_inliers=share,
                            info={"mode": "segmented", "reason": reason, "cluster": method,
                                  "support_cells": n_cells})

    # organised RGB-D frames -------------------------------------------------------------
    def _segment_frame(self, obs):
        src = obs.source
        depth, intr = obs.depth, obs.intrinsics
        valid = np.isfinite(depth)
        flat_valid = np.flatnonzero(valid.reshape(-1))
        step = max(1, len(flat_valid) // self.ransac_points)
        sample_idx = flat_valid[::step]
        sample = backproject(depth, intr, sample_idx)
        plane, on = self._plane(sample, src)
        hgt = _frame_heights(depth, intr, plane)
        with np.errstate(invalid="ignore"):
            cand = median_above(hgt, self._threshold(True)) & (hgt < self.max_height) & valid
            if self.colour and obs.color_image is not None:
                lab = lab8_from_bgr8(obs.color_image)
                table_lab = np.median(lab.reshape(-1, 3)[sample_idx[on]], axis=0)
                cand |= colour_differs(lab, table_lab, self.colour_threshold) \
                    & (hgt > -self.plane_threshold) & (hgt < self.max_height)
        n_cand = int(cand.sum())
        method = "grid" if self.cluster == "auto" else self.cluster

        found = {}

        def cluster_of(how):
            if how not in found:
                comp = self._frame_cluster(cand, depth, intr, how, src, hgt)
                found[how] = (comp, backproject(depth, intr, comp))
            return found[how]

        scene, reason = self._decide(plane, sample[on], cluster_of, n_cand)
        if scene:
            if n_cand < self.min_cloth_points:
                raise self._no_cloth(src, n_cand, True)
            comp, pts = cluster_of(method)
            if len(comp) < self.min_cloth_points:
                raise self._no_cloth(src, len(comp), True)
            return Segmentation(pts, hgt.reshape(-1)[comp].astype(float), plane, False, src,
                                pixels=comp, candidates=n_cand,
                                plane_inliers=float(on.mean()),
                                info={"mode": "scene", "reason": reason, "cluster": method})
        # cloth only: every valid pixel is cloth, and the lowest of them find the table
        support, n_cells, share = support_plane(backproject(depth, intr, flat_valid), plane,
                                                self.plane_threshold, self.support_cell,
                                                self.support_quantile, self.seed, src)
        hgt = _frame_heights(depth, intr, support)
        comp = self._frame_cluster(valid, depth, intr, method, src, hgt)
        if len(comp) < self.min_cloth_points:
            raise DataError(f"the largest cluster holds only {len(comp)} pixel(s)", src)
        pts = backproject(depth, intr, comp)
        return Segmentation(pts, support.height(pts), support, True, src, pixels=comp,
                            candidates=int(valid.sum()), plane_inliers=share,
                            info={"mode": "segmented", "reason": reason, "cluster": method,
                                  "support_cells": n_cells})

    def _frame_cluster(self, cand, depth, intr, method, src, height):
        """Flat pixel indices of the largest cluster of candidate pixels."""
        if method == "grid":
            comp = largest_component_on_grid(cand, height, self.cluster_eps)
            return np.flatnonzero(comp.reshape(-1))
        idx = np.flatnonzero(cand.reshape(-1))
        keep = largest_cluster(backproject(depth, intr, idx), self.cluster_eps,
                               self.min_cluster_points, method, src)
        return idx[keep]

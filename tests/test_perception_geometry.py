"""Perception against known geometry: synthetic scenes built in code, and the real cloud.

Tolerances (synthetic scene: table, floor, tilted Kinect v2 camera, 1 mm depth noise):
  width, height       within 1.5 cm of the shape's extents along its principal axes
  thickness           between the cloth's top (10 mm) - 1 mm and + 6 mm (the largest
                      point of ~15k with 1 mm noise lies about 4 sigma above)
  x/y symmetry        within 0.02 of the same fluent of the ideal mask of the polygon
  Hu moments          exactly OpenCV's on the extractor's own mask; hu1 within 0.01 of
                      the ideal mask's
"""

import cv2
import numpy as np
import pytest

from deductive_fold.datasets import bundled_path, load_table
from deductive_fold.errors import DataError
from deductive_fold.fluents import PAPER_FLUENT_NAMES
from deductive_fold.perception import ClothSegmenter, FluentExtractor, Observation, read_cloud
from deductive_fold.perception.mask import cloth_mask
from deductive_fold.perception.paper_fluents import log_hu, mirror_symmetries
from deductive_fold.perception.synthetic import SyntheticScene, rectangle, t_shape
from deductive_fold.recording import Intrinsics

INTR = Intrinsics.kinect_v2_depth()
CLOTH_TOP = 0.010
NOISE = 0.001


def polygon_frame(poly):
    """Principal axes of a polygon's area (dense 1 mm sampling, independent of the code
    under test): (extent along axis 1, extent along axis 2, vertices in that frame)."""
    from matplotlib.path import Path

    lo, hi = poly.min(axis=0), poly.max(axis=0)
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0], 0.001), np.arange(lo[1], hi[1], 0.001))
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    pts = pts[Path(poly).contains_points(pts)]
    c = pts.mean(axis=0)
    w, v = np.linalg.eigh(np.cov((pts - c).T))
    v = v[:, ::-1]
    verts = (poly - c) @ v
    return np.ptp(verts[:, 0]), np.ptp(verts[:, 1]), verts


def ideal_mask(verts, size=100):
    """The stretched 100x100 mask of polygon vertices given in their principal frame:
    a pixel is cloth when its centre is inside the polygon."""
    from matplotlib.path import Path

    lo, hi = verts.min(axis=0), verts.max(axis=0)
    c = (np.arange(size) + 0.5) / size
    gx, gy = np.meshgrid(lo[0] + c * (hi[0] - lo[0]), hi[1] - c * (hi[1] - lo[1]))
    inside = Path(verts).contains_points(np.column_stack([gx.ravel(), gy.ravel()]))
    return np.where(inside.reshape(size, size), 255, 0).astype(np.uint8)


def independent_symmetries(mask):
    m = mask > 0
    return ((m == m[::-1, :])[:50].sum() / 1e4, (m == m[:, ::-1])[:, :50].sum() / 1e4)


def opencv_log_hu(mask):
    h = cv2.HuMoments(cv2.moments(mask)).ravel()
    with np.errstate(divide="ignore", invalid="ignore"):
            return np.r_[-np.sign(h[:4]) * np.log10(np.abs(h[:4])), np.log10(np.abs(h[4:]))]


SHAPES = {"rectangle": rectangle(0.50, 0.30), "t-shape": t_shape(0.80, 0.16, 0.36, 0.55)}


@pytest.fixture(scope="module", params=sorted(SHAPES))
def scene(request):
    sc = SyntheticScene(SHAPES[request.param], cloth_height=CLOTH_TOP, rotation=0.5,
                        noise=NOISE, seed=3)
    depth, color, cloth = sc.render(INTR)
    return request.param, sc, depth, color


@pytest.mark.parametrize("as_cloud", [False, True], ids=["rgbd-frame", "cloud"])
def test_synthetic_scene_geometry(scene, as_cloud):
    name, sc, depth, color = scene
    if as_cloud:
        pts, rgb = sc.cloud(INTR)
        obs = Observation("synthetic", points=pts, colors=rgb)
    else:
        obs = Observation("synthetic", depth=depth, color_image=color, intrinsics=INTR)
    st = FluentExtractor("all").measure(obs)
    f = st.fluents
    assert st.segmentation.info["mode"] == "scene"
    width, height, verts = polygon_frame(sc.shape)
    assert f["width"] == pytest.approx(width, abs=0.015)
    assert f["height"] == pytest.approx(height, abs=0.015)
    assert CLOTH_TOP - 0.001 <= f["thickness"] <= CLOTH_TOP + 6 * NOISE
    ideal = ideal_mask(verts)
    x_sym, y_sym = independent_symmetries(ideal)
    assert f["x_symmetry"] == pytest.approx(x_sym, abs=0.02)
    assert f["y_symmetry"] == pytest.approx(y_sym, abs=0.02)
    # Hu moments: exactly OpenCV's (with the data's log scaling) on the extractor's mask
    hu = st.vector([f"hu{i}" for i in range(1, 8)])
    ref = opencv_log_hu(st.mask.mask)
    finite = np.isfinite(ref)          # a perfect rectangle has exact zeros (floored)
    np.testing.assert_allclose(hu[finite], ref[finite], rtol=0, atol=1e-9)
    assert f["hu1"] == pytest.approx(opencv_log_hu(ideal)[0], abs=0.01)
    # the dictionary agrees with the geometry too
    area = 0.5 * abs(np.dot(sc.shape[:, 0], np.roll(sc.shape[:, 1], 1))
                     - np.dot(sc.shape[:, 1], np.roll(sc.shape[:, 0], 1)))
    assert f["area"] == pytest.approx(area, rel=0.05)
    assert f["layer_count"] == pytest.approx(CLOTH_TOP / 0.005, abs=0.3)
    assert all(np.isfinite(v) for v in f.values())


def test_rectangle_and_t_shape_symmetries_are_as_expected():
    """A rectangle is mirror symmetric both ways; a T only across its stem."""
    rect = ideal_mask(polygon_frame(SHAPES["rectangle"])[2])
    assert mirror_symmetries(rect) == (0.5, 0.5)
    t = ideal_mask(polygon_frame(SHAPES["t-shape"])[2])
    xs, ys = mirror_symmetries(t)
    assert (xs, ys) == independent_symmetries(t)
    assert min(xs, ys) < 0.45 and max(xs, ys) == pytest.approx(0.5, abs=0.005)


def test_log_hu_matches_opencv_and_readme_signs():
    rng = np.random.default_rng(0)
    mask = np.zeros((100, 100), np.uint8)
    cv2.fillPoly(mask, [rng.integers(0, 100, (7, 2)).astype(np.int32)], 255)
    h = cv2.HuMoments(cv2.moments(mask)).ravel()
    ours = log_hu(h)
    np.testing.assert_allclose(ours[:4], -np.sign(h[:4]) * np.log10(np.abs(h[:4])))
    np.testing.assert_allclose(ours[4:], np.log10(np.abs(h[4:])))
    assert np.isfinite(log_hu(np.zeros(7))).all()      # floored, not -inf


def test_kinect_cloud_paper_fluents():
    """Done criterion: finite, width/height within 10% of the cloud's principal extents,
    and every fluent inside the range of the real data's fluents.dat."""
    obs = read_cloud(bundled_path("kinect_cloth.pcd"))
    st = FluentExtractor("paper").measure(obs)
    assert st.segmentation.segmented                  # detected as cloth only (no table)
    p = obs.points - obs.points.mean(axis=0)
    _, _, vt = np.linalg.svd(p, full_matrices=False)
    ext = np.ptp(p @ vt.T, axis=0)
    assert st.fluents["width"] == pytest.approx(ext[0], rel=0.10)
    assert st.fluents["height"] == pytest.approx(ext[1], rel=0.10)
    data = load_table().values
    for i, name in enumerate(PAPER_FLUENT_NAMES):
        v = st.fluents[name]
        assert np.isfinite(v)
        assert data[:, i].min() <= v <= data[:, i].max(), name
    assert 0.02 < st.fluents["thickness"] < 0.10


def test_stretched_mask_is_the_convention_of_the_data():
    """Keeping the aspect ratio would put the cloud's hu1 and hu2 outside the data."""
    obs = read_cloud(bundled_path("kinect_cloth.pcd"))
    data = load_table()
    lo = data.values.min(axis=0)
    kept = FluentExtractor("paper", stretch=False).measure(obs).fluents
    assert kept["hu1"] < lo[data.fluent_index("hu1")]
    assert kept["hu2"] < lo[data.fluent_index("hu2")]
    # a 3:1 rectangle, stretched, reads like the data's elongated key frames
    x, y = np.meshgrid(np.linspace(0, 0.6, 300), np.linspace(0, 0.2, 100))
    m = cloth_mask(x.ravel(), y.ravel())
    hu1 = log_hu(cv2.HuMoments(cv2.moments(m.mask)).ravel())[0]
    assert 3.15 < hu1 < data.values[:, data.fluent_index("hu1")].max()


def test_segmented_cloth_only_cloud_measures_from_its_lowest_points():
    sc = SyntheticScene(SHAPES["rectangle"], cloth_height=CLOTH_TOP, noise=NOISE, seed=1,
                        height_fn=lambda x, y: np.where(x > 0.1, 2 * CLOTH_TOP, CLOTH_TOP))
    sc.cloth_height = 2 * CLOTH_TOP
    pts, rgb = sc.cloud(INTR, cloth_only=True)
    st = FluentExtractor().measure(Observation("cloth-only", points=pts, colors=rgb))
    assert st.segmentation.segmented
    # the fold stands one layer (10 mm) above the single layer lying on the table
    assert CLOTH_TOP - 0.001 <= st.fluents["thickness"] <= CLOTH_TOP + 6 * NOISE
    assert st.fluents["width"] == pytest.approx(0.50, abs=0.015)


def test_segmented_depth_frame_is_detected():
    """A depth frame with readings on the cloth only (segmented upstream)."""
    sc = SyntheticScene(SHAPES["t-shape"], cloth_height=CLOTH_TOP, noise=NOISE, seed=5)
    depth, color, cloth = sc.render(INTR)
    depth[~cloth] = np.nan
    st = FluentExtractor().measure(Observation("cloth-only frame", depth=depth,
                                               color_image=color, intrinsics=INTR))
    assert st.segmentation.segmented
    width, height, _ = polygon_frame(sc.shape)
    assert st.fluents["width"] == pytest.approx(width, abs=0.015)
    assert st.fluents["height"] == pytest.approx(height, abs=0.015)
    assert 0 <= st.fluents["thickness"] <= 6 * NOISE      # flat: only noise above the table


def test_a_single_thin_layer_is_found_whole_in_a_noisy_frame():
    """4 mm of cloth under 1.5 mm depth noise: the median-filtered heights keep it whole."""
    sc = SyntheticScene(SHAPES["rectangle"], cloth_height=0.004, noise=0.0015, seed=6)
    depth, color, _ = sc.render(INTR)
    st = FluentExtractor("all").measure(Observation("thin", depth=depth, intrinsics=INTR))
    assert st.fluents["area"] == pytest.approx(0.50 * 0.30, rel=0.05)
    assert st.fluents["width"] == pytest.approx(0.50, abs=0.015)


def test_colour_segmentation_finds_a_single_layer_flat_on_the_table():
    """2 mm of cloth is below the 3 mm height threshold of frames; its colour shows it."""
    sc = SyntheticScene(SHAPES["rectangle"], cloth_height=0.002, noise=NOISE, seed=2)
    depth, color, _ = sc.render(INTR)
    obs = Observation("flat", depth=depth, color_image=color, intrinsics=INTR)
    with pytest.raises(DataError, match="no cloth above the table plane"):
        FluentExtractor().measure(obs)
    st = FluentExtractor(segmenter=ClothSegmenter(colour=True)).measure(obs)
    assert st.fluents["width"] == pytest.approx(0.50, abs=0.015)
    assert st.fluents["height"] == pytest.approx(0.30, abs=0.015)


def test_cluster_methods_agree_and_results_are_deterministic():
    sc = SyntheticScene(SHAPES["t-shape"], noise=NOISE, seed=4)
    pts, rgb = sc.cloud(INTR)
    obs = Observation("c", points=pts, colors=rgb)
    a = FluentExtractor(segmenter=ClothSegmenter(cluster="dbscan")).measure(obs).fluents
    b = FluentExtractor(segmenter=ClothSegmenter(cluster="grid")).measure(obs).fluents
    for k in ("width", "height", "thickness", "x_symmetry", "y_symmetry", "hu1"):
        assert a[k] == pytest.approx(b[k], abs=0.01), k
    again = FluentExtractor(segmenter=ClothSegmenter(cluster="dbscan")).measure(obs).fluents
    assert again == a


def _grid_points(inside, step=0.002, half=0.4):
    g = np.arange(-half, half, step)
    x, y = np.meshgrid(g, g)
    x, y = x.ravel(), y.ravel()
    keep = inside(x, y)
    return np.column_stack([x[keep], y[keep], np.zeros(keep.sum())])


def _turned(points, degrees):
    t = np.radians(degrees)
    r = np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])
    return points @ r.T


def test_a_near_square_stack_is_measured_along_its_sides_not_its_tilted_pca():
    """A 0.20 x 0.19 m stack with a 4 x 2 cm flap sticking out at one corner (0.20 x 0.21 m
    in all): its PCA is pulled towards the diagonal, and the extents along it are far
    longer than the sides. The
    minimum-area rectangle's sides decide for such a near-isotropic cloth, however it is
    turned on the table."""
    from deductive_fold.perception.align import align_to_plane
    from deductive_fold.perception.segment import Plane

    def stack(x, y):
        body = (np.abs(x) <= 0.10) & (np.abs(y) <= 0.095)
        flap = (x > 0.06) & (x <= 0.10) & (y > 0.095) & (y <= 0.115)
        return body | flap

    pts = _grid_points(stack)
    plane = Plane(np.array([0.0, 0.0, 1.0]), 0.0)
    for degrees in (0.0, 7.0, 33.0):
        a = align_to_plane(_turned(pts, degrees), plane)
        assert a.variances[1] / a.variances[0] > 0.8
        assert a.width == pytest.approx(0.20, abs=0.004), degrees
        assert a.height == pytest.approx(0.21, abs=0.004), degrees
        # the first axis lies along the cloth's x side, turned with it
        angle = np.degrees(np.arctan2(a.axes[0][1], a.axes[0][0])) % 180
        assert min(abs(angle - degrees), 180 - abs(angle - degrees)) < 1.0, (degrees, angle)
    # the PCA alone is off the sides by far more: the test above cannot pass on it
    p = pts[:, :2] - pts[:, :2].mean(0)
    first = np.linalg.eigh(p.T @ p)[1][:, -1]
    assert min(abs(np.degrees(np.arctan2(first[1], first[0])) % 180 - s) for s in (0, 90, 180)) > 5


def test_an_elongated_cloth_keeps_its_principal_axes():
    """Below the isotropy band the axes are the PCA's exactly, whatever its rectangle."""
    from deductive_fold.perception.align import ISOTROPY, align_to_plane, rectangle_weight
    from deductive_fold.perception.segment import Plane

    # a trapezoid (a skirt): its minimum-area rectangle's sides are not its axes of spread
    pts = _turned(_grid_points(lambda x, y: (np.abs(y) <= 0.12)
                               & (np.abs(x) <= 0.30 - 0.5 * (y + 0.12))), 20.0)
    a = align_to_plane(pts, Plane(np.array([0.0, 0.0, 1.0]), 0.0))
    assert a.variances[1] / a.variances[0] < ISOTROPY[0]
    p = pts[:, :2] - pts[:, :2].mean(0)
    first = np.linalg.eigh(p.T @ p)[1][:, -1]
    assert abs(abs(first @ a.axes[0][:2]) - 1.0) < 1e-6
    assert rectangle_weight(ISOTROPY[0]) == 0.0 and rectangle_weight(ISOTROPY[1]) == 1.0
    assert 0.0 < rectangle_weight(sum(ISOTROPY) / 2) < 1.0

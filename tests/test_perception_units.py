"""Units of the perception package: key-frame detector, mask PCA, dictionary fluents."""

import json

import cv2
import numpy as np
import pytest
from sklearn.base import clone

from deductive_fold.errors import DataError, ModelError, SchemaError
from deductive_fold.fluents import PAPER_FLUENT_NAMES, registered_fluents
from deductive_fold.perception import ALL_FLUENT_NAMES, DICTIONARY_FLUENT_NAMES, KeyframeDetector
from deductive_fold.perception.dictionary import (
    best_mirror_symmetry,
    inner_box_pixels,
    largest_inner_rectangle,
)
from deductive_fold.perception.keyframes import every_nth, given_indices
from deductive_fold.perception.learned import MaskPCA
from deductive_fold.perception.mask import ClothMask, cloth_mask
from deductive_fold.perception.paper_fluents import mirror_symmetries

# --- key frames ---------------------------------------------------------------------------

def step_series(levels=(0.0, 1.0, 3.0), still=12, move=3, noise=0.01, seed=0):
    """Fluents holding still at each level, ramping between them, with noise."""
    rng = np.random.default_rng(seed)
    values, ranges = [], []
    for i, lv in enumerate(levels):
        ranges.append((len(values), len(values) + still - 1))
        values += [lv] * still
        if i + 1 < len(levels):
            values += list(np.linspace(lv, levels[i + 1], move + 2)[1:-1])
    x = np.array(values)[:, None] * np.array([1.0, -2.0, 0.5])
    return x + rng.normal(0, noise, x.shape), ranges


def test_keyframe_detector_finds_the_middle_of_each_settled_state():
    X, ranges = step_series()
    det = KeyframeDetector(threshold=3.0, min_still=5)
    assert det.fit(X) is det
    assert len(det.keyframes_) == 3
    for k, (a, b) in zip(det.keyframes_, ranges):
        assert a + 2 <= k <= b - 2             # well inside the still stretch
    assert det.motion_.shape == (len(X),) and det.still_.dtype == bool
    assert det.scale_.shape == (3,)


def test_keyframe_detector_treats_failed_frames_as_motion_and_merges_same_states():
    X, ranges = step_series(levels=(0.0, 2.0), still=15)
    a, b = ranges[0]
    X[a + 7] = np.nan                     # a frame the extractor could not measure
    det = KeyframeDetector(min_still=3).fit(X)
    assert len(det.keyframes_) == 2        # the gap splits a run but the state is the same
    assert a + 7 not in det.keyframes_


def test_keyframe_detector_ignores_a_flickering_reading():
    """One fluent jumping between two readings on single frames (a cloth end at the
    threshold) is not motion."""
    X, ranges = step_series(levels=(0.0, 1.0), still=20)
    X[3:18:4, 0] += 0.3                     # 30 noise levels, one frame at a time
    det = KeyframeDetector().fit(X)
    assert len(det.keyframes_) == 2
    assert ranges[0][0] <= det.keyframes_[0] <= ranges[0][1]
    # without it the flickering state never settles
    assert len(KeyframeDetector(median_window=1, min_still=8).fit(X).keyframes_) == 1


def test_keyframe_detector_errors():
    with pytest.raises(DataError, match="no settled state"):
        KeyframeDetector(min_still=50).fit(step_series()[0], source="rec")
    with pytest.raises(DataError, match="could be measured"):
        KeyframeDetector().fit(np.full((5, 3), np.nan))


def test_every_nth_and_given_indices():
    assert list(every_nth(10, 4)) == [0, 4, 8]
    assert list(given_indices([3, 7, 9, 12], [12, 3])) == [0, 3]
    with pytest.raises(DataError, match=r"\[5\]"):
        given_indices([3, 7], [5])


# --- learned mask fluents ----------------------------------------------------------------

def rect_masks(n=12, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        m = np.zeros((100, 100), np.uint8)
        w, h = rng.integers(30, 100, 2)
        m[:h, :w] = 255
        out.append(m)
    return out


def test_mask_pca_is_a_seeded_sklearn_estimator(tmp_path):
    masks = rect_masks()
    est = MaskPCA(n_components=3, mask_size=16, random_state=0)
    assert clone(est).get_params() == est.get_params()
    assert est.fit(masks) is est
    assert est.components_.shape == (3, 256) and est.mean_.shape == (256,)
    assert est.explained_variance_ratio_.sum() <= 1.0 + 1e-12
    scores = est.transform(masks)
    again = MaskPCA(n_components=3, mask_size=16, random_state=0).fit(masks).transform(masks)
    np.testing.assert_array_equal(scores, again)
    assert list(est.get_feature_names_out()) == ["mask_pc1", "mask_pc2", "mask_pc3"]
    assert "mask_pc2" in registered_fluents()
    path = est.save(tmp_path / "pca.json")
    loaded = MaskPCA.load(path)
    np.testing.assert_allclose(loaded.transform(masks), scores)
    recon = est.inverse_transform(scores)
    assert recon.shape == (12, 16, 16)


def test_mask_pca_scores_are_appended_to_a_table():
    from deductive_fold.table import FluentTable

    masks = rect_masks(6)
    table = FluentTable(np.arange(12.0).reshape(6, 2), [1, 1, 1, 2, 2, 2], [0, 1, 2, 0, 1, 2],
                        ["a", "b"])
    est = MaskPCA(n_components=2, mask_size=8).fit(masks)
    out = est.append_scores(table, masks)
    assert out.fluent_names == ["a", "b", "mask_pc1", "mask_pc2"]
    np.testing.assert_array_equal(out.values[:, :2], table.values)
    np.testing.assert_allclose(out.values[:, 2:], est.transform(masks))
    assert list(out.videos) == list(table.videos) and list(out.frames) == list(table.frames)
    with pytest.raises(DataError, match="5 masks for a table of 6 rows"):
        est.append_scores(table, masks[:5])
    with pytest.raises(DataError, match=r"already has the fluents \['mask_pc1', 'mask_pc2'\]"):
        est.append_scores(out, masks)


def test_mask_pca_errors(tmp_path):
    with pytest.raises(ModelError, match="not fitted"):
        MaskPCA().transform(rect_masks(2))
    with pytest.raises(ModelError, match="needs at least"):
        MaskPCA(n_components=5).fit(rect_masks(3))
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"schema": "deductive-fold/utility", "version": 1}))
    with pytest.raises(SchemaError, match="expected schema"):
        MaskPCA.load(bad)
    doc = json.loads(MaskPCA(2, 8).fit(rect_masks()).save(tmp_path / "ok.json").read_text())
    doc["components"] = doc["components"][:1]
    bad.write_text(json.dumps(doc))
    with pytest.raises(SchemaError, match="do not fit"):
        MaskPCA.load(bad)


# --- dictionary ---------------------------------------------------------------------------

def test_dictionary_has_at_least_20_registered_fluents():
    assert len(ALL_FLUENT_NAMES) >= 20 and len(set(ALL_FLUENT_NAMES)) == len(ALL_FLUENT_NAMES)
    assert ALL_FLUENT_NAMES[:12] == PAPER_FLUENT_NAMES
    reg = registered_fluents()
    for name in DICTIONARY_FLUENT_NAMES:
        spec = reg[name]
        assert spec.description and "\n" not in spec.description
        assert " " not in spec.unit                # the table header splits on spaces
    for wanted in ("wrinkle_entropy", "squareness", "aspect_ratio", "area", "solidity",
                   "best_symmetry", "inner_box_area", "outer_box_area", "layer_count"):
        assert wanted in DICTIONARY_FLUENT_NAMES


def brute_force_inner_rectangle(b):
    """All rectangles, by integral image (small masks only)."""
    s = np.pad(np.cumsum(np.cumsum(b, 0), 1), ((1, 0), (1, 0)))
    best = 0
    h, w = b.shape
    for r0 in range(h):
        for r1 in range(r0 + 1, h + 1):
            for c0 in range(w):
                c1 = np.arange(c0 + 1, w + 1)
                area = (r1 - r0) * (c1 - c0)
                full = s[r1, c1] - s[r0, c1] - s[r1, c0] + s[r0, c0] == area
                if full.any():
                    best = max(best, int(area[full].max()))
    return best


def test_largest_inner_rectangle_matches_brute_force():
    rng = np.random.default_rng(1)
    for _ in range(5):
        b = rng.random((12, 15)) < 0.8
        r, c = largest_inner_rectangle(b)
        assert r * c == brute_force_inner_rectangle(b)
    m = np.zeros((100, 100), np.uint8)
    m[10:90, 20:60] = 255
    r, c = inner_box_pixels(m)
    assert r * c <= 80 * 40 and r * c >= 76 * 38      # coarse grid: slightly inside


def test_best_symmetry_and_mirror_symmetries():
    x, y = np.meshgrid(np.linspace(-0.3, 0.3, 120), np.linspace(-0.1, 0.1, 60))
    rect = cloth_mask(x.ravel(), y.ravel())
    assert best_mirror_symmetry(rect) == pytest.approx(1.0, abs=0.01)
    assert mirror_symmetries(rect.mask) == (0.5, 0.5)
    tri = np.zeros((100, 100), np.uint8)
    cv2.fillPoly(tri, [np.array([[0, 99], [99, 99], [0, 0]], np.int32)], 255)
    m = ClothMask(tri, (0.01, 0.01), (0.0, 1.0), 0.005, True)
    assert best_mirror_symmetry(m) == pytest.approx(1.0, abs=0.03)   # across the diagonal
    xs, ys = mirror_symmetries(tri)
    assert xs == pytest.approx(0.25, abs=0.01) and ys == pytest.approx(0.25, abs=0.01)

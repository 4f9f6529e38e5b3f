import json

import numpy as np
import pytest
import shapely

from deductive_fold.errors import DataError
from deductive_fold.world.garments import (
    garment_from_spec,
    garment_kind,
    garment_kinds,
    load_outline,
    make_garment,
)


@pytest.mark.parametrize("kind", garment_kinds())
def test_every_kind_is_a_valid_garment_with_landmarks_on_it(kind):
    for seed in (None, 0, 1, 2):
        g = make_garment(kind, seed=seed)
        assert g.outline.is_valid and g.outline.exterior.is_simple
        assert g.outline.exterior.is_ccw
        w, h = g.extent
        assert 0.3 < w < 1.6 and 0.3 < h < 1.3
        x0, y0, x1, y1 = g.outline.bounds
        assert abs(x0 + x1) < 1e-9 and abs(y0 + y1) < 1e-9     # centred
        assert len(g.landmarks) >= 4
        for name, p in g.landmarks.items():
            assert g.outline.distance(shapely.Point(p)) < 1e-6, name


def test_nominal_tshirt_matches_the_real_data_sizes():
    g = make_garment("t-shirt")
    w, h = g.extent
    # fluents.dat through the extractor: initial t-shirts about 0.74 m x 0.68 m
    assert w == pytest.approx(0.70, abs=0.03) and h == pytest.approx(0.72, abs=0.03)
    assert g.has_sleeves and g.layer_thickness == pytest.approx(0.005)
    # two sheets; the front one has the neckline cut out, so the back shows through it
    (back, t0), (front, t1) = g.panels()
    assert back.equals(g.outline) and t0 == t1 == pytest.approx(0.0025)
    assert back.area - front.area == pytest.approx(sum(o.area for o in g.openings))
    assert 0.004 < back.area - front.area < 0.02


def test_seeded_variation_is_reproducible_and_varies():
    a, b, c = (make_garment("t-shirt", seed=s) for s in (7, 7, 8))
    assert a.outline.equals_exact(b.outline, 0.0) and a.sizes == b.sizes
    assert not a.outline.equals_exact(c.outline, 1e-6)
    widths = [make_garment("towel", seed=s).extent[0] for s in range(40)]
    assert 0.01 < np.std(widths) < 0.08


def test_size_overrides_and_aliases():
    g = make_garment("tshirt", body_width=0.56)
    assert g.kind == "t-shirt" and g.sizes["body_width"] == 0.56
    assert garment_kind("Long_Sleeve_Shirt").name == "long-sleeve-shirt"
    with pytest.raises(DataError, match="has no size"):
        make_garment("towel", sleeve_length=0.2)
    with pytest.raises(DataError, match="positive length"):
        make_garment("towel", width=-1)


def test_unknown_kind_names_the_known_ones():
    with pytest.raises(DataError, match="unknown garment kind 'sock'.*towel"):
        make_garment("sock")


def test_outline_round_trip(tmp_path):
    g = make_garment("skirt", seed=3)
    path = g.save(tmp_path / "skirt.json")
    back = load_outline(path)
    assert back.outline.symmetric_difference(g.outline).area < 1e-9
    assert set(back.landmarks) == set(g.landmarks)
    assert back.plies == g.plies and back.ply_thickness == g.ply_thickness


def test_user_outline_minimal_and_recentred(tmp_path):
    p = tmp_path / "apron.json"
    p.write_text(json.dumps({"vertices": [[1, 1], [1.6, 1], [1.6, 1.7], [1, 1.7]],
                             "landmarks": {"corner": [1, 1]}}))
    g = garment_from_spec(p)
    assert g.kind == "apron" and g.extent == pytest.approx((0.6, 0.7))
    assert g.landmarks["corner"] == pytest.approx((-0.3, -0.35))
    assert not g.has_sleeves


BAD_OUTLINES = {
    "malformed": ('{"vertices": [[0, 0], [0.5, 0]', "not valid JSON"),
    "bowtie": (json.dumps({"vertices": [[0, 0], [0.5, 0.5], [0.5, 0], [0, 0.5]]}),
               "not a simple polygon"),
    "millimetres": (json.dumps({"vertices": [[0, 0], [700, 0], [700, 450], [0, 450]]}),
                    "implausible size"),
    "tiny": (json.dumps({"vertices": [[0, 0], [0.01, 0], [0.01, 0.01]]}), "implausible size"),
    "no-vertices": (json.dumps({"points": []}), "no 'vertices'"),
    "not-numbers": (json.dumps({"vertices": [["a", 0], [1, 0], [1, 1]]}), "number pairs"),
    "two-points": (json.dumps({"vertices": [[0, 0], [0.5, 0]]}), "at least 3"),
    "far-landmark": (json.dumps({"vertices": [[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5]],
                                 "landmarks": {"x": [3, 3]}}), "outside the outline"),
    # found by the property test: a null vertex of an opening reached GEOS as an open ring
    "null-opening-vertex": (json.dumps({"vertices": [[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5]],
                                        "openings": [[[None, 0.1], [0.2, 0.1], [0.2, 0.2]]]}),
                            r"openings\[0\]\[0\]\[0\]: expected a finite number"),
    "wrong-schema": (json.dumps({"schema": "other", "vertices": [[0, 0], [1, 0], [1, 1]]}),
                     "expected schema"),
}


@pytest.mark.parametrize("case", sorted(BAD_OUTLINES))
def test_bad_outline_is_a_data_error_naming_the_file(tmp_path, case):
    text, message = BAD_OUTLINES[case]
    p = tmp_path / f"{case}.json"
    p.write_text(text)
    with pytest.raises(DataError, match=message) as err:
        load_outline(p)
    assert err.value.path == str(p)


@pytest.mark.parametrize("case", ["malformed", "bowtie", "millimetres"])
def test_bad_outline_through_the_cli_is_one_line_and_exit_2(tmp_path, run_cli, case):
    text, message = BAD_OUTLINES[case]
    p = tmp_path / f"{case}.json"
    p.write_text(text)
    out = tmp_path / "rec"
    rc, stdout, stderr = run_cli("simulate", "--garment", p, "--folds",
                                 "fold_half_h_from_bottom", "--out-dir", out)
    assert rc == 2 and stdout == ""
    assert len(stderr.strip().splitlines()) == 1 and message in stderr and str(p) in stderr
    assert not out.exists()


def test_unknown_kind_through_the_cli(tmp_path, run_cli):
    rc, _, stderr = run_cli("simulate", "--garment", "sock", "--folds", "fold_sleeves",
                            "--out-dir", tmp_path / "rec")
    assert rc == 2 and "unknown garment kind 'sock'" in stderr
    assert len(stderr.strip().splitlines()) == 1


def test_garments_verb_lists_kinds(run_cli):
    rc, out, _ = run_cli("garments", "--json")
    doc = json.loads(out)
    assert rc == 0 and [g["kind"] for g in doc["garments"]] == garment_kinds()
    assert "fold_third_v_from_left" in doc["folds"]
    rc, out, _ = run_cli("garments", "pants")
    assert rc == 0 and "inseam" in out and "crotch" in out


def test_a_user_outline_folds_through_the_cli(tmp_path, run_cli):
    p = tmp_path / "apron.json"
    p.write_text(json.dumps({"kind": "apron", "plies": 1, "ply_thickness": 0.003,
                             "vertices": [[0, 0], [0.5, 0], [0.55, 0.6], [-0.05, 0.6]]}))
    rc, stdout, stderr = run_cli("simulate", "--garment", p, "--folds",
                                 "fold_half_v_from_left", "line:-0.3,0.1,0.3,0.1,left",
                                 "--out-dir", tmp_path / "rec", "--still-frames", 1,
                                 "--motion-frames", 0, "--json")
    assert rc == 0, stderr
    doc = json.loads(stdout)
    states = doc["demonstration"]["states"]
    assert doc["demonstration"]["garment"]["kind"] == "apron"
    assert [s["max_layers"] for s in states] == [1, 2, 4]
    assert states[-1]["cloth_area_m2"] == pytest.approx(states[0]["cloth_area_m2"], rel=1e-5)

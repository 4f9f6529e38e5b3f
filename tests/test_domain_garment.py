"""GarmentFacts: the garment facts a task names (kind, sleeves, flat extents)."""

import json

import pytest

from deductive_fold.domain import GarmentFacts
from deductive_fold.errors import DataError
from deductive_fold.world.garments import garment_kinds, make_garment


@pytest.mark.parametrize("kind", garment_kinds())
def test_kind_facts_follow_the_outline(kind):
    g = make_garment(kind, seed=4)
    facts = GarmentFacts.from_kind(kind, seed=4)
    assert facts.kind == g.kind
    assert facts.sleeves == (2 if g.has_sleeves else 0)
    x0, y0, x1, y1 = g.outline.bounds
    assert facts.flat_width == pytest.approx(max(x1 - x0, y1 - y0))
    assert facts.flat_height == pytest.approx(min(x1 - x0, y1 - y0))
    assert facts.flat_width >= facts.flat_height


def test_sleeves_by_kind():
    assert GarmentFacts.from_kind("t-shirt").sleeves == 2
    assert GarmentFacts.from_kind("long-sleeve-shirt").sleeves == 2
    for kind in ("shorts", "pants", "towel", "skirt"):
        assert GarmentFacts.from_kind(kind).sleeves == 0
    # a long-sleeve shirt lies wider than any t-shirt of the real data (0.68-0.80 m)
    assert GarmentFacts.from_kind("long-sleeve-shirt", seed=0).flat_width > 1.05


def test_outline_and_description(tmp_path):
    path = tmp_path / "apron.json"
    path.write_text(json.dumps({"schema": "deductive-fold/garment-outline", "version": 1,
                                "kind": "apron",
                                "vertices": [[-0.3, -0.4], [0.3, -0.4], [0.3, 0.4],
                                            [-0.3, 0.4]]}))
    facts = GarmentFacts.from_description(str(path))
    assert facts.kind == "apron" and facts.sleeves == 0 and facts.source == str(path)
    assert facts.flat_width == pytest.approx(0.8) and facts.flat_height == pytest.approx(0.6)
    assert GarmentFacts.from_description("pants").kind == "pants"


def test_from_state_orders_the_axes_and_round_trips():
    facts = GarmentFacts.from_state({"width": 0.6, "height": 0.7, "hu1": 0.2}, sleeves=0)
    assert (facts.flat_width, facts.flat_height) == (0.7, 0.6)
    assert facts.flat == {"width": 0.7, "height": 0.6}
    assert facts.flat_value("height") == 0.6
    assert GarmentFacts.from_dict(facts.to_dict()) == facts


@pytest.mark.parametrize("bad, what", [
    (dict(sleeves=3), "sleeves"), (dict(flat_width=0.0), "flat_width"),
    (dict(flat_height=float("nan")), "flat_height"), (dict(flat_height=0.9), "exceeds"),
    (dict(kind=""), "kind")])
def test_bad_facts_say_what(bad, what):
    good = dict(kind="t-shirt", sleeves=2, flat_width=0.75, flat_height=0.7)
    with pytest.raises(DataError, match=what):
        GarmentFacts(**{**good, **bad})
    with pytest.raises(DataError, match="lacks height"):
        GarmentFacts.from_state({"width": 0.7})
    with pytest.raises(DataError, match="malformed"):
        GarmentFacts.from_dict({"kind": "x"})
    with pytest.raises(DataError, match="no flat value"):
        GarmentFacts.from_kind("towel").flat_value("hu1")


@pytest.mark.parametrize("kind", garment_kinds())
def test_the_body_is_what_lies_flat_once_the_sleeves_are_folded(kind):
    from deductive_fold.domain.garment import body_extents
    from deductive_fold.world.folding import Cloth
    from deductive_fold.world.primitives import primitive

    g = make_garment(kind, seed=2)
    facts = GarmentFacts.from_garment(g)
    assert facts.body_width >= facts.body_height
    if not g.has_sleeves:
        assert facts.body == facts.flat        # nothing to fold first: all of it is body
        return
    cloth = Cloth.lay_flat(g)
    for side in ("left", "right"):
        cloth = primitive(f"fold_{side}_sleeve").plan(cloth).apply(cloth)
    u0, v0, u1, v1 = cloth.frame_bounds()
    assert sorted(body_extents(g)) == pytest.approx(sorted((u1 - u0, v1 - v0)))
    # the sleeves took something: the body's box is inside the flat garment's
    assert facts.body_width <= facts.flat_width + 1e-9
    assert facts.body_height < facts.flat_height


def test_a_long_sleeve_shirt_is_mostly_arms_across():
    facts = GarmentFacts.from_kind("long-sleeve-shirt", seed=1)
    tee = GarmentFacts.from_kind("t-shirt", seed=1)
    assert facts.body_width / facts.flat_width < 0.7       # arms out: the width is sleeves
    assert tee.body_width / tee.flat_width > 0.9


def test_observed_facts_take_the_body_in_proportion():
    outline = GarmentFacts.from_kind("long-sleeve-shirt", seed=1)
    seen = GarmentFacts.from_state({"width": outline.flat_width * 0.96,
                                    "height": outline.flat_height * 1.02}, 2,
                                   "long-sleeve-shirt", "camera", like=outline)
    assert seen.body_width == pytest.approx(outline.body_width * 0.96)
    assert seen.body_height == pytest.approx(outline.body_height * 1.02)
    assert GarmentFacts.from_state({"width": 1.0, "height": 0.7}).body is None
    assert GarmentFacts.from_dict(seen.to_dict()) == seen
    old = {k: v for k, v in seen.to_dict().items() if not k.startswith("body_")}
    assert GarmentFacts.from_dict(old).body is None       # facts written before the body


@pytest.mark.parametrize("bad, what", [
    (dict(body_width=0.5), "body_height"), (dict(body_width=0.0, body_height=0.3), "body_width"),
    (dict(body_width=0.5, body_height=float("inf")), "body_height"),
    (dict(body_width=0.3, body_height=0.5), "exceeds body_width"),
    (dict(body_width=True, body_height=0.2), "body_width")])
def test_bad_body_facts_say_what(bad, what):
    good = dict(kind="t-shirt", sleeves=2, flat_width=0.75, flat_height=0.7)
    with pytest.raises(DataError, match=what):
        GarmentFacts(**{**good, **bad})
    with pytest.raises(DataError, match="malformed"):
        GarmentFacts.from_dict({**good, "body_width": "wide", "body_height": 0.3})


def test_sleeves_the_cloth_world_cannot_fold_leave_the_body_unknown(monkeypatch, operators):
    """An outline whose sleeve landmarks no sleeve fold fits still has facts: its flat
    extents, and no body (its folds are then measured against the flat garment)."""
    from deductive_fold.world import primitives
    from deductive_fold.world.folding import FoldError

    class Stuck:
        def __init__(self, *args, **kwargs):
            pass

        def plan(self, cloth):
            raise FoldError("no sleeve fold fits these landmarks")

    monkeypatch.setattr(primitives, "primitive", lambda label, **kw: Stuck())
    facts = GarmentFacts.from_kind("t-shirt", seed=1)
    assert facts.sleeves == 2 and facts.body is None
    assert operators.scales.references(facts) == facts.flat     # no body reference, no extra

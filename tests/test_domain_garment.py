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

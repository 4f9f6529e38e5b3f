"""The fold mapping: each operator of the default model becomes a primitive of its own
kind, along the axis its effect shortens at that state, on the garment as it lies; a
sleeve operator has no primitive where no sleeve is left."""

import numpy as np
import pytest

from deductive_fold.domain.garment import GarmentFacts
from deductive_fold.execute.mapping import (
    FAMILY_LABELS,
    NoFoldPrimitive,
    choose_fold,
    family_of_label,
    fold_family,
    operator_family,
    sleeves_left,
)
from deductive_fold.world.folding import Cloth
from deductive_fold.world.garments import make_garment
from deductive_fold.world.measure import cloth_fluents
from deductive_fold.world.primitives import primitive


def laid(kind, *folds, seed=1, angle=0.0):
    cloth = Cloth.lay_flat(make_garment(kind, seed=seed), angle_deg=angle)
    for f in folds:
        cloth = primitive(f).plan(cloth).apply(cloth)
    return cloth


def state_of(cloth, operators):
    f = cloth_fluents(cloth)
    return np.array([f[n] for n in operators.fluent_names])


def test_sleeves_left_are_read_from_the_cloth():
    assert sleeves_left(laid("t-shirt")) == 2
    assert sleeves_left(laid("t-shirt", "fold_right_sleeve")) == 1
    assert sleeves_left(laid("t-shirt", "fold_sleeves")) == 0
    assert sleeves_left(laid("towel")) == 0


def facts(kind, seed=1):
    """The garment's facts, its flat extents as measured on it lying flat."""
    return GarmentFacts.from_state(cloth_fluents(laid(kind, seed=seed)), kind=kind)


def test_the_default_operators_each_have_a_family(operators):
    fams = {n: operator_family(n) for n in operators.names}
    assert set(fams.values()) <= set(FAMILY_LABELS)
    assert fams["fold_sleeve"] == fams["fold_sleeve_2"] == "sleeve"
    assert fams["fold_half_v"] == fams["fold_half_h"] == "half"
    assert operator_family("height_down_width_down") is None
    assert family_of_label("fold_third_v_from_left") == "third"
    assert family_of_label("fold_line") is None


def test_on_a_t_shirt_each_operator_maps_to_its_kind(operators):
    flat = laid("t-shirt")
    shirt = facts("t-shirt")
    x = state_of(flat, operators)
    for name in operators.names:
        choice = choose_fold(operators, name, x, flat, shirt)
        assert family_of_label(choice.label) == operator_family(name), (name, choice.label)
        assert choice.action.label == choice.label
        assert {c["label"] for c in choice.candidates} == set(FAMILY_LABELS[
            operator_family(name)])
    # a sleeve operator folds a sleeve that is out; once both are in there is none
    one = laid("t-shirt", "fold_left_sleeve")
    assert choose_fold(operators, "fold_sleeve", state_of(one, operators), one,
                       shirt).label \
        == "fold_right_sleeve"
    both = laid("t-shirt", "fold_sleeves")
    with pytest.raises(NoFoldPrimitive, match="no sleeve fold .* fold_sleeve .* t-shirt.*"
                                              "already folded"):
        choose_fold(operators, "fold_sleeve", state_of(both, operators), both, shirt)


@pytest.mark.parametrize("kind", ["t-shirt", "towel", "skirt"])
def test_a_half_fold_shortens_the_axis_its_effect_shortens(operators, kind):
    """Sleeves in, the shirt's body is long (garment y) and narrow; a towel lies wide
    (garment x). fold_half_v lowers height (the short axis) and fold_half_h width (the
    long axis) in the data: each primitive chosen shortens that same principal axis, so
    which garment axis it folds depends on how the garment lies."""
    cloth = laid(kind, *(["fold_sleeves"] if kind == "t-shirt" else []))
    u0, v0, u1, v1 = cloth.frame_bounds()
    long_axis_is_y = (v1 - v0) > (u1 - u0)
    x, f = state_of(cloth, operators), facts(kind)
    for name in ("fold_half_v", "fold_half_h"):
        fam = fold_family(operators, name, x, f)
        choice = choose_fold(operators, name, x, cloth, f)
        assert choice.label.startswith("fold_half_")
        # the fold line runs across the axis to shorten: v (a vertical line) halves x
        halves_garment_y = "_h_" in choice.label
        shortens_long = fam.shortens == "width"
        assert halves_garment_y == (shortens_long == long_axis_is_y), (kind, name, choice.label)
        if max(u1 - u0, v1 - v0) < 1.4 * min(u1 - u0, v1 - v0):
            continue      # near square, the halved long side becomes the short one
        # and the fold really shortens that principal extent most, in proportion
        names = list(operators.fluent_names)
        rel = {n: choice.primitive_change[n] / x[names.index(n)] for n in ("width", "height")}
        other = "height" if fam.shortens == "width" else "width"
        assert rel[fam.shortens] < min(rel[other], -0.3), (kind, name, rel)


@pytest.mark.parametrize("kind", ["towel", "skirt", "pants"])
def test_no_sleeve_operator_maps_on_a_garment_without_sleeves(operators, kind):
    cloth = laid(kind)
    x, f = state_of(cloth, operators), facts(kind)
    for name in operators.names:
        if operator_family(name) == "sleeve":
            with pytest.raises(NoFoldPrimitive, match=f"no sleeve fold .* {kind} .*no left "
                                                      "sleeve"):
                choose_fold(operators, name, x, cloth, f)
        else:
            choice = choose_fold(operators, name, x, cloth, f)
            assert family_of_label(choice.label) == operator_family(name)


def test_the_garment_frame_decides_the_side_not_the_table(operators):
    """Turned on the table, the garment folds the same way in its own frame."""
    x = None
    for angle in (0.0, 30.0):
        cloth = laid("towel", angle=angle)
        x = state_of(cloth, operators) if x is None else x
        choice = choose_fold(operators, "fold_half_v", x, cloth, facts("towel"))
        assert choice.label == "fold_half_h_from_bottom"
        (nx, ny) = choice.action.folds[0].normal
        ex, ey = cloth.axes()
        assert np.dot((nx, ny), ey) == pytest.approx(-1.0, abs=1e-6)   # the bottom moves


class _Proportional:
    """The default operators with a state-dependent effect: fold_half_v halves whichever
    principal extent is larger when width exceeds 0.5 m, else the smaller one."""

    def __init__(self, ops):
        self.ops = ops
        self.fluent_names = ops.fluent_names
        self.scales = ops.scales

    def as_state(self, x):
        return self.ops.as_state(x)

    def operator(self, name):
        return self.ops.operator(name)

    def apply(self, x, name, flat=None):
        y = np.array(self.ops.apply(x, name, flat), float)
        if name == "fold_half_v":
            j, k = self.fluent_names.index("width"), self.fluent_names.index("height")
            y[j], y[k] = (x[j] * 0.5, x[k]) if x[j] > 0.5 else (x[j], x[k] * 0.5)
        return y


def test_the_effect_is_read_at_the_state(operators):
    """A state-dependent effect decides the axis: the same operator on the same cloth
    maps differently when its effect at the state differs."""
    cloth = laid("towel")
    ops = _Proportional(operators)
    x = state_of(cloth, operators)
    assert x[list(operators.fluent_names).index("width")] > 0.5
    f = facts("towel")
    wide = choose_fold(ops, "fold_half_v", x, cloth, f)
    assert fold_family(ops, "fold_half_v", x, f).shortens == "width"
    assert wide.label.startswith("fold_half_v_")        # the towel's x is its long side
    x2 = x.copy()
    x2[list(operators.fluent_names).index("width")] = 0.45
    narrow = choose_fold(ops, "fold_half_v", x2, cloth, f)
    assert fold_family(ops, "fold_half_v", x2, f).shortens == "height"
    assert narrow.label.startswith("fold_half_h_")
    assert narrow.predicted_change["height"] == pytest.approx(-0.5 * x2[2])


def test_the_mismatch_is_in_spreads_of_metres(operators):
    """The changes are in metres; a relative fluent's spread (per flat extent) is scaled
    by the garment's flat extent before it divides them."""
    cloth = laid("t-shirt")
    shirt = facts("t-shirt")
    x = state_of(cloth, operators)
    choice = choose_fold(operators, "fold_half_h", x, cloth, shirt)
    names = list(operators.fluent_names)
    spread = operators.scales.nonzero("delta_std") * operators.scales.divisor(shirt)
    assert operators.scales.divisor(shirt)[names.index("width")] == pytest.approx(
        shirt.flat["width"])
    z = [(choice.primitive_change[n] - choice.predicted_change[n]) / spread[names.index(n)]
         for n in choice.predicted_change]
    assert choice.mismatch == pytest.approx(float(np.sqrt(np.mean(np.square(z)))), rel=1e-6)


def test_the_axis_is_read_from_the_extents_before_the_side(operators):
    """A long-sleeve shirt lies 1.1 m across its sleeves, wider than any demonstrated
    garment: fold_half_h's effect there shortens its long axis (width) most, and the fold
    made shortens that axis too, although a fold of the other axis fits the symmetries'
    predicted change (spreads of a few hundredths) better and so the four fluents together."""
    cloth = laid("long-sleeve-shirt")
    f = facts("long-sleeve-shirt")
    x = state_of(cloth, operators)
    assert fold_family(operators, "fold_half_h", x, f).shortens == "width"
    choice = choose_fold(operators, "fold_half_h", x, cloth, f)
    rows = [c for c in choice.candidates if "mismatch" in c]
    assert {c["shortens"] for c in rows} == {"width", "height"}
    mine = next(c for c in rows if c["label"] == choice.label)
    assert mine["shortens"] == "width"
    assert choice.primitive_change["width"] / x[1] < choice.primitive_change["height"] / x[2]
    # the nearest on the extents names the axis ...
    assert min(rows, key=lambda c: c["extent_mismatch"])["shortens"] == "width"
    # ... where the four principal fluents alone would have folded the other axis
    other = min(rows, key=lambda c: c["mismatch"])
    assert other["shortens"] == "height" and other["mismatch"] < mine["mismatch"]

"""Fold primitives: the labelled folds of ``actions.txt`` as parametrised actions.

A primitive looks at the current cloth and gives a ``FoldAction``: the fold line(s), the
grasp points (one or two hands) and their place points, the mirror images of the grasp
points across the fold line, and whether two hands are needed. The robot grounding turns
grasp and place points into end-effector poses; ``FoldAction.apply`` folds the cloth.

Directions are in the garment's frame as the camera sees it: "left" is the viewer's left,
"bottom" the hem side (nearest the demonstrator). "h" folds have a horizontal line (the
bottom or top part moves), "v" folds a vertical one.
"""

import math
import re
from dataclasses import dataclass, field, replace

import numpy as np
import shapely
import shapely.ops

from .folding import Cloth, Fold, FoldError

# One hand can lift a flap flat only if its edge along the fold line is short.
HAND_SPAN_M = 0.30
GRASP_INSET_M = 0.01     # grasp this far inside the flap's edge: pinch cloth, not air


@dataclass(frozen=True)
class Grasp:
    """Where one hand pinches the cloth and where it puts that point down."""

    hand: str            # "left" or "right" (the robot faces the table from the bottom)
    point: tuple         # (x, y) on the table, metres
    height: float        # top of the cloth stack at the point, metres above the table
    place: tuple         # (x, y): the mirror image of ``point`` across the fold line

    def to_dict(self):
        return {"hand": self.hand, "point": [round(c, 5) for c in self.point],
                "height": round(self.height, 5), "place": [round(c, 5) for c in self.place]}

    @classmethod
    def from_dict(cls, d):
        return cls(d["hand"], tuple(d["point"]), float(d["height"]), tuple(d["place"]))


@dataclass(frozen=True)
class FoldAction:
    """A planned fold: one line (two for both sleeves at once) with its grasps."""

    label: str
    folds: tuple
    grasps: tuple
    two_hands: bool
    params: dict = field(default_factory=dict)

    def apply(self, cloth: Cloth) -> Cloth:
        for f in self.folds:
            cloth = cloth.fold(f)
        return cloth

    def to_dict(self):
        return {"label": self.label, "two_hands": self.two_hands,
                "folds": [f.to_dict() for f in self.folds],
                "grasps": [g.to_dict() for g in self.grasps],
                "params": {k: (round(v, 5) if isinstance(v, float) else v)
                           for k, v in self.params.items()}}

    @classmethod
    def from_dict(cls, d):
        """The action ``to_dict`` wrote (an execution's record of the fold it made): its
        fold lines exactly, its grasps to 0.01 mm."""
        return cls(d["label"], tuple(Fold.from_dict(f) for f in d["folds"]),
                   tuple(Grasp.from_dict(g) for g in d["grasps"]), bool(d["two_hands"]),
                   dict(d.get("params", {})))


def _flap(cloth, fold):
    """The part of the footprint that a fold lifts (before it turns over)."""
    return cloth.outline.intersection(fold.half_plane(True))


def plan_grasps(cloth, fold, hands=None, hand_span=HAND_SPAN_M):
    """Grasp points on the flap's far edge: one near its farthest point, or two near its
    far corners when the flap is wider along the line than ``hand_span`` (or ``hands=2``)."""
    flap = _flap(cloth, fold)
    if flap.is_empty or flap.area < 1e-6:
        raise FoldError(f"fold {fold.describe()} lifts no cloth")
    dense = shapely.segmentize(flap, 0.01)     # edge midpoints are candidates too
    pts = np.concatenate([np.asarray(p.exterior.coords) for p in shapely.get_parts(dense)
                          if hasattr(p, "exterior")])
    u = fold.signed_distance(pts)                       # away from the line
    s = (pts - np.asarray(fold.point)) @ np.asarray(fold.direction)   # along the line
    extent = float(s.max() - s.min())
    if hands is None:
        hands = 2 if extent > hand_span else 1
    if hands == 1:
        far = u >= u.max() - max(0.01, 0.1 * u.max())
        mid = 0.5 * (s[far].min() + s[far].max())
        choices = [np.flatnonzero(far)[np.argmin(np.abs(s[far] - mid))]]
    else:
        mid = 0.5 * (s.min() + s.max())
        choices = [int(np.argmax(u - (s - mid))), int(np.argmax(u + (s - mid)))]
    grasps = []
    inner = flap.buffer(-GRASP_INSET_M)                 # pinch cloth, not its very edge
    for k in choices:
        p = pts[k]
        if not inner.is_empty:
            q = shapely.ops.nearest_points(inner, shapely.Point(p))[0]
            p = np.array(q.coords[0])
        grasps.append((p, float(cloth.height_at(p))))
    # The robot stands at the bottom of the table: its left hand takes the point with smaller x.
    grasps.sort(key=lambda g: g[0][0])
    names = ["left", "right"] if len(grasps) == 2 else \
        (["left"] if grasps[0][0][0] < cloth.outline.centroid.x else ["right"])
    return tuple(Grasp(h, (float(p[0]), float(p[1])), z,
                       tuple(float(c) for c in fold.reflect(p)))
                 for h, (p, z) in zip(names, grasps))


@dataclass(frozen=True)
class SleeveFold:
    """Fold the left, right or both sleeves (with the side of the body) in along a line
    parallel to the body's side, ``inset`` metres inside the armpit (negative: outside)."""

    side: str = "left"           # "left", "right" or "both"
    inset: float = 0.03
    angle_deg: float = 0.0       # tilt of the line from the body's side

    @property
    def label(self):
        return "fold_sleeves" if self.side == "both" else f"fold_{self.side}_sleeve"

    def _fold(self, cloth, side):
        armpit = cloth.landmarks.get(f"armpit_{side}")
        hem = cloth.landmarks.get(f"hem_{side}")
        tips = [p for k, p in cloth.landmarks.items() if k.startswith(f"sleeve_{side}")]
        if armpit is None or hem is None or not tips:
            raise FoldError(f"a {cloth.garment.kind} has no {side} sleeve to fold (no "
                            f"armpit_{side}, hem_{side} and sleeve_{side}* landmarks)")
        ua, _ = cloth.to_frame(armpit)
        sign = -1.0 if side == "left" else 1.0
        u_line = ua - sign * self.inset                  # the body's side at the chest
        if not all(sign * (cloth.to_frame(t)[0] - u_line) > 0 for t in tips):
            raise FoldError(f"the {side} sleeve of the {cloth.garment.kind} is already "
                            "folded (its tip is inside the fold line)")
        a = math.radians(self.angle_deg)
        ex, ey = cloth.axes()
        normal = sign * (math.cos(a) * ex + math.sin(a) * ey)
        point = cloth.from_frame(np.array([u_line, 0.0]))
        return Fold(tuple(point), tuple(normal))

    def plan(self, cloth: Cloth) -> FoldAction:
        sides = ["left", "right"] if self.side == "both" else [self.side]
        folds = [self._fold(cloth, s) for s in sides]
        if len(folds) == 1:
            grasps = plan_grasps(cloth, folds[0])
        else:      # one hand per sleeve, each at its sleeve's far point
            grasps = tuple(replace(plan_grasps(cloth, f, hands=1)[0], hand=h)
                           for f, h in zip(folds, ("left", "right")))
        return FoldAction(self.label, tuple(folds), grasps, len(grasps) == 2,
                          {"side": self.side, "inset": self.inset, "angle_deg": self.angle_deg})


@dataclass(frozen=True)
class EdgeFold:
    """Fold a share ``fraction`` of the cloth over from one edge: a half fold (0.5) or a
    third fold (1/3), horizontal ("h": the bottom or top moves) or vertical ("v")."""

    axis: str = "h"              # "h" or "v"
    from_side: str = "bottom"    # h: "bottom"/"top"; v: "left"/"right"
    fraction: float = 0.5
    angle_deg: float = 0.0       # tilt of the line, for imprecise human folds
    kind: str = None             # "half" or "third"; by default from the fraction

    def __post_init__(self):
        ok = {"h": ("bottom", "top"), "v": ("left", "right")}
        if self.axis not in ok or self.from_side not in ok[self.axis]:
            raise FoldError(f"an {self.axis!r} fold goes from one of "
                            f"{ok.get(self.axis, ('bottom', 'top', 'left', 'right'))}, "
                            f"not {self.from_side!r}")
        if not 0.05 <= self.fraction <= 0.95:
            raise FoldError(f"fold fraction {self.fraction} must be within 0.05..0.95")

    @property
    def label(self):
        kind = self.kind or ("third" if abs(self.fraction - 1 / 3) < 0.09 else "half")
        return f"fold_{kind}_{self.axis}_from_{self.from_side}"

    def plan(self, cloth: Cloth) -> FoldAction:
        u0, v0, u1, v1 = cloth.frame_bounds()
        ex, ey = cloth.axes()
        a = math.radians(self.angle_deg)
        if self.axis == "h":
            lo, hi, axis, other = v0, v1, ey, ex
        else:
            lo, hi, axis, other = u0, u1, ex, ey
        from_low = self.from_side in ("bottom", "left")
        c = lo + self.fraction * (hi - lo) if from_low else hi - self.fraction * (hi - lo)
        centre_other = 0.5 * ((u0 + u1) if self.axis == "h" else (v0 + v1))
        uv = np.array([centre_other, c]) if self.axis == "h" else np.array([c, centre_other])
        point = cloth.from_frame(uv)
        normal = (-1.0 if from_low else 1.0) * (math.cos(a) * axis + math.sin(a) * other)
        fold = Fold(tuple(point), tuple(normal))
        grasps = plan_grasps(cloth, fold)
        return FoldAction(self.label, (fold,), grasps, len(grasps) == 2,
                          {"axis": self.axis, "from_side": self.from_side,
                           "fraction": self.fraction, "angle_deg": self.angle_deg})


@dataclass(frozen=True)
class LineFold:
    """A fold along any line: through ``a`` and ``b`` (table frame), the cloth on the
    ``side`` of a->b moves."""

    a: tuple
    b: tuple
    side: str = "left"

    @property
    def label(self):
        return "fold_line"

    def plan(self, cloth: Cloth) -> FoldAction:
        fold = Fold.through(self.a, self.b, self.side)
        # a line past the cloth lifts none of it or all of it: neither is a fold
        stays = cloth.outline.intersection(fold.half_plane(False))
        if _flap(cloth, fold).area < 1e-6 or stays.area < 1e-6:
            cloth.fold(fold)      # raises the "misses the cloth" FoldError
        grasps = plan_grasps(cloth, fold)
        return FoldAction(self.label, (fold,), grasps, len(grasps) == 2,
                          {"a": list(self.a), "b": list(self.b), "side": self.side})


_LABEL = re.compile(r"^fold_(half|third)_(h|v)_from_(bottom|top|left|right)$")

# The 11 labels of the real data, and the primitive each names.
ACTION_LABELS = ("fold_left_sleeve", "fold_right_sleeve", "fold_sleeves",
                 "fold_half_h_from_bottom", "fold_half_h_from_top",
                 "fold_half_v_from_left", "fold_half_v_from_right",
                 "fold_third_h_from_bottom", "fold_third_h_from_top",
                 "fold_third_v_from_left", "fold_third_v_from_right")


def primitive(label, **params):
    """The primitive for an ``actions.txt`` label, e.g. ``primitive("fold_third_v_from_left")``
    or ``primitive("fold_left_sleeve", inset=0.02)``; ``line:x0,y0,x1,y1[,left|right]``
    is a fold along any line."""
    text = str(label).strip()
    try:
        if text.startswith("line:"):
            parts = text[5:].split(",")
            side = "left"
            if parts and parts[-1].strip() in ("left", "right"):
                side = parts.pop().strip()
            x0, y0, x1, y1 = (float(p) for p in parts)
            return LineFold((x0, y0), (x1, y1), side)
        if text in ("fold_left_sleeve", "fold_right_sleeve", "fold_sleeves"):
            side = "both" if text == "fold_sleeves" else text.split("_")[1]
            return SleeveFold(side=side, **params)
        m = _LABEL.match(text)
        if m:
            kind, axis, side = m.groups()
            params.setdefault("fraction", 0.5 if kind == "half" else 1 / 3)
            return EdgeFold(axis=axis, from_side=side, kind=kind, **params)
    except (ValueError, TypeError) as exc:
        raise FoldError(f"bad fold {text!r} ({exc}); a line fold is line:x0,y0,x1,y1[,left|"
                        "right] in metres") from None
    raise FoldError(f"unknown fold {text!r} (known: {', '.join(ACTION_LABELS)}, or "
                    "line:x0,y0,x1,y1[,left|right])")

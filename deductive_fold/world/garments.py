"""Garments lying flat on a table: 2-D outlines in metres with named landmarks.

Each kind is a parametric outline (sizes in metres, angles in degrees) built in the
garment's own frame: x to the viewer's right, y from the hem (or bottom edge) towards the
neck (or waist), bounding-box centre at the origin. ``make_garment(kind, seed=...)``
draws a seeded random variation of the nominal sizes, the way real garments of one kind
differ. Left and right are the viewer's (the camera's), not the wearer's.

A user garment is a JSON outline (``load_outline``); it is checked to be a simple polygon
of plausible size before anything folds it.
"""

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient
from shapely.validation import explain_validity

from .. import fields
from ..artifacts import MAX_JSON_BYTES, parse_json, read_text, write_json
from ..errors import DataError

OUTLINE_SCHEMA = "deductive-fold/garment-outline"

# Plausible garment extents: anything outside is probably in the wrong unit.
MIN_EXTENT_M = 0.05
MAX_EXTENT_M = 2.5
MIN_AREA_M2 = 0.004


@dataclass(frozen=True)
class Garment:
    """One garment: outline (garment frame, metres, counter-clockwise) and landmarks."""

    kind: str
    outline: Polygon
    landmarks: dict = field(default_factory=dict)   # name -> (x, y) in metres
    sizes: dict = field(default_factory=dict)       # the parameters it was built from
    plies: int = 2                 # fabric plies of the flat garment (a shirt is a tube: 2)
    ply_thickness: float = 0.0025  # metres per ply as it lies on a table, with its loft
    color: tuple = (235, 235, 235)  # RGB of the outer face
    seed: int = None
    has_sleeves: bool = False
    # Parts of the outline covered by the bottom ply only (a shirt's front neckline shows
    # the back panel through it); garment frame polygons.
    openings: tuple = ()
    # A ply pressed under many others keeps ``compressed`` of its loose thickness; the
    # pressing builds up over ``compression_depth`` metres of loose cloth above it.
    compressed: float = 0.45
    compression_depth: float = 0.015

    @property
    def layer_thickness(self):
        """Thickness of the garment lying flat and unfolded (all its plies)."""
        return self.plies * self.ply_thickness

    def panels(self):
        """The plies as flat sheets, bottom to top: (polygon, thickness). A two-ply
        garment (front and back of a shirt, legs of pants) is two sheets, the top one
        without its openings; any further plies stay with the top sheet."""
        if self.plies == 1:
            return [(self.outline, self.ply_thickness)]
        top = self.outline
        for hole in self.openings:
            top = top.difference(hole)
        return [(self.outline, self.ply_thickness),
                (top, (self.plies - 1) * self.ply_thickness)]

    @property
    def area(self):
        """Area of the outline (the footprint spread flat)."""
        return float(self.outline.area)

    @property
    def cloth_area(self):
        """Area of fabric, all sheets: what folding conserves."""
        return float(sum(p.area for p, _ in self.panels()))

    @property
    def extent(self):
        """(width, height) of the outline's bounding box in the garment frame."""
        x0, y0, x1, y1 = self.outline.bounds
        return float(x1 - x0), float(y1 - y0)

    def to_dict(self):
        return {
            "kind": self.kind,
            "vertices": [[round(x, 9), round(y, 9)]
                         for x, y in list(self.outline.exterior.coords)[:-1]],
            "landmarks": {k: [round(v[0], 9), round(v[1], 9)] for k, v in self.landmarks.items()},
            "sizes": {k: round(float(v), 6) for k, v in self.sizes.items()},
            "plies": self.plies,
            "ply_thickness": self.ply_thickness,
            "color": list(self.color),
            "seed": self.seed,
            "has_sleeves": self.has_sleeves,
            "openings": [[[round(x, 9), round(y, 9)] for x, y in list(o.exterior.coords)[:-1]]
                         for o in self.openings],
            "compressed": self.compressed, "compression_depth": self.compression_depth,
        }

    def save(self, path):
        """Write the outline as JSON that ``load_outline`` reads back."""
        return write_json(path, self.to_dict(), OUTLINE_SCHEMA, 1)


# -- the kinds ---------------------------------------------------------------------------

@dataclass(frozen=True)
class GarmentKind:
    name: str
    description: str
    defaults: dict          # size parameter -> nominal value (m, or degrees for *_deg)
    variation: dict         # size parameter -> relative standard deviation (absolute for *_deg)
    build: object           # sizes -> (vertices, landmarks)
    plies: int = 2
    ply_thickness: float = 0.0015
    has_sleeves: bool = False
    palette: tuple = ((235, 235, 235),)
    aliases: tuple = ()


def _arc(cx, cy, rx, ry, a0, a1, n):
    """Points of an elliptical arc from angle a0 to a1 (radians), endpoints included."""
    a = np.linspace(a0, a1, n)
    return [(cx + rx * math.cos(t), cy + ry * math.sin(t)) for t in a]


def _shirt(s):
    """T-shirt and long-sleeve shirt: straight body, set-in sleeves, scooped neck. A laid
    out shirt is never quite symmetric: ``sleeve_skew_deg`` turns the right sleeve down
    and the left one up by half of it, ``hem_tilt_deg`` tilts the hem."""
    half_w, top, bottom = s["body_width"] / 2, s["length"] / 2, -s["length"] / 2
    neck_half = s["neck_width"] / 2
    tilt = math.tan(math.radians(s.get("hem_tilt_deg", 0.0))) * half_w
    lm = {}

    def side(sign, angle_deg):
        """Hem corner to shoulder of one side (x mirrored by ``sign``), bottom-up."""
        shoulder = np.array([half_w - s["shoulder_inset"], top - s["shoulder_drop"]])
        a = math.radians(angle_deg)
        along = np.array([math.cos(a), -math.sin(a)])      # down the sleeve's top edge
        across = np.array([-math.sin(a), -math.cos(a)])    # across the cuff, downwards
        tip_top = shoulder + s["sleeve_length"] * along
        # A steep, short sleeve cannot have a wide cuff: keep the cuff outside the body.
        room = (tip_top[0] - half_w - 0.015) / max(math.sin(a), 1e-6)
        tip_bottom = tip_top + min(s["sleeve_opening"], room) * across
        armpit = np.array([half_w, shoulder[1] - s["armhole_depth"]])
        if tip_bottom[0] <= half_w + 1e-3 or tip_bottom[1] >= tip_top[1]:
            raise DataError("shirt sizes give a sleeve that folds back into the body "
                            f"(sizes {_fmt(s)})")
        hem = np.array([half_w * s["hem_ratio"], bottom + sign * tilt])
        name = "right" if sign > 0 else "left"
        pts = {f"hem_{name}": hem, f"armpit_{name}": armpit,
               f"sleeve_{name}_bottom": tip_bottom, f"sleeve_{name}_top": tip_top,
               f"shoulder_{name}": shoulder}
        for k, v in pts.items():
            lm[k] = (sign * float(v[0]), float(v[1]))
        return [lm[k] for k in pts]

    skew = s.get("sleeve_skew_deg", 0.0) / 2
    right = side(1.0, s["sleeve_angle_deg"] + skew)
    left = side(-1.0, s["sleeve_angle_deg"] - skew)
    # The silhouette has the shallow back neckline; the front neckline (a deeper half
    # ellipse) only lets the back panel show through.
    back_depth = min(s["back_neck_depth"], 0.9 * s["neck_depth"])
    back = _arc(0.0, top, neck_half, back_depth, 0.0, -math.pi, 9)
    front = _arc(0.0, top, neck_half, s["neck_depth"], 0.0, -math.pi, 13)
    vertices = right + back + list(reversed(left))
    lm.update({"neck_right": (neck_half, top), "neck_left": (-neck_half, top),
               "neck_front": (0.0, top - s["neck_depth"]),
               "neck_back": (0.0, top - back_depth)})
    return vertices, lm, [front[1:-1] + list(reversed(back[1:-1]))]


def _shorts_or_pants(s):
    """Shorts and pants: waistband, hips, two legs and the crotch between them."""
    top, bottom = s["length"] / 2, -s["length"] / 2
    waist = s["waist_width"] / 2
    hip = s["hip_width"] / 2
    gap = s["hem_gap"] / 2
    outer = gap + s["leg_opening"]
    crotch = (0.0, bottom + s["inseam"])
    hip_y = max(top - s["hip_depth"], crotch[1] + 0.02)   # the hips are above the crotch
    if not (crotch[1] > bottom + 0.02 and hip_y > crotch[1] - 1e-9 and outer > gap):
        raise DataError(f"leg sizes do not make two legs below a crotch (sizes {_fmt(s)})")
    right = [(outer, bottom), (hip, hip_y), (waist, top)]
    vertices = [(gap, bottom)] + right + [(-x, y) for x, y in reversed(right)] \
        + [(-gap, bottom), crotch]
    lm = {
        "waist_right": (waist, top), "waist_left": (-waist, top),
        "hip_right": (hip, hip_y), "hip_left": (-hip, hip_y),
        "hem_right_outer": (outer, bottom), "hem_right_inner": (gap, bottom),
        "hem_left_outer": (-outer, bottom), "hem_left_inner": (-gap, bottom),
        "crotch": crotch,
    }
    return vertices, lm


def _towel(s):
    """A rectangle with slightly rounded corners."""
    w, h, r = s["width"] / 2, s["height"] / 2, s["corner_radius"]
    r = min(r, w * 0.5, h * 0.5)
    pts, lm = [], {}
    for name, (cx, cy, a0) in zip(
            ("corner_bottom_right", "corner_top_right", "corner_top_left", "corner_bottom_left"),
            ((w - r, -h + r, -math.pi / 2), (w - r, h - r, 0.0),
             (-w + r, h - r, math.pi / 2), (-w + r, -h + r, math.pi))):
        arc = _arc(cx, cy, r, r, a0, a0 + math.pi / 2, 5)
        pts += arc
        lm[name] = arc[2]            # the middle of the rounded corner
    return pts, lm


def _skirt(s):
    """An A-line skirt: narrow waist, wide hem that sags a little in the middle."""
    top, bottom = s["length"] / 2, -s["length"] / 2
    waist, hem = s["waist_width"] / 2, s["hem_width"] / 2
    if hem < waist:
        raise DataError(f"skirt hem narrower than its waist (sizes {_fmt(s)})")
    sag = s["hem_sag"]
    xs = np.linspace(-hem, hem, 9)
    hem_pts = [(float(x), bottom + sag * (x / hem) ** 2) for x in xs]   # lowest in the middle
    vertices = hem_pts + [(waist, top), (-waist, top)]
    lm = {"waist_right": (waist, top), "waist_left": (-waist, top),
          "hem_right": (hem, bottom + sag), "hem_left": (-hem, bottom + sag),
          "hem_centre": (0.0, bottom)}
    return vertices, lm


_SHIRT_PALETTE = ((238, 238, 236), (235, 235, 235), (150, 152, 158), (40, 52, 92),
                  (170, 40, 45), (60, 110, 70))

KINDS = {k.name: k for k in [
    GarmentKind(
        "t-shirt", "short-sleeve t-shirt (the training kind of the real data)",
        # Calibrated to fluents.dat through the extractor: about 0.71 m long and 0.69 m
        # across the sleeves spread flat; a body of about 0.45 m once the sleeves are in.
        defaults=dict(body_width=0.44, length=0.71, shoulder_inset=0.035, shoulder_drop=0.055,
                      sleeve_length=0.16, sleeve_opening=0.21, sleeve_angle_deg=6.0,
                      armhole_depth=0.235, neck_width=0.18, neck_depth=0.09,
                      back_neck_depth=0.02, hem_ratio=0.92, sleeve_skew_deg=0.0,
                      hem_tilt_deg=0.0),
        variation=dict(body_width=0.04, length=0.04, shoulder_inset=0.2, shoulder_drop=0.15,
                       sleeve_length=0.06, sleeve_opening=0.05, sleeve_angle_deg=4.0,
                       armhole_depth=0.05, neck_width=0.06, neck_depth=0.10,
                       back_neck_depth=0.2, hem_ratio=0.03, sleeve_skew_deg=8.0,
                       hem_tilt_deg=1.5),
        build=_shirt, plies=2, ply_thickness=0.0025, has_sleeves=True,
        palette=_SHIRT_PALETTE, aliases=("tshirt", "t_shirt", "tee")),
    GarmentKind(
        "long-sleeve-shirt", "long-sleeve shirt or sweatshirt",
        defaults=dict(body_width=0.52, length=0.72, shoulder_inset=0.03, shoulder_drop=0.04,
                      sleeve_length=0.62, sleeve_opening=0.11, sleeve_angle_deg=55.0,
                      armhole_depth=0.23, neck_width=0.19, neck_depth=0.08,
                      back_neck_depth=0.02, hem_ratio=1.0, sleeve_skew_deg=0.0,
                      hem_tilt_deg=0.0),
        variation=dict(body_width=0.04, length=0.04, shoulder_inset=0.2, shoulder_drop=0.15,
                       sleeve_length=0.06, sleeve_opening=0.08, sleeve_angle_deg=4.0,
                       armhole_depth=0.05, neck_width=0.06, neck_depth=0.10,
                       back_neck_depth=0.2, hem_ratio=0.03, sleeve_skew_deg=6.0,
                       hem_tilt_deg=1.5),
        build=_shirt, plies=2, ply_thickness=0.003, has_sleeves=True,
        palette=_SHIRT_PALETTE, aliases=("long_sleeve_shirt", "longsleeve", "sweatshirt")),
    GarmentKind(
        "shorts", "shorts with short legs",
        defaults=dict(waist_width=0.40, hip_width=0.48, hip_depth=0.14, length=0.36,
                      inseam=0.10, leg_opening=0.23, hem_gap=0.04),
        variation=dict(waist_width=0.05, hip_width=0.04, hip_depth=0.08, length=0.06,
                       inseam=0.12, leg_opening=0.06, hem_gap=0.3),
        build=_shorts_or_pants, plies=2, ply_thickness=0.0028,
        palette=((60, 70, 110), (120, 110, 90), (30, 30, 32), (200, 190, 160))),
    GarmentKind(
        "pants", "long trousers",
        defaults=dict(waist_width=0.40, hip_width=0.50, hip_depth=0.18, length=1.02,
                      inseam=0.74, leg_opening=0.20, hem_gap=0.10),
        variation=dict(waist_width=0.05, hip_width=0.04, hip_depth=0.08, length=0.03,
                       inseam=0.03, leg_opening=0.06, hem_gap=0.2),
        build=_shorts_or_pants, plies=2, ply_thickness=0.0032,
        palette=((50, 60, 95), (90, 80, 70), (30, 30, 32), (180, 170, 140)),
        aliases=("trousers", "jeans")),
    GarmentKind(
        "towel", "rectangular bath or hand towel",
        defaults=dict(width=0.70, height=0.45, corner_radius=0.015),
        variation=dict(width=0.06, height=0.06, corner_radius=0.2),
        build=_towel, plies=1, ply_thickness=0.006,
        palette=((245, 245, 240), (120, 170, 210), (220, 200, 150), (200, 90, 90))),
    GarmentKind(
        "skirt", "A-line skirt",
        defaults=dict(waist_width=0.36, hem_width=0.62, length=0.52, hem_sag=0.03),
        variation=dict(waist_width=0.05, hem_width=0.05, length=0.05, hem_sag=0.3),
        build=_skirt, plies=2, ply_thickness=0.002,
        palette=((30, 30, 32), (150, 40, 60), (70, 90, 140), (210, 200, 180))),
]}

_ALIASES = {a: k.name for k in KINDS.values() for a in (k.name, *k.aliases)}


def _fmt(sizes):
    return ", ".join(f"{k}={v:.3g}" for k, v in sizes.items())


def garment_kind(name) -> GarmentKind:
    """The kind called ``name`` (case, '-' and '_' do not matter), or a DataError."""
    key = str(name).strip().lower()
    found = _ALIASES.get(key) or _ALIASES.get(key.replace("_", "-"))
    if found is None:
        raise DataError(f"unknown garment kind {name!r} (known: {', '.join(KINDS)}; or give "
                        "a JSON outline file)")
    return KINDS[found]


def garment_kinds():
    """Names of the built-in kinds."""
    return list(KINDS)


def make_garment(kind, seed=None, vary=None, **sizes) -> Garment:
    """A garment of ``kind``. ``seed`` draws a random variation of the nominal sizes
    (``vary=False`` keeps them nominal but still draws the colour); ``sizes`` override
    single parameters, in metres (degrees for ``*_deg``)."""
    k = garment_kind(kind)
    unknown = sorted(set(sizes) - set(k.defaults))
    if unknown:
        raise DataError(f"{k.name} has no size {', '.join(unknown)} "
                        f"(sizes: {', '.join(k.defaults)})")
    s = dict(k.defaults)
    rng = np.random.default_rng(seed) if seed is not None else None
    if rng is not None and (vary is None or vary):
        overall = float(np.clip(rng.normal(1.0, 0.04), 0.9, 1.1))   # garment size (S/M/L)
        for name, sd in k.variation.items():
            z = float(np.clip(rng.normal(), -2.5, 2.5))
            if name.endswith("_deg"):
                s[name] = s[name] + sd * z
            else:
                s[name] = s[name] * (1.0 + sd * z) * overall
    for name, v in sizes.items():
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise DataError(f"{k.name} size {name}={v!r} is not a number") from None
        if not math.isfinite(v) or (v <= 0 and not name.endswith("_deg")):
            raise DataError(f"{k.name} size {name}={v} must be a positive length in metres")
        s[name] = v
    built = k.build(s)
    vertices, landmarks = built[:2]
    color = k.palette[0] if rng is None else k.palette[int(rng.integers(len(k.palette)))]
    outline, landmarks, shift = _checked_polygon(vertices, landmarks, source=None, what=k.name)
    openings = _openings(built[2] if len(built) > 2 else [], shift, outline, None, k.name)
    return Garment(kind=k.name, outline=outline, landmarks=landmarks, sizes=s, plies=k.plies,
                   ply_thickness=k.ply_thickness, color=tuple(int(c) for c in color),
                   seed=seed, has_sleeves=k.has_sleeves, openings=openings)


def _openings(rings, shift, outline, source, what):
    """Opening polygons, moved like the outline and clipped to it."""
    out = []
    for i, ring in enumerate(rings):
        try:
            poly = Polygon(np.asarray(ring, float).reshape(-1, 2))
        except (ValueError, shapely.errors.GEOSException):
            raise DataError(f"{what}: opening {i} must be a list of [x, y] vertices",
                            source) from None
        if len(poly.exterior.coords) < 4 or not poly.is_valid:
            raise DataError(f"{what}: opening {i} is not a simple polygon", source)
        poly = shapely.affinity.translate(poly, -shift[0], -shift[1]).intersection(outline)
        if poly.area > 1e-6:
            out.extend(p for p in shapely.get_parts(poly) if isinstance(p, Polygon))
    return tuple(out)


# -- validation and user outlines --------------------------------------------------------

def _checked_polygon(vertices, landmarks, source, what):
    """Validate vertices as a simple polygon of garment size; centre it; CCW."""
    pts = np.asarray(vertices, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
        raise DataError(f"{what}: need at least 3 vertices [x, y], got shape "
                        f"{tuple(pts.shape)}", source)
    if not np.all(np.isfinite(pts)):
        raise DataError(f"{what}: vertex coordinates must be finite numbers", source)
    if np.allclose(pts[0], pts[-1]):
        pts = pts[:-1]                        # a closed ring given explicitly
    keep = np.ones(len(pts), bool)
    keep[1:] = np.any(np.abs(np.diff(pts, axis=0)) > 1e-9, axis=1)
    pts = pts[keep]
    if len(pts) < 3:
        raise DataError(f"{what}: fewer than 3 distinct vertices", source)
    poly = Polygon(pts)
    if not poly.exterior.is_simple or not poly.is_valid:
        why = explain_validity(poly)
        raise DataError(f"{what}: outline is not a simple polygon ({why}); its edges must "
                        "not cross or touch each other", source)
    x0, y0, x1, y1 = poly.bounds
    w, h = x1 - x0, y1 - y0
    if max(w, h) > MAX_EXTENT_M:
        raise DataError(f"{what}: implausible size {w:.3g} x {h:.3g} m (largest garment "
                        f"extent is {MAX_EXTENT_M} m; vertices must be in metres, not mm or "
                        "cm)", source)
    if min(w, h) < MIN_EXTENT_M or poly.area < MIN_AREA_M2:
        raise DataError(f"{what}: implausible size {w:.3g} x {h:.3g} m, area "
                        f"{poly.area:.3g} m^2 (need at least {MIN_EXTENT_M} m each way and "
                        f"{MIN_AREA_M2} m^2)", source)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    poly = orient(shapely.affinity.translate(poly, -cx, -cy), sign=1.0)
    lm = {}
    for name, p in (landmarks or {}).items():
        try:
            x, y = (float(p[0]), float(p[1]))
            if len(p) != 2 or not (math.isfinite(x) and math.isfinite(y)):
                raise ValueError
        except (TypeError, ValueError, IndexError, KeyError):
            raise DataError(f"{what}: landmark {name!r} must be [x, y] in metres, got "
                            f"{p!r}", source) from None
        q = shapely.Point(x - cx, y - cy)
        if poly.distance(q) > 0.02:
            raise DataError(f"{what}: landmark {name!r} at ({x:.3f}, {y:.3f}) is "
                            f"{poly.distance(q):.3f} m outside the outline", source)
        lm[str(name)] = (x - cx, y - cy)
    return poly, lm, (cx, cy)


def load_outline(path) -> Garment:
    """A user garment from a JSON outline::

        {"kind": "apron", "vertices": [[x, y], ...], "landmarks": {"name": [x, y]},
         "plies": 1, "ply_thickness": 0.002, "color": [r, g, b]}

    Vertices are in metres, in order around the outline; only ``vertices`` is required.
    """
    path = Path(path)
    text = read_text(path, "garment outline file", max_bytes=MAX_JSON_BYTES)
    doc = parse_json(text, path, DataError)
    if not isinstance(doc, dict):
        raise DataError("garment outline must be a JSON object with a 'vertices' list", path)
    if "schema" in doc and doc["schema"] != OUTLINE_SCHEMA:
        raise DataError(f"expected schema {OUTLINE_SCHEMA!r}, found {doc['schema']!r}", path)
    if "vertices" not in doc:
        raise DataError("garment outline has no 'vertices' list of [x, y] in metres", path)
    verts = doc["vertices"]
    if not isinstance(verts, list) or not all(
            isinstance(v, (list, tuple)) and len(v) == 2
            and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in v)
            for v in verts):
        raise DataError("'vertices' must be a list of [x, y] number pairs in metres", path)
    landmarks = doc.get("landmarks") or {}
    if not isinstance(landmarks, dict):
        raise DataError("'landmarks' must be an object of name: [x, y]", path)
    name = str(doc.get("kind") or doc.get("name") or path.stem)
    outline, landmarks, shift = _checked_polygon(verts, landmarks, path, f"garment {name!r}")
    rings = doc.get("openings") or []
    if not isinstance(rings, list):
        raise DataError("'openings' must be a list of polygons (lists of [x, y])", path)
    for i, ring in enumerate(rings):   # finite pairs: a null vertex reaches GEOS as an open ring
        for j, v in enumerate(fields.array(ring, f"openings[{i}]", path)):
            fields.numbers(v, f"openings[{i}][{j}]", path, n=2)
    openings = _openings(rings, shift, outline, path, f"garment {name!r}")
    try:
        plies = int(doc.get("plies", 1))
        ply = float(doc.get("ply_thickness", 0.002))
        color = tuple(int(c) for c in doc.get("color", (200, 200, 200)))
        compressed = float(doc.get("compressed", Garment.compressed))
        depth = float(doc.get("compression_depth", Garment.compression_depth))
    except (TypeError, ValueError, OverflowError):
        raise DataError("'plies' must be an integer, 'ply_thickness', 'compressed' and "
                        "'compression_depth' numbers and 'color' three integers 0-255",
                        path) from None
    if not (1 <= plies <= 8 and 0.0002 <= ply <= 0.02 and len(color) == 3
            and all(0 <= c <= 255 for c in color)):
        raise DataError(f"implausible plies={plies}, ply_thickness={ply} m or color={color} "
                        "(need 1-8 plies of 0.2-20 mm, RGB 0-255)", path)
    if not (0.05 <= compressed <= 1.0 and 0.0005 <= depth <= 0.2):
        raise DataError(f"implausible compressed={compressed} or compression_depth={depth} m "
                        "(need 0.05-1 and 0.5-200 mm)", path)
    return Garment(kind=name, outline=outline, landmarks=landmarks,
                   sizes={}, plies=plies, ply_thickness=ply, color=color, seed=None,
                   has_sleeves=_has_sleeve_landmarks(landmarks), openings=openings,
                   compressed=compressed, compression_depth=depth)


def _has_sleeve_landmarks(landmarks):
    need = [f"{p}_{s}" for p in ("armpit", "hem") for s in ("left", "right")]
    return all(n in landmarks for n in need) and any(
        n.startswith("sleeve_left") for n in landmarks) and any(
        n.startswith("sleeve_right") for n in landmarks)


def garment_from_spec(spec, seed=None) -> Garment:
    """``spec`` is a kind name or a path to a JSON outline (anything ending in .json)."""
    text = str(spec)
    known = text.strip().lower() in _ALIASES or text.strip().lower().replace("_", "-") in _ALIASES
    if not known and (text.lower().endswith(".json") or Path(text).is_file()):
        return load_outline(text)
    return make_garment(text, seed=seed)

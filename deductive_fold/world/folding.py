"""Paper-like folds of a cloth lying on the table.

A cloth is a stack of layers, bottom to top; each layer is a shapely polygon in the table
frame (metres, z up) with its own thickness. A fold is a line on the table and the side
that moves: every layer's part on that side is reflected across the line and laid on top
of the stack in reverse order (the flap turns over, so its top ply ends up lowest and face
down). Each layer keeps its own loose thickness; the height of the cloth above a point of
the table is the height of the stack of layers over it, each ply pressed by the plies
above it (``stack_height``), so thickness and height are physical, not guessed.

Shapely does the clipping and reflection; nothing here clips polygons by hand.
"""

import math
from dataclasses import dataclass, field, replace

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import MultiPolygon, Polygon

from ..errors import DataError

_HALF_PLANE = 50.0     # metres: "infinitely" far for any table
_MIN_AREA = 1e-6       # m^2 (1 mm x 1 mm): a smaller piece is numerical dust
_GRID = 1e-7           # m: coordinate precision of the layer polygons (0.1 micron)


def stack_height(thicknesses, compressed=0.45, depth=0.015):
    """Height of a stack of layers, ``thicknesses`` (loose, metres) from the bottom up.

    A ply under a load of ``L`` metres of loose cloth keeps the share
    ``compressed + (1 - compressed) * exp(-L / depth)`` of its thickness: the top ply
    keeps its loft, deep plies flatten to ``compressed`` of it. Arrays broadcast: each
    entry of ``thicknesses`` may be an array (one value per point or pixel); the result has
    their dtype (float32 for a rendered height field).
    """
    layers = [np.asarray(t) for t in thicknesses]
    load = total = np.zeros((), np.result_type(*layers, 0.0))
    for t in reversed(layers):
        total = total + t * (compressed + (1.0 - compressed) * np.exp(-load / depth))
        load = load + t
    return total[()] if total.ndim == 0 else total


class FoldError(DataError):
    """A fold cannot be made as asked (its line misses the cloth, a sleeve is gone ...)."""


def _polygonal(geom):
    """Only the polygon parts of ``geom`` above dust size, as a (Multi)Polygon or None."""
    if geom is None or geom.is_empty:
        return None
    parts = [p for p in shapely.get_parts(geom)
             if isinstance(p, Polygon) and p.area > _MIN_AREA]
    parts = [q for p in parts for q in shapely.get_parts(shapely.make_valid(p))
             if isinstance(q, Polygon) and q.area > _MIN_AREA]
    if not parts:
        return None
    return parts[0] if len(parts) == 1 else MultiPolygon(parts)


@dataclass(frozen=True)
class Fold:
    """A fold line through ``point`` and the side that moves: the half-plane into which
    the unit ``normal`` points, ``(q - point) . normal > 0``."""

    point: tuple
    normal: tuple

    def __post_init__(self):
        p = np.asarray(self.point, float).reshape(2)
        n = np.asarray(self.normal, float).reshape(2)
        norm = float(np.hypot(*n))
        if not (np.all(np.isfinite(p)) and np.isfinite(norm) and norm > 1e-12):
            raise FoldError(f"fold needs a finite point and a non-zero normal, got point "
                            f"{self.point} normal {self.normal}")
        object.__setattr__(self, "point", (float(p[0]), float(p[1])))
        object.__setattr__(self, "normal", (float(n[0] / norm), float(n[1] / norm)))

    # -- constructors ---------------------------------------------------------------
    @classmethod
    def through(cls, a, b, side="left"):
        """The line from ``a`` to ``b``; the cloth on its ``side`` ("left"/"right" when
        walking from a to b) moves."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        d = b - a
        if float(np.hypot(*d)) < 1e-9:
            raise FoldError(f"fold line needs two distinct points, got {tuple(a)} twice")
        left = np.array([-d[1], d[0]])
        if side not in ("left", "right"):
            raise FoldError(f"fold side must be 'left' or 'right', got {side!r}")
        return cls(tuple(a), tuple(left if side == "left" else -left))

    @classmethod
    def from_grasp_place(cls, grasp, place):
        """The fold that lays the cloth point ``grasp`` down at ``place``: the
        perpendicular bisector of grasp -> place, the grasp's side moving."""
        g, q = np.asarray(grasp, float)[:2], np.asarray(place, float)[:2]
        if float(np.hypot(*(g - q))) < 1e-9:
            raise FoldError(f"a fold needs a place apart from its grasp, got {tuple(g)} twice")
        return cls(tuple((g + q) / 2), tuple(g - q))

    @classmethod
    def from_hands(cls, pairs, min_travel=0.005):
        """The fold made by hands that carried cloth points (grasp, place): one hand, its
        bisector; two, the line through both midpoints (each on the fold line of a
        reflection), the grasps' side moving. A hand that let go where it took hold gives a
        point that stays on the line. None when no hand moved ``min_travel``."""
        pairs = [(np.asarray(g, float)[:2], np.asarray(q, float)[:2]) for g, q in pairs]
        moved = [(g, q) for g, q in pairs if float(np.hypot(*(g - q))) >= min_travel]
        if len(pairs) > 2:
            raise FoldError(f"a fold is made by one or two hands, not {len(pairs)}")
        if not moved:
            return None
        if len(pairs) == 1:
            return cls.from_grasp_place(*moved[0])
        mids = [(g + q) / 2 for g, q in pairs]
        if float(np.hypot(*(mids[1] - mids[0]))) < 0.01:
            n = sum((g - q) / np.hypot(*(g - q)) for g, q in moved)
            return cls(tuple(sum(mids) / len(mids)), tuple(n))
        d = mids[1] - mids[0]
        n = np.array([-d[1], d[0]])
        grasps = np.mean([g for g, _ in moved], axis=0)
        if (grasps - mids[0]) @ n < 0:
            n = -n
        return cls(tuple(mids[0]), tuple(n))

    @classmethod
    def vertical(cls, x, moving="right"):
        """The line x = const; ``moving`` is "left" (x smaller) or "right"."""
        return cls((x, 0.0), (1.0, 0.0) if moving == "right" else (-1.0, 0.0))

    @classmethod
    def horizontal(cls, y, moving="below"):
        """The line y = const; ``moving`` is "below" (y smaller) or "above"."""
        return cls((0.0, y), (0.0, -1.0) if moving == "below" else (0.0, 1.0))

    # -- geometry -------------------------------------------------------------------
    @property
    def direction(self):
        """Unit vector along the line (the normal turned clockwise)."""
        nx, ny = self.normal
        return (ny, -nx)

    def signed_distance(self, xy):
        """Distance of points from the line, positive on the moving side."""
        q = np.asarray(xy, float) - np.asarray(self.point)
        return q @ np.asarray(self.normal)

    def reflect(self, xy):
        """Mirror images of points across the line."""
        q = np.atleast_2d(np.asarray(xy, float))
        d = self.signed_distance(q)
        out = q - 2.0 * d[:, None] * np.asarray(self.normal)[None, :]
        return out if np.ndim(xy) > 1 else out[0]

    def _matrix(self):
        n = np.asarray(self.normal)
        r = np.eye(2) - 2.0 * np.outer(n, n)
        t = 2.0 * (np.asarray(self.point) @ n) * n
        return [r[0, 0], r[0, 1], r[1, 0], r[1, 1], t[0], t[1]]

    def reflect_geometry(self, geom):
        return affinity.affine_transform(geom, self._matrix())

    def half_plane(self, moving=True):
        """A big polygon covering the moving (or the staying) side of the line."""
        p, n, t = (np.asarray(self.point), np.asarray(self.normal), np.asarray(self.direction))
        s = 1.0 if moving else -1.0
        a, b = p - _HALF_PLANE * t, p + _HALF_PLANE * t
        return Polygon([a, b, b + s * _HALF_PLANE * n, a + s * _HALF_PLANE * n])

    def segment(self, bounds, margin=0.05):
        """The part of the line inside the box ``bounds`` (+ margin), for drawing."""
        x0, y0, x1, y1 = bounds
        box = shapely.box(x0 - margin, y0 - margin, x1 + margin, y1 + margin)
        p, t = np.asarray(self.point), np.asarray(self.direction)
        line = shapely.LineString([p - _HALF_PLANE * t, p + _HALF_PLANE * t])
        return line.intersection(box)

    def describe(self):
        (px, py), (nx, ny) = self.point, self.normal
        return f"line through ({px:.3f}, {py:.3f}) m moving the side towards ({nx:.2f}, {ny:.2f})"

    def to_dict(self):
        return {"point": list(self.point), "normal": list(self.normal)}

    @classmethod
    def from_dict(cls, d):
        return cls(tuple(d["point"]), tuple(d["normal"]))


@dataclass(frozen=True)
class Layer:
    """One flat piece of cloth in the stack."""

    shape: object          # shapely Polygon or MultiPolygon, table frame
    thickness: float       # metres
    face_up: bool = True   # the garment's outer face looks up (False after an odd number of flips)
    source: int = 0        # index of the garment layer it was cut from

    @property
    def area(self):
        return float(self.shape.area)


@dataclass(frozen=True)
class FoldRecord:
    """What a fold did to the stack, so that ``Cloth.unfold`` can undo it exactly."""

    fold: Fold
    stay_from: tuple       # old stack index of each staying layer (new indices 0..)
    moved_from: tuple      # old stack index of each moved layer, in new stack order
    old_count: int
    moved_landmarks: tuple


@dataclass(frozen=True)
class Cloth:
    """A garment on the table: a stack of layers, the landmarks and the fold history."""

    garment: object
    layers: tuple
    landmarks: dict = field(default_factory=dict)
    frame_angle: float = 0.0     # radians: the garment's x axis on the table
    history: tuple = ()

    # -- making one -----------------------------------------------------------------
    @classmethod
    def lay_flat(cls, garment, position=(0.0, 0.0), angle_deg=0.0):
        """The garment spread flat, its outline centred at ``position`` and turned by
        ``angle_deg`` on the table."""
        a = math.radians(float(angle_deg))
        c, s = math.cos(a), math.sin(a)
        m = [c, -s, s, c, float(position[0]), float(position[1])]
        layers = tuple(
            Layer(_polygonal(shapely.set_precision(affinity.affine_transform(panel, m), _GRID)),
                  thickness, True, i)
            for i, (panel, thickness) in enumerate(garment.panels()))
        lm = {k: (c * x - s * y + position[0], s * x + c * y + position[1])
              for k, (x, y) in garment.landmarks.items()}
        return cls(garment, layers, lm, a, ())

    # -- measures -------------------------------------------------------------------
    @property
    def area(self):
        """Area of cloth material (all layers): conserved by folding."""
        return float(sum(layer.area for layer in self.layers))

    @property
    def outline(self):
        """The footprint on the table: the union of all layers."""
        return shapely.unary_union([layer.shape for layer in self.layers])

    @property
    def n_layers(self):
        return len(self.layers)

    def layers_at(self, xy):
        """Number of layers over each point."""
        q = np.atleast_2d(np.asarray(xy, float))
        count = np.zeros(len(q), int)
        for layer in self.layers:
            count += shapely.contains_xy(layer.shape, q[:, 0], q[:, 1])
        return count if np.ndim(xy) > 1 else int(count[0])

    def height_at(self, xy):
        """Height of the cloth's top above the table at each point (metres): the stack
        of layers over it, pressed by its own weight (``stack_height``)."""
        q = np.atleast_2d(np.asarray(xy, float))
        g = self.garment
        h = stack_height([layer.thickness * shapely.contains_xy(layer.shape, q[:, 0], q[:, 1])
                          for layer in self.layers], g.compressed, g.compression_depth)
        h = np.zeros(len(q)) + h
        return h if np.ndim(xy) > 1 else float(h[0])

    def loose_height_at(self, xy):
        """The sum of the loose thicknesses of the layers over each point (no pressing)."""
        q = np.atleast_2d(np.asarray(xy, float))
        h = np.zeros(len(q))
        for layer in self.layers:
            h += layer.thickness * shapely.contains_xy(layer.shape, q[:, 0], q[:, 1])
        return h if np.ndim(xy) > 1 else float(h[0])

    def regions(self):
        """The footprint cut into faces of constant stacking: list of
        (polygon, layer count, height above the table), exact up to 0.1 micron."""
        edges = shapely.unary_union([shapely.set_precision(layer.shape.boundary, _GRID)
                                     for layer in self.layers])
        # Keep even tiny faces: their area counts, once per layer over them.
        faces = [f for f in shapely.get_parts(shapely.polygonize(shapely.get_parts(edges)))
                 if f.area > 1e-12]
        if not faces:
            return []
        pts = np.array([f.point_on_surface().coords[0] for f in faces])
        count = self.layers_at(pts)
        height = self.height_at(pts)
        return [(f, int(c), float(h)) for f, c, h in zip(faces, count, height) if c > 0]

    @property
    def max_layers(self):
        return max((c for _, c, _ in self.regions()), default=0)

    @property
    def max_height(self):
        return max((h for _, _, h in self.regions()), default=0.0)

    # -- the garment's own frame ----------------------------------------------------
    def axes(self):
        """Unit x and y axes of the garment frame in the table frame."""
        c, s = math.cos(self.frame_angle), math.sin(self.frame_angle)
        return np.array([c, s]), np.array([-s, c])

    def to_frame(self, xy):
        """Table coordinates -> garment-frame coordinates (same origin, turned)."""
        ex, ey = self.axes()
        q = np.asarray(xy, float)
        return np.stack([q @ ex, q @ ey], axis=-1)

    def from_frame(self, uv):
        ex, ey = self.axes()
        q = np.asarray(uv, float)
        return q[..., :1] * ex + q[..., 1:2] * ey

    def frame_bounds(self):
        """(umin, vmin, umax, vmax): the footprint's bounding box along the garment axes."""
        pts = np.concatenate([np.asarray(p.exterior.coords)
                              for layer in self.layers for p in shapely.get_parts(layer.shape)])
        uv = self.to_frame(pts)
        return (*uv.min(axis=0), *uv.max(axis=0))

    # -- folding --------------------------------------------------------------------
    def fold(self, fold: Fold):
        """The cloth after ``fold``; a FoldError if its line misses the cloth."""
        moving_side, staying_side = fold.half_plane(True), fold.half_plane(False)
        stay, moved = [], []
        for i, layer in enumerate(self.layers):
            s = _polygonal(shapely.set_precision(layer.shape.intersection(staying_side), _GRID))
            m = _polygonal(layer.shape.intersection(moving_side))
            if s is not None:
                stay.append((i, replace(layer, shape=s)))
            if m is not None:
                m = _polygonal(shapely.set_precision(fold.reflect_geometry(m), _GRID))
                moved.append((i, replace(layer, shape=m, face_up=not layer.face_up)))
        if not moved or not stay:
            x0, y0, x1, y1 = self.outline.bounds
            what = "nothing would move" if not moved else "nothing would stay on the table"
            raise FoldError(f"fold {fold.describe()} misses the cloth ({what}; the cloth "
                            f"spans x {x0:.3f}..{x1:.3f} m, y {y0:.3f}..{y1:.3f} m)")
        moved.reverse()      # the flap turns over: its top layer lands lowest
        names = tuple(k for k, p in self.landmarks.items() if fold.signed_distance(p) > 0)
        lm = dict(self.landmarks)
        for k in names:
            lm[k] = tuple(fold.reflect(lm[k]))
        record = FoldRecord(fold, tuple(i for i, _ in stay), tuple(i for i, _ in moved),
                            len(self.layers), names)
        layers = tuple(layer for _, layer in stay) + tuple(layer for _, layer in moved)
        return replace(self, layers=layers, landmarks=lm, history=self.history + (record,))

    def unfold(self):
        """Undo the last fold: lift its flap back across the line and rejoin each piece
        to the layer it was cut from."""
        if not self.history:
            raise FoldError("the cloth is not folded; there is nothing to unfold")
        rec = self.history[-1]
        n_stay = len(rec.stay_from)
        pieces = {}
        for i, layer in zip(rec.stay_from, self.layers[:n_stay]):
            pieces.setdefault(i, []).append(layer)
        for i, layer in zip(rec.moved_from, self.layers[n_stay:]):
            back = shapely.set_precision(rec.fold.reflect_geometry(layer.shape), _GRID)
            pieces.setdefault(i, []).append(replace(layer, shape=back,
                                                    face_up=not layer.face_up))
        layers = []
        for i in range(rec.old_count):
            parts = pieces[i]
            shapes = [parts[0].shape]
            # Both sides of the cut were rounded to the grid on their own: snap the lifted
            # piece onto its other half so that they join along the fold line again.
            shapes += [shapely.snap(p.shape, parts[0].shape, 10 * _GRID) for p in parts[1:]]
            shape = shapely.set_precision(shapely.unary_union(shapes), _GRID)
            # A hairline hole left along the seam is not cloth missing: fill it.
            shape = shapely.union_all([
                Polygon(p.exterior, [r for r in p.interiors if Polygon(r).area > _MIN_AREA])
                for p in shapely.get_parts(shape) if isinstance(p, Polygon)])
            layers.append(replace(parts[0], shape=_polygonal(shape)))
        lm = dict(self.landmarks)
        for k in rec.moved_landmarks:
            lm[k] = tuple(rec.fold.reflect(lm[k]))
        return replace(self, layers=tuple(layers), landmarks=lm, history=self.history[:-1])

    def slide(self, dx, dy):
        """The cloth pushed across the table by (dx, dy) metres, unchanged otherwise (its
        fold history moves with it, so ``unfold`` still works)."""
        dx, dy = float(dx), float(dy)
        layers = tuple(replace(layer, shape=_polygonal(shapely.set_precision(
            affinity.translate(layer.shape, dx, dy), _GRID))) for layer in self.layers)
        lm = {k: (x + dx, y + dy) for k, (x, y) in self.landmarks.items()}
        history = tuple(replace(r, fold=Fold((r.fold.point[0] + dx, r.fold.point[1] + dy),
                                             r.fold.normal)) for r in self.history)
        return replace(self, layers=layers, landmarks=lm, history=history)

    def summary(self):
        """Plain numbers for reports and JSON."""
        x0, y0, x1, y1 = self.outline.bounds
        u0, v0, u1, v1 = self.frame_bounds()
        regions = self.regions()      # once: max_layers and max_height each polygonise
        return {"layers": self.n_layers,
                "max_layers": max((c for _, c, _ in regions), default=0),
                "max_height_m": round(max((h for _, _, h in regions), default=0.0), 5),
                "footprint_m2": round(float(self.outline.area), 5),
                "cloth_area_m2": round(self.area, 5),
                "extent_m": [round(float(u1 - u0), 4), round(float(v1 - v0), 4)],
                "bounds_m": [round(float(b), 4) for b in (x0, y0, x1, y1)]}

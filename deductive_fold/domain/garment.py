"""GarmentFacts: what a task knows about its garment that the fluents cannot see.

The fluents measure the cloth as it lies now; they cannot say how many sleeves are still
there to fold, nor how large the garment was before any fold. A planning task names its
garment by these facts:

- ``kind``: a cloth-world kind (``t-shirt``, ``pants`` ...), ``outline`` for a user's
  outline, or ``unknown`` when only a flat state is known;
- ``sleeves``: how many sleeves it has to fold (a t-shirt 2, pants 0);
- ``flat_width``, ``flat_height``: the extents of the flat, unfolded garment along its
  first and second principal axes (the fluents ``width`` and ``height`` of its flat state,
  so ``flat_width >= flat_height``), metres;
- ``body_width``, ``body_height``: the extents of its body, what lies on the table once
  every sleeve is folded in (its flat extents for a garment without sleeves; None where
  only a flat state is known), metres.

The domain's preconditions and effects on ``width`` and ``height`` are relative to these extents,
so the same operators fold a small and a large garment: a sleeve fold's to the flat
extents, any other fold's to the body's (through the operator model's body ratio,
``FluentScales.references``), so that the body folds learned on t-shirts apply to a
long-sleeve shirt, whose arms make its flat width half as large again, and to a towel.
The flat extents of a kind come from its outline (``from_garment``; the body's from the
outline with its sleeves folded in the cloth world); of a measured garment from its flat
state (``from_state``, with the body of the same garment's outline in proportion,
``like``), which is what the planner uses when the task starts flat.

    facts = GarmentFacts.from_kind("long-sleeve-shirt", seed=3)
    facts = GarmentFacts.from_outline("my_apron.json")
    facts = GarmentFacts.from_state({"width": 0.75, "height": 0.69})
"""

import math
from dataclasses import asdict, dataclass, replace

from ..errors import DataError

KINDS_WITHOUT_WORLD = ("outline", "unknown")
# The extents the facts hold, and the fluent each one is the flat value of.
FLAT_FLUENTS = {"flat_width": "width", "flat_height": "height"}
BODY_FLUENTS = {"body_width": "width", "body_height": "height"}


def body_extents(garment):
    """(shorter, longer) side of the box of ``garment`` (a cloth-world Garment with
    sleeves) once both its sleeves are folded in by the cloth world's sleeve fold, along
    the garment frame, metres; None when the cloth world cannot fold them (an outline
    whose sleeve landmarks no sleeve fold fits): the body is then not known."""
    from ..world.folding import Cloth, FoldError
    from ..world.primitives import primitive

    cloth = Cloth.lay_flat(garment)
    try:
        for side in ("left", "right"):
            cloth = primitive(f"fold_{side}_sleeve").plan(cloth).apply(cloth)
    except FoldError:
        return None
    u0, v0, u1, v1 = cloth.frame_bounds()
    return sorted((u1 - u0, v1 - v0))


@dataclass(frozen=True)
class GarmentFacts:
    kind: str
    sleeves: int
    flat_width: float
    flat_height: float
    source: str = ""
    body_width: float = None
    body_height: float = None

    def __post_init__(self):
        if not isinstance(self.kind, str) or not self.kind:
            raise DataError(f"garment facts: kind must be a non-empty string, got {self.kind!r}")
        if not (isinstance(self.sleeves, int) and not isinstance(self.sleeves, bool)
                and 0 <= self.sleeves <= 2):
            raise DataError(f"garment facts: sleeves must be 0, 1 or 2, got {self.sleeves!r}")
        for key in FLAT_FLUENTS:
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise DataError(f"garment facts: {key} must be a length > 0 in metres, "
                                f"got {v!r}")
            object.__setattr__(self, key, float(v))
        if self.flat_height > self.flat_width:
            raise DataError(f"garment facts: flat_height {self.flat_height:g} exceeds "
                            f"flat_width {self.flat_width:g} (width is the first principal "
                            "axis, the longer one)")
        body = [getattr(self, key) for key in BODY_FLUENTS]
        if any(v is not None for v in body):
            for key in BODY_FLUENTS:
                v = getattr(self, key)
                if not (isinstance(v, (int, float)) and not isinstance(v, bool)
                        and math.isfinite(v) and v > 0):
                    raise DataError(f"garment facts: {key} must be a length > 0 in metres "
                                    f"(or both body extents absent), got {v!r}")
                object.__setattr__(self, key, float(v))
            if self.body_height > self.body_width:
                raise DataError(f"garment facts: body_height {self.body_height:g} exceeds "
                                f"body_width {self.body_width:g} (width is the longer one)")

    # -- the flat extents as fluents ----------------------------------------------------
    def flat_value(self, fluent):
        """The flat garment's value of ``width`` or ``height``."""
        for key, name in FLAT_FLUENTS.items():
            if name == fluent:
                return getattr(self, key)
        raise DataError(f"garment facts hold no flat value of fluent {fluent!r} (they hold "
                        f"{', '.join(FLAT_FLUENTS.values())})")

    @property
    def flat(self):
        """{fluent: flat value} of width and height."""
        return {name: getattr(self, key) for key, name in FLAT_FLUENTS.items()}

    @property
    def body(self):
        """{fluent: extent} of width and height once every sleeve is folded; None when the
        body is not known."""
        if self.body_width is None:
            return None
        return {name: getattr(self, key) for key, name in BODY_FLUENTS.items()}

    # -- constructors -----------------------------------------------------------------
    @classmethod
    def from_state(cls, state, sleeves=2, kind="unknown", source="flat state", like=None):
        """The facts of a garment whose flat state is ``state`` ({fluent: value}, holding
        width and height). ``like``: the facts of the same garment from its outline, whose
        body extents are taken in the proportion of the two flat extents (each axis by its
        own); without it the body is unknown."""
        missing = [n for n in FLAT_FLUENTS.values() if n not in state]
        if missing:
            raise DataError(f"garment facts: the flat state lacks {', '.join(missing)}")
        w, h = float(state["width"]), float(state["height"])
        w, h = max(w, h), min(w, h)
        body = {}
        if like is not None and like.body is not None:
            body = dict(body_width=like.body_width * w / like.flat_width,
                        body_height=like.body_height * h / like.flat_height)
            if body["body_height"] > body["body_width"]:
                body = {}        # the proportions do not carry over: the body stays unknown
        return cls(kind=kind, sleeves=int(sleeves), flat_width=w, flat_height=h,
                   source=source, **body)

    @classmethod
    def from_garment(cls, garment, source=None):
        """The facts of a cloth-world ``Garment`` (a kind made by ``make_garment`` or a
        loaded outline): sleeves from its landmarks, extents from its outline's box in the
        garment frame (a garment is laid out along that frame, so these are its principal
        axes' extents, as perception measures them), the body's from the box left once both
        sleeves are folded in (``body_extents``; the outline's own without sleeves)."""
        x0, y0, x1, y1 = garment.outline.bounds
        sides = sorted((x1 - x0, y1 - y0))
        body = body_extents(garment) if garment.has_sleeves else sides
        kind = garment.kind
        return cls(kind=kind, sleeves=2 if garment.has_sleeves else 0,
                   flat_width=sides[1], flat_height=sides[0],
                   body_width=body and body[1], body_height=body and body[0],
                   source=source or f"{kind} outline" + (
                       f" (seed {garment.seed})" if garment.seed is not None else ""))

    @classmethod
    def from_kind(cls, kind, seed=None):
        """The facts of a cloth-world garment kind, drawn with ``seed`` as
        ``world.make_garment`` draws it (nominal sizes without a seed)."""
        from ..world.garments import make_garment

        return cls.from_garment(make_garment(kind, seed=seed))

    @classmethod
    def from_outline(cls, path):
        """The facts of a user's garment outline JSON (``world.load_outline``)."""
        from ..world.garments import load_outline

        return replace(cls.from_garment(load_outline(path)), source=str(path))

    @classmethod
    def from_description(cls, text, seed=None):
        """``KIND`` or ``OUTLINE.json``: the facts of a kind or of an outline file."""
        text = str(text)
        if text.lower().endswith(".json"):
            return cls.from_outline(text)
        return cls.from_kind(text, seed)

    # -- persistence ------------------------------------------------------------------
    def to_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, d, source="<dict>"):
        try:
            body = {k: None if d.get(k) is None else float(d[k]) for k in BODY_FLUENTS}
            return cls(kind=str(d["kind"]), sleeves=int(d["sleeves"]),
                       flat_width=float(d["flat_width"]), flat_height=float(d["flat_height"]),
                       source=str(d.get("source", "")), **body)
        except (KeyError, TypeError, ValueError) as exc:
            raise DataError(f"{source}: malformed garment facts ({type(exc).__name__}: "
                            f"{exc})") from None

"""Synthetic demonstrations: a garment, a recipe of fold primitives, and the cloth state
before and after every fold.

Random recipes are modelled on the real ``actions.txt``. The opening (which sleeve first,
or both at once) is drawn with the frequencies of the data. The body folds after the
sleeves are drawn in one of two ways:

* ``"skeleton"`` (default): the skeleton of a real demonstration, i.e. its sequence of
  (half or third, h or v) folds, drawn uniformly from the videos; the side each fold
  comes from is drawn afresh with the data's frequency for that kind of fold. This keeps
  what people do (e.g. two h folds and one v fold in 30 of 44 videos) and still varies
  the order of sides.
* ``"markov"``: a first-order Markov chain over the body-fold labels, with start,
  transition and stop frequencies counted from the data; it invents new orders.

Each fold is made with a little human imprecision (line position and angle, sleeve inset),
the garment is laid down slightly off-centre and turned, and a cloth that a fold pushed
far from where it was laid is pulled back; all drawn from the seed.
"""

from collections import Counter, defaultdict
from dataclasses import dataclass, field

import numpy as np

from .folding import Cloth, FoldError
from .garments import Garment, garment_from_spec
from .primitives import EdgeFold, SleeveFold, primitive

SLEEVE_LABELS = ("fold_left_sleeve", "fold_right_sleeve", "fold_sleeves")
RECIPE_METHODS = ("skeleton", "markov")
_END = "<end>"


def _skeleton(label):
    """``fold_third_h_from_bottom`` -> ("third", "h"); its side is the rest."""
    parts = label.split("_")
    return parts[1], parts[2]


@dataclass(frozen=True)
class RecipeModel:
    """Frequencies of how real demonstrations fold: sleeve openings, then body folds."""

    openings: dict            # tuple of sleeve labels -> count
    starts: dict              # first body fold -> count
    transitions: dict         # body fold -> {next body fold or "<end>": count}
    skeletons: tuple = ()     # per real video, its body folds as (kind, axis) pairs
    sides: dict = field(default_factory=dict)   # (kind, axis) -> {side: count}
    body_lengths: tuple = (2, 4)   # body folds per recipe (the real data: 2 to 4)
    # 42 of the 45 real demonstrations fold the body both ways (h and v); the other three
    # stop early or miss a label, so a recipe must fold along both axes.
    both_axes: bool = True
    method: str = "skeleton"

    @classmethod
    def from_segments(cls, segments, method="skeleton"):
        if method not in RECIPE_METHODS:
            raise FoldError(f"recipe method must be one of {', '.join(RECIPE_METHODS)}, not "
                            f"{method!r}")
        per_video = defaultdict(list)
        for s in segments:
            per_video[s.video].append(s.label)
        openings, starts = Counter(), Counter()
        transitions = defaultdict(Counter)
        sides = defaultdict(Counter)
        skeletons, lengths = [], []
        for labels in per_video.values():
            i = 0
            while i < len(labels) and labels[i] in SLEEVE_LABELS:
                i += 1
            if i:
                openings[tuple(labels[:i])] += 1
            body = labels[i:]
            if not body:
                continue
            lengths.append(len(body))
            starts[body[0]] += 1
            for a, b in zip(body, body[1:] + [_END]):
                transitions[a][b] += 1
            for label in body:
                sides[_skeleton(label)][label.rsplit("_", 1)[1]] += 1
            if {axis for _, axis in map(_skeleton, body)} >= {"h", "v"}:
                skeletons.append(tuple(_skeleton(label) for label in body))
        lo = min(lengths) if lengths else 2
        hi = max(lengths) if lengths else 4
        return cls(dict(openings), dict(starts), {k: dict(v) for k, v in transitions.items()},
                   tuple(skeletons), {k: dict(v) for k, v in sides.items()}, (max(lo, 1), hi),
                   True, method)

    @classmethod
    def bundled(cls, method="skeleton"):
        """Counted from the bundled ``actions.txt``."""
        from ..datasets import load_segments
        return cls.from_segments(load_segments(), method)

    @staticmethod
    def _draw(counts, rng):
        keys = list(counts)
        p = np.array([counts[k] for k in keys], float)
        return keys[int(rng.choice(len(keys), p=p / p.sum()))]

    def sample(self, rng, sleeves=True):
        """A list of fold labels: sleeves first (if the garment has them), then body folds."""
        rng = np.random.default_rng(rng)
        # Only openings that fold both sleeves: a one-sleeve opening leaves a wing out.
        full = {k: v for k, v in self.openings.items()
                if set(k) == {"fold_sleeves"} or len(set(k)) == 2}
        opening = list(self._draw(full, rng)) if sleeves and full else []
        if self.method == "skeleton" and self.skeletons:
            skeleton = self.skeletons[int(rng.integers(len(self.skeletons)))]
            body = [f"fold_{kind}_{axis}_from_{self._draw(self.sides[(kind, axis)], rng)}"
                    for kind, axis in skeleton]
            return opening + body
        lo, hi = self.body_lengths
        for _ in range(1000):
            body = [self._draw(self.starts, rng)]
            while len(body) <= hi:
                nxt = self._draw(self.transitions.get(body[-1], {_END: 1}), rng)
                if nxt == _END:
                    break
                body.append(nxt)
            axes = {label.split("_")[2] for label in body}
            if lo <= len(body) <= hi and (not self.both_axes or axes >= {"h", "v"}):
                return opening + body
        raise FoldError("the recipe model cannot produce a recipe of the required length")


def jittered_primitive(label, rng):
    """The primitive for ``label`` with a human's imprecision drawn from ``rng``."""
    p = primitive(label)
    if isinstance(p, SleeveFold):
        return SleeveFold(p.side, inset=float(rng.uniform(-0.01, 0.03)),
                          angle_deg=float(rng.normal(0.0, 3.0)))
    if isinstance(p, EdgeFold):
        return EdgeFold(p.axis, p.from_side,
                        fraction=float(np.clip(p.fraction + rng.normal(0.0, 0.025), 0.2, 0.7)),
                        angle_deg=float(rng.normal(0.0, 2.5)), kind=p.kind)
    return p


# A person folding keeps the cloth in front of them: once a fold leaves its middle more than
# this far from where it was laid, they pull it back near there.
RECENTRE_M = 0.12


@dataclass
class Demonstration:
    """A garment, the fold actions made and the cloth state before and after each."""

    garment: Garment
    actions: list           # FoldAction, one per recipe step
    states: list            # Cloth: states[0] initial, states[i + 1] after actions[i]
    seed: int = None
    placement: dict = field(default_factory=dict)
    slides: list = field(default_factory=list)   # (dx, dy) pulled after each action

    @property
    def labels(self):
        return [a.label for a in self.actions]

    def frames(self, still_frames=1, motion_frames=0):
        """Frame specs for the camera (``camera.write_recording``): each state held for
        ``still_frames`` frames, each fold shown ``motion_frames`` times in motion (from
        the state before it, so before any pulling back of the cloth)."""
        from .camera import state_frames

        return state_frames(self.states, still_frames, [a.folds for a in self.actions],
                            motion_frames)

    def to_dict(self):
        return {"garment": self.garment.to_dict(), "seed": self.seed,
                "placement": self.placement, "recipe": self.labels,
                "actions": [a.to_dict() for a in self.actions],
                "slides": [[round(dx, 5), round(dy, 5)] for dx, dy in self.slides],
                "states": [s.summary() for s in self.states]}


def demonstrate(garment, folds, seed=0, jitter=False, placement=None, recentre=None):
    """Fold ``garment`` (a Garment, kind name or outline path) by ``folds`` (labels or
    primitives). ``jitter`` adds human imprecision and a random placement, from ``seed``.
    ``recentre`` (metres; default ``RECENTRE_M`` with jitter, off without) pulls the cloth
    back near where it was laid when a fold moved its middle further than that."""
    if not isinstance(garment, Garment):
        garment = garment_from_spec(garment, seed=seed)
    rng = np.random.default_rng(seed)
    if placement is None:
        placement = ({"position": [float(rng.normal(0, 0.03)), float(rng.normal(0, 0.03))],
                      "angle_deg": float(rng.normal(0, 4.0))} if jitter
                     else {"position": [0.0, 0.0], "angle_deg": 0.0})
    if recentre is None:
        recentre = RECENTRE_M if jitter else 0.0
    cloth = Cloth.lay_flat(garment, placement["position"], placement["angle_deg"])
    home = np.asarray(placement["position"], float)
    states, actions, slides = [cloth], [], []
    for f in folds:
        prim = (jittered_primitive(f, rng) if jitter else primitive(f)) if isinstance(f, str) \
            else f
        action = prim.plan(cloth)
        cloth = action.apply(cloth)
        x0, y0, x1, y1 = cloth.outline.bounds
        off = np.array([(x0 + x1) / 2, (y0 + y1) / 2]) - home
        slide = (0.0, 0.0)
        if recentre > 0 and float(np.hypot(*off)) > recentre:
            to = home + (rng.normal(0.0, 0.02, 2) if jitter else 0.0)
            slide = tuple(float(v) for v in (to - off - home))
            cloth = cloth.slide(*slide)
        actions.append(action)
        slides.append(slide)
        states.append(cloth)
    return Demonstration(garment, actions, states, seed, placement, slides)


def _random_start(garment, seed, model):
    """(garment, the generator of its recipes, model) of ``random_demonstration``."""
    model = model or RecipeModel.bundled()
    rng = np.random.default_rng(seed)
    if not isinstance(garment, Garment):
        garment = garment_from_spec(garment, seed=int(rng.integers(2**31)))
    return garment, rng, model


def first_random_recipe(garment="t-shirt", seed=0, model=None):
    """The recipe ``random_demonstration(garment, seed, model)`` tries first (it draws
    another if the garment cannot take this one): how long the demonstration will be,
    known without making it."""
    garment, rng, model = _random_start(garment, seed, model)
    return model.sample(rng, sleeves=garment.has_sleeves)


def random_demonstration(garment="t-shirt", seed=0, model=None, attempts=20):
    """A demonstration with a random recipe from ``model`` (default: counted from the real
    data), a seeded garment of that kind and human imprecision."""
    garment, rng, model = _random_start(garment, seed, model)
    last = None
    for _ in range(attempts):
        recipe = model.sample(rng, sleeves=garment.has_sleeves)
        try:
            return demonstrate(garment, recipe, seed=int(rng.integers(2**31)), jitter=True)
        except FoldError as exc:      # e.g. a third fold of a sliver; draw another recipe
            last = exc
    raise FoldError(f"no foldable random recipe for the {garment.kind} in {attempts} tries "
                    f"(last: {last})")


def random_demonstrations(n, garment="t-shirt", seed=0, model=None):
    """``n`` independent random demonstrations, reproducible from ``seed``."""
    model = model or RecipeModel.bundled()
    seeds = np.random.SeedSequence(seed).generate_state(n)
    return [random_demonstration(garment, int(s), model) for s in seeds]

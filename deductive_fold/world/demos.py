"""Synthetic demonstrations: a garment, a recipe of fold primitives, and the cloth state
before and after every fold.

Random recipes are modelled on the real ``actions.txt``: how people open (which sleeve
first, or both at once) and, after the sleeves, a first-order Markov chain over the half
and third folds, with the chain's start, transition and stop frequencies counted from the
data. Each fold is made with a little human imprecision (line position and angle, sleeve
inset) and the garment is laid down slightly off-centre and turned; all drawn from the
seed.
"""

from collections import Counter, defaultdict
from dataclasses import dataclass, field

import numpy as np

from .folding import Cloth, FoldError
from .garments import Garment, garment_from_spec
from .primitives import EdgeFold, SleeveFold, primitive

SLEEVE_LABELS = ("fold_left_sleeve", "fold_right_sleeve", "fold_sleeves")
_END = "<end>"


@dataclass(frozen=True)
class RecipeModel:
    """Frequencies of how real demonstrations fold: sleeve openings, then body folds."""

    openings: dict            # tuple of sleeve labels -> count
    starts: dict              # first body fold -> count
    transitions: dict         # body fold -> {next body fold or "<end>": count}
    body_lengths: tuple = (2, 4)   # body folds per recipe (the real data: 2 to 4)
    # 42 of the 45 real demonstrations fold the body both ways (h and v); the other three
    # stop early or miss a label, so a recipe must fold along both axes.
    both_axes: bool = True

    @classmethod
    def from_segments(cls, segments):
        per_video = defaultdict(list)
        for s in segments:
            per_video[s.video].append(s.label)
        openings, starts = Counter(), Counter()
        transitions = defaultdict(Counter)
        lengths = []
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
        lo = min(lengths) if lengths else 2
        hi = max(lengths) if lengths else 4
        return cls(dict(openings), dict(starts), {k: dict(v) for k, v in transitions.items()},
                   (max(lo, 1), hi))

    @classmethod
    def bundled(cls):
        """Counted from the bundled ``actions.txt``."""
        from ..datasets import load_segments
        return cls.from_segments(load_segments())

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
        return SleeveFold(p.side, inset=float(rng.uniform(0.0, 0.05)),
                          angle_deg=float(rng.normal(0.0, 3.0)))
    if isinstance(p, EdgeFold):
        return EdgeFold(p.axis, p.from_side,
                        fraction=float(np.clip(p.fraction + rng.normal(0.0, 0.025), 0.2, 0.7)),
                        angle_deg=float(rng.normal(0.0, 2.5)), kind=p.kind)
    return p


@dataclass
class Demonstration:
    """A garment, the fold actions made and the cloth state before and after each."""

    garment: Garment
    actions: list           # FoldAction, one per recipe step
    states: list            # Cloth: states[0] initial, states[i + 1] after actions[i]
    seed: int = None
    placement: dict = field(default_factory=dict)

    @property
    def labels(self):
        return [a.label for a in self.actions]

    def to_dict(self):
        return {"garment": self.garment.to_dict(), "seed": self.seed,
                "placement": self.placement, "recipe": self.labels,
                "actions": [a.to_dict() for a in self.actions],
                "states": [s.summary() for s in self.states]}


def demonstrate(garment, folds, seed=0, jitter=False, placement=None):
    """Fold ``garment`` (a Garment, kind name or outline path) by ``folds`` (labels or
    primitives). ``jitter`` adds human imprecision and a random placement, from ``seed``."""
    if not isinstance(garment, Garment):
        garment = garment_from_spec(garment, seed=seed)
    rng = np.random.default_rng(seed)
    if placement is None:
        placement = ({"position": [float(rng.normal(0, 0.03)), float(rng.normal(0, 0.03))],
                      "angle_deg": float(rng.normal(0, 4.0))} if jitter
                     else {"position": [0.0, 0.0], "angle_deg": 0.0})
    cloth = Cloth.lay_flat(garment, placement["position"], placement["angle_deg"])
    states, actions = [cloth], []
    for f in folds:
        prim = (jittered_primitive(f, rng) if jitter else primitive(f)) if isinstance(f, str) \
            else f
        action = prim.plan(cloth)
        cloth = action.apply(cloth)
        actions.append(action)
        states.append(cloth)
    return Demonstration(garment, actions, states, seed, placement)


def random_demonstration(garment="t-shirt", seed=0, model=None, attempts=20):
    """A demonstration with a random recipe from ``model`` (default: counted from the real
    data), a seeded garment of that kind and human imprecision."""
    model = model or RecipeModel.bundled()
    rng = np.random.default_rng(seed)
    if not isinstance(garment, Garment):
        garment = garment_from_spec(garment, seed=int(rng.integers(2**31)))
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

"""Seeing the cloth: the virtual camera renders it, the perception pipeline measures it.

This is what the loop knows of the world: the fluents ``FluentExtractor`` measures on a
rendered RGB-D frame, exactly as on a recording (``deductive-fold extract``), never the
cloth's own geometry. Each observation draws its wrinkles and sensor noise from its own
seed, so an execution is reproducible from its seed.
"""

from dataclasses import dataclass

import numpy as np

from ..perception.extract import FluentExtractor
from ..perception.io import Observation
from ..world.camera import VirtualCamera

SEED_STREAM = 2     # observations draw from (seed, 2, index); the folds from (seed, 1, .)


@dataclass
class Seen:
    """One observation: the fluents measured and what the frame held."""

    fluents: dict
    cloth_pixels: int
    timings: dict


class CameraObserver:
    """Renders a cloth with ``camera`` (default: the Kinect over the table) and measures
    its fluents with ``extractor`` (default: the 12 fluents of the real data)."""

    def __init__(self, camera=None, extractor=None, seed=0):
        self.camera = camera or VirtualCamera()
        self.extractor = extractor or FluentExtractor()
        self.seed = int(seed)

    def observe(self, cloth, index=0):
        """The Seen of ``cloth``; ``index`` (the observation's number) picks its seed."""
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, SEED_STREAM, int(index)]))
        frame = self.camera.render(cloth, rng)
        depth = np.where(frame.depth > 0, frame.depth, np.nan).astype(np.float32)
        obs = Observation(f"rendered frame {index}", depth=depth, color_image=frame.color,
                          intrinsics=self.camera.intrinsics)
        state = self.extractor.measure(obs)
        return Seen(dict(state.fluents), int(frame.cloth_mask.sum()), dict(state.timings))

    def to_dict(self):
        ex = self.extractor
        return {"camera": self.camera.to_dict(), "seed": self.seed,
                "extractor": {"fluent_set": ex.fluent_set, "mask_size": ex.mask_size,
                              "stretch": ex.stretch}}

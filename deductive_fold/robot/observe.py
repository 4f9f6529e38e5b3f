"""What the camera sees of a cloth state: render with the virtual Kinect and extract the
fluents with the perception pipeline, in memory (no recording written)."""

from dataclasses import dataclass, field

import numpy as np

from ..perception.extract import FluentExtractor
from ..perception.io import Observation
from ..world.camera import VirtualCamera


@dataclass
class Observer:
    """Fluents of a cloth state as perceived: ``camera.render`` (seeded noise), depth
    rounded to the recording's depth unit as a written frame would be, then
    ``extractor.measure``."""

    camera: VirtualCamera = field(default_factory=VirtualCamera)
    extractor: FluentExtractor = field(default_factory=FluentExtractor)

    def fluents(self, cloth, seed=0):
        frame = self.camera.render(cloth, seed=seed)
        scale = self.camera.intrinsics.depth_scale
        depth = np.round(np.asarray(frame.depth, float) * scale) / scale
        obs = Observation(f"simulated cloth (seed {seed})", depth=depth,
                          color_image=frame.color, intrinsics=self.camera.intrinsics)
        return self.extractor.measure(obs).fluents

    def vector(self, cloth, names, seed=0):
        f = self.fluents(cloth, seed)
        return np.array([f[n] for n in names], float)

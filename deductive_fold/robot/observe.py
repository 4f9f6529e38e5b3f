"""What the camera sees of a cloth state: render with the virtual Kinect and extract the
fluents with the perception pipeline, in memory (no recording written)."""

from dataclasses import dataclass, field

import numpy as np

from ..perception.extract import FluentExtractor
from ..perception.io import Observation
from ..perception.segment import ClothSegmenter
from ..world.camera import VirtualCamera


def camera_extractor():
    """The extractor of the camera over the table: the cloth is what stands above the table
    *or* differs from it in colour (``ClothSegmenter(colour=True)``). By height alone
    (``segment.FRAME_HEIGHT_THRESHOLD``, 3 mm on the median-filtered heights) a single ply
    thinner than that lies within the sensor's noise of the table and is seen in patches:
    a 2 mm apron laid flat measured 0.48 m by 0.26 m for 0.79 by 0.61, so its flat extents
    (every relative fluent's unit) and its first fold's gain were wrong. Colour adds only
    pixels the height misses; on the built-in kinds (4 mm and more) it changes the
    measured extents by a millimetre or less."""
    return FluentExtractor(segmenter=ClothSegmenter(colour=True))


@dataclass
class Observer:
    """Fluents of a cloth state as perceived: ``camera.render`` (seeded noise), depth
    rounded to the recording's depth unit as a written frame would be, then
    ``extractor.measure`` (default ``camera_extractor()``: height or colour)."""

    camera: VirtualCamera = field(default_factory=VirtualCamera)
    extractor: FluentExtractor = field(default_factory=camera_extractor)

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

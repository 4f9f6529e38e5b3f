"""What the camera sees of a cloth state: render with the virtual Kinect and extract the
fluents with the perception pipeline, in memory (no recording written)."""

from dataclasses import dataclass, field

import numpy as np

from ..perception.extract import FluentExtractor
from ..perception.io import Observation
from ..perception.segment import FRAME_HEIGHT_THRESHOLD, ClothSegmenter
from ..world.camera import VirtualCamera


def seen_by_height(garment):
    """Does ``garment`` laid flat stand out of the table by height alone? Its plies must
    be thicker than the frame's height threshold (``segment.FRAME_HEIGHT_THRESHOLD``, 3 mm
    on the median-filtered heights); a thinner one lies within the sensor's noise of the
    table and is seen in patches (the 2 mm apron outline laid flat measured 0.48 m by
    0.26 m for 0.79 by 0.61, so its flat extents, every relative fluent's unit, and its
    first fold's gain were wrong)."""
    return garment.layer_thickness > FRAME_HEIGHT_THRESHOLD + 1e-9


@dataclass
class Observer:
    """Fluents of a cloth state as perceived: ``camera.render`` (seeded noise), depth
    rounded to the recording's depth unit as a written frame would be, then
    ``extractor.measure``. ``extractor`` None (default): ``extractor_for`` the cloth's
    garment: the cloth as what stands above the table (``FluentExtractor()``, as the real
    data was measured) or, for a garment too thin for that (``seen_by_height``), what
    stands above it *or* differs from it in colour (``ClothSegmenter(colour=True)``, which
    sees the apron to 5 mm). Colour is not used on the others: on the built-in kinds (4 mm
    and more) it measures the flat extents alike but made the closed loop's gains noisier
    (the faithfulness benchmark's refined model fell from r 0.82 to 0.67)."""

    camera: VirtualCamera = field(default_factory=VirtualCamera)
    extractor: FluentExtractor = None
    _by_height: FluentExtractor = field(default_factory=FluentExtractor, init=False,
                                        repr=False)
    _by_colour: FluentExtractor = field(
        default_factory=lambda: FluentExtractor(segmenter=ClothSegmenter(colour=True)),
        init=False, repr=False)

    def extractor_for(self, cloth):
        """The extractor that measures ``cloth`` (see the class docstring)."""
        if self.extractor is not None:
            return self.extractor
        garment = getattr(cloth, "garment", None)
        return self._by_height if garment is None or seen_by_height(garment) \
            else self._by_colour

    def fluents(self, cloth, seed=0):
        frame = self.camera.render(cloth, seed=seed)
        scale = self.camera.intrinsics.depth_scale
        depth = np.round(np.asarray(frame.depth, float) * scale) / scale
        obs = Observation(f"simulated cloth (seed {seed})", depth=depth,
                          color_image=frame.color, intrinsics=self.camera.intrinsics)
        return self.extractor_for(cloth).measure(obs).fluents

    def vector(self, cloth, names, seed=0):
        f = self.fluents(cloth, seed)
        return np.array([f[n] for n in names], float)

"""Seeing the cloth: the virtual camera renders it, the perception pipeline measures it.

This is what the loop knows of the world: the fluents ``FluentExtractor`` measures on a
rendered RGB-D frame, its depth rounded to the recording's depth unit as a written frame
would be (``robot.observe.Observer``, which the robot's own checks use too), never the
cloth's own geometry. Each observation draws its wrinkles and sensor noise from its own
seed, so an execution is reproducible from its seed.
"""

from dataclasses import dataclass

import numpy as np

from ..robot.observe import Observer
from ..world.camera import VirtualCamera

SEED_STREAM = 2     # observations draw from (seed, 2, index); the folds from (seed, 1, .)


@dataclass
class Seen:
    """One observation: the fluents measured on the frame."""

    fluents: dict


class CameraObserver:
    """Renders a cloth with ``camera`` (default: the Kinect over the table) and measures
    its fluents with ``extractor`` (default: the 12 fluents of the real data, the cloth
    segmented by height, or by colour too for a garment too thin to be seen by height:
    ``robot.observe.Observer.extractor_for``)."""

    def __init__(self, camera=None, extractor=None, seed=0):
        self.sensor = Observer(camera or VirtualCamera(), extractor)
        self.seed = int(seed)

    @property
    def camera(self):
        return self.sensor.camera

    def observe(self, cloth, index=0):
        """The Seen of ``cloth``; ``index`` (the observation's number) picks its seed."""
        seed = int(np.random.SeedSequence([self.seed, SEED_STREAM, int(index)])
                   .generate_state(1)[0])
        return Seen(dict(self.sensor.fluents(cloth, seed=seed)))

    def to_dict(self):
        ex = self.sensor.extractor_for(None)
        return {"camera": self.camera.to_dict(), "seed": self.seed,
                "depth": "rounded to the recording's depth unit",
                "extractor": {"fluent_set": ex.fluent_set, "mask_size": ex.mask_size,
                              "stretch": ex.stretch}}

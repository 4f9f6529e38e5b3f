"""The fluents of a cloth measured straight from its geometry: an ideal sensor.

The cloth's stack is rasterised on a table grid (``HeightField``, the camera's own
rasteriser) and its cells, as points at their stack height on the plane z = 0, go through
the perception pipeline's alignment, mask and fluent steps, exactly as camera points do.
There is no camera, no noise and no wrinkle loft, so it is fast (a few milliseconds) and
exact up to the grid: what a fold does to the cloth, not what a camera makes of it. The
fold mapping (``execute.mapping``) compares candidate folds with it; the execution loop
observes through the camera and the extractor instead.
"""

import numpy as np

from ..perception.align import align_to_plane
from ..perception.mask import MASK_SIZE, cloth_mask
from ..perception.paper_fluents import paper_fluents
from ..perception.segment import Plane
from .camera import HeightField

GRID_M = 0.004     # metres per cell: 4 mm, finer than the 100x100 mask of any garment here


def cloth_fluents(cloth, resolution=GRID_M):
    """The 12 fluents of the real data (``paper_fluents``) of ``cloth``, measured on its
    geometry: {name: value}."""
    hf = HeightField.of(cloth, resolution)
    iy, ix = np.nonzero(hf.height > 0)
    heights = hf.height[iy, ix].astype(float)
    points = np.column_stack([hf.origin[0] + ix * resolution, hf.origin[1] + iy * resolution,
                              heights])
    alignment = align_to_plane(points, Plane(np.array([0.0, 0.0, 1.0]), 0.0))
    mask = cloth_mask(alignment.x, alignment.y, MASK_SIZE, True, alignment.spacing)
    return paper_fluents(heights, alignment, mask)

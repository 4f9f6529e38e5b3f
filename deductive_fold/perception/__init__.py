"""Perception (paper section 5): fluents of the cloth from point clouds and RGB-D frames.

    observation (cloud / RGB-D frame)  io.py
      -> table plane + cloth           segment.py   (RANSAC, height threshold, clusters)
      -> principal axes on the plane   align.py     (PCA)
      -> 100x100 aligned mask          mask.py
      -> the 12 fluents of the data    paper_fluents.py
      -> the larger dictionary         dictionary.py
      -> learned mask components       learned.py
    recordings -> key frames -> FluentTable   keyframes.py, extract.py
"""

from .dictionary import ALL_FLUENT_NAMES, DICTIONARY_FLUENT_NAMES  # noqa: F401
from .extract import ClothState, FluentExtractor, extract_table  # noqa: F401
from .io import Observation, read_cloud, read_observation, read_rgbd_frame  # noqa: F401
from .keyframes import KeyframeDetector  # noqa: F401
from .segment import ClothSegmenter  # noqa: F401

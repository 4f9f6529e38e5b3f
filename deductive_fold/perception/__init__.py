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

from ..lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    ".dictionary": ["ALL_FLUENT_NAMES", "DICTIONARY_FLUENT_NAMES"],
    ".extract": ["ClothState", "FluentExtractor", "extract_table"],
    ".io": ["Observation", "read_cloud", "read_observation", "read_rgbd_frame"],
    ".keyframes": ["KeyframeDetector"],
    ".segment": ["ClothSegmenter"],
})

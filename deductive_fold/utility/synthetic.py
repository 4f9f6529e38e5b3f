"""Synthetic ranked demonstrations for benchmarks and tests: each video follows a hidden
progress variable; each fluent is a random monotone (or irrelevant) function of it plus
noise. The true utility is the progress, so a good fit ranks later frames higher."""

import numpy as np

from ..table import FluentTable


def synthetic_table(n_videos, frames_per_video=6, n_fluents=12, noise=0.05, relevant=0.5,
                    seed=0):
    rng = np.random.default_rng(seed)
    n = n_videos * frames_per_video
    progress = np.sort(rng.uniform(0, 1, size=(n_videos, frames_per_video)), axis=1).ravel()
    kinds = rng.random(n_fluents) < relevant
    slopes = rng.choice([-1.0, 1.0], n_fluents) * rng.uniform(0.5, 2.0, n_fluents)
    powers = rng.uniform(0.5, 2.0, n_fluents)
    X = np.where(kinds, slopes * progress[:, None] ** powers, 0.0)
    X = X + rng.normal(0, 1, size=(n, n_fluents)) * np.where(kinds, noise, 1.0)
    videos = np.repeat(np.arange(1, n_videos + 1), frames_per_video)
    frames = np.tile(np.arange(frames_per_video) * 10, n_videos)
    return FluentTable(X, videos, frames, [f"f{i + 1}" for i in range(n_fluents)])

"""PNG pictures of the robot scene with pybullet's TinyRenderer (no GPU, no window)."""

import numpy as np

from ..plotting import save_png
from .scene import overview_eye


def render_rgb(scene, eye=None, target=None, width=800, height=600, fov_deg=45.0):
    """An RGB image (H, W, 3 uint8) of ``scene`` seen from ``eye`` toward ``target``
    (default: the overview from the front-left, above the gantry)."""
    p, kw = scene.p, scene._kw
    layout = scene.layout
    if eye is None:
        eye = overview_eye(layout)
    if target is None:
        t = layout.table.centre
        target = (t[0], t[1] + 0.1, 0.25)
    view = p.computeViewMatrix(list(map(float, eye)), list(map(float, target)), [0, 0, 1])
    proj = p.computeProjectionMatrixFOV(fov_deg, width / height, 0.05, 10.0)
    _, _, rgba, _, _ = p.getCameraImage(width, height, view, proj,
                                        renderer=p.ER_TINY_RENDERER,
                                        lightDirection=[0.4, -0.6, 1.0], shadow=1,
                                        lightAmbientCoeff=0.55, lightDiffuseCoeff=0.5,
                                        lightSpecularCoeff=0.05, **kw)
    img = np.asarray(rgba, np.uint8).reshape(height, width, 4)[..., :3]
    return np.ascontiguousarray(img)


def save_scene_png(path, scene, title=None, views=None, width=640, height=480):
    """Write a PNG of one or more views of ``scene`` side by side, with a title."""
    import matplotlib.pyplot as plt

    views = views or [dict()]
    fig, axes = plt.subplots(1, len(views), figsize=(width / 100 * len(views), height / 100 + 0.4),
                             squeeze=False)
    for ax, v in zip(axes[0], views):
        ax.imshow(render_rgb(scene, v.get("eye"), v.get("target"), width, height))
        ax.set_axis_off()
        if v.get("label"):
            ax.set_title(v["label"], fontsize=10)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return save_png(fig, path)

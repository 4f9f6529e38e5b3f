"""Where the noise floor of a perceived gain comes from: the camera's noise, part by part.

``faithfulness.py`` measures a noise floor -- the same cloth-world states seen again with
other camera seeds -- that bounds what any model of the folds can reach (a perfect model:
r 0.96, MAE 0.13 against the closed loop's gains). This takes it apart. The same states
(the noise floor's garments, laid flat and folded by the recipe) are seen ``--views``
times by the virtual camera with each part of its noise model (``world.camera.NoiseModel``)
alone or left out: the cloth's wrinkles (smooth bumps a few millimetres high, drawn anew
for each view, as each fold leaves its own), the depth sensor's noise, its lost pixels.
For each it prints the std of the perceived utility between views and of the fluents the
utility reads most (pooled over the states), and the utility's std term by term (the
utility is a sum of one function per fluent).

Then two questions about the perception pipeline, on the full noise model:

- what if the cloth's principal axes were the ones its exact (noise-free) view gives:
  the mask and the symmetries of each view measured on those axes instead of its own;
- what if a near-square cloth's axes turned to its fourth circular moment instead of its
  minimum-area rectangle (``perception.align``), an estimate that reads the whole area
  instead of a few outline points.

    python benchmarks/noise_sources.py            # about a minute
    python benchmarks/noise_sources.py --views 4

Seeded: the same code prints the same table.
"""

import argparse
import os
import sys
import time
from dataclasses import replace

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from faithfulness import NOISE_GARMENTS, RECIPE  # noqa: E402

from deductive_fold.domain.bundled import bundled_models  # noqa: E402
from deductive_fold.execute import ClothWorldActuator, lay_out  # noqa: E402
from deductive_fold.execute.sensing import SEED_STREAM  # noqa: E402
from deductive_fold.perception import align  # noqa: E402
from deductive_fold.perception.io import Observation  # noqa: E402
from deductive_fold.perception.mask import cloth_mask  # noqa: E402
from deductive_fold.perception.paper_fluents import mirror_symmetries  # noqa: E402
from deductive_fold.robot.observe import Observer  # noqa: E402
from deductive_fold.text import format_table  # noqa: E402
from deductive_fold.world.camera import NoiseModel, VirtualCamera  # noqa: E402
from deductive_fold.world.folding import FoldError  # noqa: E402

SHOWN = ("width", "height", "x_symmetry", "y_symmetry", "thickness")
VIEW_SEED = 10_000       # the views of faithfulness.noise_floor: CameraObserver(seed=10_000 + v)


def variants():
    full = NoiseModel()
    quiet = NoiseModel.none()
    return {
        "full (the benchmarks' camera)": full,
        "no wrinkles": replace(full, wrinkle_amplitude_m=0.0),
        "no depth noise": replace(full, depth_sigma_m=0.0),
        "no lost pixels": replace(full, dropout=0.0),
        "wrinkles only": replace(quiet, wrinkle_amplitude_m=full.wrinkle_amplitude_m),
        "depth noise and lost pixels only": replace(full, wrinkle_amplitude_m=0.0,
                                                    color_sigma=0.0, light_gradient=0.0),
    }


def states():
    """The noise floor's cloth-world states: each garment flat, then after each recipe
    fold the cloth world makes."""
    out = []
    for kind, seed, jitter in NOISE_GARMENTS:
        cloth, _ = lay_out(kind, seed, jitter)
        labels = RECIPE if cloth.garment.has_sleeves else RECIPE[1:]
        out.append(cloth)
        for i, label in enumerate(labels, 1):
            try:
                cloth = ClothWorldActuator(jitter=jitter, seed=seed).make(cloth, label, i).cloth
            except FoldError:
                continue
            out.append(cloth)
    return out


def measure(camera, cloth, view, index):
    """The ClothState the pipeline measures on view ``view`` of state ``index``, drawn as
    ``execute.CameraObserver(seed=VIEW_SEED + view).observe(cloth, index)`` draws it (so the
    full camera's row is the noise floor of ``faithfulness.py``), with the extractor the
    observer picks for the garment; depth rounded to the recording's unit as there."""
    seed = int(np.random.SeedSequence([VIEW_SEED + view, SEED_STREAM, index])
               .generate_state(1)[0])
    frame = camera.render(cloth, seed=seed)
    scale = camera.intrinsics.depth_scale
    depth = np.round(np.asarray(frame.depth, float) * scale) / scale
    extractor = Observer(camera).extractor_for(cloth)
    return extractor.measure(Observation(f"view {view} of state {index}", depth=depth,
                                         color_image=frame.color,
                                         intrinsics=camera.intrinsics)), extractor


def spread(rows, ops, view):
    """(std of U, {fluent: std}, per-term std of U) pooled over states: ``rows`` a list of
    (views, fluents) arrays, one per state."""
    f_var, c_var = [], []
    for F in rows:
        f_var.append(F.var(0, ddof=1))
        c_var.append(view.contributions(F).var(0, ddof=1))
    f_var, c_var = np.mean(f_var, 0), np.mean(c_var, 0)
    return float(np.sqrt(c_var.sum())), dict(zip(ops.fluent_names, np.sqrt(f_var))), \
        np.sqrt(c_var)


def fourth_moment_axes(vec, u, v, weight):
    """``align._turned_to_rectangle`` with the fourth circular moment of the points
    (centred) in place of the minimum-area rectangle: the sides of a square-like shape lie
    at (arg sum z^4 + pi) / 4."""
    if weight <= 0.0:
        return vec
    z = (u - u.mean()) + 1j * (v - v.mean())
    side = (np.angle(np.sum(z ** 4)) + np.pi) / 4
    first = np.arctan2(vec[1, 0], vec[0, 0])
    turn = (side - first + np.pi / 4) % (np.pi / 2) - np.pi / 4
    c, s = np.cos(first + weight * turn), np.sin(first + weight * turn)
    return np.array([[c, -s], [s, c]])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--views", type=int, default=6, help="views of each state (default 6)")
    args = ap.parse_args(argv)
    if args.views < 2:
        ap.error("--views must be at least 2")
    t0 = time.perf_counter()
    utility, ops = bundled_models()
    view = utility.evaluator(list(ops.fluent_names))
    cloths = states()
    names = list(ops.fluent_names)

    def fluents(camera):
        return [np.array([ops.as_state(measure(camera, c, v, k)[0].fluents)
                          for v in range(args.views)]) for k, c in enumerate(cloths)]

    rows, terms = [], []
    for label, noise in variants().items():
        u, f, t = spread(fluents(replace(VirtualCamera(), noise=noise)), ops, view)
        rows.append([label, f"{u:.3f}"] + [f"{f[n]:.4f}" for n in SHOWN])
        terms.append([label] + [f"{x:.3f}" for x in t])

    # the pipeline's own questions, on the full camera
    camera = VirtualCamera()
    exact = replace(VirtualCamera(), noise=NoiseModel.none())
    own, fixed = [], []
    ix, iy = names.index("x_symmetry"), names.index("y_symmetry")
    for k, c in enumerate(cloths):
        ref = measure(exact, c, 0, k)[0].alignment
        a, b = [], []
        for v in range(args.views):
            st, extractor = measure(camera, c, v, k)
            a.append(ops.as_state(st.fluents))
            p = st.segmentation.points - ref.origin
            cm = cloth_mask(p @ ref.axes[0], p @ ref.axes[1], extractor.mask_size,
                            extractor.stretch, st.alignment.spacing)
            x = a[-1].copy()
            x[ix], x[iy] = mirror_symmetries(cm.mask)
            b.append(x)
        own.append(np.array(a))
        fixed.append(np.array(b))
    original = align._turned_to_rectangle
    try:
        align._turned_to_rectangle = fourth_moment_axes
        moment = fluents(camera)
    finally:
        align._turned_to_rectangle = original
    for label, data in (("full, symmetries on the exact view's axes", fixed),
                        ("full, near-square axes from the fourth moment", moment)):
        u, f, t = spread(data, ops, view)
        rows.append([label, f"{u:.3f}"] + [f"{f[n]:.4f}" for n in SHOWN])
        terms.append([label] + [f"{x:.3f}" for x in t])

    print(f"{len(cloths)} cloth-world states (the noise floor's: "
          f"{', '.join(f'{k} {s}' for k, s, _ in NOISE_GARMENTS)}, flat and after each "
          f"recipe fold), {args.views} views each; std between views, pooled over states; "
          f"{time.perf_counter() - t0:.0f} s")
    print(format_table(["camera", "U"] + list(SHOWN), rows))
    print("\nThe utility's std between views, term by term (one term per fluent)")
    print(format_table(["camera"] + names, terms))


if __name__ == "__main__":
    main()

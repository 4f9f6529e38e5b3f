"""Pictures of the garment from the cloth world: laid flat, then after each step.

A plan lives in fluent space; to picture its steps each operator is made a fold primitive
of the cloth world on the garment as it lies (``execute.choose_fold``, the one mapping
from operators to folds). An execution pictures the folds it made.
"""

import base64
from pathlib import Path

import numpy as np

from ..errors import DeductiveFoldError
from ..execute import choose_fold
from ..plotting import plt
from ..world.folding import Cloth, FoldError
from ..world.garments import garment_from_spec
from ..world.plots import draw_cloth
from ..world.primitives import FoldAction
from .charts import data_uri

AGREE_M = 2e-3       # a replayed fold's cloth must lie within this of the one recorded


def _strip(cloths, actions, titles):
    """One row: each cloth with the fold made next drawn on it."""
    n = len(cloths)
    cols = min(n, 4)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.1 * cols, 3.2 * rows), squeeze=False)
    top = max(c.summary()["max_layers"] for c in cloths)
    limits = cloths[0].outline.bounds
    for k, ax in enumerate(axes.flat):
        if k >= n:
            ax.set_axis_off()
            continue
        draw_cloth(ax, cloths[k], actions[k], titles[k], top, limits)
    fig.tight_layout()
    return data_uri(fig, dpi=90)


def plan_pictures(plan, garment="t-shirt", seed=0):
    """(picture URI, [(step, primitive label or None)], notes): the garment laid flat and
    after each planned step, each step's operator made the fold primitive the mapping
    chooses on the cloth as it lies then."""
    g = garment_from_spec(garment, seed=seed)
    cloth = Cloth.lay_flat(g)
    notes = []
    cloths, actions, titles, chosen = [cloth], [], [f"{g.kind}, laid flat"], []
    ops = plan.operator_model()
    flat = plan.garment_facts() or plan.flat     # what relative widths and heights are of
    for i, step in enumerate(plan.steps, start=1):
        state = plan.state(i)
        try:
            choice = choose_fold(ops, step["operator"], state, cloths[-1], flat)
        except FoldError as exc:         # no primitive of its kind fits this cloth
            notes.append(f"step {i} ({step['operator']}) cannot be made on the "
                         f"{g.kind} as it lies: {' '.join(str(exc).split())}")
            break
        actions.append(choice.action)
        cloths.append(choice.action.apply(cloths[-1]))
        titles.append(f"after {i}: {choice.label.replace('fold_', '')}")
        chosen.append((i, choice.label))
    actions.append(None)
    return _strip(cloths, actions, titles), chosen, notes


def execution_pictures(ex):
    """(picture URI or None, notes): an execution's own garment as it lay, then after each
    fold it made: the folds the actuator recorded (``executed``, with any slide back to
    the middle) replayed in the cloth world, each checked against the cloth the execution
    recorded after it. Nothing is drawn that the replay does not reproduce."""
    g = ex.garment
    try:
        garment = garment_from_spec(g["spec"], seed=g.get("seed"))
    except DeductiveFoldError as exc:
        return None, [f"not pictured: its garment {g['spec']!r} cannot be made again "
                      f"({' '.join(str(exc).split())})"]
    if garment.to_dict()["vertices"] != g["outline"]["vertices"]:
        return None, [f"not pictured: the garment {g['spec']!r} made again differs from the "
                      "one the execution recorded"]
    place = g["placement"]
    cloths = [Cloth.lay_flat(garment, place["position"], place["angle_deg"])]
    actions, titles = [], [f"{garment.kind}, as it lay"]
    for s in ex.done:
        action = FoldAction.from_dict(s["executed"])
        after = action.apply(cloths[-1]).slide(*s.get("actuator", {}).get("slide_m", (0, 0)))
        seen = after.summary()
        off = float(np.max(np.abs(np.subtract(seen["bounds_m"], s["cloth"]["bounds_m"]))))
        if seen["layers"] != s["cloth"]["layers"] or off > AGREE_M:
            return None, [f"not pictured: replaying step {s['index']} ({action.label}) gives "
                          f"{seen['layers']} layers within {seen['bounds_m']} m, the "
                          f"execution recorded {s['cloth']['layers']} within "
                          f"{s['cloth']['bounds_m']} m"]
        actions.append(action)
        cloths.append(after)
        titles.append(f"after {s['index']}: {action.label.replace('fold_', '')}")
    actions.append(None)
    return _strip(cloths, actions, titles), []


PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _png_uri(path):
    """A PNG file as a data URI, or None if it is missing or not a PNG."""
    try:
        data = path.read_bytes()
    except OSError:
        return None
    if not data.startswith(PNG_SIGNATURE):
        return None
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def robot_pictures(ex):
    """([(step, operator, [(caption, picture URI)])], notes): the robot's own pictures of
    each fold it made (``execute --robot --pictures-dir``), as the execution lists them
    per step (paths as written, relative to where it ran); one that is missing or not a
    PNG is said, not drawn."""
    out, missing = [], []
    for s in ex.done:
        listed = (s.get("actuator") or {}).get("pictures") or []
        shots = []
        for p in listed:
            path = Path(p)
            uri = _png_uri(path)
            if uri is None:
                missing.append(p)
            else:        # StepPictures names them step<i>_move<k>_<event>[_<n>].png
                move, _, event = path.stem.partition("_")[2].partition("_")
                k = move[4:]
                shots.append((f"move {int(k) + 1 if k.isdigit() else move}: {event}", uri))
        if shots:
            out.append((s["index"], f"{s['operator']} → {s['executed']['label']}", shots))
    notes = ([f"{len(missing)} robot picture(s) the execution lists could not be read (moved "
              f"or deleted?), first: {missing[0]}"] if missing else [])
    return out, notes

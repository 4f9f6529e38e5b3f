"""Pictures of the garment from the cloth world: laid flat, then after each step.

A plan lives in fluent space; to picture its steps each operator is made a fold primitive
of the cloth world on the garment as it lies (``execute.choose_fold``, the one mapping
from operators to folds). An execution pictures the folds it made.
"""

from ..plotting import plt
from ..world.folding import Cloth, FoldError
from ..world.garments import garment_from_spec
from ..world.plots import draw_cloth
from .charts import data_uri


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
    try:
        from ..execute import choose_fold
    except ImportError:          # the operator -> fold mapping is not installed yet
        choose_fold = None
        notes.append("the planned steps are not pictured: the operator -> fold-primitive "
                     "mapping (deductive_fold.execute) is not part of this installation")
    cloths, actions, titles, chosen = [cloth], [], [f"{g.kind}, laid flat"], []
    ops = plan.operator_model()
    if choose_fold is not None:
        for i, step in enumerate(plan.steps, start=1):
            state = plan.state(i)
            try:
                choice = choose_fold(ops, step["operator"], state, cloths[-1])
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

"""The operator model and its evaluation as plain-text lines: what ``deductive-fold
operators learn|show|evaluate`` and the demo print."""

from ..text import format_table
from .labels import majority, mirror_merged


def operator_rows(model):
    """Per operator: name, members, relevant fluents W, mean effect, and the share of its
    members whose (mirror-merged) label is the majority label."""
    rows = []
    for op in model:
        labels = ""
        if op.member_labels is not None:
            merged = [mirror_merged(x) for x in op.member_labels if x is not None]
            if merged:
                top = majority(merged)     # the learner's rule: it names the operator
                labels = f"{100 * merged.count(top) / len(merged):.0f}% {top}"
        rows.append((op.name, op.n_members, ",".join(op.relevant_fluents) or "-",
                     op.describe_effect(3), labels))
    return rows


def model_lines(model):
    """How k was chosen, the epsilon of the regions, the table of operators, the notes."""
    sel = model.selection
    if sel["mode"] == "auto":
        scores = ", ".join(f"{k}: {v:.3f}" for k, v in sel["scores"].items())
        head = (f"{len(model)} operators, k chosen by {sel['criterion']} "
                f"({'largest' if sel.get('larger_is_better', True) else 'smallest'} of {scores})")
    elif sel["mode"] == "fixed":
        head = f"{len(model)} operators (k fixed)"
    else:
        head = f"{len(model)} operator(s) (fallback: too few distinct transitions)"
    lines = [head, f"precondition regions widened by epsilon = {model.epsilon:g} of each "
                   f"fluent's range ({model.training['epsilon']['mode']})",
             format_table(["operator", "members", "relevant fluents W", "mean effect",
                           "labels (judging only)"], operator_rows(model))]
    lines += [f"note: {n}" for n in model.notes]
    return lines


def evaluation_lines(res):
    """The lines of an ``operators.evaluate`` result: ARI/NMI against the labels,
    precondition recall and the effect error per fluent."""
    out = []
    for part in ("agreement_train", "agreement_test"):
        a = res.get(part)
        if a:
            which = "training clusters" if part.endswith("train") else "test assignments"
            out.append(f"{which:<17} vs {a['n_labels']} labels: ARI {a['ari']:.3f}  NMI "
                       f"{a['nmi']:.3f} | vs {a['n_merged_labels']} mirror-merged labels: ARI "
                       f"{a['ari_merged']:.3f}  NMI {a['nmi_merged']:.3f}  ({a['n']} of "
                       f"{a.get('n_transitions', a['n'])} transitions labelled)")
    if out:
        out.append("(fluents do not change under mirroring: left/right and top/bottom variants "
                   "of a fold cannot be told apart, so the merged labels are the fair test)")
    out.append(f"precondition recall on {res['n_test_transitions']} test transitions of "
               f"{res['n_test_videos']} videos: {100 * res['precondition_recall']:.1f}% "
               f"(epsilon {res['epsilon']:g})")
    names = list(res["effect_error"])
    out.append("effect error, mean |predicted dF - observed dF| per fluent; relative: divided "
               "by the error of predicting the training transitions' mean dF:")
    out.append(format_table(["", *names],
                            [["error", *[res["effect_error"][n] for n in names]],
                             ["relative", *[res["effect_error_relative"][n] for n in names]]],
                            "{:.4f}"))
    return out


def law_choice_lines(model):
    """Per refined operator that could take a split in regimes or paired laws
    (``refine.refine_effects``): which it took and the held-out errors it was chosen by."""
    out = []
    for op in model:
        c = (op.effect_selection or {}).get("split_or_paired")
        if not c:
            continue
        law = ("the law in every fluent" if c.get("candidate") == "all fluents"
               else "the paired law")
        kept = law if c["kept"] == "paired" else "the split"
        why = ("" if c["kept"] in ("split", "paired") else
               f", {c['kept'].split('(', 1)[1].rstrip(')')}")
        out.append(f"  {op.name}: {kept} (held-out error split {c['cv_error_split']:.3f}, "
                   f"{'every fluent' if c.get('candidate') == 'all fluents' else 'paired'} "
                   f"{c['cv_error_paired']:.3f}{why}; {law} replaces a "
                   "split only by 2% and one standard error)")
    return out

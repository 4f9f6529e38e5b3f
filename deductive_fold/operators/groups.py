"""Groups of operators by the kind of fold they make: ``sleeve``, ``half``, ``third``.

The planner's ``--allow``/``--forbid`` accept a group besides operator names and patterns.
A group is a fact about the operators, not about the words used for them: an operator's
name is its label (``OperatorLearner`` names an operator by the majority mirror-merged
action label of its members: ``fold_sleeve``, ``fold_half_v``, ``fold_third_h``, with
``_2`` ... for repeats), and the label says the kind of fold. The labels of the data set and
of the cloth world's fold primitives spell the kind in the label itself
(``fold_left_sleeve``, ``fold_sleeves``, ``fold_half_v_from_left``,
``fold_third_h_from_bottom``), so an operator belongs to a group when its name holds the
group's word. An operator named by its fluent changes (learned without labels, e.g.
``height_down_width_down``) belongs to no group.

The narrator's phrasebook has no say here: translating or rewording it cannot change which
operators a plan may use.
"""

GROUPS = {
    # group: what it holds (for help texts and error messages)
    "sleeve": "sleeve folds",
    "half": "folds in half",
    "third": "folds in thirds",
}


def in_group(name, group):
    """Whether the operator ``name`` belongs to ``group`` (see the module docstring)."""
    if group not in GROUPS:
        raise KeyError(f"no operator group {group!r} (groups: {', '.join(GROUPS)})")
    return group in str(name)


def group_members(group, names):
    """The operator names (in the given order) that belong to ``group``."""
    return [n for n in names if in_group(n, group)]


"""The OperatorLearner's choices and the defaults of its hyperparameters, in a module that
imports nothing: the CLI shows them in ``operators learn --help`` without loading
scikit-learn. ``OperatorLearner.__init__`` keeps its own defaults (scikit-learn's
convention); a test checks that they are these."""

CRITERION_NAMES = ("silhouette", "calinski_harabasz", "davies_bouldin")
METHODS = ("kmeans", "ward")
FLUENT_WEIGHTS = ("decorrelate", "equal")
REGION_FLUENTS = ("sizes", "relevant")
CLUSTER_ON = ("changes", "extent_ratios")
EXTENT_FLUENTS = ("width", "height")   # the box whose log ratios "extent_ratios" clusters on
# the keys of a garment's references beside {fluent: flat extent} (FluentScales.references):
BODY_PREFIX = "body_ref_"       # body_ref_<fluent>: the body reference of the other folds
EXTRA_PREFIX = "sleeve_extra_"  # sleeve_extra_<fluent>: what each sleeve fold takes besides
# a paired law's fluents (operators.effects): each may read its partner's start value too
PARTNER_PAIRS = (("width", "height"), ("x_symmetry", "y_symmetry"))


def partner_index(fluent_names):
    """Index of each fluent's partner (``PARTNER_PAIRS``), -1 where it has none (a list)."""
    names = list(fluent_names)
    out = [-1] * len(names)
    for a, b in PARTNER_PAIRS:
        if a in names and b in names:
            out[names.index(a)], out[names.index(b)] = names.index(b), names.index(a)
    return out


MAX_OPERATORS = 64        # largest k: more operators than a fold vocabulary has words
MAX_START_WEIGHT = 100.0  # beyond it dF no longer counts in the features

DEFAULTS = dict(n_operators=None, k_min=2, k_max=12, criterion="silhouette",
                method="kmeans", cluster_on="changes", start_weight=0.5,
                fluent_weights="decorrelate",
                agree_tol=0.5, change_tol=1.0, epsilon="auto", coverage=0.95,
                relative_fluents="auto", region_fluents="sizes", linear_effects=True,
                paired_effects=False, min_effect_members=8, n_init=20,
                seed=0)   # 8: effects.MIN_MEMBERS

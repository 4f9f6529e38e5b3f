"""The UtilityModel's choices and the defaults of its hyperparameters, in a module that
imports nothing: the CLI shows them in ``learn --help`` without loading scikit-learn.
``UtilityModel.__init__`` keeps its own defaults (scikit-learn's convention); a test checks
that they are these."""

KINDS = ("piecewise", "linear")
RANKINGS = ("sparse", "dense")
SOLVERS = ("liblinear", "cvxpy")
# Largest slack weight: liblinear's dual coordinate descent slows as C grows (ranking
# pursuit on the bundled data, 2 cores: 0.8 s at C = 1, 8 s at 1e4, 21 s at 1e5, 37 s at
# 1e8), and C * slack overflows to an objective that cannot be saved near 1e308.
MAX_C = 1e4

DEFAULTS = dict(kind="piecewise", ranking="dense", n_knots=6, knots="uniform", C=1.0,
                smoothness=10.0, pursuit=False, pursuit_tol=0.01, max_fluents=None,
                fluents=None, solver="liblinear", tol=1e-5, seed=0)

"""The paper's original planner, kept as a baseline: greedy best-first search toward a goal
vector.

    examples = member_examples(operator_model, table)
    result = greedy_plan(space, examples, goal_vector)

- The heuristic is the Euclidean distance to the goal vector in standardised fluent space
  (each fluent divided by its standard deviation over the training key frames), over the
  goal's fluents (all, by default).
- The open state nearest the goal is expanded, up to ``max_expansions`` (1000) times.
- Every operator applies everywhere (``applicability="any"``, the paper's planner: its
  nearest example stands in for a precondition), or only where it applies in the planning
  space (``applicability="space"``: its region and the state bounds, as for the beam
  search). Its effect at a state is the change of its *nearest example*: of the
  demonstrated transitions the operator was learned from, the one whose start state is
  nearest (precondition-cost distance over the relevant fluents W) contributes its dF.
  With ``"space"`` the search also counts what a fold uses up, as the space does (the
  sleeves still out, each operator's uses; a fold other than a sleeve fold waits for
  every sleeve where the demonstrations fold the sleeves first).
- The result is the path to the nearest state found; with ``goal_box`` the search stops
  as soon as it reaches the box.

It does not look at the utility: it goes where the goal vector is.
"""

import heapq
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import DataError, ModelError


@dataclass(frozen=True)
class Examples:
    """The member transitions of each operator: start states, changes, relevance, scale.
    A value: ``restrict`` and ``with_fluent_order`` give new Examples."""
    operator_names: list
    starts: list                  # per operator (n_u, m) float
    deltas: list                  # per operator (n_u, m) float
    relevant: np.ndarray          # (k, m) bool
    scale: np.ndarray             # (m,) the precondition cost's s

    def restrict(self, names, as_names=None):
        """The examples of the operators ``names``, in that order, called ``as_names``
        (default: the same names; a Problem's action names, say)."""
        idx = [self.operator_names.index(n) for n in names]
        as_names = list(names) if as_names is None else list(as_names)
        if len(as_names) != len(idx):
            raise ModelError(f"{len(idx)} operators cannot be called {as_names}")
        return Examples(as_names, [self.starts[i] for i in idx],
                        [self.deltas[i] for i in idx], self.relevant[idx], self.scale)

    def with_fluent_order(self, order):
        """The examples with their fluents in another order: column i is column
        ``order[i]`` of these."""
        order = list(order)
        return Examples(list(self.operator_names), [s[:, order] for s in self.starts],
                        [d[:, order] for d in self.deltas], self.relevant[:, order],
                        self.scale[order])

    def nearest_effect(self, j, x):
        """dF of operator j's member whose start is nearest to state x."""
        d = np.where(self.relevant[j], (self.starts[j] - x) / self.scale, 0.0)
        return self.deltas[j][int(np.argmin((d * d).sum(axis=1)))]


def member_examples(model, table):
    """The Examples of an OperatorModel from the table it was learned on."""
    missing = [n for n in model.fluent_names if n not in table.fluent_names]
    if missing:
        raise DataError(f"table lacks the operator model's fluents {missing}", table.source)
    sub = table.select_fluents(model.fluent_names)
    starts, deltas = [], []
    for op in model:
        s, dl = [], []
        for ref in op.members:
            a, _, b = str(ref).partition("-")
            x0, x1 = sub.state(a), sub.state(b)
            s.append(x0)
            dl.append(x1 - x0)
        starts.append(np.array(s))
        deltas.append(np.array(dl))
    relevant = np.array([op.relevant for op in model])
    return Examples(list(model.names), starts, deltas, relevant,
                    model.scales.s.copy())


@dataclass
class GreedyResult:
    plan: list                    # operator names
    states: np.ndarray            # (n+1, m) float: the baseline's own predicted states
    distance: float               # distance of the final state to the goal vector
    reached_box: bool
    expansions: int
    generated: int
    seconds: float
    stats: dict = field(default_factory=dict)


APPLICABILITY = ("any", "space")


def greedy_plan(space, examples, goal, weights=None, max_expansions=1000, goal_box=None,
                distance_scale=None, applicability="any", timeout=None):
    """Greedy best-first from ``space.initial`` toward the float vector ``goal`` (see the
    module docstring). ``weights`` (m,) selects/weights fluents in the distance (default:
    all 1); ``distance_scale`` (m,) standardises them (default: the examples' s);
    ``goal_box`` {fluent: (lo, hi)} stops the search once reached."""
    if examples.operator_names != space.operator_names:
        examples = examples.restrict(space.operator_names)
    if applicability not in APPLICABILITY:
        raise ModelError(f"applicability must be one of {APPLICABILITY}, got {applicability!r}")
    if not (isinstance(max_expansions, (int, np.integer)) and max_expansions >= 1):
        raise ModelError(f"max_expansions must be a positive integer, got {max_expansions!r}")
    t0 = time.perf_counter()
    deadline = None if timeout is None else t0 + float(timeout)
    m = space.n_fluents
    g = np.asarray(goal, float)
    w = np.ones(m) if weights is None else np.asarray(weights, float)
    s = examples.scale if distance_scale is None else np.asarray(distance_scale, float)
    s = np.where(s > 0, s, 1.0)
    box_lo, box_hi = _box_arrays(space, goal_box)

    def dist(x):
        z = (x - g) / s
        return float(np.sqrt(np.sum(w * z * z)))

    x0 = space.to_float(space.initial)
    c0 = np.asarray(space.initial[m:], dtype=float)        # the counters
    nodes = [(x0, c0, -1, -1)]                # state, counters, parent, operator
    heap = [(dist(x0), 0)]
    seen = {np.round(x0, 9).tobytes() + c0.tobytes()}
    best, best_d = 0, dist(x0)
    expansions = generated = 0
    reached = box_lo is not None and bool(np.all((x0 >= box_lo) & (x0 <= box_hi)))
    while heap and expansions < max_expansions and not reached:
        if deadline is not None and time.perf_counter() > deadline:
            break
        _, i = heapq.heappop(heap)
        x, c = nodes[i][:2]
        expansions += 1
        for j in np.flatnonzero(_applicable(space, x, c, applicability)):
            y = x + examples.nearest_effect(j, x)
            cy = c + np.asarray(space.offset[j, m:], dtype=float)
            key = np.round(y, 9).tobytes() + cy.tobytes()
            if key in seen:
                continue
            seen.add(key)
            generated += 1
            nodes.append((y, cy, i, int(j)))
            dy = dist(y)
            heapq.heappush(heap, (dy, len(nodes) - 1))
            if dy < best_d:
                best, best_d = len(nodes) - 1, dy
            if box_lo is not None and np.all((y >= box_lo) & (y <= box_hi)):
                best, best_d, reached = len(nodes) - 1, dy, True
                break
    path, states = _path(nodes, best, space.operator_names)
    return GreedyResult(path, states, best_d, reached, expansions, generated,
                        time.perf_counter() - t0,
                        {"open": len(heap), "nodes": len(nodes),
                         "applicability": applicability})


def _box_arrays(space, goal_box):
    """(lo, hi) float vectors of a goal box {fluent: (lo, hi)}, or (None, None)."""
    if not goal_box:
        return None, None
    lo, hi = np.full(space.n_fluents, -np.inf), np.full(space.n_fluents, np.inf)
    for n, (a, b) in goal_box.items():
        i = space.fluent_names.index(n)
        lo[i], hi[i] = a, b
    return lo, hi


def _applicable(space, x, c, applicability):
    """(k,) bool: the operators the baseline may apply at float state x with counters c."""
    if applicability == "any":
        return np.ones(space.n_operators, bool)
    m = space.n_fluents
    if space.applicability == "cost":     # the cost and the state bounds, no region
        return space.applicable(space.to_exact(x, counters=list(c))[None])[0]
    ok = np.all((x >= space.to_float(space.lo) - 1e-12) & (x <= space.to_float(space.hi) + 1e-12),
                axis=1)
    if len(c):       # the counters: what each fold needs before and leaves after
        f = lambda a: np.asarray(a[:, m:], dtype=float)     # noqa: E731
        after = c[None] + f(space.offset)
        ok &= np.all((c[None] >= f(space.lo)) & (c[None] <= f(space.hi))
                     & (after >= f(space.bound_lo)) & (after <= f(space.bound_hi)), axis=1)
    if space.conditions:
        ok &= space.applicable(space.to_exact(x)[None])[0]
    return ok


def _path(nodes, i, operator_names):
    """The operator names from the root to node i, and the states along it."""
    path, states = [], []
    while i >= 0:
        x, _, parent, j = nodes[i]
        states.append(x)
        if j >= 0:
            path.append(operator_names[j])
        i = parent
    return path[::-1], np.array(states[::-1])

"""Search over operator sequences in fluent space for the plan of highest utility.

    utility_of = utility_model.evaluator(space.fluent_names)    # U in the space's columns
    result = search_plans(space, utility_of, mode="beam", beam_width=BEAM_WIDTH,
                          max_depth=MAX_DEPTH)
    result.plan(result.best)          # operator names of the best plan

The objective of a plan is its final state's utility minus ``step_cost`` per step; the
best plan is the one of highest objective among all plans of at most ``max_depth`` steps
(the empty plan included) whose every step gains at least ``min_gain`` -- or, for a step
that gains less without losing utility, whose next step makes the two gain at least twice
``min_gain`` (a plan never ends on such a step). The utility is flat beyond the
demonstrated range, so the first fold of a garment wider than any demonstrated one gains
little by itself (pants 1.07 m wide: the half fold to 0.69 m gains 0.31) although the
fold after it gains much (to 0.40 m: 1.7); without the pair rule no plan could start. Plans within
``min_gain`` of the best objective are tied; ties go to the shorter plan, then to the
higher objective, then to the first in the order of the operators (lexicographic), so
every mode picks the same plan among equals.

``mode="beam"`` (paper section 4.2): breadth-first by depth; the children of the beam are
merged by dynamic programming (a state reached by two sequences is one node, kept with the
first sequence; a state already reached at a smaller depth is not added again, since the
same state has the same future and the shorter path is no worse), then ranked by objective
and cut to ``beam_width``. A beam wider than the number of distinct states at every depth
is exact. ``mode="exhaustive"``: every applicable sequence, no merging and no cut, so it
checks the beam's dynamic programming as well as its cut. Its size is k^depth; beyond
``max_nodes`` it refuses and says to use the beam.
"""

import time
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_integer, check_number
from ..errors import ModelError

MODES = ("beam", "exhaustive")
BEAM_WIDTH = 128   # the defaults of every planner entry point (settings, engine, CLI); 16
                   # lost the best 6-step plan on 11 of the 15 test videos, 32 on none
MAX_DEPTH = 10     # longest plan searched, in steps
# Deepest search: a level costs at most beam_width x operators expansions (a beam wider
# than the distinct states is exact and costs no more), the exhaustive mode has max_nodes.
MAX_SEARCH_DEPTH = 100
TIE = 1e-9     # objectives closer than this are equal (utilities are O(1))


@dataclass(kw_only=True)
class SearchResult:
    operator_names: list
    mode: str
    beam_width: int
    max_depth: int
    step_cost: float
    min_gain: float = 0.0         # least utility gain of a step; also the tie tolerance
    # the nodes, filled in by the search (root first)
    states: np.ndarray = None     # (N, m) exact states of every node
    utility: np.ndarray = None    # (N,) utility of each node's state
    depth: np.ndarray = None      # (N,)
    parent: np.ndarray = None     # (N,) index of the parent node, -1 for the root
    op: np.ndarray = None         # (N,) operator index that made the node, -1 for the root
    in_goal: np.ndarray = None    # (N,) bool: the node's state is in the space's goal box
    owed: np.ndarray = None       # (N,) bool: reached by a step that gained less than
    #                               min_gain; the next step must make up for it
    expanded: int = 0
    generated: int = 0
    merged: int = 0               # children merged into an equal state (dynamic programming)
    pruned: int = 0               # children cut by the beam
    seconds: float = 0.0
    timed_out: bool = False
    best: int = 0                 # node of the best plan overall
    best_in_goal: int = None      # node of the best plan ending in the goal box (or None)
    stats: dict = field(default_factory=dict)

    @property
    def n_nodes(self):
        return len(self.utility)

    @property
    def depth_reached(self):
        return int(self.depth.max()) if len(self.depth) else 0

    def score(self, i=None):
        s = self.utility - self.step_cost * self.depth
        return s if i is None else float(s[i])

    def path(self, i):
        """Operator indices from the root to node i."""
        out = []
        while self.parent[i] >= 0:
            out.append(int(self.op[i]))
            i = int(self.parent[i])
        return out[::-1]

    def plan(self, i):
        return [self.operator_names[j] for j in self.path(i)]

    @property
    def tolerance(self):
        """Objectives within this of each other are equally good (``min_gain``, at least
        ``TIE``)."""
        return max(float(self.min_gain), TIE)

    def ends(self, mask=None):
        """Which nodes among ``mask`` (all by default) a plan may end on, as a bool array:
        not one reached by a step that owes gain (``owed``)."""
        mask = np.ones(self.n_nodes, bool) if mask is None else np.asarray(mask, bool)
        return mask if self.owed is None else mask & ~self.owed

    def pick(self, mask=None, floor=None):
        """The best node among ``mask`` (all nodes by default), or None: among those within
        ``tolerance`` of the highest objective (and not below ``floor``, e.g. the best
        demonstrated score, where the best reaches it), the fewest steps, then the highest
        objective, then first in operator order."""
        idx = np.flatnonzero(self.ends(mask))
        if not len(idx):
            return None
        score = self.score()
        s = score[idx]
        cut = s.max() - self.tolerance
        if floor is not None:
            cut = max(cut, min(float(floor), s.max()))
        tied = idx[s >= cut - TIE]
        fewest = int(min(self.depth[i] for i in tied))
        tied = [i for i in tied if self.depth[i] == fewest]
        top = max(score[i] for i in tied)
        tied = [i for i in tied if score[i] >= top - TIE]
        return int(min(tied, key=lambda i: (int(self.depth[i]), self.path(i))))

    def summary(self):
        return {"mode": self.mode, "beam_width": self.beam_width, "max_depth": self.max_depth,
                "step_cost": self.step_cost, "min_gain": self.min_gain, "nodes": self.n_nodes,
                "expanded": self.expanded,
                "generated": self.generated, "merged": self.merged, "pruned": self.pruned,
                "depth_reached": self.depth_reached, "seconds": self.seconds,
                "timed_out": self.timed_out}


def _check(mode, beam_width, max_depth, step_cost):
    if mode not in MODES:
        raise ModelError(f"search mode must be one of {MODES}, got {mode!r}")
    check_integer(max_depth, "max_depth", 0, MAX_SEARCH_DEPTH, ModelError)
    if mode == "beam":
        check_integer(beam_width, "beam_width", 1, error=ModelError)
    check_number(step_cost, "step_cost", 0, error=ModelError)


def search_plans(space, utility, mode="beam", beam_width=BEAM_WIDTH, max_depth=MAX_DEPTH,
                 step_cost=0.0, timeout=None, max_nodes=2_000_000, min_gain=0.0):
    """Search ``space`` from its initial state (see the module docstring). ``utility`` maps
    float states (N, m) in the space's fluent order to utilities (the utility model's
    ``evaluator(space.fluent_names)``). A step that gains less than ``min_gain`` utility is
    not taken, and plans within ``min_gain`` of the best count as tied."""
    _check(mode, beam_width, max_depth, step_cost)
    if not (np.isfinite(min_gain) and min_gain >= 0):
        raise ModelError(f"min_gain must be a number >= 0, got {min_gain!r}")
    t0 = time.perf_counter()
    deadline = None if timeout is None else t0 + float(timeout)
    run = _exhaustive if mode == "exhaustive" else _beam
    res = run(space, utility, int(beam_width or 0), int(max_depth), float(step_cost),
              deadline, int(max_nodes), float(min_gain))
    res.in_goal = space.in_goal(res.states)
    res.best = res.pick()
    res.best_in_goal = res.pick(res.in_goal) if space.goal_lo is not None else res.best
    res.seconds = time.perf_counter() - t0
    return res


def _root(space, utility):
    """The per-level node lists (states, utilities, depths, parents, operators, owed)
    holding the root: the initial state at depth 0."""
    x0 = space.initial[None]
    return [x0], [utility(space.to_float(x0))], [np.zeros(1, int)], [np.full(1, -1)], \
        [np.full(1, -1)], [np.zeros(1, bool)]


def _assemble(res, states, utils, depth, parent, op, owed):
    """Fill ``res`` with the nodes of every level, root first."""
    res.states = np.vstack(states)
    res.utility = np.concatenate(utils)
    res.depth = np.concatenate(depth)
    res.parent = np.concatenate(parent).astype(int)
    res.op = np.concatenate(op).astype(int)
    res.owed = np.concatenate(owed).astype(bool)
    return res


def _gaining(U, parent_U, min_gain, parent_owed, grand_U, last):
    """(which children may be taken, which of those owe gain): a child gains at least
    ``min_gain`` over its parent (all do if it is 0); or it gains less but loses nothing,
    and it owes (never at the ``last`` depth, where nothing could make up for it); the
    child of a parent that owes must make the two steps gain at least 2 ``min_gain``."""
    if min_gain <= 0:
        return np.ones(len(U), bool), np.zeros(len(U), bool)
    gain = U - parent_U
    full = gain >= min_gain - TIE
    owes = ~parent_owed & ~full & (gain >= -TIE) & (not last)
    ok = np.where(parent_owed, U - grand_U >= 2 * min_gain - TIE, full | owes)
    return ok, owes & ok


def _beam(space, utility, beam_width, max_depth, step_cost, deadline, max_nodes, min_gain):
    x0 = space.initial
    states, utils, depth, parent, op, owed = _root(space, utility)
    visited = {space.key(x0)}
    beam_ids, beam_X, beam_seq = np.array([0]), x0[None], [()]
    offset = 1
    res = SearchResult(operator_names=space.operator_names, mode="beam", beam_width=beam_width,
                       max_depth=max_depth, step_cost=step_cost, min_gain=min_gain)
    beam_U, beam_owed, beam_grand_U = utils[0], owed[0], utils[0]
    for d in range(1, max_depth + 1):
        if not len(beam_ids):
            break
        if deadline is not None and time.perf_counter() > deadline:
            res.timed_out = True
            break
        A = space.applicable(beam_X)
        res.expanded += len(beam_ids)
        b_idx, j_idx = np.nonzero(A)             # parent-major, operator-minor
        res.generated += len(b_idx)
        if not len(b_idx):
            break
        Y = space.children(beam_X, b_idx, j_idx)
        gain_ok, owes = _gaining(utility(space.to_float(Y)), beam_U[b_idx], min_gain,
                                 beam_owed[b_idx], beam_grand_U[b_idx], d == max_depth)
        b_idx, j_idx, Y, owes = b_idx[gain_ok], j_idx[gain_ok], Y[gain_ok], owes[gain_ok]
        if not len(b_idx):
            break
        # state (and whether it owes gain) -> (sequence, row): a state that owes is a node
        # of its own, and never marks its state visited (reached later without owing, it
        # may end a plan)
        keep = {}
        for r, (key, b, j, w) in enumerate(zip(map(space.key, Y), b_idx.tolist(),
                                               j_idx.tolist(), owes.tolist())):
            if key in visited:
                res.merged += 1
                continue
            seq = beam_seq[b] + (j,)
            old = keep.get((key, w))
            if old is None:
                keep[(key, w)] = (seq, r)
            else:
                res.merged += 1
                if seq < old[0]:
                    keep[(key, w)] = (seq, r)
        if not keep:
            break
        visited.update(key for key, w in keep if not w)
        seq_list = [s for s, _ in keep.values()]
        rows = np.array([r for _, r in keep.values()])
        U = utility(space.to_float(Y[rows]))
        score = (U - step_cost * d).tolist()
        order = sorted(range(len(rows)), key=lambda i: (-score[i], seq_list[i]))
        rows, U = rows[order], U[order]
        seq_list = [seq_list[i] for i in order]
        n = len(rows)
        if offset + n > max_nodes:
            raise ModelError(f"the search would hold more than {max_nodes} nodes; lower "
                             "beam_width or max_depth")
        Yk = Y[rows]
        ids = np.arange(offset, offset + n)
        states.append(Yk)
        utils.append(U)
        depth.append(np.full(n, d))
        parent.append(beam_ids[b_idx[rows]])
        op.append(j_idx[rows])
        owed.append(owes[rows])
        offset += n
        res.pruned += max(0, n - beam_width)
        grand = beam_U[b_idx[rows]]
        beam_ids, beam_X, beam_seq = ids[:beam_width], Yk[:beam_width], seq_list[:beam_width]
        beam_U, beam_owed, beam_grand_U = U[:beam_width], owes[rows][:beam_width], \
            grand[:beam_width]
    return _assemble(res, states, utils, depth, parent, op, owed)


def _exhaustive(space, utility, beam_width, max_depth, step_cost, deadline, max_nodes,
                min_gain):
    x0 = space.initial
    states, utils, depth, parent, op, owed = _root(space, utility)
    res = SearchResult(operator_names=space.operator_names, mode="exhaustive", beam_width=0,
                       max_depth=max_depth, step_cost=step_cost, min_gain=min_gain)
    level, level_ids, level_U, offset = x0[None], np.array([0]), utils[0], 1
    level_owed, level_grand_U = owed[0], utils[0]
    for d in range(1, max_depth + 1):
        if deadline is not None and time.perf_counter() > deadline:
            res.timed_out = True
            break
        A = space.applicable(level)
        res.expanded += len(level)
        b_idx, j_idx = np.nonzero(A)            # parent-major: lexicographic order kept
        if not len(b_idx):
            break
        if offset + len(b_idx) > max_nodes:
            raise ModelError(f"exhaustive search to depth {max_depth} would enumerate more "
                             f"than {max_nodes} sequences; use the beam search or a smaller "
                             "depth")
        res.generated += len(b_idx)
        Y = space.children(level, b_idx, j_idx)
        U = utility(space.to_float(Y))
        ok, owes = _gaining(U, level_U[b_idx], min_gain, level_owed[b_idx],
                            level_grand_U[b_idx], d == max_depth)
        b_idx, j_idx, Y, U, owes = b_idx[ok], j_idx[ok], Y[ok], U[ok], owes[ok]
        if not len(b_idx):
            break
        ids = np.arange(offset, offset + len(Y))
        states.append(Y)
        utils.append(U)
        depth.append(np.full(len(Y), d))
        parent.append(level_ids[b_idx])
        op.append(j_idx)
        owed.append(owes)
        level_grand_U = level_U[b_idx]
        level, level_ids, level_U, level_owed, offset = Y, ids, U, owes, offset + len(Y)
    return _assemble(res, states, utils, depth, parent, op, owed)

"""Goal identification (paper section 4.1): the learned utility ranks candidate goal states.

Candidates are

- the states *reachable* from the initial state under the available operators (every node
  of the search, each with the plan that reaches it), and
- the *demonstrated* final states of the training videos (what people ended with).

Each is scored by its utility, less ``step_cost`` per step (a reachable state's plan
length; a demonstrated state's own demonstrated length). The goal is the top-ranked
candidate. Equal scores rank a reachable state first, then the shorter plan, so when the
best reachable state is as good as the best demonstrated one, the goal is reached. When a
demonstrated state outranks every reachable one, the goal cannot be reached with these
operators in this many steps: the planner says so and returns the best reachable plan.

An explicit goal box (``box``) keeps only the candidates inside it: the goal is reached
when a reachable state lies in the box, and the plan is the best such.
"""

from dataclasses import dataclass

import numpy as np

from .search import TIE


@dataclass
class GoalCandidate:
    source: str                 # "reachable" or "demonstrated"
    utility: float
    fluents: np.ndarray         # float fluent vector
    score: float                # utility - step_cost * steps
    steps: int                  # plan length (reachable) or demonstrated length
    ref: str = None             # "V:F" of a demonstrated final state
    plan: list = None           # operator names of a reachable state's plan
    node: int = None            # search node of a reachable state

    def key(self):
        return (-self.score if self.score == self.score else np.inf,
                0 if self.source == "reachable" else 1, self.steps,
                tuple(self.plan or ()), self.ref or "")

    def to_dict(self, fluent_names):
        return {"source": self.source, "utility": float(self.utility),
                "score": float(self.score), "steps": int(self.steps), "ref": self.ref,
                "plan": None if self.plan is None else list(self.plan),
                "fluents": dict(zip(fluent_names, map(float, self.fluents)))}


def demonstrated_candidates(table, videos, utility_of, fluent_names, step_cost=0.0):
    """One candidate per video: its final key frame, scored by ``utility_of`` (a utility
    model's evaluator on states with columns ``fluent_names``)."""
    sub = table.select_fluents(fluent_names)
    out = []
    for v in videos:
        rows = sub.rows_of(v)
        x = sub.values[rows[-1]]
        u = float(utility_of(x[None])[0])
        steps = len(rows) - 1
        out.append(GoalCandidate("demonstrated", u, x.copy(), u - step_cost * steps, steps,
                                 ref=f"{int(v)}:{int(sub.frames[rows[-1]])}"))
    return out


def reachable_candidates(result, space, mask=None):
    """One candidate per distinct reachable state (its best plan), from a SearchResult; a
    node reached by a step that owes gain (``SearchResult.owed``) ends no plan."""
    idx = np.flatnonzero(result.ends(mask))
    best = {}
    score = result.score()
    for i in idx:
        key = space.key(result.states[i])
        j = best.get(key)
        if j is None or (score[i] > score[j] + TIE) or (
                abs(score[i] - score[j]) <= TIE
                and (result.depth[i], result.path(i)) < (result.depth[j], result.path(j))):
            best[key] = i
    xs = space.to_float(result.states)
    return [GoalCandidate("reachable", float(result.utility[i]), xs[i], float(score[i]),
                          int(result.depth[i]), plan=result.plan(i), node=int(i))
            for i in best.values()]


def rank(candidates):
    return sorted(candidates, key=GoalCandidate.key)


@dataclass
class GoalIdentification:
    ranked: list                  # candidates best first (in the box, if there is one)
    target: GoalCandidate         # the top-ranked candidate (None if the box holds none)
    plan_node: int                # the node whose plan the planner returns
    best_reachable: GoalCandidate
    best_demonstrated: GoalCandidate
    reached: bool
    box: dict = None              # explicit goal box {fluent: (lo, hi)}, or None
    n_reachable: int = 0
    n_demonstrated: int = 0

    def to_dict(self, fluent_names, top=10):
        d = lambda c: None if c is None else c.to_dict(fluent_names)  # noqa: E731
        return {"kind": "box" if self.box is not None else "max-utility",
                "box": None if self.box is None
                else {n: [float(lo), float(hi)] for n, (lo, hi) in self.box.items()},
                "reached": bool(self.reached), "target": d(self.target),
                "best_reachable": d(self.best_reachable),
                "best_demonstrated": d(self.best_demonstrated),
                "candidates": {"reachable": self.n_reachable,
                               "demonstrated": self.n_demonstrated},
                "ranked": [{k: v for k, v in c.to_dict(fluent_names).items() if k != "fluents"}
                           for c in self.ranked[:top]]}


def identify_goal(result, space, demonstrated=(), box=None):
    """Rank the reachable states of ``result`` and the ``demonstrated`` candidates; see the
    module docstring. ``box`` (floats) must be the goal box of ``space`` if given. Scores
    within the search's tolerance (its ``min_gain``) of each other are equally good: the
    plan is the shortest among them that is not below the best demonstrated score (where
    the best plan reaches it), and a demonstrated state outranks it only by more than the
    tolerance."""
    reach_all = rank(reachable_candidates(result, space))
    demos = list(demonstrated)
    if box is not None:
        names = space.fluent_names
        inside = lambda x: all(lo <= x[names.index(n)] <= hi  # noqa: E731
                               for n, (lo, hi) in box.items())
        reach = rank(reachable_candidates(result, space, result.in_goal))
        demos = [c for c in demos if inside(c.fluents)]
    else:
        reach = reach_all
    demos = rank(demos)
    best_demo = demos[0] if demos else None
    floor = None if best_demo is None else best_demo.score
    picked = result.pick(result.in_goal if box is not None else None, floor)
    by_node = {c.node: c for c in reach_all}
    best_reachable = by_node.get(result.pick(None, floor), reach_all[0])
    mine = by_node.get(picked) if picked is not None else None
    if mine is not None:     # the picked plan heads the reachable ones
        reach = [mine] + [c for c in reach if c is not mine]
    tol = result.tolerance
    reached = mine is not None and (best_demo is None or mine.score >= best_demo.score - tol)
    ranked = (reach + demos) if reached else (demos + reach)
    target = ranked[0] if ranked else None
    plan_node = mine.node if reached else best_reachable.node
    return GoalIdentification(ranked, target, plan_node, best_reachable, best_demo, reached,
                              box, len(reach), len(demos))


def standing(goal):
    """Where a plan's end stands, from its goal document (``GoalIdentification.to_dict``):
    {"highest": it is the highest reachable score (not the shortest plan within the
    tolerance of it), "above_demonstrated": it is at or above the best demonstrated score
    (not only within the tolerance of it; True without demonstrations), "top": the
    highest reachable candidate of ``ranked`` and "top_index" its index there (None when
    ranked holds none)}. Meaningful for a reached max-utility goal."""
    target, bd = goal.get("target") or {}, goal.get("best_demonstrated")
    reach = [(k, c) for k, c in enumerate(goal.get("ranked") or [])
             if c.get("source") == "reachable"]
    k_top, top = max(reach, key=lambda kc: kc[1]["score"], default=(None, None))
    score = target.get("score", -np.inf)
    return {"highest": top is None or score >= top["score"] - TIE,
            "above_demonstrated": bd is None or score >= bd["score"] - TIE,
            "top": top, "top_index": k_top}

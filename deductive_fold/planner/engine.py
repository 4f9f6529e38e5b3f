"""The planners as unified-planning engines, registered with UP's factory by name.

    from unified_planning.shortcuts import OneshotPlanner
    from deductive_fold.planner.engine import register_engines
    register_engines()
    with OneshotPlanner(name="deductive-fold-beam", params={"utility": utility}) as planner:
        result = planner.solve(folding_problem.problem)     # the domain's numeric Problem
    with OneshotPlanner(name="enhsp") as planner:            # same Problem, goal-directed
        result = planner.solve(folding_problem.problem)

``deductive-fold-beam`` (``BeamPlannerEngine``): the beam search with dynamic programming
of ``search.py`` on the Problem's fluent space (``FluentSpace.from_problem``), maximising
the utility (a ``UtilityModel`` or the path of one, engine param ``utility``) among the
plans whose final state satisfies the Problem's goals; with no goals, among all plans.
Params: ``mode`` ("beam" or "exhaustive"), ``beam_width``, ``max_depth``, ``step_cost``,
``fluent_names`` ({UP fluent name: utility fluent name}; default: the utility's fluent whose
PDDL name it is). The result's metrics give the plan's utility.

``deductive-fold-greedy`` (``GreedyPlannerEngine``): the paper's original planner
(``baseline.py``), greedy best-first toward the Problem's goal box (its centre, or the
engine param ``target`` {fluent: value}), operators applied from their nearest example.
Params: ``operators`` (an OperatorModel or path: the examples), ``table`` (the FluentTable
they were learned from, or its path; default: the bundled data), ``max_expansions``
(1000), ``applicability`` ("space", default: only where the Problem's preconditions hold;
"any"). Its plan is replayed in the Problem and returned only if it is valid and reaches the
goal there.

Both accept problems of one garment with real fluents, actions whose preconditions are
numeric comparisons and whose effects are affine in the fluent they change (``ProblemKind``
below; static fluents such as the flat extents read as their initial values); anything else
is UNSUPPORTED_PROBLEM with the reason in the log.

Params are checked when the engine is made, as up-enhsp's engines take theirs: an unknown
name (``beam_widht``) or a bad value (``mode="bfs"``) raises ``EngineParameterError`` (a
``UPUsageError``) from ``OneshotPlanner(...)``, not an INTERNAL_ERROR at solve time. UP's
own checks of the problem kind stay as UP sets them. ``solve`` arguments an engine does not
use (``heuristic``, ``output_stream``, ``warm_start_plan``: both engines order their search
themselves and print nothing) are ignored with a warning, as UP asks of its engines.
"""

import difflib
import inspect
import math
import time
import warnings
from pathlib import Path

import numpy as np
from unified_planning.engines import Engine, PlanGenerationResult, PlanGenerationResultStatus
from unified_planning.engines.mixins import OneshotPlannerMixin
from unified_planning.engines.results import LogLevel, LogMessage
from unified_planning.model import ProblemKind
from unified_planning.plans import ActionInstance, SequentialPlan

from ..errors import DeductiveFoldError, ModelError
from .errors import EngineParameterError, UnsupportedProblem
from .search import BEAM_WIDTH, MAX_DEPTH
from .space import NO_HI, NO_LO, FluentSpace

BEAM_NAME = "deductive-fold-beam"
GREEDY_NAME = "deductive-fold-greedy"
S = PlanGenerationResultStatus


def _kind():
    kind = ProblemKind(version=3)
    kind.set_problem_class("ACTION_BASED")
    kind.set_typing("FLAT_TYPING")
    kind.set_fluents_type("REAL_FLUENTS")
    kind.set_fluents_type("INT_FLUENTS")
    kind.set_problem_type("SIMPLE_NUMERIC_PLANNING")
    kind.set_problem_type("GENERAL_NUMERIC_PLANNING")
    kind.set_effects_kind("INCREASE_EFFECTS")
    kind.set_effects_kind("DECREASE_EFFECTS")
    kind.set_effects_kind("FLUENTS_IN_NUMERIC_ASSIGNMENTS")
    kind.set_effects_kind("STATIC_FLUENTS_IN_NUMERIC_ASSIGNMENTS")
    kind.set_conditions_kind("EQUALITIES")
    # (forall (?s - sleeve) (not (sleeve_out ?s))): the sleeves come first
    kind.set_conditions_kind("NEGATIVE_CONDITIONS")
    kind.set_conditions_kind("UNIVERSAL_CONDITIONS")
    return kind


def _load(value, loader, cls, engine, param):
    """``value`` itself if it is a ``cls``, else loaded from its path."""
    if isinstance(value, (str, Path)):
        return loader(value)
    if not isinstance(value, cls):
        raise EngineParameterError(f"{engine}: param {param!r} must be a {cls.__name__} or "
                                   f"the path of one, got {type(value).__name__}")
    return value


def _number(engine, param, value, integer=False, lo=0):
    """``value`` as an int (``integer``) or a finite float, at least ``lo`` (None: any)."""
    ok = (isinstance(value, (int, np.integer)) and not isinstance(value, bool) if integer
          else isinstance(value, (int, float, np.integer, np.floating))
          and not isinstance(value, bool) and math.isfinite(value))
    if not ok or (lo is not None and value < lo):
        kind = ("an integer" if integer else "a finite number") + (
            f" >= {lo}" if lo is not None else "")
        raise EngineParameterError(f"{engine}: param {param!r} must be {kind}, got {value!r}")
    return int(value) if integer else float(value)


class _FluentSpaceEngine(Engine, OneshotPlannerMixin):
    """What both engines share: the problem kind, the params check, the fluent space of a
    Problem, and warnings for solve arguments they ignore."""

    def __init__(self, unknown):
        Engine.__init__(self)
        OneshotPlannerMixin.__init__(self)
        if unknown:
            known = [p for p in inspect.signature(type(self).__init__).parameters
                     if p not in ("self", "unknown_params")]
            hints = []
            for name in unknown:
                close = difflib.get_close_matches(name, known, n=1)
                hints.append(f"{name!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
            raise EngineParameterError(f"{self.name}: unknown param {', '.join(hints)}; its "
                                       f"params are {', '.join(known)}")

    @staticmethod
    def supported_kind():
        return _kind()

    @staticmethod
    def supports(problem_kind):
        return problem_kind <= _kind()

    def _fail(self, status, message):
        return PlanGenerationResult(status, None, self.name,
                                    log_messages=[LogMessage(LogLevel.ERROR if status in (
                                        S.UNSUPPORTED_PROBLEM, S.INTERNAL_ERROR)
                                        else LogLevel.INFO, message)])

    def _plan(self, problem, space, names):
        """The plan's action instances: the garment, and a sleeve fold's sleeve."""
        return SequentialPlan([ActionInstance(problem.action(n),
                                              tuple(problem.object(o) for o in args))
                               for n, args in zip(names, space.arguments(names))])

    def _warn_ignored(self, heuristic, output_stream, warm_start_plan, extra):
        ignored = ([f"heuristic (it orders its search by {self._ordered_by})"]
                   if heuristic is not None else [])
        ignored += ["output_stream (it writes no output)"] if output_stream is not None else []
        ignored += ["warm_start_plan"] if warm_start_plan is not None else []
        ignored += [repr(k) for k in extra]
        if ignored:
            warnings.warn(f"{self.name} ignores {'; '.join(ignored)}", UserWarning,
                          stacklevel=4)

    def _solve_with_params(self, problem, heuristic=None, timeout=None, output_stream=None,
                           warm_start_plan=None, **kwargs):
        self._warn_ignored(heuristic, output_stream, warm_start_plan, kwargs)
        try:
            space = FluentSpace.from_problem(problem)
            return self._search(problem, space, timeout)
        except UnsupportedProblem as exc:
            return self._fail(S.UNSUPPORTED_PROBLEM, str(exc))
        except DeductiveFoldError as exc:
            return self._fail(S.INTERNAL_ERROR, str(exc))

    def _solve(self, problem, heuristic=None, timeout=None, output_stream=None):
        return self._solve_with_params(problem, heuristic, timeout, output_stream)


class BeamPlannerEngine(_FluentSpaceEngine):
    """Utility-maximising beam search (see the module docstring)."""

    _ordered_by = "the learned utility"

    def __init__(self, utility=None, mode="beam", beam_width=BEAM_WIDTH, max_depth=MAX_DEPTH,
                 step_cost=0.0, fluent_names=None, **unknown_params):
        super().__init__(unknown_params)
        from ..utility import UtilityModel, load_utility
        from .search import MODES

        if utility is None:
            raise EngineParameterError(f"{BEAM_NAME} needs the engine param 'utility' (a "
                                       "UtilityModel or the path of one)")
        self.utility = _load(utility, load_utility, UtilityModel, BEAM_NAME, "utility")
        self.beam_width = _number(BEAM_NAME, "beam_width", beam_width, integer=True, lo=1)
        self.max_depth = _number(BEAM_NAME, "max_depth", max_depth, integer=True)
        self.step_cost = _number(BEAM_NAME, "step_cost", step_cost)
        if mode not in MODES:
            raise EngineParameterError(f"{BEAM_NAME}: param 'mode' must be one of {MODES}, got "
                                       f"{mode!r}")
        self.mode = mode
        if fluent_names is not None and not (
                isinstance(fluent_names, dict)
                and all(isinstance(k, str) and isinstance(v, str)
                        for k, v in fluent_names.items())):
            raise EngineParameterError(f"{BEAM_NAME}: param 'fluent_names' must map UP fluent "
                                       f"names to utility fluent names, got {fluent_names!r}")
        self.fluent_names = fluent_names
        try:
            self.utility.evaluator()          # a fitted model
        except ModelError as exc:
            raise EngineParameterError(f"{BEAM_NAME}: param 'utility': {exc}") from None

    @property
    def name(self):
        return BEAM_NAME

    def _search(self, problem, space, timeout):
        from ..domain.problem import pddl_name
        from .search import search_plans

        mapping = self.fluent_names or {pddl_name(n): n for n in self.utility.fluent_names_}
        utility_of = self.utility.evaluator([mapping.get(n, n) for n in space.fluent_names])
        t0 = time.perf_counter()
        res = search_plans(space, utility_of, self.mode, self.beam_width, self.max_depth,
                           self.step_cost, timeout)
        node = res.best_in_goal
        metrics = {"initial_utility": repr(float(res.utility[0])), "nodes": str(res.n_nodes),
                   "seconds": repr(time.perf_counter() - t0), "mode": self.mode,
                   "best_reachable_utility": repr(float(res.utility[res.best])),
                   "best_reachable_plan": " ".join(res.plan(res.best))}
        if node is None:
            status = S.TIMEOUT if res.timed_out else S.UNSOLVABLE_INCOMPLETELY
            msg = (f"no plan of at most {self.max_depth} steps reaches the goal; the best "
                   f"reachable plan ({metrics['best_reachable_plan'] or 'empty'}) has utility "
                   f"{float(res.utility[res.best]):.4f}")
            return PlanGenerationResult(status, None, self.name, metrics,
                                        [LogMessage(LogLevel.INFO, msg)])
        metrics.update(utility=repr(float(res.utility[node])),
                       plan_length=str(int(res.depth[node])))
        return PlanGenerationResult(S.SOLVED_SATISFICING,
                                    self._plan(problem, space, res.plan(node)), self.name,
                                    metrics)


def _goal_of_space(space):
    """The greedy target of a space's goal box: per fluent its centre (a one-sided bound is
    its own target), the weights (1 on bounded fluents) and the box {fluent: (lo, hi)}."""
    m = space.n_fluents
    goal, weights, box = np.zeros(m), np.zeros(m), {}
    if space.goal_lo is None:
        return goal, weights, box
    for j, n in enumerate(space.fluent_names):
        has_lo, has_hi = space.goal_lo[j] > NO_LO, space.goal_hi[j] < NO_HI
        if has_lo or has_hi:
            lo = float(space.goal_lo[j]) if has_lo else -np.inf
            hi = float(space.goal_hi[j]) if has_hi else np.inf
            goal[j] = (lo + hi) / 2 if has_lo and has_hi else (lo if has_lo else hi)
            weights[j] = 1.0
            box[n] = (lo, hi)
    return goal, weights, box


class GreedyPlannerEngine(_FluentSpaceEngine):
    """The paper's greedy best-first planner (see the module docstring)."""

    _ordered_by = "the distance to the goal vector"

    def __init__(self, operators=None, table=None, target=None, max_expansions=1000,
                 applicability="space", **unknown_params):
        super().__init__(unknown_params)
        from ..datasets import load_table
        from ..operators import OperatorModel, load_operators
        from ..table import FluentTable
        from .baseline import APPLICABILITY

        if operators is None:
            raise EngineParameterError(f"{GREEDY_NAME} needs the engine param 'operators' (an "
                                       "OperatorModel or the path of one) for its examples")
        self.operators = _load(operators, load_operators, OperatorModel, GREEDY_NAME,
                               "operators")
        self.table = (load_table() if table is None
                      else _load(table, FluentTable.read, FluentTable, GREEDY_NAME, "table"))
        if not isinstance(target or {}, dict):
            raise EngineParameterError(f"{GREEDY_NAME}: param 'target' must be a dict "
                                       f"{{fluent: value}}, got {target!r}")
        self.target = {}
        for n, v in (target or {}).items():
            if n not in self.operators.fluent_names:
                raise EngineParameterError(f"{GREEDY_NAME}: param 'target' names the unknown "
                                           f"fluent {n!r} (known: "
                                           f"{', '.join(self.operators.fluent_names)})")
            self.target[n] = _number(GREEDY_NAME, f"target[{n!r}]", v, lo=None)
        self.max_expansions = _number(GREEDY_NAME, "max_expansions", max_expansions,
                                      integer=True, lo=1)
        if applicability not in APPLICABILITY:
            raise EngineParameterError(f"{GREEDY_NAME}: param 'applicability' must be one of "
                                       f"{APPLICABILITY}, got {applicability!r}")
        self.applicability = applicability

    @property
    def name(self):
        return GREEDY_NAME

    def _search(self, problem, space, timeout):
        from ..domain.problem import PART_SEPARATOR, pddl_name
        from .baseline import greedy_plan, member_examples

        ops = self.operators
        by_action = {pddl_name(n): n for n in ops.names}
        for op in ops:       # the action of each part of a regime split is its operator's
            for part in (op.regime.parts if getattr(op, "regime", None) else ()):
                by_action[pddl_name(f"{op.name}{PART_SEPARATOR}{part.name}")] = op.name
        by_fluent = {pddl_name(n): n for n in ops.fluent_names}
        unknown = [a for a in space.operator_names if a not in by_action]
        if unknown:
            raise UnsupportedProblem(f"actions {unknown} are not operators of the model")
        names = [by_fluent.get(f, f) for f in space.fluent_names]
        if sorted(names) != sorted(ops.fluent_names):
            raise UnsupportedProblem("the problem's fluents are not the operator model's")
        perm = [ops.fluent_names.index(n) for n in names]
        examples = member_examples(ops, self.table).restrict(
            [by_action[a] for a in space.operator_names], as_names=space.operator_names)
        examples = examples.with_fluent_order(perm)
        goal, weights, box = _goal_of_space(space)
        for n, v in self.target.items():
            j = names.index(n)
            goal[j], weights[j] = v, 1.0
        if not weights.any():
            raise UnsupportedProblem(f"{GREEDY_NAME} needs a goal (the problem's goals or the "
                                     "engine param 'target')")
        std = ops.demonstrations["state_std"][perm]
        res = greedy_plan(space, examples, goal, weights, self.max_expansions, box or None, std,
                          self.applicability, timeout)
        states, ok = space.replay(res.plan)
        metrics = {"expansions": str(res.expansions), "seconds": repr(res.seconds),
                   "distance": repr(res.distance), "plan": " ".join(res.plan),
                   "valid_in_problem": str(all(ok))}
        if all(ok) and space.in_goal(states[-1:])[0]:
            return PlanGenerationResult(S.SOLVED_SATISFICING,
                                        self._plan(problem, space, res.plan), self.name,
                                        metrics)
        why = ("its plan is not applicable in the problem (its nearest-example effects "
               "differ from the operators' mean effects)" if not all(ok)
               else "it did not reach the goal")
        return PlanGenerationResult(S.UNSOLVABLE_INCOMPLETELY, None, self.name, metrics,
                                    [LogMessage(LogLevel.INFO, f"after {res.expansions} "
                                                f"expansions {why}")])


def register_engines(environment=None):
    """Add both engines to UP's factory (once); returns their names."""
    from unified_planning.shortcuts import get_environment

    env = environment or get_environment()
    for name, cls in ((BEAM_NAME, "BeamPlannerEngine"), (GREEDY_NAME, "GreedyPlannerEngine")):
        if name not in env.factory.engines:
            env.factory.add_engine(name, __name__, cls)
    return [BEAM_NAME, GREEDY_NAME]

"""The closed loop: plan, map each step to a fold, make it, look, compare, re-plan.

    from deductive_fold.execute import execute, lay_out
    cloth, garment = lay_out("t-shirt", seed=3, jitter=True)
    ex = execute(utility, operators, cloth, garment=garment)       # plans from what it sees
    ex = execute(plan.utility_model(), plan.operator_model(), cloth, plan=plan)
    ex.save("execution.json")

Each step:

1. the fold mapping (``mapping.choose_fold``) turns the plan's next operator, at the state
   the camera last saw, into a primitive of the cloth world on the cloth as it lies;
2. the actuator makes it (``actuator.ClothWorldActuator``; a robot later) -- a fold the
   world rejects (``FoldError``: no sleeve left, a line that misses the cloth) is recorded
   as a fault and, closed loop, the plan is made again without that operator until a fold
   succeeds;
3. the observer renders the cloth and measures its fluents (``sensing.CameraObserver``);
4. the step is recorded with its prediction (``predicted``: closed loop, by default
   ``predict="observed"``, the operator's effect from the state the camera saw just
   before the fold, made before it, as model-predictive control predicts; open loop, or
   ``predict="plan"``, the plan's, made at the last (re-)plan: ``made_from`` says which),
   the plan's prediction (``plan_prediction``), the operator's effect from the observed
   state (``one_step``) and the observation, each with its utility and gain;
5. closed loop, the observation is checked against the predicted region: every fluent the
   utility or the next operator's precondition reads must lie within ``tolerance`` spreads
   of the predicted value (a spread is the operator's own spread of effects, at least
   ``min_spread`` of the demonstrations' spread of changes), and the next planned operator
   must apply there. Outside it, the loop plans again from the observed state, with the
   steps left of the budget (``max_steps``, default the planner's ``max_depth``). With
   ``replan="every"`` it plans again from every observation, inside the region or not (as
   model-predictive control does): each step is then made and predicted by a plan made
   from the state seen just before it (the step's ``plan`` names the plan, the plan's
   ``at_step`` when it was made);
6. an actuator that knows what its fold should have made (``ActResult.expected``: the
   robot's planned fold) has that cloth observed too, with the same camera noise; a step
   whose utility is off that expected one, fluent by fluent (per fluent the median over
   ``detection_frames`` camera frames of both, more while in doubt; the magnitudes
   summed: ``detection.py``), by more than ``fault_threshold`` (default: the actuator's
   calibrated ``shortfall_threshold``), or whose actuator sensed a fault itself
   (``ActResult.sensed``), is flagged as a fault and, closed loop, planned again from (a
   missed grasp that left the cloth as it was gets its fold again).

The garment's facts (``domain.GarmentFacts``: kind, sleeves, flat extents) are what every
plan, re-plan and prediction of the loop measures width and height against: a given
plan's own (``Plan.flat``), else those of the state first observed (the garment lies flat
then), with the sleeves the cloth world's garment has. A re-plan after a fold keeps them:
the cloth folded is still that garment.

A plan given to ``execute`` is first checked the same way against the state observed before
the first step. The loop ends when the plan has no steps left (and, closed loop, the last
observation lay in its region), when no operator applies to the observed state (the end
then names, in ``support_limited``, the operators that only the limits on where plans go --
the support, the data's or the user's floor on the extents -- kept from applying), when the
budget or the number of faults (``max_faults``) is used up.
"""

from dataclasses import asdict, replace

import numpy as np

from ..domain.garment import GarmentFacts
from ..domain.problem import SLEEVE_PREDICATE, uses_sleeve
from ..world.folding import Cloth, FoldError
from ..world.garments import Garment, garment_from_spec
from .actuator import ClothWorldActuator
from .detection import flagged, sequential_test
from .mapping import BOTH_SLEEVES, choose_fold, sleeves_left
from .record import Execution
from .sensing import CameraObserver
from .settings import MAX_DETECTION_FRAMES, ExecuteSettings

# the camera frames a fault check looks again in are numbered from here, apart from the
# loop's own observations (0, 1, 2 ...)
DETECTION_FRAME_BASE = 1 << 24
PLACEMENT_STREAM = 0    # lay_out draws the placement from (seed, 0)


def lay_out(garment, seed=0, jitter=False):
    """A garment (kind name, outline path or Garment) spread flat on the table: (Cloth,
    garment record for execution.json). ``jitter``: laid a little off-centre and turned, as
    a person would, drawn from ``seed``."""
    spec = garment if isinstance(garment, str) else None
    if not isinstance(garment, Garment):
        garment = garment_from_spec(garment, seed=seed)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), PLACEMENT_STREAM]))
    placement = ({"position": [float(rng.normal(0, 0.03)), float(rng.normal(0, 0.03))],
                  "angle_deg": float(rng.normal(0, 4.0))} if jitter
                 else {"position": [0.0, 0.0], "angle_deg": 0.0})
    cloth = Cloth.lay_flat(garment, placement["position"], placement["angle_deg"])
    return cloth, {"spec": spec or garment.kind, "kind": garment.kind, "seed": seed,
                   "jitter": bool(jitter), "placement": placement,
                   "outline": garment.to_dict()}


def _rounded(x):
    return [round(float(v), 7) for v in x]


class _Loop:
    """One execution's state: the models, the current plan, the record."""

    def __init__(self, utility, operators, planner, settings, actuator, observer,
                 demonstrations, goal, budget):
        self.utility, self.operators = utility, operators
        self.names = list(operators.fluent_names)
        self.view = utility.evaluator(self.names)
        self.planner, self.settings = planner, settings
        self.actuator, self.observer = actuator, observer
        self.demonstrations, self.goal = demonstrations, goal
        self.spread = operators.scales.nonzero("delta_std")
        self.watched = sorted(set(utility.selected_) & set(self.names),
                              key=self.names.index)
        self.budget = budget
        self.facts = None            # GarmentFacts (or {fluent: flat}), set by run()
        self.plans, self.steps, self.faults = [], [], []
        self.n_seen = 0
        self.threshold = settings.fault_threshold
        if self.threshold is None:
            self.threshold = getattr(actuator, "shortfall_threshold", None)

    # -- helpers ------------------------------------------------------------------------
    def U(self, x):
        return float(self.view(np.asarray(x, float)[None])[0])

    def contributions(self, x):
        return self.view.contributions(np.asarray(x, float)[None])[0]

    def fluents(self, x):
        return dict(zip(self.names, map(float, x)))

    def observe(self, cloth):
        seen = self.observer.observe(cloth, self.n_seen)
        self.n_seen += 1
        return self.operators.as_state(seen.fluents)

    def make_plan(self, x, at_step, reason, forbid=()):
        """A plan from ``x`` for the garment as it is now: the sleeves the loop has folded
        are no longer there to fold, and the folds it made count against how often each
        operator may be used."""
        from ..planner.plan import make_plan

        s = self.planner
        done = sum(st["status"] == "done" for st in self.steps)
        budget = self.budget - done
        s = replace(s, max_depth=max(0, budget),
                    forbid=list(s.forbid or []) + [f for f in forbid if f not in (s.forbid or [])]
                    or None)
        if s.occurrences is not False:       # the folds made count against the data's limits
            used = dict(s.occurrences) if isinstance(s.occurrences, dict) else {}
            for st in self.steps:
                if st["status"] == "done":
                    used[st["operator"]] = used.get(st["operator"], 0) + 1
            s = replace(s, occurrences=used or True)
        plan = make_plan(self.utility, self.operators, x,
                         "observed flat state" if at_step == 0 else f"observed after step "
                         f"{at_step}", demonstrations=self.demonstrations, goal=self.goal,
                         settings=s, validate_plan=self.settings.validate,
                         garment=replace(self.facts, sleeves=self.sleeves_out()))
        self.add_plan(plan, at_step, reason)
        return plan

    def sleeves_out(self):
        """The garment's sleeves less the sleeves folded (what the loop itself did: the
        cloth world's sleeve landmarks are no guide once a half fold has moved them): one
        per sleeve fold made, two where the mapping made it as the both-sleeves fold (a
        flat long-sleeve shirt's fold_sleeve_2 is, its predicted change the size of both
        sleeves'), so no later plan counts a sleeve as out that the world folded in."""
        made = sum((2 if (s.get("primitive") or {}).get("primitive") == BOTH_SLEEVES else 1)
                   for s in self.steps if s["status"] == "done" and uses_sleeve(s["operator"]))
        return max(self.facts.sleeves - made, 0)

    def add_plan(self, plan, at_step, reason):
        v = plan.validation
        self.plans.append({"index": len(self.plans), "at_step": at_step, "reason": reason,
                           "initial": plan.initial["fluents"], "operators": plan.operators,
                           "utility_initial": plan.totals["utility_initial"],
                           "utility_final": plan.totals["utility_final"],
                           "predicted_gains": [st["gain"] for st in plan.steps],
                           "goal": {"kind": plan.goal.get("kind"),
                                    "reached": plan.goal.get("reached")},
                           "forbid": plan.settings.get("forbid"),
                           "sleeves": plan.settings.get("sleeves"),
                           "occurrences": plan.settings.get("occurrences"),
                           "max_depth": plan.settings.get("max_depth"),
                           "validation": {"status": v.get("status"), "valid": v.get("valid"),
                                          "states_match": v.get("states_match")}})

    def region(self, plan, k, x, name=None):
        """Whether ``x`` lies in the region predicted before step k (0-based) of ``plan``:
        the fluents the utility and step k's operator read, within tolerance; and whether
        that operator applies at ``x``. ``name``: the operator whose effect led here (its
        spread of effects sets the tolerance), None before the first step."""
        pred = plan.state(k + 1)
        nxt = plan.steps[k]["operator"] if k < len(plan.steps) else None
        watched = list(self.watched)
        if nxt is not None:
            watched += [n for n in self.operators.operator(nxt).relevant_fluents
                        if n not in watched]
        spread = self.spread * self.settings.min_spread
        if name is not None:
            spread = np.maximum(spread, self.operators.operator(name).spread)
        else:
            spread = np.maximum(spread, self.spread)
        # the spreads are in model coordinates (relative fluents per flat extent, or per
        # body reference for a fold after the sleeves); x is not
        spread = spread * (self.operators.operator(name).divisor(self.facts) if name
                           is not None else self.operators.scales.divisor(self.facts))
        z = {n: float((x[j] - pred[j]) / spread[j]) for j, n in enumerate(self.names)
             if n in watched}
        outside = sorted((n for n, v in z.items() if abs(v) > self.settings.tolerance),
                         key=lambda n: -abs(z[n]))
        applies = None
        if nxt is not None:
            # at x with what the folds so far used up: the plan's counters after its first
            # k steps (not its initial ones: after the sleeve folds no sleeve is out, and the
            # body folds that wait for them apply), the sleeves as the world folded them
            sp = plan.space()
            counters = np.array(plan.exact_state(k + 1), dtype=object)[sp.n_fluents:]
            if SLEEVE_PREDICATE in sp.counter_names:
                counters[sp.counter_names.index(SLEEVE_PREDICATE)] = self.sleeves_out()
            state = sp.to_exact(x, counters=list(counters))
            applies = bool(sp.applicable(state[None])[0, sp.index(nxt)])
        inside = not outside and applies is not False
        why = []
        if outside:
            why.append("observed " + ", ".join(f"{n} {z[n]:+.1f}" for n in outside[:3])
                       + " spreads off the prediction")
        if applies is False:
            why.append(f"{nxt} does not apply to the observed state")
        return {"inside": inside, "deviation": {n: round(v, 4) for n, v in z.items()},
                "outside": outside, "next_operator": nxt, "next_applies": applies,
                "why": "; ".join(why) or None}

    # -- a step ---------------------------------------------------------------------------
    def predicted(self, step):
        return {"fluents_before": step["fluents_before"], "fluents_after": step["fluents_after"],
                "utility_before": step["utility_before"], "utility_after": step["utility_after"],
                "gain": step["gain"], "made_from": "plan"}

    def attempt(self, cloth, x, plan, k):
        """Map and make step k of ``plan`` on ``cloth`` (observed as ``x``): (record,
        cloth after, fluents observed after or None if the fold was rejected)."""
        step = plan.steps[k]
        name = step["operator"]
        u0 = self.U(x)
        # the prediction of the step from the state just seen, made before the fold
        one = np.asarray(self.operators.apply(x, name, self.facts), float)
        from_plan = self.predicted(step)
        predicted = from_plan
        if self.settings.closed_loop and self.settings.predict == "observed":
            predicted = {"fluents_before": self.fluents(x), "fluents_after": self.fluents(one),
                         "utility_before": u0, "utility_after": self.U(one),
                         "gain": self.U(one) - u0, "made_from": "observed"}
        record = {"index": len(self.steps) + 1, "operator": name, "plan": len(self.plans) - 1,
                  "plan_step": k + 1, "predicted": predicted, "plan_prediction": from_plan}
        try:
            choice = choose_fold(self.operators, name, x, cloth, self.facts)
            result = self.actuator.act(cloth, choice, record["index"])
        except FoldError as exc:
            msg = " ".join(str(exc).split())
            record.update(status="rejected", fault=msg, primitive=None,
                          observed={"fluents_before": self.fluents(x), "utility_before": u0})
            self.faults.append({"step": record["index"], "operator": name, "fault": msg})
            return record, cloth, None
        seen = self.n_seen
        y = self.observe(result.cloth)
        if result.expected is not None:
            # what the fold should have made, seen with the same camera noise as what it
            # made, and both again in more frames of the camera while in doubt: a fluent
            # can jump under one frame's noise (a symmetry by 0.05, a Hu moment by a
            # unit), so the test takes per fluent the median over frames
            # (execute/detection.py)
            e = self.operators.as_state(self.observer.observe(result.expected, seen).fluents)
            frames, shorts = [], []

            def frame(j):
                if j == 0:
                    ej, yj = e, y
                else:
                    f = DETECTION_FRAME_BASE + MAX_DETECTION_FRAMES * seen + j
                    ej, yj = (self.operators.as_state(self.observer.observe(c, f).fluents)
                              for c in (result.expected, result.cloth))
                shorts.append(self.U(ej) - self.U(yj))
                # every frame's fluents (in fluent_names' order): another test can be
                # calibrated on the very frames this one saw
                frames.append({"expected": _rounded(ej), "made": _rounded(yj)})
                return self.contributions(ej), self.contributions(yj)

            st = self.settings
            test = sequential_test(frame, self.threshold, st.detection_frames,
                                   st.detection_frames_max)
            record["expected"] = {"fluents_after": self.fluents(e), "utility_after": self.U(e),
                                  "gain": self.U(e) - u0, "shortfall_frames": shorts,
                                  "frames": frames, "shortfall": test["shortfall"],
                                  "deviation": test["deviation"],
                                  "doubt_deviation": test["doubt"]}
            if self.threshold is not None:
                # fluent by fluent, either way: a fold that went wrong may also land where
                # the utility likes it better (a slipped sleeve), or trade one fluent for
                # another (a place off), and it is still not the fold that was made; and
                # whatever the camera sees, a fault the actuator sensed itself
                record["detection"] = {"shortfall": test["shortfall"],
                                       "deviation": test["deviation"],
                                       "threshold": float(self.threshold),
                                       "frames": test["frames"], "sensed": result.sensed,
                                       "flagged": flagged(test["doubt"], self.threshold,
                                                          result.sensed)}
        record.update(
            status="done", fault=None, primitive=choice.to_dict(),
            executed=result.action.to_dict(), actuator=result.info,
            one_step={"fluents_after": self.fluents(one), "utility_after": self.U(one),
                      "gain": self.U(one) - u0},
            observed={"fluents_before": self.fluents(x), "fluents_after": self.fluents(y),
                      "utility_before": u0, "utility_after": self.U(y),
                      "gain": self.U(y) - u0},
            cloth=result.cloth.summary())
        return record, result.cloth, y

    # -- the loop -------------------------------------------------------------------------
    def run(self, cloth, plan):
        from ..planner.errors import NoOperatorsError, NotApplicableError

        closed = self.settings.closed_loop
        x = self.observe(cloth)
        initial = {"fluents": self.fluents(x), "utility": self.U(x), "cloth": cloth.summary()}
        # what the task knows of the garment that the fluents cannot see: its kind, the
        # sleeves still out, its flat extents (as the camera saw it lying flat)
        self.facts = self.garment_facts(cloth, x, plan)
        initial["garment_facts"] = self.facts.to_dict()
        end = None
        try:
            if plan is None:
                plan = self.make_plan(x, 0, "planned from the observed flat state")
            else:
                self.add_plan(plan, 0, "given")
                if closed:
                    r = self.region(plan, 0, x)
                    if not r["inside"]:
                        plan = self.make_plan(x, 0, f"the given plan's start: {r['why']}")
        except (NotApplicableError, NoOperatorsError) as exc:
            return initial, self.finish("no plan", exc)
        k, rejected = 0, []
        while end is None:
            done = sum(s["status"] == "done" for s in self.steps)
            if k >= len(plan.steps):
                end = ("plan complete", "the plan has no steps left")
                break
            if done >= self.budget:
                end = ("budget", f"{self.budget} folds made, the most allowed")
                break
            record, cloth, y = self.attempt(cloth, x, plan, k)
            self.steps.append(record)
            if y is None:                            # rejected by the world
                if len(self.faults) >= self.settings.max_faults:
                    end = ("faults", f"{len(self.faults)} folds rejected")
                    break
                if not closed:
                    k += 1                           # open loop: go on with the plan
                    continue
                rejected.append(record["operator"])
                try:
                    plan = self.make_plan(x, done, f"{record['operator']} was rejected: "
                                                   f"{record['fault']}", rejected)
                except (NotApplicableError, NoOperatorsError) as exc:
                    end = self.finish("no operator", exc)
                    break
                k = 0
                continue
            rejected = []
            region = self.region(plan, k + 1, y, record["operator"])
            record["region"] = region
            x, k = y, k + 1
            det = record.get("detection") or {}
            # model-predictive control plans again from every observation, except after
            # the plan's last step when the observation lies where it said: the loop ends
            # there as it does without (the plan is complete)
            every = self.settings.replan == "every" and k < len(plan.steps)
            if closed and (every or not region["inside"] or det.get("flagged")):
                record["replanned"] = True
                why = [] if region["inside"] else [region["why"]]
                if every and not why:
                    why.append("planned again from every observation (model-predictive "
                               "control)")
                if det.get("flagged"):
                    off, dev = det["shortfall"], det.get("deviation", abs(det["shortfall"]))
                    if abs(off) > det["threshold"]:
                        why.insert(0, f"its actual gain was {abs(off):.3f} "
                                      f"{'below' if off > 0 else 'above'} what its fold should "
                                      f"have made (threshold {det['threshold']:.3f}): a fault "
                                      f"is suspected")
                    elif dev > det["threshold"]:
                        why.insert(0, f"fluent by fluent its utility was {dev:.3f} off what "
                                      f"its fold should have made (threshold "
                                      f"{det['threshold']:.3f}): a fault is suspected")
                    if det.get("sensed"):
                        why.insert(0, f"the actuator sensed a fault: {det['sensed']}")
                try:
                    plan = self.make_plan(x, record["index"], "; ".join(why))
                except (NotApplicableError, NoOperatorsError) as exc:
                    if every and region["inside"] and not det.get("flagged"):
                        # the observation is where the plan said and a plan from it finds
                        # nothing: go on with the plan as it was (complete if it is done)
                        record["replanned"] = False
                        continue
                    end = self.finish("no operator", exc)
                    break
                k = 0
        return initial, end if isinstance(end, dict) else {"reason": end[0], "detail": end[1]}

    def garment_facts(self, cloth, x, plan):
        """The facts every plan of the loop is made for: a given plan's, else the first
        observation's flat extents (and the body in proportion, ``GarmentFacts.from_state``),
        with the sleeves still out on the cloth."""
        if plan is not None and plan.garment_facts() is not None:
            return plan.garment_facts()
        # the body in the proportions of the garment's outline with its sleeves folded
        like = GarmentFacts.from_garment(cloth.garment)
        if plan is not None and plan.flat:
            return GarmentFacts.from_state(plan.flat, sleeves_left(cloth), cloth.garment.kind,
                                           "the plan's flat extents", like=like)
        return GarmentFacts.from_state(self.fluents(x), sleeves_left(cloth),
                                       cloth.garment.kind, "observed flat state", like=like)

    def finish(self, reason, exc):
        """The loop's end for a planner's error; with the operators that only the limits on
        where plans go (support, floors) kept from applying, when the planner names them."""
        out = {"reason": reason, "detail": " ".join(str(exc).split())}
        if getattr(exc, "support_limited", None):
            out["support_limited"] = exc.support_limited
        return out


def execute(utility, operators, cloth, plan=None, planner=None, settings=None, actuator=None,
            observer=None, demonstrations=None, goal=None, garment=None, sources=None):
    """Carry out ``plan`` (a Plan; None: plan from the state observed on ``cloth``) in the
    cloth world and record it (see the module docstring); returns an ``Execution``.

    ``utility``/``operators``: the models (for a given plan, its own: ``plan.utility_model()``,
    ``plan.operator_model()``). ``planner``: PlannerSettings of the plans made here (default:
    the given plan's, else the planner's defaults). ``demonstrations``: (table, videos) whose
    final states are goal candidates; ``goal``: an explicit goal box. ``actuator``: default
    ``ClothWorldActuator()``; ``observer``: default ``CameraObserver()``. ``garment``: what
    ``lay_out`` says of the garment, for the record."""
    from ..planner.plan import PlannerSettings

    settings = (settings or ExecuteSettings()).check()
    if planner is None:
        planner = plan.planner_settings() if plan is not None else PlannerSettings()
    planner = replace(planner).check()
    if goal is None and plan is not None and plan.goal.get("kind") == "box":
        goal = {n: tuple(b) for n, b in plan.goal["box"].items()}
    budget = planner.max_depth if settings.max_steps is None else settings.max_steps
    loop = _Loop(utility, operators, planner, settings, actuator or ClothWorldActuator(),
                 observer or CameraObserver(), demonstrations, goal, budget)
    initial, end = loop.run(cloth, plan)
    done = [s for s in loop.steps if s["status"] == "done"]
    final = done[-1]["observed"]["fluents_after"] if done else initial["fluents"]
    last = done[-1]["cloth"] if done else initial["cloth"]
    totals = {"steps": len(loop.steps), "done": len(done), "rejected": len(loop.faults),
              "replans": max(0, len(loop.plans) - 1), "utility_initial": initial["utility"],
              "utility_final": loop.U([final[n] for n in loop.names]),
              "predicted_gain": float(sum(s["predicted"]["gain"] for s in done)),
              "plan_predicted_gain": float(sum(s["plan_prediction"]["gain"] for s in done)),
              "actual_gain": float(sum(s["observed"]["gain"] for s in done)),
              "flagged": sum(1 for s in done if (s.get("detection") or {}).get("flagged")),
              "final_cloth": last}
    return Execution(fluent_names=loop.names, mode="closed" if settings.closed_loop else "open",
                     garment=garment or {}, initial=initial, plans=loop.plans, steps=loop.steps,
                     faults=loop.faults, totals=totals, end=end,
                     settings={"loop": asdict(settings), "planner": planner.to_dict(),
                               "budget": loop.budget},
                     actuator=_describe(loop.actuator), observer=_describe(loop.observer),
                     models={"utility": utility.to_dict(), "operators": operators.to_dict()},
                     sources=dict(sources or {}))


def _describe(part):
    to_dict = getattr(part, "to_dict", None)
    return to_dict() if callable(to_dict) else {"kind": type(part).__name__}

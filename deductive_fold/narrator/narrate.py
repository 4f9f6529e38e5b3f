"""why / how / why-not: sentences about a Plan, in the phrasebook's words.

    why(plan)                      # the plan's utility, its goal, every step's reasons
    why(plan, step=2)              # one step, with each fluent's contribution
    how(plan)                      # each step's precondition and effect
    why_not(plan, 2, "fold_half_v")  # the contrast with another operator at step 2

Every number is printed from the plan and its embedded models (utility before/after and
per-fluent contributions from ``plan.json``; precondition costs, regions and effects from
the operator model and the planning space the plan was made in; an alternative's outcome
by applying it and searching on from there) at the phrasebook's precision. Each sentence
keeps the numbers it printed, with what each one is (``ref``), so a test can recompute them.
"""

from dataclasses import dataclass, field

import numpy as np

from ..domain.problem import counted_operator, reference_of
from ..errors import DataError, ModelError
from ..operators.groups import in_group
from ..operators.params import partner_index
from .phrasebook import packaged_phrasebook


@dataclass
class Sentence:
    text: str
    numbers: list = field(default_factory=list)
    step: int = None

    def to_dict(self):
        return {"text": self.text, "step": self.step, "numbers": self.numbers}


@dataclass
class Narration:
    kind: str
    sentences: list
    data: dict = field(default_factory=dict)

    @property
    def text(self):
        return "\n".join(s.text for s in self.sentences)

    def to_dict(self):
        return {"kind": self.kind, "text": self.text,
                "sentences": [s.to_dict() for s in self.sentences], **self.data}


class _Writer:
    """Formats numbers (recording each) and fills templates."""

    def __init__(self, pb):
        self.pb = pb
        self.numbers = []

    def num(self, value, kind, ref, signed=False):
        p = self.pb.precision[kind]
        v = float(value)
        text = f"{v:+.{p}f}" if signed else f"{v:.{p}f}"
        if float(text) == 0:             # no "-0.00"
            text = f"{0:.{p}f}"
        self.numbers.append({"kind": kind, "ref": ref, "value": v, "text": text})
        return text

    def sentence(self, key, step=None, **fields):
        s = Sentence(self.pb.sentence(key, **fields), self.numbers, step)
        self.numbers = []
        return s


def _steps_word(pb, n):
    return pb.word("step" if n == 1 else "steps")


def _operators_phrase(pb, plan):
    allowed = plan.operators_allowed
    if set(allowed) == set(plan.operator_model().names):
        return pb.word("all_operators")
    return pb.join(allowed)


def _fold_key(plan, operator, i):
    """The phrasebook's key of the fold the mapping makes of ``operator`` on the state
    before step i (``execute.mapping.fold_family``): the words name that fold."""
    from ..execute.mapping import fold_family

    try:
        return fold_family(plan.operator_model(), operator, plan.state(i), plan.flat).key
    except ModelError:       # no width and height to read an axis from
        return None


def _doing(pb, plan, i):
    op = plan.steps[i - 1]["operator"]
    return pb.doing(op, _fold_key(plan, op, i))


def _check_step(plan, step):
    n = len(plan.steps)
    if not isinstance(step, (int, np.integer)) or isinstance(step, bool):
        raise DataError(f"--step must be a step number, got {step!r}")
    if not 1 <= step <= n:
        raise DataError(f"step {step} is out of range: the plan has {n} step(s)"
                        + ("" if n else " (it is empty)"))


# A fluent's change earned nothing when its part of the utility moved by less than this: its
# piecewise-linear function is flat there (it is clamped beyond the demonstrated range).
FLAT_CONTRIBUTION = 1e-9


# -- why ----------------------------------------------------------------------------------
def _goal_sentences(w, plan):
    """What the plan's end is worth against the other candidates (``plan.goal``). A
    max-utility goal is reached when the plan comes within the search's tolerance
    (``search.min_gain``) of the best demonstrated final state, so the sentences say
    whether it is at or above that state or only within the tolerance of it; and whether
    it is the highest utility reachable or the shortest plan within the tolerance of it
    (``planner.goals.identify_goal``)."""
    from ..planner.goals import standing

    pb, g = w.pb, plan.goal
    ops, depth = _operators_phrase(pb, plan), plan.settings["max_depth"]
    bd = g.get("best_demonstrated")
    if g.get("kind") == "box":
        parts = [pb.sentence("box_bound", name=pb.fluent_name(n),
                             lo=w.num(lo, "bound", f"goal.box.{n}.lo"),
                             hi=w.num(hi, "bound", f"goal.box.{n}.hi"), unit=pb.unit(n))
                 for n, (lo, hi) in g["box"].items()]
        key = "goal_box_reached" if g["reached"] else "goal_box_unreached"
        return [w.sentence(key, box=pb.join(parts), operators=ops, depth=depth)]
    if plan.search.get("timed_out"):
        return [w.sentence("goal_timed_out", operators=ops, depth=depth)]
    if not g["reached"]:
        limits = _limit_sentences(w, g)
        return [w.sentence("goal_unreached_limited" if limits else "goal_unreached",
                           operators=ops, depth=depth, ref=bd["ref"],
                           ud=w.num(bd["utility"], "utility",
                                    "goal.best_demonstrated.utility")), *limits]
    tol = float(plan.search.get("min_gain") or 0.0)
    st = standing(g)
    highest, above, top, k_top = (st["highest"], st["above_demonstrated"], st["top"],
                                  st["top_index"])
    # a number is recorded with the next sentence made, so each is written where it is said
    ud = lambda: w.num(bd["utility"], "utility", "goal.best_demonstrated.utility")  # noqa: E731
    if highest and above:
        out = [w.sentence("goal_reached", operators=ops, depth=depth, ref=bd["ref"], ud=ud())
               if bd else w.sentence("goal_reached_nodemo", operators=ops, depth=depth)]
    else:
        out = [w.sentence("goal_reached_nodemo", operators=ops, depth=depth) if highest else
               w.sentence("goal_shorter", operators=ops, depth=depth,
                          tol=w.num(tol, "gain", "search.min_gain"),
                          ub=w.num(top["utility"], "utility", f"goal.ranked[{k_top}].utility"),
                          k=top["steps"], steps=_steps_word(pb, top["steps"]))]
        if bd and above:
            out.append(w.sentence("goal_demo_above", ref=bd["ref"], ud=ud()))
        elif bd:
            out.append(w.sentence("goal_demo_tied", ref=bd["ref"], ud=ud(),
                                  tol=w.num(tol, "gain", "search.min_gain")))
    return out + _limit_sentences(w, g)


def _limit_sentences(w, g):
    """What kept the plan from a better one by more than the tolerance: the limits on where
    plans go (``goal.support_limited``) and the demonstrations' order
    (``goal.order_limited``), each with the utility the plan reaches without it."""
    out = []
    for key, sentence, u in (("support_limited", "goal_support_limited",
                              "utility_without_support"),
                             ("order_limited", "goal_order_limited", "utility_without_order")):
        held = g.get(key)
        if held and held.get("beyond_tolerance"):
            out.append(w.sentence(sentence, u=w.num(held[u], "utility", f"goal.{key}.{u}")))
    return out


def _reason(w, plan, i, names):
    pb, s = w.pb, plan.steps[i - 1]
    out = []
    for n in names:
        d = s["fluents_after"][n] - s["fluents_before"][n]
        out.append(pb.sentence("reason", change=pb.change(n, "up" if d > 0 else "down"),
                               contribution=w.num(s["contributions"][n], "contribution",
                                                  f"steps[{i}].contributions.{n}",
                                                  signed=True)))
    return out


def _step_why(w, plan, i, detail=False):
    pb, s = w.pb, plan.steps[i - 1]
    p = pb.precision["contribution"]
    half = 0.5 * 10 ** -p
    contrib = s["contributions"]
    pos = sorted((n for n, c in contrib.items() if c >= half), key=lambda n: -contrib[n])
    neg = sorted((n for n, c in contrib.items() if c <= -half), key=lambda n: contrib[n])
    doing = _doing(pb, plan, i)
    gain = s["gain"]
    gp = pb.precision["gain"]
    out = []
    if gain >= 0.5 * 10 ** -gp and pos:
        fields = dict(i=i, doing=doing, gain=w.num(gain, "gain", f"steps[{i}].gain"),
                      u0=w.num(s["utility_before"], "utility", f"steps[{i}].utility_before"),
                      u1=w.num(s["utility_after"], "utility", f"steps[{i}].utility_after"),
                      reasons=pb.join_clauses(_reason(w, plan, i, pos[:2])))
        if neg:
            fields["against"] = pb.join_clauses(_reason(w, plan, i, neg[:2]))
            out.append(w.sentence("step_up_mixed", step=i, **fields))
        else:
            out.append(w.sentence("step_up", step=i, **fields))
    else:
        if gain <= -0.5 * 10 ** -gp and neg:
            out.append(w.sentence(
                "step_down", step=i, i=i, doing=doing,
                loss=w.num(-gain, "gain", f"steps[{i}].loss"),
                u0=w.num(s["utility_before"], "utility", f"steps[{i}].utility_before"),
                u1=w.num(s["utility_after"], "utility", f"steps[{i}].utility_after"),
                reasons=pb.join_clauses(_reason(w, plan, i, neg[:2]))))
        else:
            out.append(w.sentence("step_flat", step=i, i=i, doing=doing,
                                  u1=w.num(s["utility_after"], "utility",
                                           f"steps[{i}].utility_after")))
        out.append(_payoff(w, plan, i))
    # fluents the utility depends on that changed but earned nothing: its function is flat
    # there (beyond the demonstrated range); a change that earned little is not said so
    util = plan.utility_model()
    dp = pb.precision["delta"]
    flat = [n for n in util.selected_
            if abs(s["fluents_after"][n] - s["fluents_before"][n]) >= 0.5 * 10 ** -dp
            and abs(contrib.get(n, 0.0)) < FLAT_CONTRIBUTION]
    if flat:
        out.append(w.sentence("saturated_one" if len(flat) == 1 else "saturated_many", step=i,
                              fluents=pb.join(pb.fluent_name(n) for n in flat)))
    if detail:
        shown = [n for n in plan.fluent_names
                 if n in util.selected_ or abs(contrib.get(n, 0.0)) >= half]
        for n in shown:
            out.append(w.sentence(
                "per_fluent", step=i, name=pb.fluent_name(n), unit=pb.unit(n),
                before=w.num(s["fluents_before"][n], "fluent", f"steps[{i}].fluents_before.{n}"),
                after=w.num(s["fluents_after"][n], "fluent", f"steps[{i}].fluents_after.{n}"),
                contribution=w.num(contrib.get(n, 0.0), "contribution",
                                   f"steps[{i}].contributions.{n}", signed=True)))
    return out


def _payoff(w, plan, i):
    """Why a step that does not raise utility is in the plan: what it makes possible."""
    space = plan.space()
    u_final = w.num(plan.totals["utility_final"], "utility", "totals.utility_final")
    before = plan.exact_state(i)
    after = plan.exact_state(i + 1)
    for j in range(i + 1, len(plan.steps) + 1):
        k = space.index(plan.steps[j - 1]["operator"])
        if (space.applicable(after[None])[0, k] and not space.applicable(before[None])[0, k]):
            op = plan.steps[j - 1]["operator"]
            return w.sentence("enables", step=i, next=w.pb.noun(op, _fold_key(plan, op, j)),
                              j=j, u_final=u_final)
    return w.sentence("pays_later", step=i, u_final=u_final)


def why(plan, step=None, pb=None):
    """Why the plan (or one step) is what it is: utilities and their top contributors."""
    pb = pb or packaged_phrasebook()
    w = _Writer(pb)
    if step is not None:
        _check_step(plan, step)
        return Narration("why", _step_why(w, plan, step, detail=True),
                         {"step": step, "operator": plan.steps[step - 1]["operator"]})
    t, n = plan.totals, len(plan.steps)
    if n:
        first = w.sentence("summary", u0=w.num(t["utility_initial"], "utility",
                                               "totals.utility_initial"),
                           u1=w.num(t["utility_final"], "utility", "totals.utility_final"),
                           gain=w.num(t["gain"], "gain", "totals.gain", signed=True),
                           n=n, steps=_steps_word(pb, n))
    else:
        first = w.sentence("summary_empty_timed_out" if plan.search.get("timed_out")
                           else "summary_empty", operators=_operators_phrase(pb, plan),
                           depth=plan.settings["max_depth"],
                           u0=w.num(t["utility_initial"], "utility", "totals.utility_initial"))
    out = [first, *_goal_sentences(w, plan)]
    for i in range(1, n + 1):
        out += _step_why(w, plan, i)
    return Narration("why", out, {"operators": plan.operators})


# -- how ----------------------------------------------------------------------------------
def how(plan, pb=None, n_changes=3):
    """Each step's precondition (its relevant fluents, how close the state is to the
    operator's example) and its effect."""
    pb = pb or packaged_phrasebook()
    w = _Writer(pb)
    ops = plan.operator_model()
    t, n = plan.totals, len(plan.steps)
    label = plan.initial.get("label") or "the initial state"
    if not n:
        return Narration("how", [w.sentence("how_empty", label=label,
                                            u0=w.num(t["utility_initial"], "utility",
                                                     "totals.utility_initial"))])
    out = [w.sentence("how_intro", n=n, steps=_steps_word(pb, n), label=label,
                      u0=w.num(t["utility_initial"], "utility", "totals.utility_initial"),
                      u1=w.num(t["utility_final"], "utility", "totals.utility_final"))]
    cost_mode = plan.settings["applicability"] == "cost"
    # the first fold that waited for the sleeves (the demonstrations' order), if the plan
    # kept that order and folded a sleeve before it
    first_after_sleeves = None
    if plan.settings.get("sleeves_first_kept"):
        kinds = [in_group(st["operator"], "sleeve") for st in plan.steps]
        first_after_sleeves = next((i for i, k in enumerate(kinds, 1)
                                    if not k and any(kinds[:i - 1])), None)
    for i, s in enumerate(plan.steps, 1):
        op = ops.operator(s["operator"])
        pre = s["precondition"]
        out.append(w.sentence("how_step", step=i, i=i, doing=_doing(pb, plan, i),
                              operator=op.name))
        rel = list(pre["relevant_fluents"])
        cost = w.num(pre["cost"], "cost", f"steps[{i}].precondition.cost")
        prob = w.num(pre["probability"], "probability", f"steps[{i}].precondition.probability")
        names = pb.join(pb.fluent_name(f) for f in rel)
        # the region bounds only its part of W (Operator.region_mask, by default the sizes):
        # those are the fluents that lie within the ranges; the cost reads all of W
        boxed = [f for f, b in zip(ops.fluent_names, op.region_mask) if b]
        if cost_mode:
            out.append(w.sentence("how_pre_cost", step=i, cost=cost, example=pre["example"],
                                  fluents=names, p=prob,
                                  max_cost=w.num(plan.settings["max_cost"], "cost",
                                                 "settings.max_cost")))
        elif len(boxed) == len(plan.fluent_names):
            out.append(w.sentence("how_pre_region_all", step=i, cost=cost, p=prob,
                                  example=pre["example"], fluents=pb.word("every_fluent")))
        else:
            out.append(w.sentence("how_pre_region" if len(boxed) > 1 else "how_pre_region_one"
                                  if boxed else "how_pre_unbounded",
                                  step=i, cost=cost, p=prob, example=pre["example"],
                                  fluents=pb.join(pb.fluent_name(f) for f in boxed),
                                  relevant=pb.word("every_fluent")
                                  if len(rel) == len(plan.fluent_names)
                                  else pb.sentence("its_fluents", fluents=names)))
        if i == first_after_sleeves:
            order = plan.settings.get("sleeves_first_support") or {}
            left = plan.settings.get("sleeves_first_out") or 0
            n_sleeves = plan.settings.get("sleeves") or 0
            out.append(w.sentence("how_order" if not left else "how_order_partial", step=i,
                                  agree=order.get("agree"), videos=order.get("videos"),
                                  folded=n_sleeves - left, n=n_sleeves))
        delta = {f: s["fluents_after"][f] - s["fluents_before"][f] for f in plan.fluent_names}
        scale = dict(zip(plan.fluent_names, ops.scales.nonzero("delta_std")))
        dp = pb.precision["delta"]
        top = [f for f in sorted(delta, key=lambda f: -abs(delta[f]) / scale[f])
               if abs(delta[f]) >= 0.5 * 10 ** -dp][:n_changes]
        changes = pb.join(pb.sentence("change", name=pb.fluent_name(f),
                                      verb=pb.word("rises" if delta[f] > 0 else "falls"),
                                      amount=w.num(abs(delta[f]), "delta",
                                                   f"steps[{i}].delta.{f}"),
                                      unit=pb.unit(f)) for f in top)
        gp = pb.precision["gain"]
        if abs(s["gain"]) >= 0.5 * 10 ** -gp:
            out.append(w.sentence("how_effect", step=i, changes=changes,
                                  verb=pb.word("rises" if s["gain"] > 0 else "falls"),
                                  gain=w.num(abs(s["gain"]), "gain", f"steps[{i}].abs_gain"),
                                  u1=w.num(s["utility_after"], "utility",
                                           f"steps[{i}].utility_after")))
        else:
            out.append(w.sentence("how_effect_flat", step=i, changes=changes,
                                  u1=w.num(s["utility_after"], "utility",
                                           f"steps[{i}].utility_after")))
        if op.regime is not None and s.get("part"):
            out.append(_regime_sentence(w, plan, op, s, i))
        paired = _paired_sentence(w, op, s, i)
        if paired is not None:
            out.append(paired)
        dense = _all_fluents_sentence(w, op, s, i)
        if dense is not None:
            out.append(dense)
    return Narration("how", out, {"operators": plan.operators})


# the least share of the other extent a paired law must read for `how` to tell it (a tenth:
# less moves the extent by under a tenth of the other's, which its own law dwarfs)
PAIRED_TOLD = 0.1


def _paired_sentence(w, op, s, i):
    """For an operator whose law of an extent reads the other extent too (a paired law,
    ``Operator.effect_partner``) by at least ``PAIRED_TOLD`` of it, that law and the other
    extent the step starts from; None otherwise (a paired law of the symmetries is not
    told)."""
    names = list(op.fluent_names)
    p = partner_index(names)
    rel = [j for j in range(len(names)) if abs(op.effect_partner[j]) >= PAIRED_TOLD
           and names[j] in op.scales.relative_fluents]
    if not rel:
        return None
    pb = w.pb
    j = max(rel, key=lambda k: abs(op.effect_partner[k]))
    f, o = names[j], names[p[j]]
    where = f"operators.{op.name}.effect"
    return w.sentence("how_paired", step=i, fluent=pb.fluent_name(f), partner=pb.fluent_name(o),
                      slope=w.num(op.effect_slope[j], "ratio", f"{where}.slope.{f}", True),
                      coef=w.num(op.effect_partner[j], "ratio", f"{where}.partner.{f}", True),
                      value=w.num(s["fluents_before"][o], "fluent",
                                  f"steps[{i}].fluents_before.{o}"), unit=pb.unit(o))


def _all_fluents_sentence(w, op, s, i):
    """For an operator whose law of an extent reads other fluents than its partner (a law
    in every fluent, ``Operator.effect_coupling``), that law's own slope, how many fluents
    it reads and the one whose term is the largest at the step's start (coefficient times
    the value the step starts from); None otherwise. Of the extents whose terms sum to the
    most here, one."""
    names = list(op.fluent_names)
    before = s["fluents_before"]
    rel = [j for j in range(len(names)) if np.any(op.effect_coupling[j])
           and names[j] in op.scales.relative_fluents]
    if not rel:
        return None

    def terms(j):
        return sorted(((abs(c * before[names[k]]), k, c) for k, c in
                       enumerate(op.effect_coupling[j]) if c), reverse=True)
    j = max(rel, key=lambda r: sum(t[0] for t in terms(r)))
    _, k, c = terms(j)[0]
    pb = w.pb
    f, o = names[j], names[k]
    where = f"operators.{op.name}.effect"
    return w.sentence("how_all_fluents", step=i, fluent=pb.fluent_name(f),
                      others="one other fluent" if len(terms(j)) == 1
                      else f"{len(terms(j))} other fluents", other=pb.fluent_name(o),
                      slope=w.num(op.effect_slope[j], "ratio", f"{where}.slope.{f}", True),
                      coef=w.num(c, "ratio", f"{where}.coupling.{f}.{o}", True),
                      value=w.num(before[o], "fluent", f"steps[{i}].fluents_before.{o}"),
                      unit=pb.unit(o))


def _regime_sentence(w, plan, op, s, i):
    """Which of an operator's two laws (``Operator.regime``) the step follows, and the
    state's numbers its condition compares: the part the plan records (``steps[i].part``),
    which the planner took by the same exact condition (against the flat extent, or for a
    fold after the sleeves the body reference where the plan has one)."""
    pb = w.pb
    regime = op.regime
    f = regime.fluent
    cmp = pb.word("at_least" if s["part"] == regime.parts[1].name else "less_than")
    value = w.num(s["fluents_before"][f], "fluent", f"steps[{i}].fluents_before.{f}")
    threshold = w.num(regime.threshold, "ratio", f"steps[{i}].regime.threshold")
    if regime.over is not None:
        o = regime.over
        ref = w.num(s["fluents_before"][o], "fluent", f"steps[{i}].fluents_before.{o}")
        return w.sentence("how_regime_ratio", step=i, fluent=pb.fluent_name(f), cmp=cmp,
                          threshold=threshold, over=pb.fluent_name(o), value=value,
                          unit=pb.unit(f), ref=ref, unit_over=pb.unit(o))
    flat = plan.flat or {}
    key = reference_of(flat, op.name).get(f, f)
    ref = w.num(flat.get(key, 1.0), "fluent", f"flat.{key}")
    return w.sentence("how_regime_flat" if key == f else "how_regime_body", step=i,
                      fluent=pb.fluent_name(f), cmp=cmp, threshold=threshold, value=value,
                      unit=pb.unit(f), ref=ref)


# -- why not ------------------------------------------------------------------------------
def _violation_text(w, plan, op, v, i):
    pb = w.pb
    if v["kind"] == "cost":
        return pb.sentence("violation_cost",
                           cost=w.num(v["cost"], "cost", "alternative.cost"),
                           max_cost=w.num(v["max_cost"], "cost", "settings.max_cost"))
    if v["kind"] == "condition":
        return pb.sentence("violation_condition")
    if v["kind"] == "used up":
        op = counted_operator(v["counter"])
        if op:                                # folds_<operator>: its limit of uses
            n = plan.settings.get("occurrence_limits", {}).get(op)
            return pb.sentence("violation_uses", operator=op,
                               limit=pb.word("once") if n == 1 else pb.word("twice") if n == 2
                               else f"{n} {pb.word('times')}")
        if plan.settings.get("sleeves") == 0:
            return pb.sentence("violation_no_sleeves")
        return pb.sentence("violation_sleeves_folded")
    if v["kind"] == "order":
        return pb.sentence("violation_order", n=v["value"])
    n = v["fluent"]
    unit = pb.unit(n)
    if v["kind"] == "state bound":
        return pb.sentence("violation_bound", name=pb.fluent_name(n), unit=unit,
                           after=w.num(v["after"], "fluent", f"alternative.fluents_after.{n}"),
                           bound=w.num(v["bound"], "bound", f"settings.state_bounds.{n}"))
    value = w.num(v["value"], "fluent", f"steps[{i}].fluents_before.{n}")
    space = plan.space()     # the region in table units (a relative one times the flat size)
    k, j = space.index(op.name), plan.fluent_names.index(n)
    lo_t = w.num(float(space.region_lo[k, j]), "bound", f"region.{op.name}.{n}.lo")
    hi_t = w.num(float(space.region_hi[k, j]), "bound", f"region.{op.name}.{n}.hi")
    return pb.sentence("violation_region", name=pb.fluent_name(n), value=value, unit=unit,
                       side=pb.word(v["side"]), lo=lo_t, hi=hi_t)


def why_not(plan, step, instead, pb=None, max_reasons=3):
    """Why step ``step`` uses its operator and not ``instead``: either ``instead`` was not
    available or not applicable there, and why, or what it would have given."""
    pb = pb or packaged_phrasebook()
    _check_step(plan, step)
    ops = plan.operator_model()
    if instead not in ops.names:
        raise DataError(f"--instead: unknown operator {instead!r} (the plan's model has "
                        f"{', '.join(ops.names)})")
    chosen = plan.steps[step - 1]["operator"]
    if instead == chosen:
        raise DataError(f"--instead: step {step} already uses {instead}; name another "
                        f"operator ({', '.join(n for n in ops.names if n != chosen)})")
    w = _Writer(pb)
    head = dict(i=step, noun=_cap(pb.noun(instead, _fold_key(plan, instead, step))),
                alt=instead, chosen=chosen)
    data = {"step": step, "chosen": chosen, "instead": instead}
    if instead not in plan.operators_allowed:
        s = w.sentence("whynot_forbidden", step=step, i=step, noun=head["noun"], alt=instead,
                       operators=pb.join(plan.operators_allowed))
        return Narration("why-not", [s], {**data, "outcome": "not available"})
    space = plan.space()
    x = plan.exact_state(step)
    if not space.applicable(x[None])[0, space.index(instead)]:
        return _why_not_inapplicable(w, plan, step, x, instead, head, data, max_reasons)
    return _why_not_applicable(w, plan, step, x, instead, head, data)


def _why_not_inapplicable(w, plan, step, x, instead, head, data, max_reasons):
    """``instead`` does not apply at step ``step``: its violated preconditions, those
    furthest outside its region (in units of each fluent's range) first."""
    pb, ops = w.pb, plan.operator_model()
    viol = plan.space().violations(x, instead)
    scale = dict(zip(plan.fluent_names, ops.scales.nonzero("start_range")))

    def excess(v):
        if v["kind"] != "region":
            return np.inf
        b = v["lo"] if v["side"] == "below" else v["hi"]
        return abs(v["value"] - b) / scale[v["fluent"]]

    viol.sort(key=lambda v: -excess(v))
    reasons = pb.word("clause_separator").join(
        _violation_text(w, plan, ops.operator(instead), v, step) for v in viol[:max_reasons])
    if len(viol) > max_reasons:
        more = len(viol) - max_reasons
        reasons = pb.sentence("whynot_more" if more > 1 else "whynot_more_one",
                              reasons=reasons, k=more)
    s = w.sentence("whynot_inapplicable", step=step, reasons=reasons, **head)
    return Narration("why-not", [s], {**data, "outcome": "not applicable",
                                      "violations": viol})


def _why_not_applicable(w, plan, step, x, instead, head, data):
    """``instead`` applies at step ``step``: the utility it gives, then the best plan on
    from there (searched as the plan was, ending in its goal box if it had one) against the
    plan's own score."""
    from ..planner.search import TIE, search_plans

    pb, space = w.pb, plan.space()
    chosen = head["chosen"]
    utility_of = plan.utility_evaluator()
    y = space.step(x, instead)
    u_alt = float(utility_of(space.to_float(y[None]))[0])
    s0 = plan.steps[step - 1]
    gain = u_alt - s0["utility_before"]
    gp = pb.precision["gain"]
    verb = pb.word("raise" if gain >= 0.5 * 10 ** -gp else
                   "lower" if gain <= -0.5 * 10 ** -gp else "leave")
    out = [w.sentence("whynot_applicable", step=step, verb=verb,
                      gain=w.num(abs(gain), "gain", "alternative.abs_gain"),
                      u_alt=w.num(u_alt, "utility", "alternative.utility_after"),
                      u_chosen=w.num(s0["utility_after"], "utility",
                                     f"steps[{step}].utility_after"),
                      **head)]
    st = plan.planner_settings()
    remaining = st.max_depth - step
    goal = plan.goal.get("box") if plan.goal.get("reached") else None
    res = search_plans(space.with_initial(y).with_goal(goal), utility_of, st.mode,
                       st.beam_width, remaining, st.step_cost,
                       min_gain=float(plan.settings.get("min_gain_value") or 0.0))
    # a plan made for a goal box is weighed against continuations that end in that box too
    best = res.best if goal is None else res.best_in_goal
    if best is None:
        out.append(w.sentence("whynot_misses_goal", step=step, chosen=chosen, r=remaining,
                              steps=_steps_word(pb, remaining)))
        return Narration("why-not", out, {**data, "outcome": "applicable", "verdict": "worse",
                                          "utility_after": u_alt, "replan_utility": None,
                                          "replan": None, "remaining_steps": remaining})
    u_best = float(res.utility[best])
    score_alt = res.score(best) - st.step_cost * step
    score_plan = plan.totals["score"]
    out.append(w.sentence("whynot_replan", step=step, r=remaining,
                          steps=_steps_word(pb, remaining),
                          u_best=w.num(u_best, "utility", "alternative.replan_utility"),
                          u_plan=w.num(plan.totals["utility_final"], "utility",
                                       "totals.utility_final")))
    tol = float(plan.search.get("min_gain") or 0.0)
    n_alt = step + len(res.plan(best))
    if score_alt < score_plan - TIE:
        out.append(w.sentence("whynot_worse", step=step, chosen=chosen))
        verdict = "worse"
    elif score_alt <= score_plan + TIE:
        out.append(w.sentence("whynot_equal", step=step))
        verdict = "equal"
    elif score_alt <= score_plan + tol and n_alt > len(plan.steps):
        # the planner's rule, not the beam: within its tolerance the shorter plan wins
        out.append(w.sentence("whynot_tied", step=step, tol=w.num(tol, "gain", "search.min_gain"),
                              k=n_alt, n=len(plan.steps)))
        verdict = "tied"
    else:
        out.append(w.sentence("whynot_better", step=step))
        verdict = "better"
    return Narration("why-not", out, {**data, "outcome": "applicable", "verdict": verdict,
                                      "utility_after": u_alt, "replan_utility": u_best,
                                      "replan": res.plan(best), "remaining_steps": remaining})


def _cap(text):
    return text[:1].upper() + text[1:]

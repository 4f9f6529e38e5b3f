"""what: the motion of a grounded or executed plan, in the phrasebook's words.

    what(execution)               # an execution.json made on the robot (execute --robot)
    what(grounded_doc)            # a grounded.json (deductive-fold ground), checked
    what(execution, step=2)       # one step

Per step: which fold it is, which arm pinches the cloth where, how far it carries it and
how high, where its carriage stands, whether the cloth was handed over; for an execution
also how far from the plan each hand pinched and let go, what went wrong (a miss, a slip, a
protective stop), what the camera then saw change, the utility gain against the plan's
and against the gain the fold should have made, and whether the step was flagged as a
fault. Every number is printed from the file at the phrasebook's precision, and each
sentence keeps its numbers with ``ref``: the path of the value in the file (``a - b`` for a
difference of two), and ``scale`` when it is printed in other units (mm), so a test can
recompute them.
"""

from ..errors import DataError, ModelError
from .narrate import Narration, _cap, _steps_word, _Writer
from .phrasebook import packaged_phrasebook

MM = 1000.0
SHAPE_FLUENTS = ("width", "height", "x_symmetry", "y_symmetry", "thickness")
SEEN_SPREADS = 0.1      # a shape fluent "changed" when it moved this many spreads of changes


class _W(_Writer):
    def num(self, value, kind, ref, signed=False, scale=1.0):
        text = super().num(float(value) * scale, kind, ref, signed)
        if scale != 1.0:
            self.numbers[-1]["scale"] = scale
        return text


def _moves_of_execution_step(s, where):
    """Common moves from an execution step's robot summary (``actuator``)."""
    info = s.get("actuator") or {}
    out = []
    for k, m in enumerate(info.get("moves") or []):
        w = f"{where}.actuator.moves[{k}]"
        hands = []
        for j, h in enumerate(m["hands"]):
            hw = f"{w}.hands[{j}]"
            hands.append({"arm": h["arm"], "point": h["planned_point"],
                          "place": h["planned_place"], "travel": h["travel_m"],
                          "lift": h["lift_m"], "outcome": h, "ref": hw,
                          "point_ref": f"{hw}.planned_point", "place_ref": f"{hw}.planned_place",
                          "travel_ref": f"{hw}.travel_m", "lift_ref": f"{hw}.lift_m"})
        out.append({"arms": m["arms"], "rails": m["rails"], "rails_ref": f"{w}.rails",
                    "handover": m.get("handover"), "hands": hands, "stopped": m.get("stopped")})
    return out


def _moves_of_grounded_step(s, where):
    ex = s.get("execution")
    out = []
    for k, m in enumerate(s["moves"]):
        w = f"{where}.moves[{k}]"
        outcomes = {}
        if ex is not None and k < len(ex["moves"]):
            outcomes = {h["arm"]: (h, f"{where}.execution.moves[{k}].hands[{j}]")
                        for j, h in enumerate(ex["moves"][k]["hands"])}
        hands = []
        for arm, t in m["arms"].items():
            tw = f"{w}.arms.{arm}"
            o, oref = outcomes.get(arm, (None, None))
            hands.append({"arm": arm, "point": t["point"], "place": t["place"],
                          "travel": t["travel"], "lift": t["lift"], "outcome": o, "ref": oref,
                          "point_ref": f"{tw}.point", "place_ref": f"{tw}.place",
                          "travel_ref": f"{tw}.travel", "lift_ref": f"{tw}.lift"})
        stopped = None
        if ex is not None and k < len(ex["moves"]):
            stopped = ex["moves"][k].get("stopped")
        out.append({"arms": list(m["arms"]), "rails": m["rails"], "rails_ref": f"{w}.rails",
                    "handover": m.get("handover"), "hands": hands, "stopped": stopped})
    return out


# Two hands carry an edge together when the shorter travel is at least this share of the
# longer; below it one carries and the other holds the cloth near the fold line.
TOGETHER = 0.5


def _move_sentences(w, i, moves):
    pb, out = w.pb, []
    for m in moves:
        if len(m["hands"]) == 2 and not m["handover"]:
            a, b = sorted(m["hands"], key=lambda h: h["travel"])
            if a["travel"] >= TOGETHER * b["travel"]:
                out.append(w.sentence("what_together", step=i))
            else:            # one hand carries, the other stays near the fold line
                out.append(w.sentence("what_anchor", step=i, mover=pb.word(f"arm_{b['arm']}"),
                                      holder=pb.word(f"arm_{a['arm']}")))
        for h in m["hands"]:
            arm = h["arm"]
            if m["handover"] and arm == m["handover"]["to"]:
                continue            # the taker puts down what the giver carried
            out.append(w.sentence(
                "what_arm", step=i, arm=pb.word(f"arm_{arm}"),
                rail=w.num(m["rails"][arm], "position", f"{m['rails_ref']}.{arm}", signed=True),
                x=w.num(h["point"][0], "position", f"{h['point_ref']}[0]", signed=True),
                y=w.num(h["point"][1], "position", f"{h['point_ref']}[1]", signed=True),
                travel=w.num(h["travel"], "distance", h["travel_ref"]),
                px=w.num(h["place"][0], "position", f"{h['place_ref']}[0]", signed=True),
                py=w.num(h["place"][1], "position", f"{h['place_ref']}[1]", signed=True),
                lift=w.num(h["lift"], "distance", h["lift_ref"])))
            if m["handover"]:
                out.append(w.sentence("what_handover", step=i,
                                      taker=pb.word(f"arm_{m['handover']['to']}")))
        for h in m["hands"]:
            o = h["outcome"]
            if o is None:
                continue
            arm, ref = pb.word(f"arm_{h['arm']}"), h["ref"]
            event = o.get("event")
            if event in ("miss",):
                out.append(w.sentence("what_missed", step=i, arm=arm))
            elif event in ("slip", "stop") and o.get("place_error_m") is not None:
                out.append(w.sentence(
                    "what_slipped" if event == "slip" else "what_let_go_stop", step=i, arm=arm,
                    pe=w.num(o["place_error_m"], "millimetre", f"{ref}.place_error_m",
                             scale=MM)))
            elif o.get("grasp_error_m") is not None and o.get("place_error_m") is not None:
                out.append(w.sentence(
                    "what_pinched", step=i, arm=arm,
                    ge=w.num(o["grasp_error_m"], "millimetre", f"{ref}.grasp_error_m", scale=MM),
                    pe=w.num(o["place_error_m"], "millimetre", f"{ref}.place_error_m",
                             scale=MM)))
        if m["stopped"]:
            out.append(w.sentence("what_stopped", step=i, why=m["stopped"]))
    return out


def _motion_sentence(w, i, stats, where, legs):
    ompl = sum(1 for leg in legs if leg == "ompl")
    return w.sentence("what_motion", step=i, legs=len(legs), ompl=ompl,
                      secs=w.num(stats["motion_seconds"], "seconds",
                                 f"{where}.statistics.motion_seconds"),
                      ik=stats["ik_solves"],
                      ms=w.num(stats["ik_median_ms"], "milliseconds",
                               f"{where}.statistics.ik_median_ms"))


def _changes(w, s, where, names, scales=None, n=3):
    """The fluents the camera saw change most, in units of their spread of changes; the
    extents, symmetries and thickness (what a person sees) before the shape moments."""
    pb = w.pb
    ob = s["observed"]
    delta = {f: ob["fluents_after"][f] - ob["fluents_before"][f] for f in names}
    dp = pb.precision["delta"]
    z = {f: abs(d) / (scales or {}).get(f, 1.0) for f, d in delta.items()
         if abs(d) >= 0.5 * 10 ** -dp}
    shape = sorted((f for f in z if f in SHAPE_FLUENTS and z[f] >= SEEN_SPREADS),
                   key=lambda f: -z[f])
    top = (shape or sorted(z, key=lambda f: -z[f]))[:n]
    if not top:
        return pb.word("no_visible_change")
    return pb.join(pb.sentence("change", name=pb.fluent_name(f),
                               verb=pb.word("rises" if delta[f] > 0 else "falls"),
                               amount=w.num(abs(delta[f]), "delta",
                                            f"|{where}.observed.fluents_after.{f} - "
                                            f"{where}.observed.fluents_before.{f}|"),
                               unit=pb.unit(f)) for f in top)


def _execution(ex, step, pb):
    from ..execute.mapping import fold_family

    w = _W(pb)
    d = ex.to_dict()
    robot = (d.get("actuator") or {}).get("kind") == "robot"
    if not robot:
        raise DataError("this execution was not made by the robot (execute --robot): it has "
                        "no motion to narrate")
    steps = d["steps"]
    n_steps = len(steps)
    if step is not None:
        if not isinstance(step, int) or isinstance(step, bool) or not 1 <= step <= n_steps:
            raise DataError(f"step {step!r} is out of range: the execution has {n_steps} "
                            "step(s)")
    t = d["totals"]
    out = []
    if step is None:
        done = t["done"]
        out.append(w.sentence(
            "what_intro_execution", n=done, steps=_steps_word(pb, done),
            kind=d["garment"].get("kind"), mode=pb.word(f"loop_{d['mode']}"),
            u0=w.num(t["utility_initial"], "utility", "totals.utility_initial"),
            u1=w.num(t["utility_final"], "utility", "totals.utility_final"),
            gp=w.num(t["predicted_gain"], "gain", "totals.predicted_gain", signed=True),
            ga=w.num(t["actual_gain"], "gain", "totals.actual_gain", signed=True),
            flagged=t.get("flagged", 0), replans=t["replans"],
            replan_word=pb.word("replan" if t["replans"] == 1 else "replans")))
    operators = ex.models.get("operators")
    opmodel = None
    if operators is not None:
        from ..operators.model import OperatorModel

        opmodel = OperatorModel.from_dict(operators)
    scales = dict(zip(ex.fluent_names, opmodel.scales.nonzero("delta_std"))) if opmodel else None
    for k, s in enumerate(steps):
        i = k + 1
        if step is not None and i != step:
            continue
        where = f"steps[{k}]"
        if s["status"] == "rejected":
            out.append(w.sentence("what_rejected", step=i, i=i, operator=s["operator"],
                                  fault=s["fault"]))
            continue
        # the fold the mapping chose and made (its family and the axis it shortens), as the
        # grounded plan's steps say it; else the operator's effect at the observed state
        prim = s.get("primitive") or {}
        key = (f"{prim['operator_family']}:{prim['shortens']}"
               if prim.get("operator_family") and prim.get("shortens") else None)
        if key is None and opmodel is not None:
            try:
                names = list(ex.fluent_names)
                x = [s["observed"]["fluents_before"][n] for n in names]
                key = fold_family(opmodel, s["operator"], x).key
            except ModelError:      # a model without width/height: the operator's words
                key = None
        out.append(w.sentence("what_step", step=i, i=i, doing=pb.doing(s["operator"], key),
                              primitive=s["primitive"]["primitive"]))
        info = s.get("actuator") or {}
        if info.get("fault_injected"):
            out.append(w.sentence("what_injected", step=i,
                                  fault=info["fault_injected"]["kind"]))
        out += _move_sentences(w, i, _moves_of_execution_step(s, where))
        if "statistics" in info:
            out.append(_motion_sentence(w, i, info["statistics"], f"{where}.actuator",
                                        [leg["kind"] for m in info["moves"]
                                         for leg in m["legs"]]))
        ob = s["observed"]
        gain = ob["gain"]
        fields = dict(changes=_changes(w, s, where, ex.fluent_names, scales),
                      verb=pb.word("rises" if gain > 0 else "falls"),
                      gain=w.num(abs(gain), "gain", f"|{where}.observed.gain|"),
                      u1=w.num(ob["utility_after"], "utility", f"{where}.observed.utility_after"),
                      gp=w.num(s["predicted"]["gain"], "gain", f"{where}.predicted.gain",
                               signed=True))
        if "expected" in s:
            out.append(w.sentence("what_changed_expected", step=i, **fields,
                                  ge=w.num(s["expected"]["gain"], "gain",
                                           f"{where}.expected.gain", signed=True)))
        else:
            out.append(w.sentence("what_changed", step=i, **fields))
        det = s.get("detection")
        if det and det.get("flagged"):
            if det.get("sensed"):
                out.append(w.sentence("what_sensed", step=i, sensed=det["sensed"]))
            thr = w.num(det["threshold"], "gain", f"{where}.detection.threshold")
            dev = det.get("deviation", abs(det["shortfall"]))
            if dev <= det["threshold"]:
                out.append(w.sentence("what_flagged_sensed", step=i, thr=thr))
            elif abs(det["shortfall"]) <= det["threshold"]:
                # the gains and losses of its fluents nearly cancel: not the planned fold
                out.append(w.sentence("what_flagged_fluents", step=i, thr=thr, dev=w.num(
                    dev, "gain", f"{where}.detection.deviation"), net=w.num(
                    det["shortfall"], "gain", f"{where}.detection.shortfall", signed=True)))
            elif det["shortfall"] > 0:
                out.append(w.sentence("what_flagged", step=i, thr=thr,
                                      frames=det.get("frames", 1), short=w.num(
                    det["shortfall"], "gain", f"{where}.detection.shortfall")))
            else:
                out.append(w.sentence("what_flagged_over", step=i, thr=thr, over=w.num(
                    -det["shortfall"], "gain", f"|{where}.detection.shortfall|")))
    return Narration("what", out, {"source": "execution", "step": step})


def _grounded(doc, step, pb):
    w = _W(pb)
    steps = doc["steps"]
    skipped = {sk["index"]: sk for sk in doc.get("skipped") or []}
    n = len(steps)
    known = sorted({s["index"] for s in steps} | set(skipped))
    if step is not None and (not isinstance(step, int) or isinstance(step, bool)
                             or step not in known):
        raise DataError(f"step {step!r} is out of range: the grounded plan has steps "
                        f"{', '.join(map(str, known)) or '(none)'}")
    out = []
    if step is None:
        st = doc["statistics"]
        out.append(w.sentence("what_intro_grounded", n=n, steps=_steps_word(pb, n),
                              ik=st["ik_solves"], legs=sum(len(m["legs"]) for s in steps
                                                           for m in s["moves"]),
                              secs=w.num(st["motion_seconds"], "seconds",
                                         "statistics.motion_seconds")))
    at = {s["index"]: (k, s) for k, s in enumerate(steps)}
    for i in known:
        if step is not None and i != step:
            continue
        if i in skipped:
            out.append(w.sentence("what_skipped", step=i, i=i, operator=skipped[i]["operator"],
                                  reason=skipped[i]["reason"]))
            continue
        k, s = at[i]
        where = f"steps[{k}]"
        label = s["primitive"]["label"]
        op = s.get("operator")
        fold = (s.get("mapping") or {})
        key = (f"{fold['operator_family']}:{fold['shortens']}"
               if fold.get("operator_family") and fold.get("shortens") else None)
        doing = pb.doing(op, key) if op else _cap(label.replace("_", " "))
        out.append(w.sentence("what_step", step=i, i=i, doing=doing, primitive=label))
        out += _move_sentences(w, i, _moves_of_grounded_step(s, where))
        out.append(_motion_sentence(w, i, s["statistics"], where,
                                    [leg["kind"] for m in s["moves"] for leg in m["legs"]]))
        before = s["cloth_before"]
        ex = s.get("execution")
        if ex is not None:
            after, aref = ex["cloth_after"], f"{where}.execution.cloth_after"
            out.append(w.sentence(
                "what_cloth", step=i, l0=before["max_layers"], l1=after["max_layers"],
                w0=w.num(before["extent_m"][0], "distance", f"{where}.cloth_before.extent_m[0]"),
                h0=w.num(before["extent_m"][1], "distance", f"{where}.cloth_before.extent_m[1]"),
                w1=w.num(after["extent_m"][0], "distance", f"{aref}.extent_m[0]"),
                h1=w.num(after["extent_m"][1], "distance", f"{aref}.extent_m[1]")))
    return Narration("what", out, {"source": "grounded plan", "step": step})


def what(source, step=None, pb=None):
    """The motion of ``source``: an ``Execution`` made by the robot, or a grounded-plan
    document (``robot.artifact.read_grounded_plan``). ``step``: one step (1-based)."""
    pb = pb or packaged_phrasebook()
    if isinstance(source, dict):
        return _grounded(source, step, pb)
    return _execution(source, step, pb)


"""Grounding fold steps on the two-arm robot and the robot in the closed loop: the targets
of issue 12.

``--only motion``: IK, OMPL legs, a whole step, reach per garment kind, fault detection at
the FoldAction level (the closed loop's test under ``--threshold``, default
``SHORTFALL_THRESHOLD``), Fluent Dynamics of a t-shirt. ``--only loop``: closed-loop
executions on the robot, every garment kind and the user outlines: predicted against
actual gain (Fig. 5, ``--plot``), the fault threshold calibrated on fault-free runs and
its false alarms on runs of other seeds, detection per injected fault kind (by the
utility deviation, by the robot's own sensing, by either), a t-shirt end to end.

    python benchmarks/grounding.py [--quick] [--only motion|loop] [--seed 0] [--plot F.png]
    python benchmarks/grounding.py --only loop --json > run.json; ... --report run.json
    python benchmarks/grounding.py --only loop --effects both --refined-model refined.json

Timings are wall-clock on this machine (a step also in CPU seconds); when other work
shares its cores (the load average is printed) wall-clock times are inflated accordingly.
"""

import argparse
import json
import os
import statistics
import sys
import time
from dataclasses import replace
from types import SimpleNamespace

import numpy as np

from deductive_fold.artifacts import write_json
from deductive_fold.errors import DeductiveFoldError, GroundingError
from deductive_fold.execute import CameraObserver, ExecuteSettings, execute, lay_out
from deductive_fold.execute.detection import flagged
from deductive_fold.execute.figures import agreement, gain_figure, step_gains
from deductive_fold.execute.robot import RobotActuator
from deductive_fold.robot.dynamics import fluent_dynamics
from deductive_fold.robot.execution import Executor
from deductive_fold.robot.faults import (
    FAULT_KINDS,
    SHORTFALL_THRESHOLD,
    FaultInjector,
    calibrate_threshold,
    fold_trial,
    hands_per_move,
)
from deductive_fold.robot.grounding import HOLDING_LEGS, Grounder, set_fingers
from deductive_fold.robot.ik import IKSolver
from deductive_fold.robot.motion import MotionPlanner
from deductive_fold.robot.observe import Observer
from deductive_fold.robot.reach import reach_study, user_garments
from deductive_fold.robot.scene import ARMS, FINGER_CLOSED, FINGER_OPEN, RobotScene
from deductive_fold.text import format_table
from deductive_fold.world.demos import demonstrate, random_demonstrations


def ik_benchmark(scene, n, seed):
    """CLIK on table targets around a carriage that a reference solver (80 restarts)
    reaches: per-solve time, success with restarts, success from the first start."""
    arm = "left"
    scene.set_rail(arm, 0.0)
    rot, base = scene.base_frame(arm)
    down = rot.T @ np.array([0.0, 0.0, -1.0])
    ref = IKSolver(posture=scene.layout.posture, seed=seed + 11, restarts=80, max_iter=200,
                   stall_iter=1000)
    rng = np.random.default_rng(seed)
    targets, tried = [], 0
    while len(targets) < n:
        tried += 1
        r, a = rng.uniform(0.08, 0.8), rng.uniform(-np.pi, np.pi)
        xyz = np.array([base[0] + r * np.cos(a), base[1] + r * np.sin(a),
                        rng.uniform(0.009, 0.25)])
        if ref.solve(scene.to_base(arm, xyz), down).success:
            targets.append(xyz)
    ik = IKSolver(posture=scene.layout.posture, seed=seed)
    res = [ik.solve(scene.to_base(arm, x), down) for x in targets]
    ms = np.array([r.seconds for r in res]) * 1e3
    ok = np.array([r.success for r in res])
    return {"targets": n, "reference_reachable_share": n / tried,
            "median_ms": float(np.median(ms)), "p90_ms": float(np.percentile(ms, 90)),
            "success": float(ok.mean()),
            "first_start": float(np.mean([r.success and r.restarts == 0 for r in res])),
            "median_iterations": float(np.median([r.iterations for r in res if r.success]))}


def collect_legs(grounder, demos):
    """(move, leg) of every transit, carry and return leg of the grounded steps."""
    legs, steps = [], []
    for demo in demos:
        for action, cloth in zip(demo.actions, demo.states[:-1]):
            try:
                step = grounder.ground(cloth, action)
            except GroundingError:
                continue
            steps.append((action, cloth, step))
            for move in step.moves:
                for leg in move.legs:
                    if leg.name in ("transit", "carry", "return"):
                        legs.append((move, leg))
    return legs, steps


def ompl_benchmark(scene, legs, seed):
    """Each leg planned again by RRTConnect (no straight-line shortcut), from a fresh
    seed: planning time, simplification time, solved share; per number of arms."""
    out = {}
    for dim in (1, 2):
        times, simp, solved, n = [], [], 0, 0
        for k, (move, leg) in enumerate(legs):
            if len(leg.arms) != dim:
                continue
            n += 1
            for arm in ARMS:
                scene.set_rail(arm, move.rails[arm])
                scene.set_joints(arm, move.start[arm])
            # the fingers as the leg was planned with them: closed while the hands hold
            set_fingers(scene, leg.arms, FINGER_CLOSED if leg.name in HOLDING_LEGS
                        else FINGER_OPEN)
            planner = MotionPlanner(scene, seed=seed + k + 1, straight_first=False)
            w = leg.path.waypoints
            try:
                path = planner.plan(leg.arms, w[0], w[-1])
                solved += 1
                times.append(path.stats.plan_seconds)
                simp.append(path.stats.simplify_seconds)
            except GroundingError:
                pass
            set_fingers(scene, ARMS, FINGER_OPEN)
        out[dim] = {"legs": n, "solved": solved / n if n else float("nan"),
                    "median_plan_s": statistics.median(times) if times else float("nan"),
                    "median_simplify_s": statistics.median(simp) if simp else float("nan"),
                    "max_plan_s": max(times) if times else float("nan")}
    return out


def step_benchmark(scene, steps):
    """Ground and execute (no rendering, no pictures) each step again: wall seconds."""
    grounder = Grounder(scene)
    executor = Executor(scene, show=False)
    walls, grounds, cpus, sims = [], [], [], []
    for action, cloth, _ in steps:
        t0, c0 = time.perf_counter(), time.process_time()
        step = grounder.ground(cloth, action)
        t1 = time.perf_counter()
        done = executor.execute(step, cloth)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        grounds.append(t1 - t0)
        sims.append(done.sim_seconds)
    return {"steps": len(walls), "median_s": statistics.median(walls),
            "median_cpu_s": statistics.median(cpus),
            "median_ground_s": statistics.median(grounds), "max_s": max(walls),
            "median_motion_s": statistics.median(sims)}


def fault_benchmark(scene, utility, n_clean, n_fault, seed, threshold=SHORTFALL_THRESHOLD):
    """Fault detection at the FoldAction level with the closed loop's test and decision
    (``fold_trial``: the ideal fold and the executed one observed in the same camera
    frames, per fluent the median over frames, more frames while in doubt; flagged beyond
    ``threshold``, calibrated on closed-loop runs of other seeds, or when the robot
    sensed a fault): false alarms on fault-free folds, detections per fault kind, by the
    utility test, by the robot's own sensing and by either."""
    grounder = Grounder(scene)
    executor = Executor(scene, show=False)
    observer = Observer()
    pool = []
    for kind in ("t-shirt", "towel", "pants", "skirt", "long-sleeve-shirt", "shorts"):
        for demo in random_demonstrations(3, kind, seed):
            pool += list(zip(demo.actions, demo.states[:-1]))
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(pool))
    pick = [pool[i] for i in order]

    def trial(i, fault):
        action, cloth = pick[i % len(pick)]
        return fold_trial(grounder, executor, utility, observer, cloth, action, fault,
                          seed=seed * 1000 + i, threshold=threshold)

    clean = [trial(i, None) for i in range(n_clean)]
    rows = {"none": clean}
    start = n_clean
    for kind in FAULT_KINDS:
        inj = FaultInjector(rate=1.0, kinds=(kind,), seed=seed)
        got, i = [], start
        while len(got) < n_fault and i < start + 10 * n_fault:
            action, cloth = pick[i % len(pick)]
            fault = inj.draw(i, hands_per_move(action))
            if fault is not None:
                got.append(trial(i, fault))
            i += 1
        rows[kind] = got
        start = i
    table = {}
    for kind, trials in rows.items():
        tested = [t for t in trials if t.test is not None]
        if kind == "none":      # a fault-free fold the robot did not complete is a real fault
            stopped = [t for t in tested if not t.completed]
            tested = [t for t in tested if t.completed]
        table[kind] = {"trials": len(trials),
                       **{by: _rate([t.flagged(by=by) for t in tested])
                          for by in ("utility", "sensed", "either")},
                       "median_doubt": float(np.median([t.doubt for t in tested]))
                       if tested else float("nan"),
                       "not_grounded": sum(1 for t in trials if t.error)}
        if kind == "none":
            table[kind]["not_completed"] = [t.to_dict() for t in stopped]
    done = [t for t in clean if t.test is not None]
    pred = np.array([t.predicted for t in done])
    act = np.array([t.actual for t in done])
    return {"threshold": threshold, "by_kind": table,
            "pearson_r": float(np.corrcoef(pred, act)[0, 1]),
            "mae": float(np.mean(np.abs(pred - act)))}


def dynamics_table(scene, utility, seed):
    """Fluent Dynamics per move of the sleeves-half-third-half t-shirt recipe."""
    demo = demonstrate("t-shirt", ["fold_sleeves", "fold_half_v_from_left",
                                   "fold_third_h_from_bottom", "fold_half_h_from_top"],
                       seed=seed)
    grounder, executor, observer = Grounder(scene), Executor(scene, show=False), Observer()
    rows = []
    for action, cloth in zip(demo.actions, demo.states):
        done = executor.execute(grounder.ground(cloth, action), cloth)
        for move in done.moves:
            fd = fluent_dynamics(utility, observer, move, scene, seed=seed)
            if fd is None:
                continue
            joint, slope = fd.most_sensitive_joint()
            place, dv = fd.costliest_placement()
            rows.append({"step": action.label, "arms": list(move.move.arms),
                         "norm_dV_da": fd.norm, "joint": joint, "dV_dq": slope,
                         "placement": place, "dV_per_cm": 0.01 * dv})
    return rows


LOOP_KINDS = ("t-shirt", "long-sleeve-shirt", "shorts", "pants", "towel", "skirt",
              "outline:apron", "outline:dress", "outline:scarf", "outline:pillowcase")
CALIBRATION_FALSE_ALARM = 0.01


def _garment(spec, tmp):
    if spec.startswith("outline:"):
        name = spec.split(":", 1)[1]
        return next(g for g in user_garments(tmp) if g.kind == name)
    return spec


def robot_execution(scene, utility, operators, spec, seed, tmp, faults=None, threshold=None):
    """One closed-loop execution on the robot (garment laid with jitter, seeded)."""
    cloth, garment = lay_out(_garment(spec, tmp), seed, jitter=True)
    garment["kind"] = spec.split(":", 1)[-1]
    robot = RobotActuator(scene=scene, faults=faults, seed=seed, shortfall_threshold=threshold,
                          keep_records=False)
    return execute(utility, operators, cloth, garment=garment, actuator=robot,
                   observer=CameraObserver(seed=seed),
                   settings=ExecuteSettings(validate=False, fault_threshold=threshold))


def _deviation(step):
    """The loop's test statistic (execute/detection.py): per fluent the median over the
    camera frames of the expected minus the actual utility term, the magnitudes summed;
    of the looks made, the smallest (a step is flagged under threshold t exactly when it
    is beyond t; without a threshold every look is made)."""
    return float(step["expected"]["doubt_deviation"])


def _sensed(step):
    """Did the robot sense a fault of its own hands in this step (no camera needed)?"""
    return (step.get("detection") or {}).get("sensed") is not None


def _flagged(step, threshold, sensing=True):
    """The loop's decision (``detection.flagged``) on a recorded step under ``threshold``:
    its deviation, and with ``sensing`` what the robot felt."""
    sensed = (step.get("detection") or {}).get("sensed") if sensing else None
    return flagged(_deviation(step), threshold, sensed)


def _rate(hits):
    return {"n": len(hits), "hits": int(sum(hits)),
            "rate": float(np.mean(hits)) if hits else float("nan")}


def loop_benchmark(scene, utility, operators, n_calib, n_eval, n_fault_runs, seed, plot=None,
                   progress=print, save=None, threshold=None):
    """Closed-loop executions on the robot, every kind of LOOP_KINDS each seed:
    fault-free runs on ``n_calib`` seeds calibrate the deviation threshold (the 99%
    quantile of their deviations), fault-free runs on ``n_eval`` other seeds count
    its false alarms; then per fault kind ``n_fault_runs`` runs (yet other seeds) with
    that fault injected at rate 0.5 under the calibrated threshold: detection per fault
    kind by the utility deviation, by the robot's own sensing, and by either; Figure 5 of
    the fault-free runs. ``save``: a folder to write every execution to (clean_KIND_seedS.json,
    fault_FAULT_KIND_seedS.json), for ``deductive-fold gains``."""
    import tempfile
    from pathlib import Path

    kinds = list(LOOP_KINDS)
    t_exec, timings = [], {}
    if save:
        Path(save).mkdir(parents=True, exist_ok=True)

    def run(k, s, **kw):
        t0 = time.perf_counter()
        ex = robot_execution(scene, utility, operators, k, s, tmp, **kw)
        t_exec.append((time.perf_counter() - t0, len(ex.done)))
        if save:
            f = kw.get("faults")
            tag = "clean" if f is None else "fault_" + f.kinds[0].replace(" ", "-")
            name = f"{tag}_{k.split(':', 1)[-1]}_seed{s}.json"
            ex.save(Path(save) / name)
            timings[name] = t_exec[-1][0]
            write_json(Path(save) / TIMINGS, timings, "deductive-fold/benchmark-timings", 1)
        if progress:
            progress(f"  {k} seed {s}: {len(ex.done)} steps, {ex.end['reason']} "
                     f"({t_exec[-1][0]:.1f} s)", flush=True)
        return ex

    with tempfile.TemporaryDirectory() as tmp:
        calib = [] if threshold is not None else \
            [run(k, seed + s) for s in range(n_calib) for k in kinds]
        # the 99% quantile: the 95% one would give 5% false alarms on other runs only on
        # average, and a hundred-odd calibration steps leave its estimate +-2% off
        if threshold is None:
            threshold = calibrate_threshold([_deviation(st) for ex in calib for st in ex.done],
                                            false_alarm=CALIBRATION_FALSE_ALARM)
        held = [run(k, seed + 100 + s, threshold=threshold) for s in range(n_eval)
                for k in kinds]
        # the fault kinds in turn, run by run: a run cut short has seen every kind
        faulty = {fk: [] for fk in FAULT_KINDS}
        for j in range(n_fault_runs):
            for f, fk in enumerate(FAULT_KINDS):
                faulty[fk].append(run(kinds[j % len(kinds)], seed + 1000 + 100 * f + j,
                                      threshold=threshold,
                                      faults=FaultInjector(rate=0.5, kinds=(fk,),
                                                           seed=seed + 7 * f + 100 * j)))
    return loop_analysis(calib, held, faulty, threshold, t_exec, plot)


TIMINGS = "timings.json"
OWN = "plan's own"


def saved_executions(folder):
    """The executions a ``--executions DIR`` run wrote, as ``loop_analysis`` takes them:
    (calibration runs, held-out runs, {fault kind: runs}, [(seconds, steps)])."""
    from pathlib import Path

    from deductive_fold.artifacts import read_json
    from deductive_fold.execute import load_execution

    folder = Path(folder)
    times = read_json(folder / TIMINGS, "deductive-fold/benchmark-timings", (1,)) \
        if (folder / TIMINGS).exists() else {}
    order = {k.split(":", 1)[-1]: i for i, k in enumerate(LOOP_KINDS)}

    def load(pattern):
        paths = list(folder.glob(pattern))
        exs = [load_execution(p) for p in paths]
        keyed = sorted(zip(paths, exs), key=lambda pe: (pe[1].garment["seed"],
                                                        order.get(pe[1].garment["kind"], 99)))
        return [e for _, e in keyed], [p.name for p, _ in keyed]

    clean, names = load("clean_*.json")
    calib = [e for e in clean if e.garment["seed"] % 1000 < 100]
    held = [e for e in clean if e.garment["seed"] % 1000 >= 100]
    faulty, steps = {}, {n: len(e.done) for n, e in zip(names, clean)}
    for fk in FAULT_KINDS:
        faulty[fk], n = load(f"fault_{fk.replace(' ', '-')}_*.json")
        steps.update({name: len(e.done) for name, e in zip(n, faulty[fk])})
    t_exec = [(times[n], k) for n, k in steps.items() if n in times]
    return calib, held, faulty, t_exec


def loop_analysis(calib, held, faulty, threshold, t_exec, plot=None):
    """The loop benchmark's figures from its executions (see ``loop_benchmark``);
    ``threshold`` None: calibrated on ``calib``; ``t_exec``: (seconds, steps made) of each
    execution."""
    kinds = list(LOOP_KINDS)
    if threshold is None:
        threshold = calibrate_threshold([_deviation(st) for ex in calib for st in ex.done],
                                        false_alarm=CALIBRATION_FALSE_ALARM)
    # a fault-free run's step that the robot did not complete (a protective stop: an arm
    # touched the other on the way, no fault injected) is a real fault, not a false alarm
    # when flagged; such steps are counted apart
    held_all = [st for ex in held for st in ex.done]
    held_steps = [st for st in held_all if st["actuator"]["completed"]]
    real_faults = [{"kind": ex.garment["kind"], "seed": ex.garment["seed"], "step": st["index"],
                    "sensed": (st.get("detection") or {}).get("sensed"),
                    "deviation": _deviation(st),
                    "flagged": bool((st.get("detection") or {}).get("flagged")),
                    "outline_iou_expected": st["actuator"]["outline_iou_expected"]}
                   for ex in held for st in ex.done if not st["actuator"]["completed"]]
    false_alarms = {"utility": _rate([_flagged(st, threshold, False) for st in held_steps]),
                    "sensed": _rate([_sensed(st) for st in held_steps]),
                    "either": _rate([_flagged(st, threshold) for st in held_steps])}
    by_kind, clean_in_faulty, replanned_after_flag = {}, [], []
    for fk, runs in faulty.items():
        util, sensed, either, rejected, short, loop_flag = [], [], [], 0, [], []
        iou_missed, iou_hit = [], []
        for ex in runs:
            injected = {f["step"]: f for f in ex.actuator["injected"]}
            for st in ex.steps:
                f = injected.get(st["index"])
                if st["status"] == "rejected":
                    rejected += f is not None
                    continue
                if f is None:
                    if st["actuator"]["completed"]:
                        clean_in_faulty.append(_flagged(st, threshold, False))
                    continue
                u, sn = _flagged(st, threshold, False), _sensed(st)
                util.append(u)
                sensed.append(sn)
                either.append(_flagged(st, threshold))
                short.append(_deviation(st))
                iou = st["actuator"].get("outline_iou_expected")
                (iou_hit if u or sn else iou_missed).append(iou)
                flag = st["detection"]["flagged"]
                loop_flag.append(flag)
                if flag:
                    replanned_after_flag.append(bool(st.get("replanned")) or st is ex.steps[-1])
        by_kind[fk] = {"utility": _rate(util), "sensed": _rate(sensed), "either": _rate(either),
                       "loop_flagged": _rate(loop_flag), "rejected": rejected,
                       "median_deviation": float(np.median(short)) if short
                       else float("nan"),
                       # the cloth world's overlap of the fold made with the fold planned
                       "iou_missed": sorted(iou_missed), "iou_detected": sorted(iou_hit)}
    clean = calib + held
    clean_iou = [st["actuator"]["outline_iou_expected"] for ex in clean for st in ex.done]
    fig5 = {a: agreement(step_gains(clean, a)) for a in ("plan", "one-step", "expected")}
    # the step's prediction ("predicted") is made from the state seen just before the fold
    # (ExecuteSettings.predict="observed"); the plan's own, made at the last (re-)plan:
    own = [(st.get("plan_prediction") or st["predicted"])["gain"] for ex in clean
           for st in ex.done]
    fig5["plan's own"] = agreement([replace(g, predicted=float(p)) for g, p in
                                    zip(step_gains(clean), own)])
    per_kind = {}
    for k in kinds:
        name = k.split(":", 1)[-1]
        mine = [ex for ex in clean if ex.garment["kind"] == name]
        per_kind[name] = agreement([g for g in step_gains(mine)])
        per_kind[name]["expected_r"] = agreement(step_gains(mine, "expected"))["pearson_r"]
        fa = [_flagged(st, threshold, False) for ex in held if ex.garment["kind"] == name
              for st in ex.done if st["actuator"]["completed"]]
        per_kind[name].update(runs=len(mine), no_steps=sum(1 for ex in mine if not ex.done),
                              end=sorted({ex.end["reason"] for ex in mine if not ex.done}),
                              false_alarms=_rate(fa))
    # per execution: the sum of its steps' predicted gains against the sum of actual ones
    pp = np.array([(sum(st["predicted"]["gain"] for st in ex.done),
                    sum(st["observed"]["gain"] for st in ex.done))
                   for ex in clean if ex.done]).reshape(-1, 2)
    written = None
    if plot:
        written = str(gain_figure(step_gains(clean), plot, title=(
            f"Robot, closed loop, fault-free: {fig5['plan']['n']} steps on {len(clean)} "
            f"executions, r {_fmt(fig5['plan']['pearson_r'])}")))
    per_step = [t / n for t, n in t_exec if n]
    t_exec = t_exec or [(float("nan"), None)]
    all_faulty = [ex for runs in faulty.values() for ex in runs]
    return {"threshold": threshold, "min_iou_fault_free": min(clean_iou) if clean_iou else None,
            "calibration_steps": sum(len(ex.done) for ex in calib),
            "false_alarms": false_alarms, "held_out_steps": len(held_steps),
            "held_out_not_completed": real_faults,
            "false_alarms_faulty_runs": _rate(clean_in_faulty),
            "by_kind": by_kind, "replanned_after_flag": float(np.mean(replanned_after_flag))
            if replanned_after_flag else float("nan"),
            "figure5": fig5, "figure5_per_kind": per_kind, "plot": written,
            "per_plan": {"n": len(pp), "pearson_r": float(np.corrcoef(pp.T)[0, 1])
                         if len(pp) > 2 else None,
                         "mae": float(np.mean(np.abs(pp[:, 0] - pp[:, 1]))) if len(pp) else None},
            "executions": len(clean) + len(all_faulty),
            "median_execution_s": statistics.median(t for t, _ in t_exec),
            "median_step_s": statistics.median(per_step) if per_step else float("nan"),
            "final_utility_clean": statistics.median(ex.totals["utility_final"] for ex in clean),
            "final_utility_faulty": statistics.median(ex.totals["utility_final"]
                                                      for ex in all_faulty)
            if all_faulty else None}


def end_to_end(utility, operators, seed):
    """A t-shirt planned from what the camera sees, grounded and executed on the robot
    step by step (closed loop, each plan checked by unified-planning), perceived, and the
    execution narrated (``what``): wall seconds."""
    from deductive_fold.narrator import what

    t0 = time.perf_counter()
    cloth, garment = lay_out("t-shirt", seed)
    with RobotActuator(seed=seed) as robot:
        ex = execute(utility, operators, cloth, garment=garment, actuator=robot,
                     observer=CameraObserver(seed=seed))
    t1 = time.perf_counter()
    text = what(ex).text
    t2 = time.perf_counter()
    return {"seconds": t2 - t0, "narrate_seconds": t2 - t1, "steps": len(ex.done),
            "sentences": len(text.splitlines())}


def loop_rows(lp):
    f5 = lp["figure5"]
    pp = lp["per_plan"]

    def pct(d):
        return f"{100 * d['rate']:.1f}% ({d['hits']}/{d['n']})" if d["n"] else "- (0 steps)"

    fa = lp["false_alarms"]
    rows = [["predicted vs actual gain per step, fault-free closed loop (step's prediction)",
             "r >= 0.8", f"r {_fmt(f5['plan']['pearson_r'])}, MAE {f5['plan']['mae']:.3f}, "
                         f"{f5['plan']['n']} steps"],
            ["  ... the plan's own prediction (made at the last plan)", "",
             f"r {_fmt(f5.get(OWN, f5['plan'])['pearson_r'])}, "
             f"MAE {f5.get(OWN, f5['plan'])['mae']:.3f}"],
            ["  ... one step from the observed state", "",
             f"r {_fmt(f5['one-step']['pearson_r'])}, MAE {f5['one-step']['mae']:.3f}"],
            ["  ... the fold as the robot planned it (expected)", "",
             f"r {_fmt(f5['expected']['pearson_r'])}, MAE {f5['expected']['mae']:.4f}"],
            ["  ... per execution (sum of its steps, plan vs actual)", "",
             f"r {_fmt(pp['pearson_r'])}, MAE {_fmt(pp['mae'])}, {pp['n']} executions"],
            ["false alarms, held-out fault-free runs (utility deviation)", "<= 5%",
             pct(fa["utility"])],
            ["  ... (robot's own sensing; either)", "<= 5%",
             f"{pct(fa['sensed'])}; {pct(fa['either'])}"],
            ["false alarms, fault-free steps of faulty runs (utility)", "<= 5%",
             pct(lp["false_alarms_faulty_runs"])]]
    for rf in lp.get("held_out_not_completed", []):
        rows.append([f"  (not counted: {rf['kind']} seed {rf['seed']} step {rf['step']}, no "
                     "fault injected, not completed)", "flagged",
                     f"{'flagged' if rf['flagged'] else 'NOT flagged'}: {rf['sensed'] or '-'}; "
                     f"deviation {rf['deviation']:.2f}, IoU {rf['outline_iou_expected']:.2f}"])
    for kind, d in lp["by_kind"].items():
        extra = f"; {d['rejected']} more not groundable" if d["rejected"] else ""
        rows.append([f"detected: {kind} (utility | sensed | either)", ">= 90%",
                     f"{pct(d['utility'])} | {pct(d['sensed'])} | {pct(d['either'])}{extra}"])
    rows.append(["flagged steps followed by a re-plan", "all",
                 f"{100 * lp['replanned_after_flag']:.0f}%"])
    return rows


def _fmt(v):
    return "-" if v is None or v != v else f"{v:.3f}"


def loop_models(args, bundled):
    """{effects: operator model} the loop plans with, in order (--operators,
    --effects, --refined-model)."""
    from deductive_fold.operators import load_operators

    videos = bundled if args.operators == "bundled" else load_operators(args.operators)
    models = {}
    if args.effects in ("videos", "both"):
        models["videos"] = videos
    if args.effects in ("experience", "both"):
        models["experience"] = load_operators(args.refined_model)
    return models


def model_rows(out):
    """Figure 5 of each operator model the loop planned with (--effects both)."""
    rows = []
    for key in [k for k in out if k == "loop" or k.startswith("loop_")]:
        lp = out[key]
        f5, fa = lp["figure5"], lp["false_alarms"]["either"]
        own = f5.get(OWN, f5["plan"])
        rows.append([lp.get("effects", "videos"), f5["plan"]["n"], _fmt(f5["plan"]["pearson_r"]),
                     _fmt(f5["plan"]["mae"]), _fmt(own["pearson_r"]), _fmt(own["mae"]),
                     _fmt(f5["one-step"]["pearson_r"]),
                     _fmt(f5["expected"]["pearson_r"]), _fmt(lp["per_plan"]["pearson_r"]),
                     f"{fa['hits']}/{fa['n']}", lp["plot"] or "-"])
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer samples (about a third)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", choices=("all", "motion", "loop"), default="all",
                    help="motion: IK, OMPL, steps, reach, FoldAction faults, dynamics; loop: "
                         "closed-loop executions on the robot (detection, Figure 5)")
    ap.add_argument("--plot", metavar="FILE.png",
                    help="draw Figure 5 of the fault-free closed-loop runs here")
    ap.add_argument("--calib-seeds", type=int, metavar="N",
                    help="loop: fault-free seeds (every kind) calibrating the threshold "
                         "(default 3, --quick 1)")
    ap.add_argument("--eval-seeds", type=int, metavar="N",
                    help="loop: other fault-free seeds counting false alarms (default 3, "
                         "--quick 1)")
    ap.add_argument("--fault-runs", type=int, metavar="N",
                    help="loop: runs per fault kind, the fault at rate 0.5 (default 8, "
                         "--quick 2)")
    ap.add_argument("--executions", metavar="DIR",
                    help="loop: write every execution here (deductive-fold gains "
                         "DIR/clean_*.json draws Figure 5 of the fault-free ones)")
    ap.add_argument("--threshold", type=float, metavar="T",
                    help="loop: flag under this threshold, calibrated on other runs "
                         "(e.g. robot.faults.SHORTFALL_THRESHOLD), and make no calibration runs")
    ap.add_argument("--from-executions", metavar="DIR",
                    help="loop: the figures of the executions a run with --executions DIR "
                         "wrote (the threshold calibrated on them again), running nothing")
    ap.add_argument("--operators", metavar="FILE|bundled", default="bundled",
                    help="the operator model the robot plans with (default: the bundled "
                         "videos-only one)")
    ap.add_argument("--effects", choices=("videos", "experience", "both"), default="videos",
                    help="loop: plan with the operators' effects learned from the videos "
                         "(--operators; default), refined on the cloth world's own folds "
                         "(--refined-model), or both: the whole loop with the videos' model, "
                         "then its fault-free runs (the same seeds, calibrated alike) "
                         "with the refined one, Figure 5 of each")
    ap.add_argument("--refined-model", metavar="FILE",
                    help="loop: the operator model with refined effects (`deductive-fold "
                         "operators refine` writes it), for --effects experience|both")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--report", metavar="RUN.json",
                    help="print the tables of a run saved with --json, and nothing else")
    args = ap.parse_args()
    if args.effects != "videos" and not args.refined_model:
        ap.error(f"--effects {args.effects} needs --refined-model FILE "
                 "(deductive-fold operators refine writes one)")
    if args.report:
        with open(args.report) as f:
            report(json.load(f))
        return
    q = args.quick
    if args.from_executions:
        calib, held, faulty, t_exec = saved_executions(args.from_executions)
        out = {"load_average": os.getloadavg()[0], "cores": os.cpu_count(), "seconds": 0.0,
               "loop": loop_analysis(calib, held, faulty, args.threshold, t_exec, args.plot)}
        print(json.dumps(out, indent=2)) if args.json else report(out)
        return
    from deductive_fold.domain.bundled import bundled_models

    utility, operators = bundled_models()
    try:
        models = loop_models(args, operators)
    except DeductiveFoldError as exc:
        sys.exit(f"grounding.py: {exc}")
    operators = models.get("videos", operators)
    load = os.getloadavg()[0]
    t_all = time.perf_counter()
    out = {"load_average": load, "cores": os.cpu_count()}
    with RobotScene() as scene:
        if args.only in ("all", "motion"):
            out["ik"] = ik_benchmark(scene, 100 if q else 300, args.seed)
            grounder = Grounder(scene)
            demos = random_demonstrations(2 if q else 4, "t-shirt", args.seed) \
                + random_demonstrations(1 if q else 2, "towel", args.seed) \
                + random_demonstrations(1 if q else 2, "pants", args.seed)
            legs, steps = collect_legs(grounder, demos)
            out["ompl"] = ompl_benchmark(scene, legs, args.seed)
            out["step"] = step_benchmark(scene, steps)
            out["reach"] = reach_study(grounder, n_demos=3 if q else 8, seed=args.seed)
            out["faults"] = fault_benchmark(
                scene, utility, 20 if q else 60, 6 if q else 20, args.seed,
                SHORTFALL_THRESHOLD if args.threshold is None else args.threshold)
            out["dynamics"] = dynamics_table(scene, utility, args.seed)
        if args.only in ("all", "loop"):
            def pick(v, quick, full):
                return v if v is not None else quick if q else full

            for n, (key, ops) in enumerate(models.items()):
                # the first model: the whole loop; another: its fault-free runs
                save = args.executions if n == 0 or not args.executions else \
                    os.path.join(args.executions, key)
                plot = args.plot if n == 0 or not args.plot else \
                    f"{os.path.splitext(args.plot)[0]}_{key}.png"
                lp = loop_benchmark(
                    scene, utility, ops, pick(args.calib_seeds, 1, 3),
                    pick(args.eval_seeds, 1, 3), pick(args.fault_runs, 2, 8) if n == 0 else 0,
                    args.seed, plot, progress=lambda *a, **k: print(*a, file=sys.stderr, **k),
                    save=save, threshold=args.threshold)
                lp["effects"] = key
                out["loop" if n == 0 else f"loop_{key}"] = lp
            out["end_to_end"] = end_to_end(utility, next(iter(models.values())), args.seed)
    out["seconds"] = time.perf_counter() - t_all
    if args.json:
        if "reach" in out:
            out["reach"] = [r.to_dict() for r in out["reach"]]
        print(json.dumps(out, indent=2))
        return
    report(out)


def report(out):
    """Print the tables of a run (``out`` as ``main`` makes it, or read back from --json)."""
    if out.get("reach") and isinstance(out["reach"][0], dict):
        out = {**out, "reach": [SimpleNamespace(**r) for r in out["reach"]]}
    print(f"{out['cores']} cores, load average {out['load_average']:.1f} at the start "
          f"(timings are wall-clock and shared with whatever else runs)\n")
    rows = motion_rows(out) if "ik" in out else []
    if "loop" in out:
        e2e = out.get("end_to_end")
        if e2e is not None:
            rows.append(["a t-shirt end to end: plan, ground, execute, perceive, narrate",
                         "<= 30 s", f"{e2e['seconds']:.1f} s wall ({e2e['steps']} steps; "
                                    f"narration {e2e['narrate_seconds']:.2f} s)"])
        rows += loop_rows(out["loop"])
    print(format_table(["measure", "target", "measured"], rows))
    if "faults" in out:
        print(f"\nFoldAction level: the closed loop's test (execute/detection.py) under its "
              f"deviation threshold {out['faults']['threshold']:.3f}, calibrated on "
              "closed-loop runs of other seeds")
    if "loop" in out:
        lp = out["loop"]
        cal = (f"calibrated on {lp['calibration_steps']} fault-free steps"
               if lp["calibration_steps"] else "given (--threshold)")
        print(f"closed loop: deviation threshold {lp['threshold']:.4f} {cal} "
              f"(robot.faults.SHORTFALL_THRESHOLD "
              f"= {SHORTFALL_THRESHOLD:g}); {lp['executions']} executions, median "
              f"{lp['median_execution_s']:.1f} s each ({lp['median_step_s']:.2f} s a step); "
              f"median final utility {lp['final_utility_clean']:.2f} fault-free, "
              f"{_fmt(lp['final_utility_faulty'])} with faults")
        print(format_table(["kind", "runs", "runs without a step", "steps",
                            "r (plan vs actual)", "MAE", "r (expected vs actual)",
                            "false alarms (held out)"],
                           [[k, d["runs"], f"{d['no_steps']} ({', '.join(d['end'])})"
                             if d["no_steps"] else "0", d["n"], _fmt(d["pearson_r"]),
                             _fmt(d["mae"]), _fmt(d["expected_r"]),
                             f"{d['false_alarms']['hits']}/{d['false_alarms']['n']}"]
                            for k, d in lp["figure5_per_kind"].items()]))
        print("fault kind: injected steps detected by the utility deviation | by the robot's "
              "own sensing | by either; the loop's flag; median deviation; the cloth "
              "world's overlap of each missed step's fold with the planned one")
        print(format_table(["fault", "utility", "sensed", "either", "loop flagged",
                            "not groundable", "median deviation",
                            "missed: outline IoU with the planned fold"],
                           [[fk, f"{d['utility']['hits']}/{d['utility']['n']}",
                             f"{d['sensed']['hits']}/{d['sensed']['n']}",
                             f"{d['either']['hits']}/{d['either']['n']}",
                             f"{d['loop_flagged']['hits']}/{d['loop_flagged']['n']}",
                             d["rejected"], f"{d['median_deviation']:.3f}",
                             " ".join(f"{v:.2f}" for v in d["iou_missed"]) or "-"]
                            for fk, d in lp["by_kind"].items()]))
        print(f"(fault-free steps: outline IoU with the planned fold >= "
              f"{_fmt(lp['min_iou_fault_free'])})")
        if lp["plot"]:
            print(f"Figure 5 -> {lp['plot']}")
        if any(k.startswith("loop_") for k in out):
            print("\npredicted vs actual gain per step, fault-free runs, per operator model "
                  "(the same seeds): the step's prediction (from the state seen before it), "
                  "the plan's own, one step from the observed state, the fold as planned "
                  "(expected), per execution")
            print(format_table(["effects", "steps", "r (step)", "MAE (step)", "r (plan's own)",
                                "MAE (plan's own)", "r (one step)",
                                "r (expected)", "r (per execution)", "false alarms",
                                "Figure 5"], model_rows(out)))
    if "reach" in out:
        print("\nsteps grounded per garment kind (full IK, collisions, OMPL legs)")
        print(format_table(["kind", "steps", "grounded", "share", "failures"],
                           [[r.kind, r.steps, r.grounded, f"{100 * r.share:.1f}%",
                             ", ".join(f"{k}: {v}" for k, v in r.failures.items()) or "-"]
                            for r in out["reach"]]))
    if "dynamics" in out:
        print("\nFluent Dynamics, sleeves-half-third-half t-shirt: dV/da = dV/dF dF/du du/da")
        print(format_table(["step", "arms", "|dV/da|", "most sensitive joint", "dV/dq",
                            "costliest placement", "dV per cm"],
                           [[d["step"], "+".join(d["arms"]), f"{d['norm_dV_da']:.3f}",
                             d["joint"], f"{d['dV_dq']:+.3f}", d["placement"],
                             f"{d['dV_per_cm']:+.4f}"] for d in out["dynamics"]]))
    print(f"\n{out['seconds']:.0f} s in all")


def motion_rows(out):
    ik, ompl, step, reach, faults = (out[k] for k in ("ik", "ompl", "step", "reach", "faults"))
    o1, o2 = (ompl.get(k, ompl.get(str(k))) for k in (1, 2))    # str: read back from JSON
    worst = min(reach, key=lambda r: r.share)
    rows = [
        ["IK per solve (median)", "<= 2 ms", f"{ik['median_ms']:.2f} ms (p90 {ik['p90_ms']:.1f})"],
        ["IK success, reachable targets, restarts", ">= 99%",
         f"{100 * ik['success']:.1f}% of {ik['targets']} "
         f"(first start {100 * ik['first_start']:.1f}%)"],
        ["OMPL single-arm leg (median plan)", "<= 0.1 s",
         f"{o1['median_plan_s']:.3f} s (+{o1['median_simplify_s']:.3f} s simplify), "
         f"{o1['legs']} legs"],
        ["OMPL single-arm legs solved", ">= 98%", f"{100 * o1['solved']:.1f}%"],
        ["OMPL two-arm leg (median plan)", "<= 0.2 s",
         f"{o2['median_plan_s']:.3f} s (+{o2['median_simplify_s']:.3f} s simplify), "
         f"{o2['legs']} legs"],
        ["OMPL two-arm legs solved", ">= 98%", f"{100 * o2['solved']:.1f}%"],
        ["fold step grounded + executed (median)", "<= 1 s",
         f"{step['median_s']:.2f} s wall, {step['median_cpu_s']:.2f} s CPU (grounding "
         f"{step['median_ground_s']:.2f} s; {step['median_motion_s']:.1f} s of motion "
         f"simulated), {step['steps']} steps"],
        ["steps grounded, worst kind", ">= 95%", f"{100 * worst.share:.1f}% ({worst.kind})"],
        ["ideal vs executed fold's gain, fault-free (FoldAction level, same frame)", "",
         f"r {faults['pearson_r']:.3f}, MAE {faults['mae']:.3f}"],
    ]
    fk = faults["by_kind"]

    def share(r):
        return f"{r['hits']}/{r['n']}"

    none = fk["none"]
    rows.append(["false alarms on fault-free folds (FoldAction level, the loop's test)",
                 "<= 5%", f"{100 * none['either']['rate']:.1f}%: {share(none['either'])} "
                          f"(utility {share(none['utility'])}, sensed {share(none['sensed'])})"
                 + (f"; {len(none['not_completed'])} not completed, apart"
                    if none.get("not_completed") else "")])
    for kind in FAULT_KINDS:
        d = fk[kind]
        cannot = d["not_grounded"]
        rows.append([f"detected (FoldAction level): {kind}", ">= 90%",
                     f"{100 * d['either']['rate']:.0f}%: {share(d['either'])} (utility "
                     f"{share(d['utility'])}, sensed {share(d['sensed'])}; median "
                     f"deviation {d['median_doubt']:.2f}"
                     + (f"; {cannot} not groundable" if cannot else "") + ")"])
    return rows


if __name__ == "__main__":
    main()

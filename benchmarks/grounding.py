"""Grounding fold steps on the two-arm robot: IK, OMPL legs, a whole step, reach per
garment kind, fault detection at the FoldAction level, and Fluent Dynamics of a t-shirt.
Prints the table of issue 12's targets that can be measured without a planner in the loop.

    python benchmarks/grounding.py [--quick] [--seed 0] [--json]

Timings are wall-clock on this machine (a step also in CPU seconds); when other work
shares its cores (the load average is printed) wall-clock times are inflated accordingly.
"""

import argparse
import json
import os
import statistics
import time

import numpy as np

from deductive_fold.errors import GroundingError
from deductive_fold.execute import CameraObserver, ExecuteSettings, execute, lay_out
from deductive_fold.execute.figures import agreement, gain_figure, step_gains
from deductive_fold.execute.robot import RobotActuator
from deductive_fold.robot.dynamics import fluent_dynamics
from deductive_fold.robot.execution import Executor
from deductive_fold.robot.faults import (
    FAULT_KINDS,
    SHORTFALL_THRESHOLD,
    FaultInjector,
    calibrate_threshold,
    flagged,
    fold_trial,
    hands_per_move,
)
from deductive_fold.robot.grounding import Grounder
from deductive_fold.robot.ik import IKSolver
from deductive_fold.robot.motion import MotionPlanner
from deductive_fold.robot.observe import Observer
from deductive_fold.robot.reach import reach_study, user_garments
from deductive_fold.robot.scene import ARMS, RobotScene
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
            planner = MotionPlanner(scene, seed=seed + k + 1, straight_first=False)
            w = leg.path.waypoints
            try:
                path = planner.plan(leg.arms, w[0], w[-1])
                solved += 1
                times.append(path.stats.plan_seconds)
                simp.append(path.stats.simplify_seconds)
            except GroundingError:
                pass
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


def fault_benchmark(scene, utility, n_clean, n_fault, seed):
    """Calibrate the shortfall threshold on fault-free folds, then count false alarms on
    other fault-free folds and detections per fault kind (FoldAction level: predicted =
    the ideal fold observed, actual = the executed fold observed)."""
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
                          seed=seed * 1000 + i)

    calib = [trial(i, None) for i in range(n_clean)]
    threshold = calibrate_threshold([t.shortfall for t in calib])
    clean = [trial(n_clean + i, None) for i in range(n_clean)]
    rows = {"none": clean}
    start = 2 * n_clean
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
        flags = [flagged(t.predicted, t.actual, threshold) for t in trials]
        table[kind] = {"trials": len(trials), "flagged": float(np.mean(flags)) if flags else 0.0,
                       "median_shortfall": float(np.median([t.shortfall for t in trials]))
                       if trials else float("nan"),
                       "not_grounded": sum(1 for t in trials if t.error)}
    pred = np.array([t.predicted for t in calib + clean])
    act = np.array([t.actual for t in calib + clean])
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
              "outline:apron", "outline:dress")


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


def _shortfalls(executions):
    return [s["expected"]["gain"] - s["observed"]["gain"] for ex in executions for s in ex.done]


def loop_benchmark(scene, utility, operators, n_seeds, n_faulty, seed, plot=None):
    """Closed-loop executions on the robot: fault-free runs of every kind (half calibrate
    the shortfall threshold, the other half count false alarms), then runs with injected
    faults (rate 0.5) under that threshold: detection per fault kind, re-plans, Figure 5."""
    import tempfile

    kinds = list(LOOP_KINDS)
    with tempfile.TemporaryDirectory() as tmp:
        runs = [(k, seed + s) for s in range(n_seeds) for k in kinds]
        calib, held, t_exec = [], [], []
        for i, (k, s) in enumerate(runs):
            t0 = time.perf_counter()
            ex = robot_execution(scene, utility, operators, k, s, tmp)
            t_exec.append((time.perf_counter() - t0, len(ex.done)))
            (calib if i % 2 == 0 else held).append(ex)
        # the loop flags a step off its expected gain either way (execute/loop.py)
        threshold = calibrate_threshold(np.abs(_shortfalls(calib)))
        false_alarms = [abs(sf) > threshold for sf in _shortfalls(held)]
        short_only = [sf > threshold for sf in _shortfalls(held)]
        # each run its own fault seed: the faults are drawn per step number
        faulty = [robot_execution(scene, utility, operators, kinds[i % len(kinds)],
                                  seed + 1000 + i, tmp, threshold=threshold,
                                  faults=FaultInjector(rate=0.5, seed=seed + 100 + i))
                  for i in range(n_faulty)]
    by_kind = {k: {"steps": 0, "flagged": 0, "short": 0, "rejected": 0} for k in FAULT_KINDS}
    clean_in_faulty, replanned_after_flag = [], []
    for ex in faulty:
        for st in ex.steps:
            info = st.get("actuator") or {}
            if st["status"] == "rejected":
                kind = next((f["kind"] for f in ex.actuator["injected"]
                             if f["step"] == st["index"]), None)
                if kind:
                    by_kind[kind]["rejected"] += 1
                continue
            f = info.get("fault_injected")
            flag = st["detection"]["flagged"]
            if f is None:
                clean_in_faulty.append(flag)
                continue
            by_kind[f["kind"]]["steps"] += 1
            by_kind[f["kind"]]["flagged"] += int(flag)
            by_kind[f["kind"]]["short"] += int(st["detection"]["shortfall"] > threshold)
            if flag:
                replanned_after_flag.append(bool(st.get("replanned")) or st is ex.steps[-1])
    clean = calib + held
    # the same detector offline with the plan's (or the one-step) prediction instead of
    # the robot's expected fold: why the loop compares with what the fold should have made
    offline = {}
    for against, part in (("plan", "predicted"), ("one-step", "one_step")):
        def short(ex_list, part=part):
            return [(s, s[part]["gain"] - s["observed"]["gain"]) for ex in ex_list
                    for s in ex.done]
        thr = calibrate_threshold([v for _, v in short(calib)])
        fa = [v > thr for _, v in short(held)]
        hit = [v > thr for s, v in short(faulty)
               if (s.get("actuator") or {}).get("fault_injected")]
        offline[against] = {"threshold": thr, "false_alarms": float(np.mean(fa)),
                            "detected": float(np.mean(hit)) if hit else float("nan"),
                            "faulty_steps": len(hit)}
    fig5 = {a: agreement(step_gains(clean, a)) for a in ("plan", "one-step", "expected")}
    per_kind = {}
    for k in kinds:
        name = k.split(":", 1)[-1]
        per_kind[name] = agreement([g for g in step_gains(clean) if g.kind == name])
        mine = [ex for ex in clean if ex.garment["kind"] == name]
        per_kind[name].update(runs=len(mine), no_steps=sum(1 for ex in mine if not ex.done),
                              end=sorted({ex.end["reason"] for ex in mine if not ex.done}))
    written = None
    if plot:
        written = str(gain_figure(step_gains(clean), plot, title=(
            f"Robot, closed loop, fault-free: {fig5['plan']['n']} steps on {len(clean)} "
            f"garments, r {fig5['plan']['pearson_r']:.2f}")))
    per_step = [t / n for t, n in t_exec if n]
    return {"threshold": threshold, "calibration_steps": len(_shortfalls(calib)),
            "false_alarms": float(np.mean(false_alarms)) if false_alarms else float("nan"),
            "held_out_steps": len(false_alarms),
            "false_alarms_short_only": float(np.mean(short_only)) if short_only else float("nan"),
            "false_alarms_faulty_runs": float(np.mean(clean_in_faulty))
            if clean_in_faulty else float("nan"),
            "clean_steps_faulty_runs": len(clean_in_faulty),
            "by_kind": by_kind, "replanned_after_flag": float(np.mean(replanned_after_flag))
            if replanned_after_flag else float("nan"),
            "figure5": fig5, "figure5_per_kind": per_kind, "plot": written,
            "offline": offline,
            "executions": len(clean) + len(faulty),
            "median_execution_s": statistics.median(t for t, _ in t_exec),
            "median_step_s": statistics.median(per_step) if per_step else float("nan"),
            "final_utility_clean": statistics.median(ex.totals["utility_final"] for ex in clean),
            "final_utility_faulty": statistics.median(ex.totals["utility_final"]
                                                      for ex in faulty) if faulty else None}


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
    rows = [["predicted vs actual gain per step, fault-free closed loop (plan)", "r >= 0.8",
             f"r {_fmt(f5['plan']['pearson_r'])}, MAE {f5['plan']['mae']:.3f}, "
             f"{f5['plan']['n']} steps"],
            ["  ... one step from the observed state", "",
             f"r {_fmt(f5['one-step']['pearson_r'])}, MAE {f5['one-step']['mae']:.3f}"],
            ["  ... the fold as the robot planned it (expected)", "",
             f"r {_fmt(f5['expected']['pearson_r'])}, MAE {f5['expected']['mae']:.4f}"],
            ["false alarms, held-out fault-free runs", "<= 5%",
             f"{100 * lp['false_alarms']:.1f}% of {lp['held_out_steps']} steps"],
            ["false alarms, fault-free steps of faulty runs", "<= 5%",
             f"{100 * lp['false_alarms_faulty_runs']:.1f}% of {lp['clean_steps_faulty_runs']}"]]
    for kind, d in lp["by_kind"].items():
        extra = f"; {d['rejected']} more not groundable (rejected)" if d["rejected"] else ""
        share = f"{100 * d['flagged'] / d['steps']:.0f}%" if d["steps"] else "-"
        rows.append([f"detected in the loop: {kind}", ">= 90%",
                     f"{share} of {d['steps']}{extra} ({d['short']} by a shortfall alone)"])
    rows.append(["flagged steps followed by a re-plan", "all",
                 f"{100 * lp['replanned_after_flag']:.0f}%"])
    for against, d in lp["offline"].items():
        rows.append([f"  (offline: shortfall from the {against} prediction instead)", "",
                     f"detects {100 * d['detected']:.0f}% of {d['faulty_steps']} faulty steps, "
                     f"{100 * d['false_alarms']:.0f}% false alarms (threshold "
                     f"{d['threshold']:.2f})"])
    return rows


def _fmt(v):
    return "-" if v is None else f"{v:.3f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer samples (about a third)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", choices=("all", "motion", "loop"), default="all",
                    help="motion: IK, OMPL, steps, reach, FoldAction faults, dynamics; loop: "
                         "closed-loop executions on the robot (detection, Figure 5)")
    ap.add_argument("--plot", metavar="FILE.png",
                    help="draw Figure 5 of the fault-free closed-loop runs here")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    q = args.quick
    from deductive_fold.domain.bundled import bundled_models

    utility, operators = bundled_models()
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
            out["faults"] = fault_benchmark(scene, utility, 10 if q else 30, 6 if q else 20,
                                            args.seed)
            out["dynamics"] = dynamics_table(scene, utility, args.seed)
        if args.only in ("all", "loop"):
            out["loop"] = loop_benchmark(scene, utility, operators, 1 if q else 2,
                                         6 if q else 16, args.seed, args.plot)
            out["end_to_end"] = end_to_end(utility, operators, args.seed)
    out["seconds"] = time.perf_counter() - t_all
    if args.json:
        if "reach" in out:
            out["reach"] = [r.to_dict() for r in out["reach"]]
        print(json.dumps(out, indent=2))
        return
    print(f"{os.cpu_count()} cores, load average {load:.1f} at the start "
          f"(timings are wall-clock and shared with whatever else runs)\n")
    rows = motion_rows(out) if "ik" in out else []
    if "loop" in out:
        e2e = out["end_to_end"]
        rows.append(["a t-shirt end to end: plan, ground, execute, perceive, narrate",
                     "<= 30 s", f"{e2e['seconds']:.1f} s wall ({e2e['steps']} steps; "
                                f"narration {e2e['narrate_seconds']:.2f} s)"])
        rows += loop_rows(out["loop"])
    print(format_table(["measure", "target", "measured"], rows))
    if "faults" in out:
        print(f"\nshortfall threshold {out['faults']['threshold']:.3f} at the FoldAction level "
              "(95% quantile of fault-free folds' predicted minus actual utility gain)")
    if "loop" in out:
        lp = out["loop"]
        print(f"closed loop: shortfall threshold {lp['threshold']:.4f} calibrated on "
              f"{lp['calibration_steps']} fault-free steps (robot.faults.SHORTFALL_THRESHOLD "
              f"= {SHORTFALL_THRESHOLD:g}); {lp['executions']} executions, median "
              f"{lp['median_execution_s']:.1f} s each ({lp['median_step_s']:.2f} s a step); "
              f"median final utility {lp['final_utility_clean']:.2f} fault-free, "
              f"{lp['final_utility_faulty']:.2f} with faults")
        print(format_table(["kind", "runs", "runs without a step", "steps",
                            "r (plan vs actual)", "MAE"],
                           [[k, d["runs"], f"{d['no_steps']} ({', '.join(d['end'])})"
                             if d["no_steps"] else "0", d["n"], _fmt(d["pearson_r"]),
                             "-" if d["mae"] is None else f"{d['mae']:.3f}"]
                            for k, d in lp["figure5_per_kind"].items()]))
        if lp["plot"]:
            print(f"Figure 5 -> {lp['plot']}")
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
    o1, o2 = ompl[1], ompl[2]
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
        ["predicted vs actual gain, fault-free (FoldAction level)", "r >= 0.8",
         f"r {faults['pearson_r']:.3f}, MAE {faults['mae']:.3f}"],
    ]
    fk = faults["by_kind"]
    rows.append(["false alarms on fault-free folds (FoldAction level)", "<= 5%",
                 f"{100 * fk['none']['flagged']:.1f}% of {fk['none']['trials']}"])
    for kind in FAULT_KINDS:
        cannot = fk[kind]["not_grounded"]
        rows.append([f"detected (FoldAction level): {kind}", ">= 90%",
                     f"{100 * fk[kind]['flagged']:.0f}% of {fk[kind]['trials']} "
                     f"(median shortfall {fk[kind]['median_shortfall']:.2f}"
                     + (f"; {cannot} not groundable" if cannot else "") + ")"])
    return rows


if __name__ == "__main__":
    main()

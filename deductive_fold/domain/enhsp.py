"""Solve a folding problem with ENHSP through unified-planning's OneshotPlanner.

ENHSP (the ``up-enhsp`` package) is a Java program: it needs a Java 17 (or newer) runtime
on PATH. ``check_enhsp`` says in one line what is missing; ``solve`` always passes a hard
time limit (UP kills the planner's process when it is up).
"""

import functools
import re
import shutil
import subprocess
import time
from dataclasses import dataclass, field

from ..errors import DeductiveFoldError
from .problem import GOAL_TOLERANCE

JAVA_HINT = ("install a Java 17 runtime (Debian/Ubuntu: apt-get install openjdk-17-jre-headless; "
             "`make setup` does it)")
ENHSP_HINT = "install ENHSP for unified-planning: pip install up-enhsp (in the project's .venv)"
ENGINES = ("enhsp", "enhsp-opt")
# ENHSP's own defaults (greedy best-first on h_add) without its AIBR preprocessing: the
# interval relaxation declares the domain's state-dependent assign effects
# ``(assign f (+ c (* k f)))`` unsolvable before searching (checked on every test video),
# and the search itself handles them exactly.
ENHSP_PARAMS = {"enhsp": "-dap -h hadd -s gbfs"}


class PlannerUnavailable(DeductiveFoldError):
    """The planning engine (ENHSP or the Java it runs on) is not installed."""


@functools.lru_cache(maxsize=8)
def _java_major(java):
    try:
        out = subprocess.run([java, "-version"], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise PlannerUnavailable(f"ENHSP needs Java, but {java} -version failed ({exc}); "
                                 f"{JAVA_HINT}") from None
    m = re.search(r'version "(\d+)(?:\.(\d+))?', out.stderr + out.stdout)
    if not m:
        raise PlannerUnavailable(f"ENHSP needs Java 17, but {java} does not report a version; "
                                 f"{JAVA_HINT}")
    major = int(m.group(1))
    return int(m.group(2)) if major == 1 and m.group(2) else major   # "1.8" -> 8


def check_enhsp(engine="enhsp"):
    """Raise PlannerUnavailable (one line: what to install) unless ENHSP can run."""
    if engine not in ENGINES:
        raise PlannerUnavailable(f"unknown engine {engine!r} (choose from {', '.join(ENGINES)})")
    java = shutil.which("java")
    if java is None:
        raise PlannerUnavailable(f"ENHSP needs Java, and no `java` is on PATH; {JAVA_HINT}")
    major = _java_major(java)
    if major < 17:
        raise PlannerUnavailable(f"ENHSP needs Java 17 or newer, {java} is Java {major}; "
                                 f"{JAVA_HINT}")
    try:
        import up_enhsp  # noqa: F401
    except ImportError:
        raise PlannerUnavailable(f"the ENHSP engine is not installed; {ENHSP_HINT}") from None
    from unified_planning.shortcuts import get_environment
    if engine not in get_environment().factory.engines:
        raise PlannerUnavailable(f"unified-planning does not know the engine {engine!r}; "
                                 f"{ENHSP_HINT}")
    return java


@dataclass
class SolveResult:
    status: str                   # solved, unsolvable, timeout, error
    plan: list                    # operator names, in order (empty unless solved)
    actions: list                 # the plan's actions as text, e.g. "fold_half_h(shirt)"
    seconds: float                # wall time of the planner call
    engine: str
    message: str = ""
    states: list = field(default_factory=list)   # exact states along the plan (dicts)

    @property
    def solved(self):
        return self.status == "solved"

    def to_dict(self):
        return {"status": self.status, "plan": self.plan, "actions": self.actions,
                "seconds": self.seconds, "engine": self.engine, "message": self.message,
                "states": [{k: float(v) for k, v in s.items()} for s in self.states]}


def solve(folding_problem, timeout=10.0, engine="enhsp"):
    """Solve a FoldingProblem with ENHSP (``engine``: "enhsp" satisficing, "enhsp-opt"
    optimal in plan length) under a hard ``timeout`` in seconds."""
    from unified_planning.engines import PlanGenerationResultStatus as S
    from unified_planning.shortcuts import OneshotPlanner, get_environment

    if not (timeout and timeout > 0):
        raise DeductiveFoldError(f"a solve needs a time limit > 0 s, got {timeout}")
    check_enhsp(engine)
    env = get_environment()
    env.credits_stream = None      # no engine banner on stdout
    problem = folding_problem.problem
    t0 = time.perf_counter()
    params = {"params": ENHSP_PARAMS[engine]} if engine in ENHSP_PARAMS else {}
    with OneshotPlanner(name=engine, params=params) as planner:
        res = planner.solve(problem, timeout=float(timeout))
    seconds = time.perf_counter() - t0
    status = {S.SOLVED_SATISFICING: "solved", S.SOLVED_OPTIMALLY: "solved",
              S.UNSOLVABLE_PROVEN: "unsolvable", S.UNSOLVABLE_INCOMPLETELY: "unsolvable",
              S.TIMEOUT: "timeout", S.MEMOUT: "error", S.INTERNAL_ERROR: "error",
              S.UNSUPPORTED_PROBLEM: "error"}.get(res.status, "error")
    message = ""
    if status == "error":
        logs = " ".join(" ".join(m.message.split()) for m in res.log_messages or [] if m.message)
        message = f"{res.status.name}: {logs[-300:]}" if logs else res.status.name
    elif status == "timeout":
        message = f"no plan within {timeout:g} s"
    plan, actions, states = [], [], []
    if status == "solved" and res.plan is not None:
        for ai in res.plan.actions:
            plan.append(folding_problem.operator_name(ai.action.name))
            actions.append(str(ai))
        states = folding_problem.simulate(plan)
    return SolveResult(status, plan, actions, seconds, engine, message, states)


def video_task(model, table, video, tolerance=GOAL_TOLERANCE, fluents="agreeing", digits=4):
    """The FoldingProblem "from video's initial state, reach a box around its final state"."""
    from .problem import build_problem, goal_box, state_of_video

    rows = table.rows_of(video)
    start = state_of_video(table, (video, int(table.frames[rows[0]])), model)
    final = state_of_video(table, (video, int(table.frames[rows[-1]])), model)
    return build_problem(model, start, goal_box(model, final, tolerance, fluents),
                         name=f"fold_video_{int(video)}", digits=digits)


def solve_videos(model, table, videos, tolerance=GOAL_TOLERANCE, fluents="agreeing", timeout=30.0,
                 engine="enhsp", progress=False):
    """Solve each video's task (``video_task``) with ENHSP; one row per video with status,
    plan, plan length, demonstrated length and seconds."""
    from tqdm import tqdm

    check_enhsp(engine)
    rows = []
    for v in tqdm(list(videos), desc="ENHSP", disable=not progress, leave=False):
        fp = video_task(model, table, v, tolerance, fluents)
        res = solve(fp, timeout=timeout, engine=engine)
        reached = bool(res.solved and fp.goal.contains(
            [float(res.states[-1][n]) for n in model.fluent_names], model.fluent_names))
        rows.append({"video": int(v), "status": res.status, "plan": res.plan,
                     "plan_length": len(res.plan) if res.solved else None,
                     "demonstrated_length": len(table.rows_of(v)) - 1,
                     "goal_reached": reached, "seconds": res.seconds, "message": res.message})
    return rows

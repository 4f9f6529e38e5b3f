"""WHAT: fold primitives grounded on a simulated two-arm robot and executed.

    scene = RobotScene()                           # two Pandas on overhead rails, p.DIRECT
    step = Grounder(scene).ground(cloth, action)   # FoldAction -> poses, IK, OMPL legs
    done = Executor(scene).execute(step, cloth)    # pybullet replay; done.after is the cloth
    write_grounded_plan("grounded.json", [step_record(0, step, cloth, done)], scene.layout)

Modules: ``scene`` (layout, pybullet world, collisions), ``ik`` (pinocchio CLIK),
``motion`` (OMPL legs, time law), ``grounding`` (moves, arms, rails, legs), ``execution``
(replay, pinch, fold the cloth world), ``spaces`` (actuator and union space),
``dynamics`` (dV/da chain), ``faults`` (injection, calibration, detection), ``observe``
(render + extract in memory), ``artifact`` (grounded-plan JSON), ``pictures`` (PNGs),
``reach`` (how many steps can be grounded). pinocchio, OMPL and pybullet are imported
only by the modules that need them.
"""

from .artifact import read_grounded_plan, step_record, write_grounded_plan
from .execution import ExecutedStep, Executor
from .faults import FAULT_KINDS, FaultInjector, StepFault, calibrate_threshold
from .grounding import GroundedStep, Grounder
from .scene import ARMS, Layout, RobotScene

__all__ = ["ARMS", "FAULT_KINDS", "ExecutedStep", "Executor", "FaultInjector",
           "GroundedStep", "Grounder", "Layout", "RobotScene", "StepFault",
           "calibrate_threshold", "read_grounded_plan", "step_record",
           "write_grounded_plan"]

"""The closed loop (DESIGN.md's ``execute``): plan -> map each step to a fold primitive ->
act -> perceive -> compare -> re-plan; and the one mapping from operators to folds.

    from deductive_fold.execute import choose_fold, execute, lay_out, load_execution
    cloth, garment = lay_out("t-shirt", seed=3)
    ex = execute(utility, operators, cloth, garment=garment)
    ex.save("execution.json")
"""

from .actuator import ActResult, ClothWorldActuator  # noqa: F401
from .loop import ExecuteSettings, execute, lay_out  # noqa: F401
from .mapping import FoldChoice, FoldFamily, NoFoldPrimitive, choose_fold, fold_family  # noqa: F401
from .record import Execution, load_execution  # noqa: F401
from .sensing import CameraObserver, Seen  # noqa: F401

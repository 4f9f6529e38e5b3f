"""The closed loop (DESIGN.md's ``execute``): plan -> map each step to a fold primitive ->
act -> perceive -> compare -> re-plan; and the one mapping from operators to folds.

    from deductive_fold.execute import choose_fold, execute, lay_out, load_execution
    cloth, garment = lay_out("t-shirt", seed=3)
    ex = execute(utility, operators, cloth, garment=garment)
    ex.save("execution.json")
"""

from ..lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    ".actuator": ["ActResult", "ClothWorldActuator"],
    ".loop": ["execute", "lay_out"],
    ".mapping": ["FoldChoice", "FoldFamily", "NoFoldPrimitive", "choose_fold", "fold_family"],
    ".settings": ["ExecuteSettings"],
    ".record": ["Execution", "load_execution"],
    ".sensing": ["CameraObserver", "Seen"],
})

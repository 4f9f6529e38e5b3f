"""The robot's own experience in the cloth world, for refining the operators' effects.

``gather`` runs the closed loop (``loop.execute``) with the given models on training
garments -- by default ``TRAINING_GARMENTS``: the mix of kinds of the faithfulness
benchmark on seeds of their own (1000 and up), disjoint from the benchmark's and the
examples' -- and ``from_executions`` turns executions into an ``operators.refine.Experience``
(the done steps: operator, fluents observed before and after, the garment's flat extents).
``operators.refine.refine_effects`` then refits the effects on it:

    executions = gather(utility, operators)
    refined = refine_effects(operators, from_executions(executions, operators))

The experience-refined model is an extension of the paper's, labelled as such; the models
learned from the videos alone stay the default.
"""

import numpy as np

from ..domain.garment import GarmentFacts
from ..errors import DataError
from ..operators.refine import Experience

KINDS = ("long-sleeve-shirt", "shorts", "pants", "towel", "skirt")
TRAINING_SEED = 1000
# 20 t-shirts (every other one laid and folded with a person's imprecision), 3 of each
# other kind: the benchmark's mix, on seeds 1000 and up
TRAINING_GARMENTS = tuple([("t-shirt", TRAINING_SEED + i, i % 2 == 1) for i in range(20)]
                          + [(k, TRAINING_SEED + i, False) for k in KINDS for i in range(3)])


def gather(utility, operators, garments=TRAINING_GARMENTS, planner=None, demonstrations=None,
           progress=False):
    """Execution documents (dicts) of the closed loop on each (kind, seed, jitter) of
    ``garments``, planned with ``utility`` and ``operators`` and seen by the camera."""
    from tqdm.auto import tqdm

    from .actuator import ClothWorldActuator
    from .loop import execute, lay_out
    from .sensing import CameraObserver
    from .settings import ExecuteSettings

    out = []
    for kind, seed, jitter in tqdm(garments, desc="experience", unit="garment", leave=False,
                                   disable=None if progress else True):
        cloth, garment = lay_out(kind, seed, jitter)
        ex = execute(utility, operators, cloth, planner=planner, demonstrations=demonstrations,
                     garment=garment, settings=ExecuteSettings(validate=False),
                     actuator=ClothWorldActuator(jitter=jitter, seed=seed),
                     observer=CameraObserver(seed=seed))
        out.append(ex.to_dict())
    return out


def from_executions(executions, model, skip_flagged=True):
    """The ``Experience`` of execution documents (``Execution.to_dict()`` or a read
    execution.json): every done step's operator and the fluents observed before and after
    it, with its garment's flat extents. A step flagged as a fault (``skip_flagged``) is
    left out: it is not what the operator does."""
    names = list(model.fluent_names)
    ops, start, delta, div, garments = [], [], [], [], []
    for i, ex in enumerate(executions):
        facts = (ex.get("initial") or {}).get("garment_facts")
        if facts is None and model.relative_fluents:
            raise DataError(f"execution {i} has no garment facts; the operators measure "
                            + ", ".join(model.relative_fluents) + " relative to them")
        d = model.scales.divisor(GarmentFacts.from_dict(facts) if facts else None)
        g = ex.get("garment") or {}
        who = f"{g.get('kind', '?')}:{g.get('seed', '?')}:{i}"
        for s in ex.get("steps", []):
            if s.get("status") != "done":
                continue
            if skip_flagged and (s.get("detection") or {}).get("flagged"):
                continue
            obs = s["observed"]
            try:
                b = np.array([obs["fluents_before"][n] for n in names], float)
                a = np.array([obs["fluents_after"][n] for n in names], float)
            except KeyError as exc:
                raise DataError(f"execution {i}, step {s.get('index')}: no observed fluent "
                                f"{exc}") from None
            ops.append(s["operator"])
            start.append(b)
            delta.append(a - b)
            div.append(d)
            garments.append(who)
    m = len(names)
    return Experience(names, ops, np.reshape(start, (-1, m)), np.reshape(delta, (-1, m)),
                      np.reshape(div, (-1, m)), garments)

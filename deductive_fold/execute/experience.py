"""The robot's own experience in the cloth world, for refining the operators' effects.

``gather`` runs the closed loop (``loop.execute``) with the given models on training
garments -- by default ``TRAINING_GARMENTS``: the mix of kinds of the faithfulness
benchmark on seeds of their own (1000 and up), disjoint from the benchmark's and the
examples' -- and ``from_executions`` turns executions into an ``operators.refine.Experience``
(the done steps: operator, fluents observed before and after, the garment's flat extents).
``operators.refine.refine_effects`` then refits the effects on it:

    executions = gather(utility, operators)
    refined = refine_effects(operators, from_executions(executions, operators))

``refine_by_experience`` does it in rounds, aggregating (as DAgger does): round 1 gathers
with the videos' model and refits; each later round gathers again on the same training
garments with the model the round before refined, and refits on the folds of every round
so far. The refitted laws are then learned on the states the refined model itself leads
the cloth to, not only on those the videos' model does. On the faithfulness benchmark's
closed loop, the second round took the per-step r of predicted against actual gain from
0.60 to 0.69 (MAE 0.50 to 0.46; one step from the observed state, 0.68 to 0.77 and 0.45 to
0.40). The folds of every round are kept, not only the last's: the law fitted on the last
round's alone predicted the round-1 model's folds better still but the videos' model's
worse (r 0.58 against 0.59 pooled).

    refined, experience, executions = refine_by_experience(utility, operators, rounds=2)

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
def training_garments(scale=1):
    """The training garments, ``scale`` times the benchmark's mix: 20 * scale t-shirts
    (every other one jittered) and 3 * scale of each other kind, seeds 1000 and up."""
    if not (isinstance(scale, (int, np.integer)) and not isinstance(scale, bool)
            and 1 <= scale <= 20):
        raise DataError(f"the training garments' scale must be an integer 1 to 20, got "
                        f"{scale!r}")
    return tuple([("t-shirt", TRAINING_SEED + i, i % 2 == 1) for i in range(20 * scale)]
                 + [(k, TRAINING_SEED + i, False) for k in KINDS for i in range(3 * scale)])


TRAINING_GARMENTS = training_garments()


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
    ops, start, delta, div, garments, extra = [], [], [], [], [], []
    for i, ex in enumerate(executions):
        facts = (ex.get("initial") or {}).get("garment_facts")
        if facts is None and model.relative_fluents:
            raise DataError(f"execution {i} has no garment facts; the operators measure "
                            + ", ".join(model.relative_fluents) + " relative to them")
        facts = GarmentFacts.from_dict(facts) if facts else None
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
            op = model.operator(s["operator"])
            div.append(op.divisor(facts))
            extra.append(op.extra(facts))
            garments.append(who)
    m = len(names)
    return Experience(names, ops, np.reshape(start, (-1, m)), np.reshape(delta, (-1, m)),
                      np.reshape(div, (-1, m)), garments, np.reshape(extra, (-1, m)))


ROUNDS = 2


def refine_by_experience(utility, operators, rounds=ROUNDS, garments=TRAINING_GARMENTS,
                         planner=None, demonstrations=None, progress=False,
                         min_members=None, min_garments=None, source=None, regimes=True,
                         partners=True, dense=True):
    """(refined OperatorModel, the pooled Experience, every round's execution documents):
    ``rounds`` rounds of ``gather`` on ``garments``, the first with ``operators``, each later
    one with the model the round before refined, each refit on the folds of all rounds so
    far (see the module docstring). A garment is one group of the refit's cross-validation
    in every round (``kind:seed``), so no garment is ever both fitted and held out.
    ``min_members``/``min_garments``: as ``operators.refine.refine_effects`` (None: its
    defaults). ``regimes`` (default True): also split effects in regimes where
    cross-validation over the garments, by the error of the utility's predicted gain, says
    so (``refine_effects``); ``partners`` (default True): let a law read its partner axis
    too where cross-validation over the garments says so (``refine_effects``); ``dense``
    (default True): let a law read every fluent's start value where that beats. The
    figures of each choice on the faithfulness benchmark are in the README ("Laws of the
    fluents")."""
    from ..operators.effects import MIN_MEMBERS
    from ..operators.refine import MIN_GARMENTS, refine_effects

    if not (isinstance(rounds, (int, np.integer)) and not isinstance(rounds, bool)
            and rounds >= 1):
        raise DataError(f"rounds must be an integer >= 1, got {rounds!r}")
    where = source or (f"the closed loop on {len(garments)} training garments (seeds "
                       f"{min(s for _, s, _ in garments)}+)")
    model, parts, executions = operators, [], []
    for k in range(1, int(rounds) + 1):
        docs = gather(utility, model, garments, planner, demonstrations, progress)
        executions.append(docs)
        exp = from_executions(docs, operators)
        parts.append(_by_garment(exp, docs))
        pooled = _pool(parts)
        how = where if k == 1 else (f"{where}, {k} rounds: the videos' model's folds, then "
                                    "those of each round's refined model, pooled")
        model = refine_effects(operators, pooled, min_members or MIN_MEMBERS,
                               min_garments or MIN_GARMENTS, how, regimes=regimes,
                               partners=partners, dense=dense,
                               utility=utility.evaluator(list(operators.fluent_names))
                               if regimes else None)
        model.training["effects"]["rounds"] = k
    return model, pooled, executions


def _by_garment(exp, docs):
    """``exp`` with each transition's garment named ``kind:seed`` (the same in every
    round) instead of ``from_executions``'s ``kind:seed:index``."""
    return Experience(exp.fluent_names, list(exp.operators), exp.start, exp.delta,
                      exp.divisor, [g.rsplit(":", 1)[0] for g in exp.garments], exp.extra)


def _pool(parts):
    """One Experience of the transitions of all ``parts``."""
    m = len(parts[0].fluent_names)
    return Experience(parts[0].fluent_names, [o for p in parts for o in p.operators],
                      np.vstack([p.start.reshape(-1, m) for p in parts]),
                      np.vstack([p.delta.reshape(-1, m) for p in parts]),
                      np.vstack([p.divisor.reshape(-1, m) for p in parts]),
                      [g for p in parts for g in p.garments],
                      np.vstack([p.extra.reshape(-1, m) for p in parts]))

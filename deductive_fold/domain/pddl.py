"""domain.pddl and problem.pddl, written by unified-planning's PDDLWriter (never by string
templates) and read back by its PDDLReader to check they hold the same problem.

``write_pddl`` writes both files into a fresh temporary directory beside the target, reads
them back, compares the two problems (``signature``), and only then moves them into place:
into a new directory in one rename, or file by file (each an atomic rename) into an existing
one. A failed check or a crash leaves the target as it was.
"""

import os
import shutil
from fractions import Fraction
from pathlib import Path

from ..artifacts import check_output_dir, check_output_file, signals_deferred, temp_dir_for
from ..errors import DataError, ModelError

DOMAIN_FILE, PROBLEM_FILE = "domain.pddl", "problem.pddl"


class PDDLRoundTripError(ModelError):
    """The PDDL files do not read back to the problem they were written from."""


def _canon(e, bound=None):
    """The text of an expression with the arguments of sums and products sorted (the
    reader may order ``(+ (* k f) (* c g))`` either way) and a quantifier's variables named
    by their type and place (the reader may rename ``?s`` to ``?s_0``)."""
    bound = dict(bound or {})
    if e.is_variable_exp():
        v = e.variable()
        return bound.get(v.name, str(e))
    if e.is_fluent_exp():
        if not bound:
            return str(e)
        return f"{e.fluent().name}({', '.join(_canon(a, bound) for a in e.args)})"
    if not e.args:
        return str(e)
    if e.is_forall() or e.is_exists():
        names = []
        for v in e.variables():
            bound[v.name] = f"?{v.type}#{len(bound)}"
            names.append(bound[v.name])
        return f"{e.node_type.name}[{', '.join(names)}]({_canon(e.args[0], bound)})"
    parts = [_canon(a, bound) for a in e.args]
    if e.is_plus() or e.is_times():
        parts = sorted(parts)
    return f"{e.node_type.name}({', '.join(parts)})"


def _expr(e):
    return _canon(e.environment.simplifier.simplify(e)) if hasattr(e, "environment") else str(e)


def _conjuncts(e):
    """The atoms of a conjunction (the writer may join or split an And)."""
    e = e.environment.simplifier.simplify(e)
    if e.is_and():
        return [x for a in e.args for x in _conjuncts(a)]
    return [_canon(e)]


def _value(v):
    """A constant as an exact number where it is one, else its text."""
    if v.is_real_constant() or v.is_int_constant():
        return Fraction(v.constant_value())
    return _expr(v)


def signature(problem):
    """A canonical, comparable description of a (numeric, sequential) UP problem: its types,
    objects, fluents, actions (parameters, preconditions, effects), initial values and
    goals; constants as exact Fractions."""
    actions = {}
    for a in problem.actions:
        effects = sorted((str(e.kind), _expr(e.fluent), str(_value(e.value)), _value(e.value))
                         for e in a.effects)
        actions[a.name] = {
            "parameters": [(p.name, str(p.type)) for p in a.parameters],
            "preconditions": sorted(x for c in a.preconditions for x in _conjuncts(c)),
            "effects": [(k, f, v) for k, f, _, v in effects],
        }
    return {
        "name": problem.name,
        "types": sorted(str(t) for t in problem.user_types),
        "objects": sorted((o.name, str(o.type)) for o in problem.all_objects),
        "fluents": sorted((f.name, str(f.type), tuple(str(p.type) for p in f.signature))
                          for f in problem.fluents),
        "actions": actions,
        "initial": {str(k): _value(v) for k, v in problem.initial_values.items()},
        "goals": sorted(x for g in problem.goals for x in _conjuncts(g)),
    }


def compare(a, b):
    """The first difference between two problems' signatures, or None."""
    sa, sb = signature(a), signature(b)
    for key in ("types", "objects", "fluents", "goals"):
        if sa[key] != sb[key]:
            return f"{key} differ: {sa[key]} vs {sb[key]}"
    if set(sa["actions"]) != set(sb["actions"]):
        return f"actions differ: {sorted(sa['actions'])} vs {sorted(sb['actions'])}"
    for name in sa["actions"]:
        for part in ("parameters", "preconditions", "effects"):
            if sa["actions"][name][part] != sb["actions"][name][part]:
                return (f"action {name}: {part} differ: {sa['actions'][name][part]} vs "
                        f"{sb['actions'][name][part]}")
    if sa["initial"] != sb["initial"]:
        diff = sorted(k for k in set(sa["initial"]) | set(sb["initial"])
                      if sa["initial"].get(k) != sb["initial"].get(k))
        return f"initial values differ at {diff}"
    return None


def pddl_text(problem):
    """(domain text, problem text) from UP's PDDLWriter."""
    from unified_planning.io import PDDLWriter

    w = PDDLWriter(problem)
    return w.get_domain(), w.get_problem()


def read_pddl(domain_path, problem_path):
    """The UP problem of a domain.pddl/problem.pddl pair (PDDLReader)."""
    from unified_planning.io import PDDLReader

    for p in (domain_path, problem_path):
        if not Path(p).is_file():
            raise DataError("PDDL file not found", p)
    try:
        return PDDLReader().parse_problem(str(domain_path), str(problem_path))
    except Exception as exc:  # the reader raises pyparsing and UP errors alike
        raise DataError(f"cannot read the PDDL pair: {' '.join(str(exc).split())}",
                        problem_path) from None


def check_round_trip(problem, domain_path, problem_path):
    """Read the pair back and raise PDDLRoundTripError unless it is the same problem."""
    back = read_pddl(domain_path, problem_path)
    diff = compare(problem, back)
    if diff:
        raise PDDLRoundTripError(f"{problem_path}: the PDDL does not read back to the "
                                 f"problem: {diff}")
    return back


def write_pddl(problem, out_dir, check=True):
    """Write ``domain.pddl`` and ``problem.pddl`` of ``problem`` into ``out_dir``; returns
    their paths. With ``check`` (default) they are read back and compared first."""
    out_dir = check_output_dir(out_dir)
    tmp = temp_dir_for(out_dir)
    try:
        domain_text, problem_text = pddl_text(problem)
        for name, text in ((DOMAIN_FILE, domain_text), (PROBLEM_FILE, problem_text)):
            with open(tmp / name, "w", encoding="utf-8") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
        if check:
            try:
                check_round_trip(problem, tmp / DOMAIN_FILE, tmp / PROBLEM_FILE)
            except (DataError, PDDLRoundTripError) as exc:  # name the output, not the tmp copy
                raise type(exc)(f"{out_dir}: nothing written; "
                                + str(exc).replace(str(tmp), str(out_dir))) from None
        with signals_deferred():
            if not out_dir.exists():
                os.replace(tmp, out_dir)
            else:
                for name in (DOMAIN_FILE, PROBLEM_FILE):
                    check_output_file(out_dir / name)
                    os.replace(tmp / name, out_dir / name)
    except OSError as exc:
        raise DataError(f"cannot write the PDDL pair: {exc.strerror or exc}", out_dir) from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out_dir / DOMAIN_FILE, out_dir / PROBLEM_FILE


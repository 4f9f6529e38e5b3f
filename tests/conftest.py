import pytest

from deductive_fold.cli.main import main
from deductive_fold.datasets import load_table, paper_split


@pytest.fixture(scope="session")
def table():
    return load_table()


@pytest.fixture(scope="session")
def split(table):
    return paper_split(table)


@pytest.fixture(scope="session")
def models():
    """The default models (utility, operators) learned on the paper's split: the cached
    ones of ``domain.bundled``, as the CLI, the demo and the examples use them."""
    from deductive_fold.domain.bundled import bundled_models
    return bundled_models()


@pytest.fixture(scope="session")
def operators(models):
    """The default operator model (``models[1]``)."""
    return models[1]


@pytest.fixture
def run_cli(capsys, monkeypatch, tmp_path_factory):
    """Run the CLI in-process from an empty working directory (so that no outputs/ of an
    earlier run is read as a default model); return (exit code, stdout, stderr). A usage
    error exits through argparse (SystemExit) with code 2, returned as the others;
    ``--help``'s SystemExit(0) is raised."""
    monkeypatch.chdir(tmp_path_factory.mktemp("cwd"))

    def run(*argv):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as exc:
            if not exc.code:
                raise
            rc = exc.code
        out, err = capsys.readouterr()
        return rc, out, err
    return run


@pytest.fixture(scope="session")
def half_fold_experience():
    """``_half_fold_experience``, for module-scoped fixtures."""
    return _half_fold_experience


def _half_fold_experience(model, n, starts, law, seed=0, noise=0.002):
    """A synthetic ``Experience`` of ``n`` fold_half_h transitions on garments g0-g9 with
    flat extents drawn in [0.5, 0.9] m: ``starts(rng, flat_w, flat_h)`` gives the start
    widths and heights, ``law(w, h, flat_w, flat_h)`` the changes of width and height (the
    other fluents stay), each change with Gaussian ``noise`` in flat extents."""
    import numpy as np

    from deductive_fold.operators.refine import Experience

    rng = np.random.default_rng(seed)
    names = list(model.fluent_names)
    flat_w, flat_h = rng.uniform(0.5, 0.9, n), rng.uniform(0.5, 0.9, n)
    base = np.tile(model.operator("fold_half_h").example, (n, 1))
    w, h = names.index("width"), names.index("height")
    base[:, w], base[:, h] = starts(rng, flat_w, flat_h)
    div = np.ones((n, len(names)))
    div[:, w], div[:, h] = flat_w, flat_h
    delta = np.zeros_like(base)
    delta[:, w], delta[:, h] = law(base[:, w], base[:, h], flat_w, flat_h)
    delta += rng.normal(0, noise, delta.shape) * div
    return Experience(names, ["fold_half_h"] * n, base, delta, div,
                      [f"g{i % 10}" for i in range(n)])


@pytest.fixture(scope="session")
def coupled_fold_experience():
    """``_coupled_fold_experience``, for module-scoped fixtures."""
    return _coupled_fold_experience


def _coupled_fold_experience(model, n=160, seed=0, reads=0.4):
    """fold_half_h transitions on garments g0-g9 whose width change reads the model's
    third fluent q besides the width: dW = -0.6 W + reads * F_q (table units); height loses
    30%; q varies over the transitions and does not change."""
    import numpy as np

    from deductive_fold.operators.refine import Experience

    rng = np.random.default_rng(seed)
    names = list(model.fluent_names)
    w, h = names.index("width"), names.index("height")
    q = next(j for j, n in enumerate(names) if n not in ("width", "height"))
    flat_w, flat_h = rng.uniform(0.5, 0.9, n), rng.uniform(0.5, 0.9, n)
    base = np.tile(model.operator("fold_half_h").example, (n, 1))
    base[:, w] = flat_w * rng.uniform(0.3, 1.0, n)
    base[:, h] = flat_h * rng.uniform(0.3, 1.0, n)
    base[:, q] = base[:, q] * rng.uniform(0.5, 1.5, n)
    div = np.ones((n, len(names)))
    div[:, w], div[:, h] = flat_w, flat_h
    delta = np.zeros_like(base)
    delta[:, w] = -0.6 * base[:, w] + reads * base[:, q]
    delta[:, h] = -0.3 * base[:, h]
    delta += rng.normal(0, 0.002, delta.shape) * div
    return Experience(names, ["fold_half_h"] * n, base, delta, div,
                      [f"g{i % 10}" for i in range(n)]), q


@pytest.fixture(scope="session")
def spaces_agree():
    """``_spaces_agree``: a space from the operators and one read back from its Problem."""
    return _spaces_agree


def _spaces_agree(space, back, operator, X, n=20):
    """Assert that ``space`` and ``back`` (``FluentSpace.from_problem`` of its Problem) find
    the same operators applicable at the states ``X`` and that ``operator`` applies at some
    and makes the same exact state from the first ``n`` of them; return those states."""
    i, k = space.index(operator), back.index(operator)
    ok, ok_back = space.applicable(X), back.applicable(X)
    assert ok[:, i].any()
    for name in space.operator_names:
        assert (ok[:, space.index(name)] == ok_back[:, back.index(name)]).all()
    some = X[ok[:, i]][:n]
    for x in some:
        assert (space.step(x, i) == back.step(x, k)).all()
    return some


@pytest.fixture(scope="session")
def problem_round_trips(up_reaches):
    """``_problem_round_trips``: a Problem's plan and PDDL checked against its space."""
    return lambda *a: _problem_round_trips(up_reaches, *a)


def _problem_round_trips(up_reaches, fp, space, utility, ops, table, x0, ref, directory):
    """Assert that the sleeves and a fold in half apply in ``space`` and UP's simulator of
    ``fp`` reaches the same states, that a plan of ``ops`` from ``x0`` (named ``ref``)
    validates with matching states, and that the PDDL written to ``directory`` reads back
    as the same Problem; return the domain file's text."""
    from deductive_fold.domain import read_pddl, write_pddl
    from deductive_fold.domain.pddl import compare
    from deductive_fold.planner import make_plan

    seq = ["fold_sleeve", "fold_sleeve_2", "fold_half_h"]
    states, applies = space.replay(seq)
    assert all(applies)
    up_reaches(fp, space, seq, states)
    plan = make_plan(utility, ops, x0, ref, demonstrations=(table, utility.train_videos_))
    assert plan.validation["status"] == "VALID" and plan.validation["states_match"]
    domain, problem = write_pddl(fp.problem, directory)
    assert compare(fp.problem, read_pddl(domain, problem)) is None
    return domain.read_text()


@pytest.fixture(scope="session")
def up_reaches():
    """``_up_reaches``, for tests of the Problem the planner's space is made from."""
    return _up_reaches


def _up_reaches(fp, space, seq, states):
    """Assert that UP's sequential simulator of ``fp``'s Problem applies each action of
    ``seq`` (operator or part names) and reaches ``states[1:]`` (the space's exact states)
    to the last digit, in Fractions."""
    from fractions import Fraction

    from unified_planning.shortcuts import SequentialSimulator

    with SequentialSimulator(problem=fp.problem, name="sequential_simulator") as sim:
        state = sim.get_initial_state()
        for ai, want in zip(fp.action_instances(seq), states[1:]):
            assert sim.is_applicable(state, ai)
            state = sim.apply(state, ai)
            got = [state.get_value(fp.fluent_of[n](fp.garment)).constant_value()
                   for n in space.fluent_names]
            assert got == list(want[:space.n_fluents])
            assert all(isinstance(v, Fraction) for v in got)


@pytest.fixture(scope="session")
def states_around():
    """``_states_around``: exact states near a space's initial state."""
    return _states_around


def _states_around(space, n, seed=0):
    """(n, w) exact states: the space's initial fluents moved by up to 0.3 each, its
    sleeves folded (the other folds wait for them), no operator used yet."""
    import numpy as np

    rng = np.random.default_rng(seed)
    dx = space.to_exact(rng.integers(-3000, 3000, (n, space.n_fluents)).ravel()
                        / 10 ** 4).reshape(n, -1)
    dc = np.zeros((n, len(space.counter_names)), object)
    dc[:, space.counter_names.index("sleeve_out")] = -space.initial[space.n_fluents]
    return space.initial + np.hstack([dx, dc])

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

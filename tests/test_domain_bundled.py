"""domains/cloth_folding/ must be what the generator writes today."""

from pathlib import Path

from deductive_fold.domain import read_pddl
from deductive_fold.domain.bundled import bundled_task
from deductive_fold.domain.pddl import compare, pddl_text

BUNDLED = Path(__file__).resolve().parents[1] / "domains" / "cloth_folding"
HOW = "regenerate with: deductive-fold domain --out domains/cloth_folding"


def test_bundled_pddl_is_in_sync_with_the_generator(table):
    fp = bundled_task(table=table)
    domain, problem = pddl_text(fp.problem)
    assert (BUNDLED / "domain.pddl").read_text() == domain, f"domain.pddl is stale; {HOW}"
    assert (BUNDLED / "problem.pddl").read_text() == problem, f"problem.pddl is stale; {HOW}"
    back = read_pddl(BUNDLED / "domain.pddl", BUNDLED / "problem.pddl")
    assert compare(fp.problem, back) is None


def test_cli_regenerates_the_same_files(tmp_path, run_cli):
    rc, out, _ = run_cli("domain", "--operators", "bundled", "--out-dir",
                         tmp_path / "cloth_folding")
    assert rc == 0 and "read back and checked" in out
    for name in ("domain.pddl", "problem.pddl"):
        assert (tmp_path / "cloth_folding" / name).read_text() == (BUNDLED / name).read_text()

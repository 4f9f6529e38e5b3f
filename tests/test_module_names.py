"""Every module of the package is what its dotted name says: no function or class exported
by a package hides a submodule of the same name (``deductive_fold.planner.search`` is the
search module, not a function)."""

import importlib
import pkgutil
import types

import deductive_fold


def _modules():
    for info in pkgutil.walk_packages(deductive_fold.__path__, "deductive_fold."):
        yield info.name


def test_every_submodule_is_reachable_by_its_dotted_name():
    names = list(_modules())
    assert "deductive_fold.planner.search" in names and len(names) > 50
    shadowed = []
    for name in names:
        module = importlib.import_module(name)
        parent, _, leaf = name.rpartition(".")
        attr = getattr(importlib.import_module(parent), leaf)
        if attr is not module:
            shadowed.append(f"{name} is {type(attr).__name__} {attr!r}"[:120])
        assert isinstance(module, types.ModuleType)
    assert not shadowed, "\n".join(shadowed)

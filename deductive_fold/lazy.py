"""Package exports imported when first used (PEP 562), so that importing one light module
of a package (a constant the CLI shows in ``--help``) does not load scikit-learn,
unified-planning or open3d through the package's ``__init__``.

    __getattr__, __dir__, __all__ = lazy_exports(__name__, {".model": ["UtilityModel"]})
"""

import importlib


def lazy_exports(package, exports):
    """``exports`` maps a submodule (relative, ``.model``) to the names it provides; returns
    the package's ``__getattr__``, ``__dir__`` and ``__all__``."""
    where = {name: module for module, names in exports.items() for name in names}

    def __getattr__(name):
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(where[name], package), name)
        globals_of(package)[name] = value          # looked up once
        return value

    def __dir__():
        return sorted(set(globals_of(package)) | set(where))

    return __getattr__, __dir__, sorted(where)


def globals_of(package):
    return vars(importlib.import_module(package))

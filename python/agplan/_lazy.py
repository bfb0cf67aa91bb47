"""PEP 562 lazy attributes for a package's __init__: a public name is imported from its
module when first used, so that importing one part of agplan (a judge, the scenario
types) does not load the others (the planners, the C++ core)."""
from __future__ import annotations

import importlib
from typing import Callable, Dict, Iterable, Tuple


def lazy_attributes(package: str, where: Dict[str, Tuple[str, ...]],
                    submodules: Iterable[str] = ()) -> Callable[[str], object]:
    """A module __getattr__ for `package` that finds each name of `where` (relative module
    -> the names it provides) in its module, and caches it in the package's namespace.
    A name of `submodules` is that submodule, imported on first use (`agplan.api` after a
    bare `import agplan`)."""
    origin = {name: module for module, names in where.items() for name in names}
    submodules = frozenset(submodules)

    def __getattr__(name: str):
        module = origin.get(name)
        if module is None and name in submodules:
            return importlib.import_module("." + name, package)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module, package), name)
        setattr(importlib.import_module(package), name, value)
        return value

    return __getattr__

"""The compared planners of the paper (issue 4). Each module here registers itself with
agplan.planners on import; planners.get() imports this package on first use."""
import importlib
import pkgutil

for _mod in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_mod.name}")

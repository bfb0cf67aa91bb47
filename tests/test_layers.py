"""What the import-linter contracts cannot see: no module of the package imports another
module's private name (a leading underscore), so a helper another module needs is public
in the lower module that owns it."""
import ast
import sys
from pathlib import Path

import agplan

PACKAGE = Path(agplan.__file__).parent


def _module_name(path: Path) -> str:
    parts = ("agplan",) + path.relative_to(PACKAGE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(dotted: str) -> bool:
    rel = Path(*dotted.split(".")[1:])
    return ((PACKAGE / rel).with_suffix(".py").exists() or (PACKAGE / rel / "__init__.py").exists()
            or any(PACKAGE.joinpath(rel.parent).glob(rel.name + ".*.so"))
            or (PACKAGE / rel).with_suffix(".pyi").exists())


def private_imports():
    """(importing module, imported module, name) of every private name imported from
    another module of the package."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        me = _module_name(path)
        package = me if path.name == "__init__.py" else me.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ImportFrom):
                continue
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if not source.startswith("agplan") or source == me:
                continue
            for alias in node.names:
                name = alias.name
                private = name.startswith("_") and not name.startswith("__")
                if private and not _is_module(f"{source}.{name}"):
                    found.append((me, source, name))
    return found


def test_no_private_name_is_imported_across_modules():
    assert private_imports() == []


def test_the_scan_sees_a_private_import(tmp_path, monkeypatch):
    # The scan itself can fail: a module that imports another's private helper is found.
    fake = tmp_path / "agplan"
    (fake / "check").mkdir(parents=True)
    (fake / "__init__.py").write_text("")
    (fake / "check" / "__init__.py").write_text("")
    (fake / "check" / "verify.py").write_text("def _helper():\n    pass\n")
    (fake / "nlp.py").write_text("from .check.verify import _helper\nfrom . import check\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", fake)
    assert private_imports() == [("agplan.nlp", "agplan.check.verify", "_helper")]

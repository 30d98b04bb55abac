"""The import rules of docs/architecture.md, on the import statements of every module (those
inside functions too): each rule names the modules that break it."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("controller", "models", "cosim", "rss6")


def module_name(path: Path) -> str:
    parts = path.relative_to(REPO_ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path) -> set[str]:
    """Every module ``path`` imports, absolute (relative imports resolved)."""
    package = module_name(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            module = ".".join(base + ([node.module] if node.module else []))
            found.add(module)
            found.update(f"{module}.{alias.name}" for alias in node.names)
    return found


IMPORTS = {module_name(path): imports_of(path)
           for package in PACKAGES for path in sorted((REPO_ROOT / package).rglob("*.py"))}


def within(module: str, prefixes: tuple[str, ...]) -> bool:
    return any(module == prefix or module.startswith(prefix + ".") for prefix in prefixes)


def within_prefix(module: str, prefixes: tuple[str, ...]) -> str:
    """The first of ``prefixes`` that ``module`` is (or is inside)."""
    return next(p for p in prefixes if module == p or module.startswith(p + "."))


# (importers, what they must not import, why): docs/architecture.md, "Import rules"
RULES = [
    (("controller",), ("models", "cosim", "rss6"), "the controller stands alone: its "
     "parameters arrive as a plain mapping"),
    (("models",), ("controller", "cosim", "rss6"), "the plant computes its truth without the "
     "controller"),
    (("cosim.master",), ("models", "controller", "rss6", "cosim.analysis", "cosim.sweep",
                         "cosim.bench"), "the master knows FMUs, not what is inside them"),
    (("cosim",), ("rss6",), "the command line is the top layer"),
    (("controller", "models", "rss6"), ("fmpy",), "only cosim/ hosts FMUs"),
    (("controller", "cosim", "rss6"), ("exudyn",), "only models/ runs Exudyn"),
]


@pytest.mark.parametrize("importers, forbidden, why", RULES, ids=[
    f"{'+'.join(rule[0])}-not-{'+'.join(rule[1])}" for rule in RULES])
def test_import_rule(importers, forbidden, why):
    broken = sorted({f"{module} imports {within_prefix(target, forbidden)}"
                     for module, targets in IMPORTS.items() if within(module, importers)
                     for target in targets if within(target, forbidden)})
    assert not broken, f"{why}: " + "; ".join(broken)


def test_every_package_is_seen():
    assert all(any(within(module, (package,)) for module in IMPORTS) for package in PACKAGES)

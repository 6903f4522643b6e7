"""The package's layers, as docs/architecture.md states them, hold in the code.

Each module imports only from its own layer and the layers below it (function-level imports
included), and no module reads a private name (``_x``) that another module defines.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "flexchain"

#: Bottom to top; a module belongs to the first layer whose prefix it starts with.
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    ("base", ("flexchain.errors", "flexchain.validation", "flexchain.summary",
              "flexchain.units", "flexchain._version", "flexchain.deprecation",
              "flexchain.limits", "flexchain.threads", "flexchain.optional")),
    ("description", ("flexchain.description",)),
    ("chain", ("flexchain.chain",)),
    ("io", ("flexchain.io",)),
    ("export", ("flexchain.export",)),
    ("model", ("flexchain.model",)),
    ("analysis", ("flexchain.analysis",)),
    ("view", ("flexchain.view",)),
    ("facade", ("flexchain.flexmodel",)),
    ("robots", ("flexchain.robots",)),
    ("control", ("flexchain.identify", "flexchain.control")),
    ("cli", ("flexchain.cli", "flexchain.__main__")),
]
#: References and examples outside the core path, with the layers they may be used from.
REFERENCES = {
    "flexchain.analytic": ("base", {"view", "cli"}),      # closed forms, drawn beside results
    "flexchain.paper": ("robots", {"cli"}),                # the seed paper's worked example
}
THIRD_PARTY_PRIVATE_OK = {"etree"}   # lxml's etree._Element in annotations


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(SRC.rglob("*.py"))}


def _layer(module: str) -> int | None:
    for k, (_, prefixes) in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return k
    return None


def _layer_index(name: str) -> int:
    return [n for n, _ in LAYERS].index(name)


def _imports(path: Path, module: str) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("flexchain")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("flexchain"):
                continue
            for alias in node.names:       # "from flexchain.x import y": y may be a module
                sub = f"{target}.{alias.name}"
                out.append((node.lineno, sub if sub in MODULES else target))
    return out


def _is_type_checking_block(node: ast.AST) -> bool:
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)


def test_every_module_has_a_layer() -> None:
    stray = [m for m in MODULES if _layer(m) is None and m not in REFERENCES
             and m != "flexchain"]
    assert not stray, f"modules outside every layer of docs/architecture.md: {stray}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m != "flexchain"))
def test_imports_only_from_its_own_layer_or_below(module: str) -> None:
    own = _layer(module)
    bad = []
    for line, target in _imports(MODULES[module], module):
        if target in REFERENCES:
            used_from = REFERENCES[target][1]
            if module not in REFERENCES and (own is None or LAYERS[own][0] not in used_from):
                bad.append(f"line {line}: {target} (a reference, used only from {used_from})")
            continue
        if target == "flexchain":
            bad.append(f"line {line}: the package facade flexchain")
            continue
        ceiling = (_layer_index(REFERENCES[module][0]) if module in REFERENCES else own)
        theirs = _layer(target)
        if theirs is not None and ceiling is not None and theirs > ceiling:
            bad.append(f"line {line}: {target} ({LAYERS[theirs][0]} is above "
                       f"{LAYERS[ceiling][0]})")
    assert not bad, f"{module} imports upwards:\n" + "\n".join(bad)


def _private_definitions(tree: ast.Module) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            names.add(node.attr)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            names.add(node.value)      # __slots__ entries
    return {n for n in names if n.startswith("_") and not n.startswith("__")}


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_private_name_of_another_module_is_used(module: str) -> None:
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"))
    own = _private_definitions(tree)
    bad = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith(
                "flexchain")):
            bad += [f"line {node.lineno}: imports {a.name}" for a in node.names
                    if a.name.startswith("_") and not a.name.startswith("__")]
        elif (isinstance(node, ast.Attribute) and node.attr.startswith("_")
              and not node.attr.startswith("__") and node.attr not in own):
            value = node.value
            if isinstance(value, ast.Name) and value.id in THIRD_PARTY_PRIVATE_OK:
                continue
            bad.append(f"line {node.lineno}: {ast.unparse(node)}")
    assert not bad, f"{module} uses private names defined elsewhere:\n" + "\n".join(bad)


def test_no_module_is_over_500_lines() -> None:
    long = {m: n for m, p in MODULES.items()
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > 500}
    assert not long, f"modules over ~500 lines (split by concept): {long}"

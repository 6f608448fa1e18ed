"""The library's import graph: every import points down the layers of docs/architecture.md, no
module imports itself round a cycle, and the library never imports the studio (viser)."""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

ROOT = Path(__file__).resolve().parents[1]

#: The layers, top first; a module may import from its own layer and the ones below.
LAYERS = [
    {"cli", "__main__", "__init__"},  # the package's face: its names are the library's public ones
    {"demo", "summary", "programs", "batch", "job"},
    {"project"},
    {"export"},
    {"timing"},
    {"optimize"},
    {"control"},
    {"reach"},
    {"robot"},
    {"cell"},
    {"cad"},
    {"path"},
    {"budget", "isolation"},
    {"checks", "compiled", "errors", "limits", "options", "tolerances", "data", "assets"},
]


def _layer(package: str) -> int:
    return next(i for i, names in enumerate(LAYERS) if package in names)


def _imports(path: Path) -> list[tuple[str, int]]:
    """Every ``cadpath`` module a file imports (also inside functions), with its line."""
    tree = ast.parse(path.read_text())
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found += [(node.module, node.lineno)] + [(f"{node.module}.{a.name}", node.lineno) for a in node.names]
        elif isinstance(node, ast.Import):
            found += [(a.name, node.lineno) for a in node.names]
    return [(name, line) for name, line in found if name == "cadpath" or name.startswith("cadpath.")]


def _modules() -> dict[str, Path]:
    out = {}
    for f in (ROOT / "cadpath").rglob("*.py"):
        parts = list(f.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_every_import_points_down_the_layers():
    modules = _modules()
    upward = []
    for name, path in modules.items():
        for target, line in _imports(path):
            while target not in modules and "." in target:  # "cadpath.path.poses.approach_line" -> the module
                target = target.rsplit(".", 1)[0]
            if target == "cadpath" or _package(target) == _package(name):
                continue
            if _layer(_package(target)) < _layer(_package(name)):
                upward.append(f"{path.relative_to(ROOT)}:{line}: {name} imports {target}")
    assert not upward, "imports that point up the layers:\n" + "\n".join(sorted(set(upward)))


def test_no_import_cycle_between_modules():
    modules = _modules()
    graph = nx.DiGraph()
    for name, path in modules.items():
        graph.add_node(name)
        for target, _ in _imports(path):
            while target not in modules and "." in target:
                target = target.rsplit(".", 1)[0]
            # a package's __init__ gathering its own modules is not a cycle of the code
            if (
                target != name
                and target in modules
                and not (name.startswith(target + ".") or target.startswith(name + "."))
            ):
                graph.add_edge(name, target)
    cycles = list(nx.simple_cycles(graph))
    assert not cycles, "import cycles: " + "; ".join(" -> ".join([*c, c[0]]) for c in cycles[:10])


def test_the_library_never_imports_the_studio_or_viser():
    for name, path in _modules().items():
        if name.startswith("cadpath.studio"):
            continue
        for target, line in _imports(path):
            assert not target.startswith("cadpath.studio"), f"{path}:{line} imports the studio"
        text = path.read_text()
        assert "import viser" not in text and "from viser" not in text, f"{path} imports viser"


def test_the_studio_has_no_import_cycle_and_panels_never_import_each_other_or_the_studio():
    app = ROOT / "app"
    modules = {}
    for f in app.rglob("*.py"):
        parts = list(f.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = f
    graph = nx.DiGraph()
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ImportFrom) or node.level == 0:
                continue
            base = package.split(".")
            base = base[: len(base) - (node.level - 1)]
            target = ".".join([*base, *(node.module.split(".") if node.module else [])])
            for t in [target, *(f"{target}.{a.name}" for a in node.names)]:
                if t in modules and t != name and not name.startswith(t + "."):
                    graph.add_edge(name, t)
    cycles = list(nx.simple_cycles(graph))
    assert not cycles, "import cycles in the studio: " + "; ".join(" -> ".join([*c, c[0]]) for c in cycles[:10])
    for name in modules:
        if name.startswith("app.panels.") and name != "app.panels.binding":
            others = {t for t in graph.successors(name) if t.startswith("app.panels.") or t == "app.studio"}
            assert others <= {"app.panels.binding"}, f"{name} imports {sorted(others)}"

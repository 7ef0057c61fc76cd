"""The package's shape: layers, no import cycle, no private hooks into dependencies.

Imports are read from the source (every ``import`` statement, function-local ones
included), so a cycle hidden inside a function counts as one.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "quadvmc"

MUJOCO_PACKAGES = ("sim", "viz")
"""The only subpackages that may import MuJoCo."""

FORBIDDEN = ("._address", "ctypes.Structure", "add_symbol", "llvmlite")
"""Private hooks into MuJoCo, DAQP and numba that the code must not use."""


def _modules() -> dict[str, Path]:
    out = {}
    for f in sorted(SRC.rglob("*.py")):
        parts = list(f.relative_to(SRC.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """The quadvmc modules that ``name`` imports anywhere in its source."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1])
                base = f"{base}.{node.module}" if node.module else base
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base
                       for a in node.names]  # fmt: skip
        else:
            continue
        for t in targets:
            while t and t not in MODULES:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle() -> None:
    graph = {name: _imports(name, path) for name, path in MODULES.items()}
    # importing a.b.c runs a and a.b first: a package's own __init__ is not a dependency
    for name, deps in graph.items():
        graph[name] = {d for d in deps if not name.startswith(d + ".")}
    assert _cycles(graph) == []


def test_cycle_finder_finds_a_cycle() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.parametrize("name", sorted(MODULES))
def test_mujoco_only_in_sim_and_viz(name: str) -> None:
    tree = ast.parse(MODULES[name].read_text())
    uses = any(
        (isinstance(n, ast.Import) and any(a.name.split(".")[0] == "mujoco" for a in n.names))
        or (isinstance(n, ast.ImportFrom) and (n.module or "").split(".")[0] == "mujoco")
        for n in ast.walk(tree)
    )
    layer = name.split(".")[1] if "." in name else ""
    assert not uses or layer in MUJOCO_PACKAGES, f"{name} imports mujoco"


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_private_hooks(name: str) -> None:
    text = MODULES[name].read_text()
    assert [w for w in FORBIDDEN if w in text] == []


@pytest.mark.parametrize("name", sorted(n for n, p in MODULES.items() if p.name != "__init__.py"))
def test_no_shim_modules(name: str) -> None:
    """A module that only re-exports another's names is a shim (packages' __init__ may)."""
    body = ast.parse(MODULES[name].read_text()).body
    own = [
        n for n in body
        if not isinstance(n, ast.Import | ast.ImportFrom)
        and not (isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant))
        and not (isinstance(n, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in n.targets))
    ]  # fmt: skip
    assert own, f"{name} only re-exports"


def test_layers_are_folders() -> None:
    for layer in ("model", "gait", "controllers", "sim", "viz", "experiments", "outputs", "envs"):
        assert (SRC / layer / "__init__.py").is_file(), layer


LAYERS = (
    "errors", "jit", "interface", "model", "gait", "estimation", "controllers", "sim",
    "config", "outputs", "experiments", "viz", "envs", "cli",
)  # fmt: skip
"""Bottom to top: a module imports only from its own layer and the layers below it
(``quadvmc/__init__.py``, the package's public face, may import any)."""


def test_imports_point_down() -> None:
    rank = {name: i for i, name in enumerate(LAYERS)}
    upward = []
    for name, path in MODULES.items():
        if name == "quadvmc":
            continue
        own = rank[name.split(".")[1]]
        for dep in _imports(name, path):
            if dep != "quadvmc" and rank[dep.split(".")[1]] > own:
                upward.append(f"{name} -> {dep}")
    assert upward == []

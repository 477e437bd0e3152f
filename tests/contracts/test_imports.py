"""The library's import graph (docs/decisions.md D18.2, docs/design.md "Packages and data flow"):
no cycle between modules, at run time or for types only, and no module imports the studies."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "mkalpha_mj"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _graph() -> dict[str, set[str]]:
    """Each library module's imports of other library modules, every import statement counted
    (module level, inside functions and under ``TYPE_CHECKING`` alike); a package's
    ``__init__`` is a module like the others."""
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            deps.update(t for t in targets if t in modules and t != name)
        graph[name] = deps
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of the graph as a path, or None (depth-first search with colours)."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for dep in sorted(graph[node]):
            if state.get(dep) == 1:
                return [*stack[stack.index(dep) :], dep]
            if dep not in state and (found := visit(dep)) is not None:
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)) is not None:
            return found
    return None


def test_the_library_has_no_import_cycle() -> None:
    """A package ``__init__`` importing its own submodules is the one allowed back edge: the
    submodule importing the package name only reaches the ``__init__`` of its parent."""
    graph = _graph()
    assert len(graph) > 80
    for name in graph:  # drop the edges from a module to the packages that contain it
        graph[name] = {d for d in graph[name] if not name.startswith(d + ".")}
    assert _cycle(graph) is None, " -> ".join(_cycle(graph) or [])


def test_the_cycle_finder_finds_one() -> None:
    """The finder itself on a hand-made graph (so the test above can fail)."""
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_no_library_module_imports_the_studies() -> None:
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module:
                assert not node.module.startswith("studies"), path
            if isinstance(node, ast.Import):
                assert not any(a.name.startswith("studies") for a in node.names), path


def test_no_study_script_shadows_an_installed_package() -> None:
    """``python studies/X.py`` puts ``studies/`` first on ``sys.path``, so a study script named like a
    top-level package (``studies/rerun.py`` and the rerun SDK) is imported in its place by every
    study run as a script (``make demo`` failed with "'rerun' is not a package"). No file or folder
    in ``studies/`` takes the name of a module importable without it."""
    import importlib.util
    import sys

    studies = ROOT / "studies"
    names = {p.stem for p in studies.glob("*.py")} | {p.name for p in studies.iterdir() if p.is_dir()}
    names -= {"__init__", "__pycache__"}
    saved = sys.path[:]
    sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != studies]
    try:
        shadowing = sorted(n for n in names if n not in sys.modules and importlib.util.find_spec(n))
        shadowing += sorted(n for n in names if n in sys.modules and n != "studies")
    finally:
        sys.path[:] = saved
    assert not shadowing, f"studies/ shadows installed modules: {shadowing}"

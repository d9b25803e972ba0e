"""The package's layers: no import cycle, and the edges (files, drawings, the command line)
imported by nothing below them.

Every import statement of src/flatpush counts, including those inside functions (a cycle
held together by a deferred import is still a cycle); only imports under
``if TYPE_CHECKING:`` are left out, since they never run.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

#: Modules at the edge: they may import anything, and nothing outside them imports them.
EDGE = (
    "flatpush.cli",
    "flatpush.io",
    "flatpush.viewer",
    "flatpush.figures",
    "flatpush.plotting",
    "flatpush.batching",
    "flatpush.pusht.runner",
)


def _modules() -> dict[str, Path]:
    found = {}
    for file in (SRC / "flatpush").rglob("*.py"):
        parts = list(file.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(parts)] = file
    return found


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imported(name: str, file: Path, modules: dict[str, Path]) -> set[str]:
    """The flatpush modules that ``name`` (defined in ``file``) imports."""
    package = name.split(".") if file.name == "__init__.py" else name.split(".")[:-1]
    targets: list[str] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for branch in node.orelse:
                visit(branch)
            return
        if isinstance(node, ast.Import):
            targets.extend(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                stem = package[: len(package) - node.level + 1]
                base = ".".join([*stem, *([node.module] if node.module else [])])
            targets.append(base)
            targets.extend(f"{base}.{alias.name}" for alias in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(file.read_text(encoding="utf-8")))
    out = set()
    for target in targets:
        while target and target not in modules:
            target = target.rpartition(".")[0]
        if target.startswith("flatpush") and target != name:
            out.add(target)
    return out


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imported(name, file, modules) for name, file in modules.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (a package importing its own submodules is none), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def edges(name: str) -> list[str]:
        # importing a submodule runs its package's __init__ first, not the other way round
        return sorted(d for d in graph[name] if not d.startswith(name + "."))

    def dfs(name: str) -> list[str] | None:
        state[name] = 1
        stack.append(name)
        for dep in edges(name):
            if state.get(dep) == 1:
                return [*stack[stack.index(dep) :], dep]
            if dep not in state and (found := dfs(dep)) is not None:
                return found
        stack.pop()
        state[name] = 2
        return None

    for name in sorted(graph):
        if name not in state and (found := dfs(name)) is not None:
            return found
    return None


def test_src_has_no_import_cycle() -> None:
    graph = _graph()
    assert len(graph) > 40  # the walk found the package
    cycle = _cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"a.b"}, "a.b": {"a"}}) is None
    assert _cycle({"a": {"b"}, "b": set()}) is None


@pytest.mark.parametrize("edge", EDGE)
def test_nothing_below_the_edge_imports_it(edge: str) -> None:
    graph = _graph()
    users = sorted(
        name
        for name, deps in graph.items()
        if any(d == edge or d.startswith(edge + ".") for d in deps)
        and not any(name == e or name.startswith(e + ".") for e in EDGE)
    )
    assert users == [], f"{edge} is imported by {users}"


def test_execution_takes_no_types_from_the_timing_solver() -> None:
    graph = _graph()
    users = sorted(
        name
        for name, deps in graph.items()
        if name.startswith("flatpush.execution")
        and any(d.startswith("flatpush.planning.timing.optimal") for d in deps)
    )
    assert users == []


#: planning/'s parts from the bottom up (the docs' planner page draws the same map). A part
#: imports only from parts on lower layers, besides its own modules; the scenario lies
#: below them all.
PLANNING_LAYERS = (
    ("flatpush.scenario",),
    (
        "flatpush.planning.clock",
        "flatpush.planning.options",
        "flatpush.planning.obstacles",
    ),
    ("flatpush.planning.scp", "flatpush.planning.run"),
    ("flatpush.planning.path", "flatpush.planning.timing"),
    ("flatpush.planning.routes", "flatpush.planning.verify"),
    ("flatpush.planning.joint", "flatpush.planning.result"),
    ("flatpush.planning.faces",),
    ("flatpush.planning.planner",),
    ("flatpush.planning.replan",),
)


def _part(name: str) -> tuple[int, str] | None:
    """The layer and part of module ``name``, or None outside them."""
    for layer, parts in enumerate(PLANNING_LAYERS):
        for part in parts:
            if name == part or name.startswith(part + "."):
                return layer, part
    return None


def test_planning_s_parts_import_only_from_below() -> None:
    graph = _graph()
    placed = {name for name in graph if name.startswith(("flatpush.planning.", "flatpush.scenario"))}
    assert placed == {name for name in placed if _part(name) is not None}, "a module outside the map"
    wrong = []
    for name in sorted(placed):
        layer, part = _part(name)  # type: ignore[misc]
        for dep in sorted(graph[name]):
            where = _part(dep)
            if where is not None and where[1] != part and where[0] >= layer:
                wrong.append(f"{name} -> {dep}")
    assert wrong == [], wrong


def test_the_layer_check_sees_an_upward_import() -> None:
    assert _part("flatpush.planning.path.rows") == (3, "flatpush.planning.path")
    assert _part("flatpush.planning.joint.stage")[0] > _part("flatpush.planning.timing.optimal")[0]  # type: ignore[index]
    assert _part("flatpush.planning") is None


def test_the_planner_page_maps_every_part_of_planning() -> None:
    """docs/planner.md's map names every subpackage and top-level module of planning/."""
    page = (SRC.parent / "docs" / "planner.md").read_text(encoding="utf-8")
    block = page.split("## Where the code lives", 1)[1].split("```text", 1)[1].split("```", 1)[0]
    planning = SRC / "flatpush" / "planning"
    parts = {f"{p.name}/" for p in planning.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    parts |= {p.name for p in planning.glob("*.py") if p.name != "__init__.py"}
    words = set(block.split())
    assert parts <= words, sorted(parts - words)
    assert {p for p in words if p.endswith("/") and p.count("/") == 1} <= parts | {"flatpush/"}

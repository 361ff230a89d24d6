"""``mcgd_agent`` is laid out by role: every subpackage imports only the subpackages below it
(lazy imports inside functions included), no module import circles back to itself, and every
subpackage says in one line what it holds, as the map at the top of docs/agent.md does."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).parents[2] / "mcgd_agent"
AGENT_DOC = Path(__file__).parents[2] / "docs" / "agent.md"

FLOORS = {
    "diffusion": 0,
    "base": 0,
    "networks": 1,
    "mcgd": 2,
    "baselines": 2,
    "training": 3,
    "experiments": 4,
    "pictures": 4,
    "commands": 5,
}
"""Subpackage -> floor: a subpackage imports only subpackages of lower floors (and itself)."""


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(path: Path, modules: set[str]) -> set[str]:
    """The ``mcgd_agent`` modules ``path`` imports anywhere in its code."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                candidate = f"{node.module}.{alias.name}"
                found.add(candidate if candidate in modules else node.module)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return {name for name in found if name in modules}


def import_graph() -> dict[str, set[str]]:
    paths = {module_name(path): path for path in PACKAGE.rglob("*.py")}
    return {name: imported_modules(path, set(paths)) for name, path in paths.items()}


def subpackage(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def test_every_subpackage_has_a_floor() -> None:
    found = {path.name for path in PACKAGE.iterdir() if (path / "__init__.py").is_file()}
    assert found == set(FLOORS)
    assert not [path.name for path in PACKAGE.glob("*.py") if path.name != "__init__.py"]


def test_subpackages_import_only_the_floors_below() -> None:
    upward = [
        f"{module} imports {target}"
        for module, targets in import_graph().items()
        for target in targets
        if subpackage(module) is not None
        and subpackage(target) != subpackage(module)
        and FLOORS[subpackage(target)] >= FLOORS[subpackage(module)]
    ]
    assert upward == []


def test_no_module_imports_circle_back_to_it() -> None:
    graph = import_graph()
    graph.pop("mcgd_agent")  # the package's lazy MCGDPolicy, imported by nothing inside
    cycles, state = [], {}

    def visit(module: str, path: list[str]) -> None:
        state[module] = "open"
        for target in sorted(graph.get(module, ())):
            if state.get(target) == "open":
                cycles.append(path[path.index(target) :] + [target])
            elif target not in state:
                visit(target, [*path, target])
        state[module] = "done"

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])
    assert cycles == []


@pytest.mark.parametrize("name", sorted(FLOORS))
def test_each_subpackage_says_in_one_line_what_it_holds(name: str) -> None:
    docstring = ast.get_docstring(ast.parse((PACKAGE / name / "__init__.py").read_text()))
    assert docstring and docstring.splitlines()[0].endswith(".")
    package_map = AGENT_DOC.read_text().split("\n## The package\n", 1)[1].split("\n## ", 1)[0]
    assert f"| `{name}/` |" in package_map

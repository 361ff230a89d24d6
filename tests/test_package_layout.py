"""The whole house is laid out by role: ``mcgd_envs`` below ``data_tools`` below ``mcgd_agent``
below ``benchmarks``; inside each package every subpackage imports only the subpackages below
it (lazy imports inside functions included); no module import circles back to itself; and every
subpackage says in one line what it holds, as the map at the top of ``docs/index.md`` does."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]

PACKAGE_FLOORS = {"mcgd_envs": 0, "data_tools": 1, "mcgd_agent": 2, "benchmarks": 3}
"""Package -> floor: a package imports only packages of lower floors (and itself)."""

SUBPACKAGE_FLOORS = {
    "mcgd_envs": {"wrappers": 0, "mpe": 1, "mamujoco": 1, "integrations": 2},
    "data_tools": {
        "common": 0,
        "file_format": 1,
        "behavior": 1,
        "loading": 2,
        "generation": 3,
        "exchange": 3,
    },
    "mcgd_agent": {
        "base": 0,
        "diffusion": 1,
        "networks": 2,
        "mcgd": 3,
        "baselines": 3,
        "training": 4,
        "experiments": 5,
        "pictures": 5,
        "commands": 6,
    },
    "benchmarks": {},
}
"""Package -> subpackage -> floor. Modules at a package's root (``mcgd_envs``' registry, its
shared helpers) sit outside the floors; the circle test covers them."""

ROOT_MODULES_ALLOWED = {"mcgd_envs": True, "data_tools": False, "mcgd_agent": False}
"""Whether a package keeps modules at its root beside ``__init__`` (``benchmarks`` is scripts)."""


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(path: Path, modules: set[str]) -> set[str]:
    """The house's modules ``path`` imports anywhere in its code."""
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
    paths = {
        module_name(path): path
        for package in PACKAGE_FLOORS
        for path in (ROOT / package).rglob("*.py")
    }
    return {name: imported_modules(path, set(paths)) for name, path in paths.items()}


def package_of(module: str) -> str:
    return module.split(".")[0]


def subpackage_of(module: str) -> str | None:
    """The subpackage ``module`` lies in, ``None`` for a module at its package's root."""
    parts = module.split(".")
    subpackages = SUBPACKAGE_FLOORS[parts[0]]
    return parts[1] if len(parts) > 1 and parts[1] in subpackages else None


@pytest.mark.parametrize("package", sorted(SUBPACKAGE_FLOORS))
def test_every_subpackage_has_a_floor(package: str) -> None:
    folder = ROOT / package
    found = {path.name for path in folder.iterdir() if (path / "__init__.py").is_file()}
    assert found == set(SUBPACKAGE_FLOORS[package])
    if not ROOT_MODULES_ALLOWED.get(package, True):
        assert [path.name for path in folder.glob("*.py")] == ["__init__.py"]


def test_packages_import_only_the_floors_below() -> None:
    upward = [
        f"{module} imports {target}"
        for module, targets in import_graph().items()
        for target in targets
        if PACKAGE_FLOORS[package_of(target)] > PACKAGE_FLOORS[package_of(module)]
    ]
    assert upward == []


def test_subpackages_import_only_the_floors_below() -> None:
    upward = []
    for module, targets in import_graph().items():
        here = subpackage_of(module)
        for target in targets:
            there = subpackage_of(target)
            if package_of(target) != package_of(module) or None in (here, there) or here == there:
                continue
            floors = SUBPACKAGE_FLOORS[package_of(module)]
            if floors[there] >= floors[here]:
                upward.append(f"{module} imports {target}")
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


@pytest.mark.parametrize(
    "package, name",
    [(package, name) for package, floors in SUBPACKAGE_FLOORS.items() for name in sorted(floors)],
)
def test_each_subpackage_says_in_one_line_what_it_holds(package: str, name: str) -> None:
    docstring = ast.get_docstring(ast.parse((ROOT / package / name / "__init__.py").read_text()))
    assert docstring and docstring.split("\n\n")[0].rstrip().endswith(".")
    house_map = (ROOT / "docs" / "index.md").read_text().split("\n## The house\n", 1)[1]
    assert f"`{package}/{name}/`" in house_map.split("\n## ", 1)[0]


PUBLIC_NAMES = {
    "data_tools": [
        "CorruptDatasetError",
        "DatasetError",
        "DatasetWriter",
        "EnvMismatchError",
        "ExternalDataError",
        "MissingKeyError",
        "OfflineDataset",
        "SchemaError",
        "UnsupportedFormatVersionError",
        "ValidationReport",
        "import_omar",
        "load",
        "validate",
        "write_dataset",
    ],
    "mcgd_agent": ["MCGDPolicy"],
}
"""The packages' public names before ``data_tools`` was laid out by role: the move kept them."""


@pytest.mark.parametrize("package", sorted(PUBLIC_NAMES))
def test_the_public_names_survive_the_move(package: str) -> None:
    module = importlib.import_module(package)
    assert sorted(module.__all__) == sorted(PUBLIC_NAMES[package])
    for name in PUBLIC_NAMES[package]:
        assert getattr(module, name).__name__ == name

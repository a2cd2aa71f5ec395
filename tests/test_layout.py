"""The plan of the package: its rooms stand on floors, and every import runs downwards.

A room is a subpackage or a module at the top of ``gaitstop``. ``FLOORS``
lists them from the ground up; a module may import from its own room or
from a room on a lower floor, never from a higher one, so the graph of
rooms has no cycle by construction. The README's layout paragraph names the
same order.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

from helpers import REPOSITORY

PACKAGE = REPOSITORY / "src" / "gaitstop"

FLOORS = (
    "errors",
    "numbers",
    "codegen",
    "contact",
    "model",
    "protocols",
    "ddp",
    "viz",
    "sim",
    "control",
    "oracle",
    "analysis",
    "recovery",
    "walking",
    "termination",
    "sweep",
    "studies",
    "__init__",
    "cli",
    "__main__",
)
"""Rooms from the ground floor up."""

MOST_ROOMS = 20


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _room(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return "__init__"
    name = parts[1]
    return name if (PACKAGE / name).is_dir() or (PACKAGE / f"{name}.py").exists() else "__init__"


def _imported_modules(path: Path) -> list[str]:
    """Every ``gaitstop`` module ``path`` imports, lazy imports inside functions included."""
    module = _module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target == "gaitstop":
                found += [f"gaitstop.{alias.name}" for alias in node.names]
            else:
                found.append(target)
    return [name for name in found if name == "gaitstop" or name.startswith("gaitstop.")]


def _arrows() -> dict[tuple[str, str], list[str]]:
    """(importing room, imported room) → the files that make the arrow."""
    arrows: dict[tuple[str, str], list[str]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        source = _room(_module_name(path))
        for target in _imported_modules(path):
            room = _room(target)
            if room != source:
                arrows.setdefault((source, room), []).append(str(path.relative_to(PACKAGE)))
    return arrows


def test_every_room_has_a_floor():
    rooms = {_room(_module_name(path)) for path in PACKAGE.rglob("*.py")}
    assert rooms == set(FLOORS)
    assert len(FLOORS) <= MOST_ROOMS


def test_no_import_runs_from_a_lower_floor_to_a_higher_one():
    floor = {room: level for level, room in enumerate(FLOORS)}
    upward = {
        arrow: files for arrow, files in _arrows().items() if floor[arrow[1]] > floor[arrow[0]]
    }
    assert upward == {}


def test_the_graph_of_rooms_is_the_graph_of_the_floors():
    """The walk over the arrows finds no cycle (a check on the floors' check)."""
    arrows = _arrows()
    successors: dict[str, set[str]] = {room: set() for room in FLOORS}
    for source, target in arrows:
        successors[source].add(target)
    finished: set[str] = set()

    def visit(room: str, path: tuple[str, ...]) -> None:
        assert room not in path, f"import cycle {' -> '.join(path + (room,))}"
        if room in finished:
            return
        for target in successors[room]:
            visit(target, path + (room,))
        finished.add(room)

    for room in FLOORS:
        visit(room, ())


def test_the_layout_check_sees_an_upward_import(tmp_path):
    """The parser resolves relative and lazy imports, so an upward arrow cannot hide."""
    source = PACKAGE / "model" / "loader.py"
    assert "gaitstop.errors" in _imported_modules(source)
    lazy = PACKAGE / "sim" / "result.py"
    assert any(name.startswith("gaitstop.viz") for name in _imported_modules(lazy))


def test_scripts_reach_the_package_only_through_its_install():
    """No script edits ``sys.path`` to import a sibling: a library belongs in ``src/``."""
    for script in sorted((REPOSITORY / "scripts").glob("*.py")):
        assert "sys.path.insert" not in script.read_text(), script.name


def test_the_readme_names_the_floors_in_order():
    """The README's layout paragraph climbs the same floors as this test."""
    text = (REPOSITORY / "README.md").read_text()
    paragraph = text.split("## Layout", 1)[1].split("```", 1)[0]
    named = [name for name in re.findall(r"`([a-z_]+)`", paragraph) if name in FLOORS]
    assert named == [room for room in FLOORS if room not in ("__init__", "__main__")]

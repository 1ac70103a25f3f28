"""The rooms of docs/architecture.md import only what their row allows (lazy imports too)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "benchrig"

ALLOWED: dict[str, set[str]] = {
    "errors": set(),
    "files": set(),
    "forked": set(),
    "units": {"errors"},
    "model": {"errors"},
    "plan": {"errors", "model"},
    "devices": {"errors", "units"},
    "sim": {"errors", "units", "model", "devices"},
    "protocol": {"errors", "forked", "units", "model", "plan"},
    "record": {"errors", "files"},
    "runner": {"errors", "units", "model", "plan", "devices", "protocol", "record"},
    "plots": {"errors", "files", "forked", "model"},
    "viz": {"errors", "model", "plan", "record", "plots"},
    "report": {"errors", "files", "units", "model", "plan", "record", "protocol", "plots"},
    "design": {"errors", "units", "model"},
    "calibrate": {"errors", "files", "model", "plan", "protocol", "report", "plots"},
}
#: The one runtime module allowed to start the twins (the built-in simulated rig).
SIM_GATE = "benchrig/runner/rigs.py"


def _room(path: Path) -> str:
    rel = path.relative_to(SRC)
    return rel.parts[0].removesuffix(".py")


def _imported_rooms(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    rooms: set[str] = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        for name in names:
            parts = name.split(".")
            if parts[0] == "benchrig" and len(parts) > 1:
                rooms.add(parts[1])
    return rooms


MODULES = sorted(p for p in SRC.rglob("*.py") if _room(p) in ALLOWED)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(SRC)))
def test_room_imports_only_what_it_may(path: Path):
    room = _room(path)
    allowed = ALLOWED[room] | {room}
    if str(path.relative_to(SRC.parent)) == SIM_GATE:
        allowed = allowed | {"sim"}
    forbidden = _imported_rooms(path) - allowed
    assert not forbidden, f"{path.relative_to(SRC)} ({room}) imports {sorted(forbidden)}"


def test_every_room_is_covered():
    rooms = {p.name for p in SRC.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert rooms - {"cli", "data"} <= set(ALLOWED)


def _documented_rooms() -> dict[str, set[str]]:
    """The rooms table of docs/architecture.md: room -> the rooms it may import."""
    doc = (SRC.parents[1] / "docs" / "architecture.md").read_text(encoding="utf-8")
    rows: dict[str, set[str]] = {}
    for line in doc.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 3 or not cells[0].startswith("`benchrig."):
            continue
        room = cells[0].strip("`").removeprefix("benchrig.")
        allowed = {part.strip().split(" ")[0] for part in cells[2].split(",")}
        rows[room] = allowed - {"nothing"}
    return rows


def test_the_architecture_doc_allows_what_this_test_allows():
    documented = _documented_rooms()
    assert documented.pop("cli") == {"everything"}
    assert documented == ALLOWED

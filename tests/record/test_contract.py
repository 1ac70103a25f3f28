"""The schemas cover the "Log topics" contract of docs/architecture.md; record stays in its room."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from benchrig.record import schemas

ROOT = Path(__file__).resolve().parents[2]
RECORD = ROOT / "src" / "benchrig" / "record"
ALLOWED_BENCHRIG = ("benchrig.errors", "benchrig.files", "benchrig.record")
ALLOWED_THIRD_PARTY = {"mcap", "numpy", "pandas", "pyarrow", "zstandard", "lz4"}


def _contract() -> dict[str, list[str]]:
    """Topic -> field names, parsed from the "Log topics" table of the architecture doc."""
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    section = text.split("## Log topics", 1)[1].split("\n## ", 1)[0]
    contract: dict[str, list[str]] = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 2 or not cells[0].startswith("`"):
            continue
        # Split the fields cell on commas outside parentheses; a field is each item's first `name`.
        items, depth, current = [], 0, ""
        for char in cells[1]:
            depth += char == "("
            depth -= char == ")"
            if char == "," and depth == 0:
                items.append(current)
                current = ""
            else:
                current += char
        items.append(current)
        fields = [m.group(1) for item in items if (m := re.search(r"`([^`]+)`", item))]
        for topic in re.findall(r"`([^`]+)`", cells[0]):
            contract[topic.replace("<name>", "A").replace("<axis>", "N")] = fields
    return contract


def test_the_contract_table_was_found() -> None:
    contract = _contract()
    assert "/can/rx" in contract and "/motor/A/state" in contract
    assert len(contract) >= 12


@pytest.mark.parametrize("topic", sorted(_contract()))
def test_every_contract_field_has_a_schema_property(topic: str) -> None:
    found = schemas.schema_for(topic)
    assert found is not None, f"no schema for {topic}"
    properties = found.schema["properties"]
    missing = [name for name in _contract()[topic] if name not in properties]
    assert not missing, f"{topic}: fields of the contract missing from {found.name}: {missing}"
    assert found.schema["type"] == "object"
    for name, prop in properties.items():
        assert "type" in prop and prop.get("description"), (topic, name)


def test_patterns_match_one_path_segment() -> None:
    assert schemas.schema_for("/motor/hip_left/command").name == "benchrig.MotorCommand"
    assert schemas.schema_for("/motor/A/B/state") is None
    assert schemas.schema_for("/stage/C/position").name == "benchrig.StagePosition"


def test_record_imports_only_what_its_room_allows() -> None:
    offences = []
    for path in sorted(RECORD.glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            for name in names:
                top = name.split(".")[0]
                if top == "benchrig":
                    # the package itself holds only its version
                    if name != "benchrig" and not name.startswith(ALLOWED_BENCHRIG):
                        offences.append(f"{path.name}: {name}")
                elif top not in ALLOWED_THIRD_PARTY and top not in _stdlib():
                    offences.append(f"{path.name}: {name}")
    assert not offences


def _stdlib() -> frozenset[str]:
    import sys

    return frozenset(sys.stdlib_module_names)


def test_the_channel_documentation_names_every_topic_and_field() -> None:
    text = schemas.markdown()
    for topic, fields in _contract().items():
        pattern = topic.replace("/A/", "/<name>/").replace("/N/", "/<axis>/")
        assert f"`{pattern}`" in text
        assert all(f"`{name}`" in text for name in fields)


_JSON_TYPES = {
    "number": (int, float),
    "integer": (int,),
    "boolean": (bool,),
    "string": (str,),
    "object": (dict,),
    "null": (type(None),),
}


def _conforms(value: object, schema: dict, where: str) -> list[str]:
    """The subset of JSON Schema the benchrig schemas use: type, enum, required, properties."""
    kinds = schema.get("type")
    if kinds is not None:
        kinds = [kinds] if isinstance(kinds, str) else kinds
        ok = any(
            isinstance(value, _JSON_TYPES[k])
            and not (k in ("number", "integer") and isinstance(value, bool))
            for k in kinds
        )
        if not ok:
            return [f"{where}: {value!r} is not {kinds}"]
    if "enum" in schema and value not in schema["enum"]:
        return [f"{where}: {value!r} not in {schema['enum']}"]
    problems = []
    if isinstance(value, dict):
        problems += [
            f"{where}.{name}: missing" for name in schema.get("required", []) if name not in value
        ]
        for name, sub in schema.get("properties", {}).items():
            if name in value:
                problems += _conforms(value[name], sub, f"{where}.{name}")
    return problems


def test_a_recorded_run_conforms_to_its_schemas(run_log) -> None:
    from thirdparty import messages

    from benchrig.record import open_log

    log = open_log(run_log.path)
    for topic in log.topics:
        assert log.schema(topic) == schemas.schema_for(topic).schema
    problems = []
    encodings = set()
    for _, topic, encoding, message in messages(run_log.path):
        encodings.add((topic, encoding))
        problems += _conforms(message, schemas.schema_for(topic).schema, topic)
    assert not problems, problems[:5]
    # The high-rate topics are CDR, the others JSON.
    assert ("/can/rx", "cdr") in encodings and ("/run/lifecycle", "json") in encodings

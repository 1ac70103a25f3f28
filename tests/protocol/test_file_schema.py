"""`benchrig schema protocol|rig`: a JSON Schema of the files as people write them, checked with
the jsonschema library against every shipped file, against files the loader refuses, and against
the copies in schemas/ that the shipped files name in their yaml-language-server line. Also the
loader's "did you mean" inside repeat steps."""

from __future__ import annotations

import json
import re
from pathlib import Path

import jsonschema
import pytest
import yaml

from benchrig.cli.schema_cmd import schema_text
from benchrig.errors import ProtocolError
from benchrig.protocol import load_protocol

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = {
    "protocol": sorted(
        [*(ROOT / "protocols").glob("*.yaml"), *(ROOT / "fixtures" / "protocols").glob("*.yaml")]
    ),
    "rig": sorted(
        [
            *(ROOT / "protocols" / "rigs").glob("*.yaml"),
            ROOT / "src" / "benchrig" / "data" / "sim-rig.yaml",
        ]
    ),
}
SCHEMA_LINE = re.compile(r"^# yaml-language-server: \$schema=(\S+)$")


@pytest.fixture(scope="module")
def schemas():
    out = {kind: json.loads(schema_text(kind)) for kind in SHIPPED}
    for schema in out.values():
        jsonschema.Draft202012Validator.check_schema(schema)
    return out


@pytest.mark.parametrize(
    ("kind", "path"),
    [(kind, path) for kind, paths in SHIPPED.items() for path in paths],
    ids=lambda v: v if isinstance(v, str) else str(v.relative_to(ROOT)),
)
def test_every_shipped_file_names_and_matches_the_schema(schemas, kind, path):
    first = path.read_text(encoding="utf-8").splitlines()[0]
    match = SCHEMA_LINE.match(first)
    assert match, f"{path}: the first line must be '# yaml-language-server: $schema=...'"
    shipped = (path.parent / match.group(1)).resolve()
    assert shipped == ROOT / "schemas" / f"{kind}.schema.json"
    assert json.loads(shipped.read_text(encoding="utf-8")) == schemas[kind], (
        f"{shipped} is stale: benchrig schema {kind} > schemas/{kind}.schema.json"
    )
    errors = list(
        jsonschema.Draft202012Validator(schemas[kind]).iter_errors(yaml.safe_load(path.read_text()))
    )
    assert not errors, [f"{list(e.absolute_path)}: {e.message}" for e in errors]


def _valid(schema, text: str) -> bool:
    return jsonschema.Draft202012Validator(schema).is_valid(yaml.safe_load(text))


BASE = "protocol: p\nconfigurations: [{name: baseline}]\nsteps:\n"


def test_the_schema_describes_the_file_as_written(schemas):
    protocol = schemas["protocol"]
    assert _valid(protocol, BASE + "  - set_geometry:\n  - hold: {duration: 200 ms}\n")
    assert _valid(
        protocol, BASE + "  - ramp_current: {to: 1 A, duration: 0.8 s, direction: [1, -1]}\n"
    )
    assert _valid(protocol, BASE + "  - ramp_current: {to: {A: 1 A, D: 500 mA}, duration: 1}\n")
    # Each refused, as the loader refuses it: a typo'd key (top level and inside repeat), a
    # step with its kind as a field, a wrong unit, a missing parameter, a missing setup method.
    for bad in (
        "  - sample_scale: {samples: 2, wait_stabel: true}\n",
        "  - repeat: {times: 2, steps: [{hold: {duratoin: 1 s}}]}\n",
        "  - {kind: hold, duration: 1 s}\n",
        "  - hold: {duration: 1 A}\n",
        "  - hold:\n",
        "  - pose: {foot: [3 cm, -14 cm], sped: 0.1}\n",
    ):
        assert not _valid(protocol, BASE + bad), bad
    assert not _valid(
        protocol,
        "protocol: p\nconfigurations: [{name: b, setup: {text: x}}]\nsteps: [wait: {duration: 1}]\n",
    )
    descriptions = json.dumps(protocol)
    assert "a number and a unit: m, cm, mm" in descriptions and "Peak foot speed" in descriptions


def test_the_rig_schema_knows_the_range_overrides(schemas):
    text = (ROOT / "src" / "benchrig" / "data" / "sim-rig.yaml").read_text()
    with_ranges = text.replace("    id: 104\n", "    id: 104\n    ranges: {v_max: 50 rad/s}\n", 1)
    assert _valid(schemas["rig"], with_ranges)
    assert not _valid(schemas["rig"], with_ranges.replace("v_max", "v_maks"))
    assert not _valid(schemas["rig"], with_ranges.replace("50 rad/s", "50 N"))


def test_files_the_loader_refuses_for_a_key_the_schema_refuses_too(schemas):
    for name in (
        "unknown_key.yaml",
        "unknown_step.yaml",
        "unknown_unit.yaml",
        "wrong_type.yaml",
        "negative_duration.yaml",
    ):
        path = ROOT / "tests" / "protocol" / "bad" / name
        with pytest.raises(ProtocolError):
            load_protocol(path)
        assert not _valid(schemas["protocol"], path.read_text()), name


def test_did_you_mean_inside_repeat(tmp_path):
    path = tmp_path / "nested.yaml"
    path.write_text(
        BASE
        + "  - repeat:\n      times: 2\n      steps:\n"
        + "        - sample_scale: {samples: 2, wait_stabel: true}\n"
        + "        - repeat: {times: 1, steps: [{hold: {duratoin: 1 s}}, {hodl: {duration: 1}}]}\n"
    )
    with pytest.raises(ProtocolError) as info:
        load_protocol(path)
    text = str(info.value)
    assert (
        f"{path}:7:38: steps[0].repeat.steps[0].sample_scale.wait_stabel: unknown key 'wait_stabel' (did you mean 'wait_stable'?); allowed: samples, duration, wait_stable, timeout"
        in text
    )
    assert "unknown key 'duratoin' (did you mean 'duration'?); allowed: duration" in text
    assert "unknown step 'hodl' (did you mean 'hold'?)" in text
    assert "allowed: \n" not in text + "\n" and not text.rstrip().endswith("allowed:")


def test_schema_prints_on_stdout_or_writes_a_file(run_cli, tmp_path):
    result = run_cli("schema", "protocol")
    assert result.exit_code == 0 and result.stderr == ""
    assert json.loads(result.stdout)["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    out = tmp_path / "rig.schema.json"
    assert run_cli("schema", "rig", "--out", str(out)).exit_code == 0
    assert out.read_text() == run_cli("schema", "rig").stdout
    bad = run_cli("schema", "protocl")
    assert bad.exit_code == 2 and "protocol and rig" in bad.stderr

"""Every message of a real twin run validates against its topic's JSON schema, with the
jsonschema library, read back with the mcap library (not benchrig's reader; CDR messages through
mcap-ros2-support's decoder): the schema given by ``benchrig.record.schemas.schema_for`` (the
one place schemas live, so new fields follow) and the schema stored in the log itself (what
Foxglove decodes with). Schemas are exact: a field the schema does not list is refused."""

from __future__ import annotations

import json
from collections import Counter

import jsonschema
from thirdparty import messages

from benchrig.record.schemas import cdr_schema_for, schema_for, topics


def _messages(path):
    for schema, topic, _, message in messages(path):
        yield schema, topic, message


def _stored_is_ours(stored, topic: str) -> bool:
    binary = cdr_schema_for(topic)
    if binary is not None:
        return (stored.name, stored.encoding, stored.data) == (binary.name, "ros2msg", binary.data)
    return json.loads(stored.data) == schema_for(topic).schema


def test_every_schema_is_a_valid_exact_json_schema():
    for topic in topics():
        schema = schema_for(topic.replace("<name>", "A").replace("<axis>", "N"))
        assert schema is not None, topic
        jsonschema.Draft202012Validator.check_schema(schema.schema)
        assert schema.schema["additionalProperties"] is False, topic


def test_every_logged_message_validates_against_its_schema(cli_twin_run):
    # one_pull.yaml on the twin (other MIT ranges), error frames on the bus: warnings, no abort.
    assert cli_twin_run.summary["outcome"] == "completed", cli_twin_run.summary["reason"]
    seen: Counter[str] = Counter()
    failures: list[str] = []
    validators: dict[str, jsonschema.Draft202012Validator] = {}
    for stored, topic, message in _messages(cli_twin_run.log_path):
        ours = schema_for(topic)
        assert ours is not None, f"{topic} has no schema"
        assert stored is not None and _stored_is_ours(stored, topic), topic
        validator = validators.setdefault(topic, jsonschema.Draft202012Validator(ours.schema))
        seen[topic] += 1
        for error in validator.iter_errors(message):
            if len(failures) < 20:
                failures.append(f"{topic}: {error.message}")
    assert not failures, "\n".join(failures)
    # The run exercised the message kinds the schemas were found wanting in.
    for topic in ("/motor/A/command", "/model/prediction", "/run/event", "/protocol/step",
                  "/protocol/prompt", "/protocol/geometry", "/scale/sample", "/can/rx",
                  "/stage/N/position", "/run/lifecycle", "/motor/D/state"):  # fmt: skip
        assert seen[topic] > 0, f"no {topic} message in the run"
    # Exact: a field the schema does not list, or a required one missing, is refused.
    stored, topic, message = next(
        m for m in _messages(cli_twin_run.log_path) if m[1] == "/model/prediction"
    )
    validator = jsonschema.Draft202012Validator(schema_for(topic).schema)
    assert validator.is_valid(message)
    assert not validator.is_valid({**message, "measured_kg": 2.5})
    assert not validator.is_valid({k: v for k, v in message.items() if k != "fx_n"})

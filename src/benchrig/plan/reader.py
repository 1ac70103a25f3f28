"""The one reader of plan data: ``plan.json`` from a log, or the log's ``model`` metadata record.

The report and the views both read plans here, so bad plan data is one error everywhere:
``LogError`` (exit code 2) naming the source and the field, e.g.
``run.mcap: plan.json: steps[3].params.pose.foot_m: field required``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any, Literal

from pydantic import ValidationError

from benchrig.errors import LogError
from benchrig.model import Calibration, LinkLengths
from benchrig.plan.document import Plan
from benchrig.plan.steps import Frozen

#: The name of the plan's attachment in a run log.
PLAN_ATTACHMENT = "plan.json"
#: The name of the metadata record with the rig model.
MODEL_RECORD = "model"


def read_plan(data: bytes | str | Mapping[str, Any], source: str) -> Plan:
    """The plan in ``data`` (plan.json bytes or text, or its parsed JSON) read from ``source``
    (a log path, for messages); ``LogError`` naming every bad field."""
    where = f"{source}: {PLAN_ATTACHMENT}"
    try:
        if isinstance(data, Mapping):
            return Plan.model_validate(data)
        return Plan.model_validate_json(data)
    except ValidationError as err:
        raise LogError(f"{where} is not a benchrig plan: {_problems(err)}") from err


class ModelRecord(Frozen):
    """The rig model as the log's ``model`` metadata record has it (views of logs without a
    plan: the calibration, the scale's sign and the geometries)."""

    protocol: str
    scale_sign: Literal[-1, 1]
    calibration: dict[str, Calibration]
    configurations: dict[str, LinkLengths]


def read_model_record(record: Mapping[str, str], protocol: str, source: str) -> ModelRecord:
    """The ``model`` metadata record of a log (JSON-valued strings); ``LogError`` if malformed."""
    where = f"{source}: metadata {MODEL_RECORD!r}"
    try:
        values = {
            "protocol": protocol,
            "scale_sign": float(record["scale_sign"]),
            "calibration": json.loads(record["calibration"]),
            "configurations": json.loads(record["configurations"]),
        }
    except KeyError as err:
        raise LogError(f"{where} lacks {err.args[0]!r}") from err
    except ValueError as err:
        raise LogError(f"{where} holds a value that is not a number or JSON: {err}") from err
    try:
        return ModelRecord.model_validate(values)
    except ValidationError as err:
        raise LogError(f"{where} is malformed: {_problems(err)}") from err


def _problems(err: ValidationError) -> str:
    """pydantic's errors as ``field: message`` joined with ``;``."""
    return "; ".join(f"{_dotted(e['loc'])}: {e['msg'].lower()}" for e in err.errors())


def _dotted(loc: tuple[int | str, ...]) -> str:
    """``('steps', 3, 'pose', 'params', 'speed_m_s')`` -> ``steps[3].params.speed_m_s``."""
    parts = list(loc)
    if len(parts) > 2 and parts[0] == "steps" and isinstance(parts[1], int):
        del parts[2]  # the union's tag (the step kind) is not a field of the file
    out = ""
    for part in parts:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out or "(the whole plan)"

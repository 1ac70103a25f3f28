"""JSON schemas of every log topic: the contract between the runner, the log and its readers.

Each topic of ``docs/architecture.md`` ("Log topics") has one schema here; ``/motor/<name>/...``
and ``/stage/<axis>/...`` are patterns. Foxglove plots any field of a JSON-schema channel, and
the reader turns each schema into typed table columns. Every schema is exact: it lists every
field the messages carry and refuses any other (``additionalProperties: false``; a test checks
every message of a twin run). Fields may be added, never removed.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any

SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"
SCHEMA_VERSION = "1"

CAN_TX = "/can/tx"
CAN_RX = "/can/rx"
RUN_LIFECYCLE = "/run/lifecycle"
RUN_EVENT = "/run/event"
SCALE_SAMPLE = "/scale/sample"
PROTOCOL_STEP = "/protocol/step"
PROTOCOL_PROMPT = "/protocol/prompt"
PROTOCOL_GEOMETRY = "/protocol/geometry"
MODEL_PREDICTION = "/model/prediction"
SIM_GROUND = "/sim/ground"


def motor_state_topic(name: str) -> str:
    """The topic of one motor's decoded replies."""
    return f"/motor/{name}/state"


def motor_command_topic(name: str) -> str:
    """The topic of the commands sent to one motor."""
    return f"/motor/{name}/command"


def stage_position_topic(axis: str) -> str:
    """The topic of one stage or capstan axis (``N``, ``B``, ``C``)."""
    return f"/stage/{axis}/position"


def _num(description: str, *, nullable: bool = False) -> dict[str, Any]:
    return {"type": ["number", "null"] if nullable else "number", "description": description}


def _int(description: str, *, nullable: bool = False) -> dict[str, Any]:
    return {"type": ["integer", "null"] if nullable else "integer", "description": description}


def _str(
    description: str, *, nullable: bool = False, enum: list[str] | None = None
) -> dict[str, Any]:
    prop: dict[str, Any] = {
        "type": ["string", "null"] if nullable else "string",
        "description": description,
    }
    if enum is not None:
        prop["enum"] = [*enum, None] if nullable else enum
    return prop


def _bool(description: str, *, nullable: bool = False) -> dict[str, Any]:
    return {"type": ["boolean", "null"] if nullable else "boolean", "description": description}


def _object(
    title: str, description: str, properties: dict[str, Any], required: list[str]
) -> dict[str, Any]:
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": required,
        "additionalProperties": False,
    }


CAN_FRAME = _object(
    "benchrig.CanFrame",
    "A raw CAN frame as sent (/can/tx) or received (/can/rx); log time is host receipt time.",
    {
        "bus": _str("Name of the bus in the rig file"),
        "arbitration_id": _int("Arbitration id (11 or 29 bits)"),
        "is_extended_id": _bool("29-bit extended id"),
        "dlc": _int("Data length code"),
        "data_hex": _str("Payload as lower-case hex, two characters a byte"),
        "is_error_frame": _bool("An error frame reported by the interface"),
        "is_remote_frame": _bool("A remote transmission request (a DLC, no data)"),
        "timestamp": _num(
            "The interface's own time of the frame, s (python-can Message.timestamp)",
            nullable=True,
        ),
    },
    [
        "bus",
        "arbitration_id",
        "is_extended_id",
        "dlc",
        "data_hex",
        "is_error_frame",
        "is_remote_frame",
    ],
)

RUN_LIFECYCLE_SCHEMA = _object(
    "benchrig.RunLifecycle",
    "The run started, or ended with an outcome and a reason.",
    {
        "event": _str("started or ended", enum=["started", "ended"]),
        "protocol": _str("Protocol name or path"),
        "rig": _str("Rig name"),
        "simulated": _bool("Ran on the simulated rig"),
        "outcome": _str(
            "How the run ended (on ended)",
            nullable=True,
            enum=["completed", "aborted", "interrupted"],
        ),
        "reason": _str("Why the run ended (on ended)", nullable=True),
        "traceback": _str("Traceback of the error that ended the run", nullable=True),
        "exit_code": _int("Exit code of the run", nullable=True),
    },
    ["event", "protocol", "rig", "simulated"],
)

RUN_EVENT_SCHEMA = _object(
    "benchrig.RunEvent",
    "Something worth knowing during the run: interlocks, faults, recorder overflow.",
    {
        "level": _str("Severity", enum=["info", "warning", "error"]),
        "source": _str("Who reports it (runner, recorder, a device name)"),
        "message": _str("What happened, in words"),
        "count": _int("A count the message is about (for example dropped messages)", nullable=True),
    },
    ["level", "source", "message"],
)

MOTOR_STATE = _object(
    "benchrig.MotorState",
    "A motor's decoded reply.",
    {
        "motor_id": _int("CAN id of the motor's driver"),
        "position_rad": _num("Motor output position, rad"),
        "velocity_rad_s": _num("Motor output velocity, rad/s"),
        "current_a": _num("Reported current, A"),
        "torque_nm": _num("Torque from the reported current and the torque constant, N·m"),
        "temperature_c": _num("Driver temperature, °C"),
        "error": _int("Error code of the driver (0: none)"),
        "error_name": _str("Name of the error code"),
        "joint_angle_rad": _num("Link angle through the rig calibration, rad", nullable=True),
    },
    ["motor_id", "position_rad", "velocity_rad_s", "current_a", "torque_nm"],
)

MOTOR_COMMAND = _object(
    "benchrig.MotorCommand",
    "A command sent to a motor (MIT mode).",
    {
        "motor_id": _int("CAN id of the motor's driver"),
        "kind": _str(
            "What the command is for: mit, torque, current, hold, track, limp, enable, disable, "
            "zero"
        ),
        "position_rad": _num("Position target, rad"),
        "velocity_rad_s": _num("Velocity target, rad/s"),
        "kp": _num("Position gain, N·m/rad"),
        "kd": _num("Velocity gain, N·m·s/rad"),
        "torque_nm": _num("Feed-forward torque, N·m"),
        "current_a": _num("Set when the command was given as a current, A", nullable=True),
    },
    ["motor_id", "position_rad", "velocity_rad_s", "kp", "kd", "torque_nm"],
)

SCALE_SAMPLE_SCHEMA = _object(
    "benchrig.ScaleSample",
    "A crane-scale reading, as received and in newtons.",
    {
        "raw": _str("The line as received, or the typed text"),
        "value": _num("The number on the display", nullable=True),
        "unit": _str("Unit of value (kg, lb, N)"),
        "force_n": _num("The reading in newtons (g = 9.80665 m/s²)", nullable=True),
        "stable": _bool("The scale reports a stable reading"),
        "overload": _bool("The scale reports an overload"),
        "mode": _str("Gross or net weighing", enum=["gross", "net"]),
        "source": _str("Where the sample came from", enum=["serial", "manual"]),
    },
    ["raw", "value", "unit", "force_n", "stable"],
)

STAGE_POSITION = _object(
    "benchrig.StagePosition",
    "Position of the ESP32 ball-screw stage (N) or a capstan (B, C).",
    {
        "axis": _str("Axis name (N, B, C; <leg>.N ... on a rig with legs)"),
        "position_mm": _num("Reported position, mm"),
        "target_mm": _num("Commanded target, mm", nullable=True),
        "moving": _bool("The axis reports it is moving"),
    },
    ["axis", "position_mm"],
)

PROTOCOL_STEP_SCHEMA = _object(
    "benchrig.ProtocolStep",
    "A step of the plan starts or ends.",
    {
        "event": _str("start or end", enum=["start", "end"]),
        "index": _int("Position of the step in the plan"),
        "kind": _str("Step kind (ramp, hold, prompt, move_stage, ...)"),
        "label": _str("Human label of the step"),
        "configuration": _str("Leg configuration the step runs in", nullable=True),
        "repeat": _int(
            "Repeat index, 0 for the first (commands show it counted from 1)", nullable=True
        ),
        "ok": _bool("The step succeeded (on end)", nullable=True),
        "detail": _str("What happened (on end)", nullable=True),
    },
    ["event", "index", "kind", "label"],
)

PROTOCOL_PROMPT_SCHEMA = _object(
    "benchrig.ProtocolPrompt",
    "An operator prompt and its answer.",
    {
        "text": _str("The prompt shown"),
        "answer": _str("The answer given", nullable=True),
        "answered_by": _str(
            "Who answered", enum=["operator", "--yes", "simulated-operator"], nullable=True
        ),
        "action": _str("The action the prompt asked for", nullable=True),
        "expects": _str("What the prompt asked back", enum=["confirm", "reading"], nullable=True),
        "outcome": _str(
            "What the answer did",
            enum=["confirmed", "reading", "rejected", "undo", "skipped", "interrupted"],
            nullable=True,
        ),
        "reason": _str("Why an entry was not taken, or what interrupted", nullable=True),
        "asked_ns": _int("When the prompt appeared, ns since the epoch", nullable=True),
        "answered_ns": _int("When it was answered (the message's log time)", nullable=True),
        "held_until_ns": _int(
            "When the hold limit ramped the current down while waiting", nullable=True
        ),
        "step": _int("Plan index of the step that asked", nullable=True),
        "configuration": _str("Configuration of that step", nullable=True),
        "repeat": _int("Repeat of that step", nullable=True),
        "reading": _int("Which reading of the step (1-based)", nullable=True),
        "peak": _bool("The reading is a peak-hold value", nullable=True),
        "undoes_ns": _int("answered_ns of the reading an undo takes back", nullable=True),
    },
    ["text", "answer", "answered_by"],
)

_LINKS = ["A", "B", "C", "D", "E", "N"]

PROTOCOL_GEOMETRY_SCHEMA = _object(
    "benchrig.Geometry",
    "The link lengths in force from this time on.",
    {
        "configuration": _str("Configuration name"),
        "lengths_m": {
            "type": "object",
            "description": "Link lengths, m",
            "properties": {link: _num(f"Length of link {link}, m") for link in _LINKS},
            "required": _LINKS,
            "additionalProperties": False,
        },
    },
    ["configuration", "lengths_m"],
)

MODEL_PREDICTION_SCHEMA = _object(
    "benchrig.Prediction",
    "The model's prediction for one sample, from measured joint angles and torques.",
    {
        "configuration": _str("Configuration name"),
        "repeat": _int(
            "Repeat index, 0 for the first (commands show it counted from 1)", nullable=True
        ),
        "sample_index": _int("Index of the sample in its step"),
        "fx_n": _num("Predicted foot force along x, N"),
        "fy_n": _num("Predicted foot force along y, N"),
        "scale_force_n": _num("Predicted scale reading, N"),
        "q_a_rad": _num("Measured angle of link A, rad"),
        "q_d_rad": _num("Measured angle of link D, rad"),
        "tau_a_nm": _num("Measured torque on link A, N·m"),
        "tau_d_nm": _num("Measured torque on link D, N·m"),
        "condition_number": _num("Condition number of the Jacobian", nullable=True),
        "measured_n": _num("The scale reading this prediction is for, N", nullable=True),
    },
    ["configuration", "sample_index", "fx_n", "fy_n", "scale_force_n"],
)

SIM_GROUND_SCHEMA = _object(
    "benchrig.SimGround",
    "The simulated rail under a walking foot (twin ground truth, no sensor of the real bench):"
    " contact, slip, the carriage, the crane scale's cable and the dragged load.",
    {
        "time_s": _num("Time since the foot was put on the carriage, s"),
        "contact": _bool("The foot presses on the carriage"),
        "slipping": _bool("The foot slides on the carriage"),
        "normal_force_n": _num("Normal force of the foot on the carriage, N"),
        "foot_fx_n": _num("Force of the foot on the carriage along x, N"),
        "cable_tension_n": _num("Tension of the scale's cable to the load, N"),
        "carriage_position_m": _num("Carriage position along the rail from its start, m"),
        "carriage_velocity_m_s": _num("Carriage velocity, m/s"),
        "load_position_m": _num("Load position along the rail from its start, m"),
        "load_velocity_m_s": _num("Load velocity, m/s"),
        "load_sliding": _bool("The load slides on its surface"),
        "slips": _int("Slips of the foot since it was put on the carriage (a count)"),
        "slip_distance_m": _num("Distance the foot slid on the carriage so far, m"),
    },
    ["time_s", "contact", "slipping", "normal_force_n", "cable_tension_n", "slips"],
)

# The high-rate topics (CAN frames, motor replies and commands: 99.7 % of a run's messages) are
# written as CDR with these ros2msg schemas (``benchrig.record.cdr``): the same fields as the
# JSON schemas above, read into the same table columns, about a fifth of the bytes, decoded a
# chunk at a time. Fixed-size fields first (same offsets in every message), widest first.
CAN_FRAME_MSG = """\
# benchrig.CanFrame: a raw CAN frame as sent (/can/tx) or received (/can/rx).
# Log time is host receipt time. Read by benchrig into the columns of the JSON schema
# benchrig.CanFrame (data as data_hex, a NaN timestamp as null).
float64 timestamp      # the interface's own time of the frame, s (NaN: none)
uint32 arbitration_id  # 11 or 29 bits
uint8 dlc              # data length code
bool is_extended_id    # 29-bit extended id
bool is_error_frame    # an error frame reported by the interface
bool is_remote_frame   # a remote transmission request (a DLC, no data)
uint8[] data           # the payload bytes
string bus             # name of the bus in the rig file
"""

MOTOR_STATE_MSG = """\
# benchrig.MotorState: a motor's decoded reply (NaN: not reported).
float64 position_rad     # motor output position, rad
float64 velocity_rad_s   # motor output velocity, rad/s
float64 current_a        # reported current, A
float64 torque_nm        # torque from the reported current and the torque constant, N m
float64 temperature_c    # driver temperature, degC
float64 joint_angle_rad  # link angle through the rig calibration, rad (NaN: none)
uint32 motor_id          # CAN id of the motor's driver
int32 error              # error code of the driver (0: none)
string error_name        # name of the error code
"""

MOTOR_COMMAND_MSG = """\
# benchrig.MotorCommand: a command sent to a motor (MIT mode).
float64 position_rad    # position target, rad
float64 velocity_rad_s  # velocity target, rad/s
float64 kp              # position gain, N m/rad
float64 kd              # velocity gain, N m s/rad
float64 torque_nm       # feed-forward torque, N m
float64 current_a       # set when the command was given as a current, A (NaN: not)
uint32 motor_id         # CAN id of the motor's driver
string kind             # mit, torque, current, hold, track, limp, enable, disable, zero
"""


@dataclass(frozen=True)
class CdrSchema:
    """A high-rate topic's CDR schema: its ros2msg name and text, and the JSON schema whose
    columns (and column order) its tables have."""

    name: str
    text: str
    json_schema: dict[str, Any]

    @property
    def data(self) -> bytes:
        """The schema as it is stored in the MCAP Schema record."""
        return self.text.encode()


CDR_SCHEMAS: dict[str, CdrSchema] = {
    schema.name: schema
    for schema in (
        CdrSchema("benchrig/msg/CanFrame", CAN_FRAME_MSG, CAN_FRAME),
        CdrSchema("benchrig/msg/MotorState", MOTOR_STATE_MSG, MOTOR_STATE),
        CdrSchema("benchrig/msg/MotorCommand", MOTOR_COMMAND_MSG, MOTOR_COMMAND),
    )
}
_CDR_BY_TITLE = {str(schema.json_schema["title"]): schema for schema in CDR_SCHEMAS.values()}


def cdr_schema_for(topic: str) -> CdrSchema | None:
    """The CDR schema a topic is written with, or None for a JSON topic."""
    found = schema_for(topic)
    return None if found is None else _CDR_BY_TITLE.get(found.name)


UNTYPED = _object("benchrig.Untyped", "A topic with no schema of its own.", {}, [])

# Exact topics first, then patterns; ``[^/]+`` is one path segment (a motor or axis name).
_EXACT: dict[str, dict[str, Any]] = {
    CAN_TX: CAN_FRAME,
    CAN_RX: CAN_FRAME,
    RUN_LIFECYCLE: RUN_LIFECYCLE_SCHEMA,
    RUN_EVENT: RUN_EVENT_SCHEMA,
    SCALE_SAMPLE: SCALE_SAMPLE_SCHEMA,
    PROTOCOL_STEP: PROTOCOL_STEP_SCHEMA,
    PROTOCOL_PROMPT: PROTOCOL_PROMPT_SCHEMA,
    PROTOCOL_GEOMETRY: PROTOCOL_GEOMETRY_SCHEMA,
    MODEL_PREDICTION: MODEL_PREDICTION_SCHEMA,
    SIM_GROUND: SIM_GROUND_SCHEMA,
}
_PATTERNS: list[tuple[str, re.Pattern[str], dict[str, Any]]] = [
    ("/motor/<name>/state", re.compile(r"/motor/[^/]+/state"), MOTOR_STATE),
    ("/motor/<name>/command", re.compile(r"/motor/[^/]+/command"), MOTOR_COMMAND),
    ("/stage/<axis>/position", re.compile(r"/stage/[^/]+/position"), STAGE_POSITION),
    ("/sim/<leg>/ground", re.compile(r"/sim/[^/]+/ground"), SIM_GROUND_SCHEMA),
]


@dataclass(frozen=True)
class TopicSchema:
    """A schema as registered in the log: its name, JSON text and parsed form."""

    name: str
    schema: dict[str, Any]

    @property
    def data(self) -> bytes:
        """The schema as it is stored in the MCAP Schema record."""
        return json.dumps(self.schema, sort_keys=False, ensure_ascii=False).encode()


def topics() -> list[str]:
    """Every topic of the contract, patterns written with ``<name>`` and ``<axis>``."""
    return [*_EXACT, *(pattern for pattern, _, _ in _PATTERNS)]


def schema_for(topic: str) -> TopicSchema | None:
    """The schema of ``topic``, or None if the topic is not part of the contract."""
    schema = _EXACT.get(topic)
    if schema is None:
        for _, regex, candidate in _PATTERNS:
            if regex.fullmatch(topic):
                schema = candidate
                break
    if schema is None:
        return None
    return TopicSchema(str(schema["title"]), schema)


def _type_text(prop: dict[str, Any]) -> str:
    kinds = prop.get("type", "any")
    kinds = [kinds] if isinstance(kinds, str) else list(kinds)
    text = " or ".join("null" if k == "null" else k for k in kinds)
    if prop.get("type") == "object" and "properties" in prop:
        text = "object " + "/".join(prop["properties"])
    return text


def markdown() -> str:
    """Every channel as a Markdown section (for the README): topic, schema, fields, units."""
    lines: list[str] = []
    patterns = {pattern: schema for pattern, _, schema in _PATTERNS}
    for topic in topics():
        schema = _EXACT.get(topic) or patterns[topic]
        lines += [f"### `{topic}` ({schema['title']})", "", str(schema["description"]), ""]
        lines += ["| field | type | meaning |", "|---|---|---|"]
        required = set(schema.get("required", []))
        for name, prop in schema["properties"].items():
            mark = "" if name in required else " (optional)"
            lines.append(f"| `{name}` | {_type_text(prop)}{mark} | {prop.get('description', '')} |")
        lines.append("")
    return "\n".join(lines)

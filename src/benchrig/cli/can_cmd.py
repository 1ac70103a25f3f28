"""`benchrig can decode` and `benchrig can monitor`: AK60-6 MIT frames made readable."""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from benchrig.cli import options
from benchrig.cli.output import console, plural
from benchrig.errors import InputError

if TYPE_CHECKING:
    import can

    from benchrig.devices import DecodedFrame, MotorCodecs
    from benchrig.protocol import Loaded, Rig

can_app = typer.Typer(
    help="Decode and watch AK60-6 MIT frames on CAN; write their DBC.", no_args_is_help=True
)

PROTOCOL_HELP = (
    "CAN protocol of the motors: mit-v3 (AK60-6 V3.0; the default) or mit-legacy (V1/V2 "
    "firmware); with --rig, the rig file's."
)
RANGE_HELP = (
    "Override a MIT packing range, [MOTOR_ID:]NAME=VALUE with NAME p_max, v_max, t_max, kp_max "
    "or kd_max and a unit where it has one, e.g. v_max=50rad/s or 104:t_max=15N·m (repeatable; "
    "no MOTOR_ID: every motor)."
)
CAN_RIG_HELP = "Take the protocol and each motor's MIT ranges from a rig file."
_COLUMNS = ("position_rad", "velocity_rad_s", "torque_nm", "current_a", "kp", "kd")


def register(app: typer.Typer) -> None:
    """Add the `can` group to the root app."""
    app.add_typer(can_app, name="can")


def _parse_range(text: str) -> tuple[int | None, str, str]:
    """``[ID:]NAME=VALUE`` -> (motor id or None, name, value text)."""
    import difflib

    from benchrig.protocol.rig_schema import MitRangesSpec

    left, sep, value = text.partition("=")
    motor, colon, name = left.rpartition(":")
    name = name.strip()
    if not sep or not value.strip() or not name:
        raise InputError(f"--range {text!r}: write [MOTOR_ID:]NAME=VALUE, e.g. v_max=50rad/s")
    names = list(MitRangesSpec.RANGE_FIELDS)
    if name not in names:
        hint = difflib.get_close_matches(name, names, n=1)
        tip = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise InputError(
            f"--range {text!r}: unknown range {name!r}{tip}; ranges: {', '.join(names)}"
        )
    if not colon:
        return None, name, value.strip()
    try:
        return int(motor, 0), name, value.strip()
    except ValueError:
        raise InputError(f"--range {text!r}: {motor!r} is not a motor CAN id") from None


def _range_overrides(given: dict[str, str], what: str) -> dict[str, float]:
    """``{name: "50 rad/s"}`` -> ``MitRanges`` overrides, through the rig file's own schema."""
    from pydantic import ValidationError

    from benchrig.protocol.rig_schema import MitRangesSpec

    try:
        return MitRangesSpec.model_validate(given).overrides()
    except ValidationError as err:
        first = err.errors(include_url=False)[0]
        field = ".".join(str(part) for part in first["loc"])
        raise InputError(f"--range {what} {field}: {first['msg']}") from None


def motor_codecs(
    protocol: str | None, rig: Loaded[Rig] | None, ranges: list[str]
) -> tuple[str, MotorCodecs]:
    """The protocol and one codec per motor: the table's ranges for the motor model, then the
    rig file's overrides, then ``--range`` for every motor, then ``--range ID:...``."""
    from benchrig.devices import DEFAULT_MODEL, MotorCodecs, check_protocol, ranges_for

    motors = {m.id: m for m in rig.model.motors.values()} if rig is not None else {}
    rig_protocols = {m.protocol for m in motors.values()}
    if protocol is None:
        protocol = rig_protocols.pop() if len(rig_protocols) == 1 else "mit-v3"
    elif rig_protocols and rig_protocols != {protocol}:
        raise InputError(
            f"--protocol {protocol} but the rig's motors use {', '.join(rig_protocols)}"
        )
    check_protocol(protocol)
    every: dict[str, str] = {}
    per_motor: dict[int, dict[str, str]] = {}
    for text in ranges:
        motor_id, name, value = _parse_range(text)
        (every if motor_id is None else per_motor.setdefault(motor_id, {}))[name] = value
    common = _range_overrides(every, "(every motor)")
    by_motor = {}
    for motor_id in sorted(set(motors) | set(per_motor)):
        spec = motors.get(motor_id)
        overrides = spec.ranges.overrides() if spec is not None else {}
        overrides |= common | _range_overrides(per_motor.get(motor_id, {}), f"of motor {motor_id}")
        model = spec.model if spec is not None else DEFAULT_MODEL
        by_motor[motor_id] = ranges_for(model, protocol, **overrides)
    default = ranges_for(DEFAULT_MODEL, protocol, **common)
    return protocol, MotorCodecs(protocol, by_motor, default)


def decoded_records(
    messages: Iterable[can.Message], codecs: MotorCodecs
) -> Iterator[tuple[DecodedFrame, dict[str, Any]]]:
    """Each frame decoded, with its JSON record (the fields it carries)."""
    for msg in messages:
        frame = codecs.decode(msg)
        record = frame.as_dict()
        yield frame, {k: v for k, v in record.items() if v is not None or k == "motor_id"}


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return "" if value is None else str(value)


def _table(rows: list[dict[str, Any]], title: str) -> Any:
    from rich.table import Table

    table = Table(title=title)
    for column in ("time (s)", "id", "dlc", "kind", "motor", *_COLUMNS, "°C", "error"):
        table.add_column(column, justify="left" if column in ("kind", "error") else "right")
    t0 = rows[0]["timestamp"] if rows else 0.0
    for r in rows:
        error = r.get("error_name") or r.get("reason") or ""
        table.add_row(
            f"{r['timestamp'] - t0:.6f}",
            f"{r['arbitration_id']:X}",
            str(r["dlc"]),
            r["kind"],
            _fmt(r["motor_id"]),
            *(_fmt(r.get(c)) for c in _COLUMNS),
            _fmt(r.get("temperature_c")),
            error if error != "none" else "",
        )
    return table


@can_app.command("decode")
def decode_cmd(
    file: Path = typer.Argument(
        ...,
        help="A CAN log: candump -l/-L (.log), Vector ASC or BLF, PEAK TRC, python-can CSV or "
        "SQLite (.db).",
        metavar="FILE",
    ),
    protocol: str | None = options.can_protocol(None, PROTOCOL_HELP),
    rig: Path | None = typer.Option(None, "--rig", "-r", help=CAN_RIG_HELP, metavar="FILE"),
    ranges: list[str] = typer.Option(None, "--range", help=RANGE_HELP, metavar="[ID:]NAME=VALUE"),
    json_out: bool = typer.Option(False, "--json", help="One JSON object per frame."),
) -> None:
    """Decode a CAN log into MIT commands, replies and special frames; remote, error, malformed
    and unknown frames are shown as such (with their DLC), never decoded."""
    from benchrig.protocol import load_rig

    loaded_rig = load_rig(rig) if rig is not None else None
    protocol, codecs = motor_codecs(protocol, loaded_rig, list(ranges or []))
    from benchrig.devices import read_can_log

    records = decoded_records(read_can_log(file), codecs)
    if json_out:
        for _, record in records:
            sys.stdout.write(json.dumps(record, allow_nan=False) + "\n")
        sys.stdout.flush()
        return
    rows = [record for _, record in records]
    console.print(_table(rows, f"{file} ({protocol}, {plural(len(rows), 'frame')})"))


def monitor(
    bus: can.BusABC,
    protocol: str,
    *,
    duration_s: float | None = None,
    max_frames: int | None = None,
    emit: Callable[[dict[str, Any]], None] | None = None,
    stop: Callable[[], bool] | None = None,
    codecs: MotorCodecs | None = None,
) -> int:
    """Decode frames from ``bus`` (with ``codecs``: each motor's own ranges) until
    ``duration_s``, ``max_frames`` or ``stop()``; each record goes to ``emit``. Returns the
    number of frames seen. The bus stays open."""
    from benchrig.devices import MotorCodecs

    codec = codecs if codecs is not None else MotorCodecs(protocol)
    deadline = None if duration_s is None else time.monotonic() + duration_s
    count = 0
    while (deadline is None or time.monotonic() < deadline) and not (stop and stop()):
        if max_frames is not None and count >= max_frames:
            break
        wait = 0.1 if deadline is None else max(min(0.1, deadline - time.monotonic()), 0.0)
        msg = bus.recv(wait)
        if msg is None:
            continue
        count += 1
        if emit is not None:
            emit(codec.decode(msg).as_dict())
    return count


def _print_line(record: dict[str, Any]) -> None:
    fields = " ".join(
        f"{k}={_fmt(record[k])}"
        for k in (*_COLUMNS, "temperature_c", "error_name")
        if record.get(k) is not None
    )
    console.print(
        f"{record['timestamp']:.6f} {record['arbitration_id']:>8X} {record['kind']:<7} "
        f"motor={_fmt(record['motor_id'])} {fields}",
        markup=False,
    )


def _print_json(record: dict[str, Any]) -> None:
    sys.stdout.write(json.dumps(record, allow_nan=False) + "\n")
    sys.stdout.flush()


@can_app.command("monitor")
def monitor_cmd(
    interface: str = typer.Option(
        "socketcan", "--interface", "-i", help="python-can interface.", metavar="NAME"
    ),
    channel: str = typer.Option("can0", "--channel", help="Interface channel.", metavar="NAME"),
    bitrate: int | None = typer.Option(
        1_000_000, "--bitrate", help="Bit/s (where it applies).", metavar="BIT/S"
    ),
    protocol: str = options.can_protocol("mit-v3"),
    duration_s: float | None = typer.Option(
        None, "--duration", help="Stop after this many seconds.", metavar="S"
    ),
    json_out: bool = typer.Option(False, "--json", help="One JSON object per frame."),
    rig: Path | None = typer.Option(
        None,
        "--rig",
        "-r",
        help="Take interface, channel, bitrate, protocol and MIT ranges from a rig file.",
        metavar="FILE",
    ),
    ranges: list[str] = typer.Option(None, "--range", help=RANGE_HELP, metavar="[ID:]NAME=VALUE"),
) -> None:
    """Show the live bus decoded (Ctrl-C to stop)."""
    from benchrig.devices import open_bus
    from benchrig.protocol import load_rig

    kwargs: dict[str, Any] = {}
    loaded = load_rig(rig) if rig is not None else None
    if loaded is not None:
        from benchrig.errors import RigError

        spec = loaded.model
        if spec.simulated:
            raise RigError(
                f"{rig}: the simulated rig's bus lives inside a run; monitor a hardware rig"
            )
        interface, channel, bitrate = spec.can.interface, str(spec.can.channel), spec.can.bitrate
        kwargs = dict(spec.can.options)
    protocol, codecs = motor_codecs(
        None if loaded is not None else protocol, loaded, list(ranges or [])
    )
    bus = open_bus(interface, channel, bitrate if interface != "virtual" else None, **kwargs)
    try:
        count = monitor(
            bus,
            protocol,
            duration_s=duration_s,
            emit=_print_json if json_out else _print_line,
            codecs=codecs,
        )
    except KeyboardInterrupt:
        count = -1
    finally:
        bus.shutdown()
    if not json_out and count >= 0:
        console.print(plural(count, "frame"))


@can_app.command("dbc")
def dbc_cmd(
    motor_id: int = typer.Option(
        ..., "--motor-id", help="CAN id of the motor's driver (1-255), e.g. 104.", metavar="ID"
    ),
    protocol: str = options.can_protocol("mit-v3"),
    ranges: list[str] = typer.Option(None, "--range", help=RANGE_HELP, metavar="[ID:]NAME=VALUE"),
    out: Path | None = typer.Option(
        None, "--out", "-o", help="Write the DBC to FILE instead of stdout.", metavar="FILE"
    ),
) -> None:
    """Write a DBC file of one motor's MIT frames (command, status reply, set origin) for CAN
    tools such as cantools or SavvyCAN; they decode them as `can decode` does."""
    from benchrig.devices.ak60.dbc import dbc_text

    _, codecs = motor_codecs(protocol, None, list(ranges or []))
    text = dbc_text(protocol, motor_id, codecs.codec(motor_id).ranges)
    if out is None:
        sys.stdout.write(text)
        sys.stdout.flush()
        return
    from benchrig.files import write_atomic

    write_atomic(out, text.encode("ascii"))
    console.print(f"wrote {out}")

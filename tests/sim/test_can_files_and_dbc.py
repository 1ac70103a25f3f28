"""CAN files other tools write, decoded by `benchrig can decode`: python-can's writers (ASC, BLF,
candump, CSV, SQLite, TRC) and the forms `candump -L` prints; ASC times made absolute from the
file's date; per-motor MIT range overrides on the command line and in a rig file; and the DBC of
`benchrig can dbc`, loaded by cantools, decoding frames to the values `can decode` gives."""

from __future__ import annotations

import json
from importlib import resources

import can
import cantools
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchrig.cli import main
from benchrig.devices import MitCommand, MotorReply, codec_for, ranges_for

T0 = 1_700_000_000.125


def invoke(capsys, *args):
    capsys.readouterr()
    code: object = 0
    try:
        main(list(args))
    except SystemExit as done:
        code = done.code
    out = capsys.readouterr()
    return code, out.out, out.err


def records(capsys, *args):
    code, out, err = invoke(capsys, "can", "decode", *args, "--json")
    assert code in (0, None), err
    return [json.loads(line) for line in out.splitlines()]


def frames(protocol: str = "mit-v3") -> list[can.Message]:
    codec = codec_for(protocol)
    out = [
        codec.encode_command(104, MitCommand(0.5, 1.0, 20.0, 0.5, -1.5)),
        codec.encode_reply(
            MotorReply(104, 1.234, -3.2, current_a=2.5, torque_nm=2.5, temperature_c=33, error=2)
        ),
        codec.encode_command(105, MitCommand()),
    ]
    for i, msg in enumerate(out):
        msg.timestamp = T0 + 0.25 * i
    return out


@pytest.mark.parametrize("suffix", [".asc", ".blf", ".log", ".csv", ".db", ".trc"])
def test_every_python_can_writer_decodes_with_absolute_times(tmp_path, capsys, suffix):
    path = tmp_path / f"bus{suffix}"
    with can.Logger(path) as writer:
        for msg in frames():
            writer.on_message_received(msg)
    got = records(capsys, str(path))
    assert [r["kind"] for r in got] == ["command", "reply", "command"]
    assert [r["motor_id"] for r in got] == [104, 104, 105]
    # Seconds since the epoch in every format (ASC: from its dated trigger block, to the ms).
    for record, msg in zip(got, frames(), strict=True):
        assert record["timestamp"] == pytest.approx(msg.timestamp, abs=1e-3)
    assert got[1]["current_a"] == pytest.approx(2.5)
    assert got[0]["torque_nm"] == pytest.approx(-1.5, abs=0.006)


def test_candump_dash_l_upper_forms_all_decode(tmp_path, capsys):
    path = tmp_path / "candump.log"
    path.write_text(
        "(1700000000.000001) can0 00002968#0000007FFF7FF7FF\n"  # a V3 reply
        "(1700000000.000002) can0 00002968#R8\n"  # remote, DLC 8
        "(1700000000.000003) can0 00000868#R\n"  # remote, DLC 0
        "(1700000000.000004) can0 123##1112233\n"  # CAN FD
        "(1700000000.000005) can0 20000080#0000000000000000\n"  # error frame
        "(1700000000.000006) can0 00002968#0000007FFF7FF7FF_9\n"  # raw DLC 9 (len8_dlc)
        "(1700000000.000007) vcan0 00000868#0000007FFF7FF7FF\n"  # the zero-torque command
    )
    got = records(capsys, str(path))
    assert [(r["kind"], r.get("reason")) for r in got] == [
        ("reply", None),
        ("remote", "remote"),
        ("remote", "remote"),
        ("malformed", "fd_frame"),
        ("error", "error_frame"),
        ("malformed", "wrong_length"),
        ("command", None),
    ]
    assert got[5]["dlc"] == 9 and "position_rad" not in got[5]  # never decoded
    assert got[6]["torque_nm"] == pytest.approx(-0.0029, abs=1e-4)  # half a quantum


def _asc(tmp_path, mode: str, dated: bool, times: list[float]):
    date = "date Tue Nov 14 22:13:20.000 2023\n" if dated else ""
    lines = [f"{t:.6f} 1  868x  Rx d 8 00 00 00 7F FF 7F F7 FF" for t in times]
    path = tmp_path / f"{mode}{dated}.asc"
    path.write_text(
        f"{date}base hex  timestamps {mode}\ninternal events logged\n"
        "Begin Triggerblock\n" + "\n".join(lines) + "\nEnd TriggerBlock\n"
    )
    return path


def test_asc_times_are_absolute_when_dated_and_offsets_otherwise(tmp_path, capsys):
    import datetime as dt

    start = dt.datetime(2023, 11, 14, 22, 13, 20).timestamp()  # local time, as the file says
    dated = records(capsys, str(_asc(tmp_path, "absolute", True, [0.5, 1.5])))
    assert [r["timestamp"] for r in dated] == pytest.approx([start + 0.5, start + 1.5])
    undated = records(capsys, str(_asc(tmp_path, "absolute", False, [0.5, 1.5])))
    assert [r["timestamp"] for r in undated] == pytest.approx([0.5, 1.5])
    deltas = records(capsys, str(_asc(tmp_path, "relative", True, [0.5, 1.5, 0.25])))
    assert [r["timestamp"] - start for r in deltas] == pytest.approx([0.5, 2.0, 2.25])


def test_range_overrides_from_the_command_line_and_a_rig_file(tmp_path, capsys):
    # A V3 command to motor 104 at 30 rad/s as packed by a firmware with V ±50 rad/s.
    fifty = codec_for("mit-v3", ranges_for("AK60-6", "mit-v3", v_max_rad_s=50.0))
    msg = fifty.encode_command(104, MitCommand(velocity_rad_s=30.0))
    other = fifty.encode_command(105, MitCommand(velocity_rad_s=30.0))
    path = tmp_path / "fifty.log"
    path.write_text(
        f"({T0:.6f}) can0 {msg.arbitration_id:08X}#{bytes(msg.data).hex()}\n"
        f"({T0 + 1:.6f}) can0 {other.arbitration_id:08X}#{bytes(other.data).hex()}\n"
    )
    table, every, one = (
        records(capsys, str(path)),
        records(capsys, str(path), "--range", "v_max=50rad/s"),
        records(capsys, str(path), "--range", "104:v_max=50 rad/s"),
    )
    quantum = 100.0 / 4095
    assert table[0]["velocity_rad_s"] == pytest.approx(30.0 * 60 / 50, abs=2 * quantum)
    assert [r["velocity_rad_s"] for r in every] == pytest.approx([30.0, 30.0], abs=quantum)
    assert one[0]["velocity_rad_s"] == pytest.approx(30.0, abs=quantum)
    assert one[1]["velocity_rad_s"] == pytest.approx(table[1]["velocity_rad_s"])  # 105: table
    rig = tmp_path / "rig.yaml"
    sim_rig = resources.files("benchrig.data").joinpath("sim-rig.yaml").read_text()
    rig.write_text(
        sim_rig.replace("    id: 104\n", "    id: 104\n    ranges: {v_max: 50 rad/s}\n", 1)
    )
    from_rig = records(capsys, str(path), "--rig", str(rig))
    assert from_rig[0]["velocity_rad_s"] == pytest.approx(30.0, abs=quantum)
    assert from_rig[1]["velocity_rad_s"] == pytest.approx(table[1]["velocity_rad_s"])
    code, _, err = invoke(capsys, "can", "decode", str(path), "--range", "v_maks=50")
    assert code == 2 and "did you mean 'v_max'" in err
    code, _, err = invoke(capsys, "can", "decode", str(path), "--range", "v_max=50 N")
    assert code == 2 and "v_max" in err


def _dbc(capsys, tmp_path, protocol: str, *extra: str):
    path = tmp_path / f"{protocol}.dbc"
    code, _, err = invoke(
        capsys,
        "can",
        "dbc",
        "--protocol",
        protocol,
        "--motor-id",
        "104",
        "--out",
        str(path),
        *extra,
    )
    assert code in (0, None), err
    return cantools.database.load_file(str(path))


def _decode_file(capsys, tmp_path, protocol: str, msg: can.Message, *extra: str) -> dict:
    path = tmp_path / "one.log"
    ident = f"{msg.arbitration_id:08X}" if msg.is_extended_id else f"{msg.arbitration_id:03X}"
    path.write_text(f"({T0:.6f}) can0 {ident}#{bytes(msg.data).hex()}\n")
    (record,) = records(capsys, str(path), "--protocol", protocol, *extra)
    return record


FIELDS = ("position_rad", "velocity_rad_s", "current_a", "torque_nm", "kp", "kd", "temperature_c")


def _same(dbc_values: dict, record: dict) -> None:
    shared = [k for k in FIELDS if k in dbc_values]
    assert shared
    for key in shared:
        assert dbc_values[key] == pytest.approx(record[key], rel=1e-12, abs=1e-12), key
    if "error" in dbc_values:
        assert dbc_values["error"] == record["error"]


def test_dbc_prints_on_stdout_and_names_the_frames(capsys):
    code, out, _ = invoke(capsys, "can", "dbc", "--protocol", "mit-v3", "--motor-id", "104")
    assert code in (0, None)
    db = cantools.database.load_string(out, "dbc")
    ids = {m.name: (m.frame_id, m.is_extended_frame) for m in db.messages}
    assert ids == {
        "AK60_104_MIT_COMMAND": (0x868, True),
        "AK60_104_STATUS": (0x2968, True),
        "AK60_104_SET_ORIGIN": (0x568, True),
    }


@pytest.mark.parametrize("protocol", ["mit-v3", "mit-legacy"])
def test_cantools_decodes_a_reply_and_the_zero_command_as_can_decode_does(
    capsys, tmp_path, protocol
):
    db = _dbc(capsys, tmp_path, protocol)
    codec = codec_for(protocol)
    reply = codec.encode_reply(
        MotorReply(104, -2.2, 7.5, current_a=-3.25, torque_nm=-3.25, temperature_c=41, error=1)
    )
    _same(
        db.decode_message(reply.arbitration_id, bytes(reply.data), decode_choices=False),
        _decode_file(capsys, tmp_path, protocol, reply),
    )
    zero = codec.disable_frames(104)[0]
    decoded = db.decode_message(zero.arbitration_id, bytes(zero.data))
    _same(decoded, _decode_file(capsys, tmp_path, protocol, zero))
    assert decoded["kp"] == 0 and decoded["kd"] == 0
    assert abs(decoded["torque_nm"]) < codec.quanta()["torque_nm"]  # zero torque, not -12 N·m


@settings(max_examples=25, deadline=None)
@given(
    p=st.floats(-12.5, 12.5),
    v=st.floats(-45, 45),
    kp=st.floats(0, 500),
    kd=st.floats(0, 5),
    t=st.floats(-12, 12),
    protocol=st.sampled_from(["mit-v3", "mit-legacy"]),
)
def test_dbc_and_codec_agree_on_every_command(p, v, kp, kd, t, protocol):
    ranges = ranges_for("AK60-6", protocol)
    from benchrig.devices.ak60.dbc import dbc_text

    db = cantools.database.load_string(dbc_text(protocol, 104, ranges), "dbc")
    codec = codec_for(protocol)
    msg = codec.encode_command(104, MitCommand(p, v, kp, kd, t))
    ours = codec.decode(msg).fields
    theirs = db.decode_message(msg.arbitration_id, bytes(msg.data))
    assert isinstance(theirs, dict)
    for key in ("position_rad", "velocity_rad_s", "kp", "kd", "torque_nm"):
        assert theirs[key] == pytest.approx(ours[key], rel=1e-12, abs=1e-12), key
    # And back: cantools packs the decoded values into the very same payload.
    assert bytes(db.encode_message(msg.arbitration_id, theirs)) == bytes(msg.data)


def test_dbc_follows_range_overrides(capsys, tmp_path):
    db = _dbc(capsys, tmp_path, "mit-v3", "--range", "v_max=50rad/s")
    speed = db.get_message_by_name("AK60_104_MIT_COMMAND").get_signal_by_name("velocity_rad_s")
    assert (speed.minimum, speed.maximum) == (-50, 50)
    assert speed.scale == pytest.approx(100 / 4095)

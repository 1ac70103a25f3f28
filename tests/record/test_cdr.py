"""The CDR topics: what the recorder writes as CDR reads back into the very tables a JSON log
gives, a third-party decoder (mcap-ros2-support) reads the same values, messages the CDR schema
cannot hold are kept on a JSON channel of the topic, and damaged CDR payloads are refused with
the topic named."""

from __future__ import annotations

import math
import struct
from pathlib import Path

import can
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_ros2.decoder import DecoderFactory
from recordkit import frame, state
from thirdparty import json_equivalent

from benchrig.errors import LogError
from benchrig.record import Recorder, cdr, open_log, schemas

COMMAND = {
    "motor_id": 104,
    "kind": "mit",
    "position_rad": 0.25,
    "velocity_rad_s": -1.0,
    "kp": 20.0,
    "kd": 0.5,
    "torque_nm": 0.0,
    "current_a": None,
}


def _frames() -> list[tuple[can.Message, str]]:
    """Frames of every shape: DLC 0 to 8, standard and extended ids, an error frame, a remote
    frame, two buses (so a chunk holds payloads of several lengths)."""
    out = [(frame(i, extended=i % 3 != 0), "can0") for i in range(40)]
    out += [(can.Message(arbitration_id=0x68, data=bytes(range(n))), "can0") for n in range(9)]
    out.append((can.Message(arbitration_id=0x7FF, is_error_frame=True, data=b""), "can0"))
    out.append((can.Message(arbitration_id=0x168, is_remote_frame=True, dlc=8), "slcan-bus-1"))
    out += [(frame(100 + i), "slcan-bus-1") for i in range(5)]
    return out


def _write(path: Path, encoding: str) -> None:
    with Recorder(path, encoding=encoding, fsync=False) as recorder:  # type: ignore[arg-type]
        recorder.start({"benchrig": {"rig_name": "cdr-test"}})
        for i, (message, bus) in enumerate(_frames()):
            recorder.write_can(message, "rx" if i % 2 else "tx", bus, 1_000 + i)
        for i in range(30):
            recorder.write("/motor/A/state", state(i, 104), 2_000 + i)
            recorder.write("/motor/A/command", {**COMMAND, "kp": float(i)}, 2_000 + i)
        # Unicode in a string, an integer where a float goes, the largest uint32 id.
        recorder.write("/motor/A/state", {**state(7, 104), "error_name": "Übertemp °C"}, 3_000)
        recorder.write(
            "/motor/A/command", {**COMMAND, "torque_nm": 1, "motor_id": 2**32 - 1}, 4_000
        )


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("cdr")
    binary, text = folder / "cdr.mcap", folder / "json.mcap"
    _write(binary, "cdr")
    _write(text, "json")
    return binary, text


def _encodings(path: Path) -> dict[str, set[str]]:
    found: dict[str, set[str]] = {}
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    for channel in summary.channels.values():
        found.setdefault(channel.topic, set()).add(channel.message_encoding)
    return found


def test_cdr_and_json_logs_read_into_identical_tables(logs) -> None:
    binary, text = logs
    assert _encodings(binary)["/can/rx"] == {"cdr"} and _encodings(text)["/can/rx"] == {"json"}
    assert _encodings(binary)["/run/lifecycle"] == {"json"}
    cdr_log, json_log = open_log(binary), open_log(text)
    assert cdr_log.topics == json_log.topics
    high_rate = ["/can/rx", "/can/tx", "/motor/A/state", "/motor/A/command"]
    for topic in high_rate:
        ours, theirs = cdr_log.table(topic), json_log.table(topic)
        pd.testing.assert_frame_equal(ours, theirs, check_exact=True)
        assert cdr_log.schema(topic) == schemas.schema_for(topic).schema
    assert cdr_log.messages("/motor/A/state")[-1]["error_name"] == "Übertemp °C"
    assert cdr_log.table("/motor/A/command")["motor_id"].iloc[-1] == 2**32 - 1
    # The CDR log is the smaller one (the JSON one spells every field name in every message).
    assert binary.stat().st_size < text.stat().st_size


def test_a_third_party_cdr_decoder_reads_what_the_tables_hold(logs) -> None:
    binary, _ = logs
    log = open_log(binary)
    factory = DecoderFactory()
    seen: dict[str, list[dict[str, object]]] = {}
    with binary.open("rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            if channel.message_encoding != "cdr":
                continue
            assert schema is not None and schema.encoding == "ros2msg"
            decode = factory.decoder_for(channel.message_encoding, schema)
            assert decode is not None
            seen.setdefault(channel.topic, []).append(json_equivalent(decode(message.data)))
    assert set(seen) == {"/can/rx", "/can/tx", "/motor/A/state", "/motor/A/command"}
    for topic, decoded in seen.items():
        rows = log.messages(topic)
        assert len(rows) == len(decoded)
        for row, theirs in zip(rows, decoded, strict=True):
            assert set(theirs) == set(row), topic
            for name, value in theirs.items():
                if isinstance(value, float):
                    assert math.isclose(value, row[name], rel_tol=0, abs_tol=0), (topic, name)
                else:
                    assert value == row[name], (topic, name)


def test_the_can_fast_path_encodes_what_the_schema_says() -> None:
    layout = cdr.parse_layout("benchrig/msg/CanFrame", schemas.CAN_FRAME_MSG)
    encode = cdr.encoder(layout)
    for n in (0, 1, 5, 8):
        fields = {
            "bus": "can0",
            "arbitration_id": 0x2968,
            "is_extended_id": True,
            "dlc": n,
            "data": bytes(range(10, 10 + n)),
            "is_error_frame": False,
            "is_remote_frame": n == 0,
            "timestamp": 1.7e9 + n,
        }
        fast = cdr.encode_can_cdr("can0", 0x2968, True, n, fields["data"], False, n == 0, 1.7e9 + n)  # type: ignore[arg-type]
        assert fast == encode(fields)
        # By hand, per the spec: header, timestamp at 0, id at 8, dlc and flags, data count.
        assert fast[:4] == b"\x00\x01\x00\x00"
        assert struct.unpack_from("<dIB???I", fast, 4) == (
            1.7e9 + n,
            0x2968,
            n,
            True,
            False,
            n == 0,
            n,
        )
        tail = 24 + n + (-n) % 4
        assert struct.unpack_from("<I", fast, tail) == (5,) and fast[tail + 4 :] == b"can0\x00"


def test_messages_the_cdr_schema_cannot_hold_go_to_a_json_channel(tmp_path: Path) -> None:
    path = tmp_path / "mixed.mcap"
    partial = {"motor_id": 104, "position_rad": 1.0, "velocity_rad_s": 0.0, "current_a": 0.0,
               "torque_nm": 0.0}  # fmt: skip  # error and error_name are optional
    with Recorder(path, fsync=False) as recorder:
        recorder.start({"benchrig": {"rig_name": "cdr-test"}})
        recorder.write("/motor/A/state", state(1, 104), 10)
        recorder.write("/motor/A/state", partial, 20)
        recorder.write("/motor/A/state", {**state(3, 104), "error": 2.5}, 30)  # not an integer
        recorder.write("/motor/A/state", state(4, 104), 40)
    assert _encodings(path)["/motor/A/state"] == {"cdr", "json"}
    log = open_log(path)
    table = log.table("/motor/A/state")
    assert table["log_time_ns"].tolist() == [10, 20, 30, 40]
    assert table["sequence"].tolist() == [0, 1, 2, 3]
    assert table["position_rad"].tolist() == [0.001, 1.0, 0.003, 0.004]
    assert table["error"].isna().tolist() == [False, True, False, False]
    assert table["error"].iloc[2] == 2.5
    assert not log.integrity.missing_messages


def _log_with_payload(path: Path, payload: bytes, text: str = schemas.CAN_FRAME_MSG) -> Path:
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start()
        schema = writer.register_schema("benchrig/msg/CanFrame", "ros2msg", text.encode())
        channel = writer.register_channel("/can/rx", "cdr", schema)
        good = cdr.encode_can_cdr("can0", 0x68, False, 8, bytes(8), False, False, 1.0)
        writer.add_message(channel, 1, good, 1, 0)
        writer.add_message(channel, 2, payload, 2, 1)
        writer.finish()
    return path


@pytest.mark.parametrize(
    ("payload", "problem"),
    [
        (b"\x00\x00\x00\x00" + bytes(40), "encapsulation"),  # big endian
        (cdr.encode_can_cdr("can0", 0x68, False, 8, bytes(8), False, False, 1.0)[:30], "past"),
        (
            cdr.encode_can_cdr("can0", 0x68, False, 8, bytes(8), False, False, 1.0)[:-1] + b"!",
            "NUL",
        ),
        (
            cdr.encode_can_cdr("cana", 0x68, False, 8, bytes(8), False, False, 1.0).replace(
                b"cana\x00", b"can\xff\x00"
            ),
            "UTF-8",
        ),
        (b"\x00\x01\x00\x00" + bytes(8), "shorter"),
    ],
)
def test_a_damaged_cdr_payload_is_refused_naming_the_topic(tmp_path, payload, problem) -> None:
    log = open_log(_log_with_payload(tmp_path / "bad.mcap", payload))
    with pytest.raises(LogError, match=rf"/can/rx: .*{problem}"):
        log.table("/can/rx")


def test_a_ros2msg_schema_beyond_the_flat_subset_reads_as_raw_bytes(tmp_path) -> None:
    nested = "std_msgs/Header header\nfloat64 x\n"
    payload = cdr.encode_can_cdr("can0", 0x68, False, 8, bytes(8), False, False, 1.0)
    log = open_log(_log_with_payload(tmp_path / "nested.mcap", payload, nested))
    assert log.table("/can/rx")["data"].tolist()[1] == payload


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(
        st.tuples(
            st.integers(0, 2**29 - 1),
            st.binary(max_size=8),
            st.floats(allow_nan=True, allow_infinity=False, width=64),
            st.text(min_size=1, max_size=12).filter(lambda s: "\x00" not in s),
        ),
        min_size=1,
        max_size=12,
    )
)
def test_any_frames_read_back_as_written(tmp_path_factory, rows) -> None:
    path = tmp_path_factory.mktemp("any") / "any.mcap"
    with Recorder(path, fsync=False) as recorder:
        recorder.start({"benchrig": {"rig_name": "cdr-test"}})
        for i, (arbitration_id, data, stamp, bus) in enumerate(rows):
            message = can.Message(arbitration_id=arbitration_id, data=data, timestamp=stamp)
            recorder.write_can(message, "rx", bus, i + 1)
    table = open_log(path).table("/can/rx")
    assert table["arbitration_id"].tolist() == [r[0] for r in rows]
    assert table["data_hex"].tolist() == [r[1].hex() for r in rows]
    assert table["dlc"].tolist() == [len(r[1]) for r in rows]
    assert table["bus"].tolist() == [r[3] for r in rows]
    stamps = table["timestamp"].tolist()
    assert [math.isnan(s) for s in stamps] == [math.isnan(r[2]) for r in rows]
    assert [s for s in stamps if not math.isnan(s)] == [r[2] for r in rows if not math.isnan(r[2])]


def test_the_decoded_columns_are_the_json_schemas_properties() -> None:
    for binary in schemas.CDR_SCHEMAS.values():
        layout = cdr.parse_layout(binary.name, binary.text)
        assert {f.column for f in layout.fields} == set(binary.json_schema["properties"])
        assert all(not f.variable for f in layout.fields[: len(layout.fixed)])


def test_payloads_of_one_length_but_other_field_lengths_read_right(tmp_path) -> None:
    # 8 data bytes on "can0" and 4 on "can0wxyz": both payloads are 41 bytes long.
    path = tmp_path / "lengths.mcap"
    sent = [(bytes(range(8)), "can0"), (b"\xaa\xbb\xcc\xdd", "can0wxyz")] * 3
    assert (
        len({len(cdr.encode_can_cdr(b, 1, False, len(d), d, False, False, 0.0)) for d, b in sent})
        == 1
    )
    with Recorder(path, fsync=False) as recorder:
        recorder.start({"benchrig": {"rig_name": "cdr-test"}})
        for i, (data, bus) in enumerate(sent):
            recorder.write_can(can.Message(arbitration_id=0x68, data=data), "rx", bus, i + 1)
    table = open_log(path).table("/can/rx")
    assert table["data_hex"].tolist() == [d.hex() for d, _ in sent]
    assert table["bus"].tolist() == [b for _, b in sent]

"""`benchrig can decode` on logs the twin recorded (candump -l, ASC, BLF), and `can monitor`."""

from __future__ import annotations

import json

import can
import pytest

from benchrig.cli import main
from benchrig.cli.can_cmd import monitor
from benchrig.devices import Ak60Motor, codec_for
from benchrig.sim import SimulatedBench


def invoke(capsys, *args):
    with pytest.raises(SystemExit) as info:
        main(list(args))
    out = capsys.readouterr()
    return info.value.code, out.out, out.err


def drive(bench, protocol):
    bus = bench.open_bus()
    a = Ak60Motor(bus, 1, name="A", protocol=protocol)
    d = Ak60Motor(bus, 2, name="D", protocol=protocol)
    a.enable()
    d.enable()
    for i in range(5):
        a.command(position_rad=0.01 * i, kp=10.0, kd=0.5, torque_nm=0.1)
        d.torque(-0.2)
    a.close()
    d.close()
    bus.shutdown()


@pytest.mark.parametrize("protocol", ["mit-v3", "mit-legacy"])
def test_decode_round_trips_a_candump_the_twin_recorded(tmp_path, capsys, protocol):
    log = tmp_path / "bench.log"
    with SimulatedBench(protocol=protocol, instant=True, candump_path=log) as bench:
        drive(bench, protocol)
        import time

        time.sleep(0.05)
        received = {j: list(t.received) for j, t in bench.twins.items()}
    assert log.read_text().startswith("(")  # candump -l: "(timestamp) channel id#data"
    code, out, _ = invoke(capsys, "can", "decode", str(log), "--protocol", protocol, "--json")
    assert code in (0, None)
    records = [json.loads(line) for line in out.splitlines()]
    sent = [r for r in records if r["kind"] != "reply"]
    replies = [r for r in records if r["kind"] == "reply"]
    # Every frame the twins received is in the log, decoded to the same kind and fields.
    by_motor = {1: received["A"], 2: received["D"]}
    for motor_id, frames in by_motor.items():
        logged = [r for r in sent if r["motor_id"] == motor_id]
        assert [r["kind"] for r in logged] == [f.kind for f in frames]
        for record, frame in zip(logged, frames, strict=True):
            assert record["data_hex"] == frame.data_hex
            for key, value in frame.fields.items():
                assert record[key] == pytest.approx(value)
    assert len(replies) == sum(len(f) for f in by_motor.values())  # one reply per frame
    for record in records:
        assert {"timestamp", "arbitration_id", "kind", "motor_id"} <= set(record)
    first_command = next(r for r in sent if r["motor_id"] == 1 and r["kind"] == "command")
    assert first_command["torque_nm"] == pytest.approx(0.0, abs=0.01)
    reply_fields = {"position_rad", "velocity_rad_s", "temperature_c", "error"}
    assert reply_fields <= set(replies[0])
    assert ("current_a" if protocol == "mit-v3" else "torque_nm") in replies[0]


@pytest.mark.parametrize("suffix", [".asc", ".blf"])
def test_decode_asc_and_blf(tmp_path, capsys, suffix):
    path = tmp_path / f"frames{suffix}"
    codec = codec_for("mit-v3")
    frames = [
        codec.encode_command(1, codec.decode_command(bytes.fromhex("7FF7FFBFFFBFF3FF"))),
        codec.zero_frame(2),
    ]
    with can.Logger(path) as writer:
        for i, frame in enumerate(frames):
            frame.timestamp = 1_700_000_000.0 + i
            writer.on_message_received(frame)
    code, out, _ = invoke(capsys, "can", "decode", str(path), "--json")
    assert code in (0, None)
    records = [json.loads(line) for line in out.splitlines()]
    assert [r["kind"] for r in records] == ["command", "origin"]
    assert records[0]["kp"] == pytest.approx(250.0, abs=0.13)
    assert records[0]["position_rad"] == pytest.approx(6.28, abs=4e-4)


def test_decode_table_output(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "250")
    log = tmp_path / "t.log"
    log.write_text("(1700000000.000000) can0 00000801#0000007FFF7FF7FF\n")
    code, out, _ = invoke(capsys, "can", "decode", str(log))
    assert code in (0, None)
    assert "command" in out
    assert "801" in out


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("missing.log", None, "no such file"),
        ("frames.csvx", "x", "unknown log format"),
        ("bad.log", "(nonsense\n", "bad.log:1: malformed .log line '(nonsense'"),
    ],
)
def test_bad_files_exit_2(tmp_path, capsys, name, content, message):
    path = tmp_path / name
    if content is not None:
        path.write_text(content)
    code, _, err = invoke(capsys, "can", "decode", str(path))
    assert code == 2
    assert message in err


def test_unknown_protocol_exits_2(tmp_path, capsys):
    log = tmp_path / "t.log"
    log.write_text("")
    code, _, err = invoke(capsys, "can", "decode", str(log), "--protocol", "mit-v4")
    assert code == 2
    assert "did you mean 'mit-v3'" in err


def test_monitor_decodes_the_live_bus():
    with SimulatedBench(instant=True) as bench:
        watch = bench.open_bus()
        records = []
        bus = bench.open_bus()
        a = Ak60Motor(bus, 1, name="A")
        a.enable()
        a.torque(0.3)
        count = monitor(watch, "mit-v3", duration_s=0.5, max_frames=4, emit=records.append)
        a.close()
        bus.shutdown()
        watch.shutdown()
    assert count == 4
    assert [r["kind"] for r in records] == ["command", "reply", "command", "reply"]
    assert records[2]["torque_nm"] == pytest.approx(0.3, abs=0.006)


def test_monitor_cli_on_a_virtual_channel(capsys):
    code, out, _ = invoke(
        capsys, "can", "monitor", "--interface", "virtual", "--channel", "mon", "--duration", "0.1"
    )
    assert code in (0, None)
    assert "0 frames" in out

"""`benchrig can decode` on files with remote (RTR) frames, DLC-0 frames and bad lines: remote
frames are shown as such with their DLC and never decoded, a DLC-0 data frame is told apart,
and a line that does not parse exits 2 naming its line number. Files are written by
python-can's own ASC, BLF and candump writers (and by hand, as ``candump -L`` writes them)."""

from __future__ import annotations

import json

import can
import pytest

from benchrig.cli import main
from benchrig.devices import ZERO_COMMAND, codec_for

COMMAND_FIELDS = {"position_rad", "velocity_rad_s", "kp", "kd", "torque_nm", "current_a"}


def invoke(capsys, *args):
    with pytest.raises(SystemExit) as info:
        main(list(args))
    out = capsys.readouterr()
    return info.value.code, out.out, out.err


def frames(protocol: str) -> list[can.Message]:
    """Per protocol: RTR DLC 8 on the reply id and on a command id, a DLC-0 data frame on the
    reply id, then one real command (so a file holds something decodable too)."""
    v3 = protocol == "mit-v3"
    reply_id, command_id = (0x2968, 0x868) if v3 else (0x000, 0x068)
    out = [
        can.Message(arbitration_id=reply_id, is_extended_id=v3, is_remote_frame=True, dlc=8),
        can.Message(arbitration_id=command_id, is_extended_id=v3, is_remote_frame=True, dlc=8),
        can.Message(arbitration_id=reply_id, is_extended_id=v3, dlc=0, data=b""),
        codec_for(protocol).encode_command(104, ZERO_COMMAND),
    ]
    for i, msg in enumerate(out):
        msg.timestamp = 1_700_000_000.0 + i
    return out


def write(path, messages):
    with can.Logger(path) as writer:
        for msg in messages:
            writer.on_message_received(msg)


@pytest.mark.parametrize("protocol", ["mit-v3", "mit-legacy"])
@pytest.mark.parametrize("suffix", [".asc", ".blf", ".log"])
def test_remote_frames_are_shown_as_remote_never_decoded(
    tmp_path, capsys, monkeypatch, protocol, suffix
):
    monkeypatch.setenv("COLUMNS", "250")
    path = tmp_path / f"rtr{suffix}"
    if suffix == ".log":
        # python-can's candump writer drops an RTR's DLC ("#R"); candump -L writes "#R8".
        v3 = protocol == "mit-v3"
        reply, command = ("00002968", "00000868") if v3 else ("000", "068")
        data = bytes(codec_for(protocol).encode_command(104, ZERO_COMMAND).data).hex().upper()
        path.write_text(
            f"(1700000000.000000) can0 {reply}#R8\n"
            f"(1700000001.000000) can0 {command}#R8\n"
            f"(1700000002.000000) can0 {reply}#\n"
            f"(1700000003.000000) can0 {command}#{data}\n"
        )
    else:
        write(path, frames(protocol))
    code, out, err = invoke(capsys, "can", "decode", str(path), "--protocol", protocol, "--json")
    assert code in (0, None), err
    records = [json.loads(line) for line in out.splitlines()]
    assert [r["kind"] for r in records] == ["remote", "remote", "malformed", "command"]
    for remote in records[:2]:
        assert remote["dlc"] == 8
        assert remote["data_hex"] == ""
        assert remote["reason"] == "remote"
        assert not COMMAND_FIELDS & set(remote)  # never decoded as a command or a reply
    # A DLC-0 data frame is told apart from a remote one.
    assert records[2]["dlc"] == 0
    assert records[2]["reason"] == "wrong_length"
    assert not COMMAND_FIELDS & set(records[2])
    assert records[3]["torque_nm"] == pytest.approx(0.0, abs=0.01)
    # The table shows the same, with the DLC (piped: TSV, a header line under the title).
    code, out, _ = invoke(capsys, "can", "decode", str(path), "--protocol", protocol)
    assert code in (0, None)
    lines = [line.split("\t") for line in out.splitlines() if not line.startswith("#")]
    header, rows = lines[0], [dict(zip(lines[0], row, strict=True)) for row in lines[1:]]
    assert "dlc" in header
    remote = [row for row in rows if row["kind"] == "remote"]
    assert len(remote) == 2
    assert all(row["dlc"] == "8" for row in remote)


@pytest.mark.parametrize(
    ("name", "content", "line"),
    [
        ("bad.log", "(1.0) can0 00000868#0000007FFF7FF7FF\n(hi) can0 123#00\n", 2),
        ("bad.log", "(1.0) can0 868#0000007FFF7FF7FF\n\n(2.0) can0 12Z#00\n", 3),
        (
            "bad.asc",
            "date Tue Nov 14 22:13:20.0 2023\nbase hex  timestamps absolute\n"
            "Begin Triggerblock\n 1.0 1 868x Rx d 8 00 00 00 7F FF 7F F7 FF\n"
            " 2.0 1 868x Rx d 8 00 00 00 7F FF ZZ F7 FF\n",
            5,
        ),
    ],
)
def test_an_unparsable_line_exits_2_naming_its_line(tmp_path, capsys, name, content, line):
    path = tmp_path / name
    path.write_text(content)
    code, _, err = invoke(capsys, "can", "decode", str(path), "--json")
    assert code == 2
    assert f"{path}:{line}: malformed" in err
    assert "Traceback" not in err

"""Golden bytes of both MIT codecs, worked out by hand from the fact sheet's tables.

Packing: code = trunc((x - min) * (2^n - 1) / (max - min)), clamped to [0, 2^n - 1].
AK60-6 V3: P ±12.56 rad, V ±60 rad/s, T ±12 N·m, Kp 0-500, Kd 0-5 (p 16 bits, the rest 12).
Legacy AK60-6 (V1.0.8): P ±12.5, V ±45, T ±15, same gains.
V3 command bytes: kp[11:4] | kp[3:0] kd[11:8] | kd[7:0] | p[15:8] | p[7:0] | v[11:4] |
v[3:0] t[11:8] | t[7:0]. Legacy: p[15:8] | p[7:0] | v[11:4] | v[3:0] kp[11:8] | kp[7:0] |
kd[11:4] | kd[3:0] t[11:8] | t[7:0].
"""

from __future__ import annotations

import math

import can
import pytest

from benchrig.devices import (
    LegacyMitCodec,
    MitCommand,
    V3MitCodec,
    codec_for,
    decode_frame,
    ranges_for,
)
from benchrig.errors import LimitError, RigError


def hexbytes(text: str) -> bytes:
    return bytes.fromhex(text.replace(" ", ""))


V3 = V3MitCodec()
LEGACY = LegacyMitCodec()


# ---- V3 commands ---------------------------------------------------------------------------
def test_v3_zero_command_is_the_enable_and_off_frame():
    # kp 0 -> 0x000, kd 0 -> 0x000.
    # p 0: (0 + 12.56) * 65535 / 25.12 = 32767.5 -> 32767 = 0x7FFF.
    # v 0: 60 * 4095 / 120 = 2047.5 -> 0x7FF;  t 0: 12 * 4095 / 24 = 2047.5 -> 0x7FF.
    # D0 = 0x00, D1 = 0x0 << 4 | 0x0 = 0x00, D2 = 0x00, D3 D4 = 7F FF, D5 = 0x7FF >> 4 = 0x7F,
    # D6 = (0x7FF & 0xF) << 4 | 0x7FF >> 8 = 0xF0 | 0x7 = 0xF7, D7 = 0xFF.
    msg = V3.encode_command(1, MitCommand())
    assert bytes(msg.data) == hexbytes("00 00 00 7F FF 7F F7 FF")
    # ID = (mode 8 << 8) | 1 = 0x801, 29-bit.
    assert msg.arbitration_id == 0x801
    assert msg.is_extended_id is True
    assert msg.dlc == 8
    assert [bytes(m.data) for m in V3.disable_frames(1)] == [hexbytes("00 00 00 7F FF 7F F7 FF")]
    assert V3.enable_frames(104)[0].arbitration_id == 0x868  # the manual's ID 104


def test_v3_range_ends():
    # Every field at its maximum: all codes 2^n - 1 -> every byte 0xFF.
    top = MitCommand(position_rad=12.56, velocity_rad_s=60.0, kp=500.0, kd=5.0, torque_nm=12.0)
    assert bytes(V3.encode_command(1, top).data) == hexbytes("FF FF FF FF FF FF FF FF")
    # Every field at its minimum: all codes 0.
    bottom = MitCommand(position_rad=-12.56, velocity_rad_s=-60.0, kp=0.0, kd=0.0, torque_nm=-12.0)
    assert bytes(V3.encode_command(1, bottom).data) == hexbytes("00 00 00 00 00 00 00 00")


def test_v3_clamps_beyond_the_range():
    # p 100 -> clamp 12.56 -> 0xFFFF; t -50 -> clamp -12 -> 0x000; kp -3 -> 0; kd 9 -> 0xFFF.
    # D0 = 0x00, D1 = 0x0F, D2 = 0xFF, D3 D4 = FF FF, v 0 -> 0x7FF: D5 = 0x7F, D6 = 0xF0, D7 = 0x00.
    cmd = MitCommand(position_rad=100.0, kp=-3.0, kd=9.0, torque_nm=-50.0)
    assert bytes(V3.encode_command(1, cmd).data) == hexbytes("00 0F FF FF FF 7F F0 00")


def test_v3_mid_values():
    # kp 250: 250 * 4095 / 500 = 2047.5 -> 0x7FF.   kd 2.5: 2.5 * 4095 / 5 = 2047.5 -> 0x7FF.
    # p 6.28: 18.84 * 65535 / 25.12 = 49151.25 -> 0xBFFF.  v 30: 90 * 4095 / 120 = 3071.25 -> 0xBFF.
    # t -6: 6 * 4095 / 24 = 1023.75 -> 0x3FF.
    # D0 = 0x7F, D1 = 0xF0 | 0x7 = 0xF7, D2 = 0xFF, D3 D4 = BF FF, D5 = 0xBF, D6 = 0xF0 | 0x3 = 0xF3,
    # D7 = 0xFF.
    cmd = MitCommand(position_rad=6.28, velocity_rad_s=30.0, kp=250.0, kd=2.5, torque_nm=-6.0)
    assert bytes(V3.encode_command(2, cmd).data) == hexbytes("7F F7 FF BF FF BF F3 FF")


def test_v3_small_gains_as_in_the_manual_example():
    # kp 2: 2 * 4095 / 500 = 16.38 -> 16 = 0x010; kd 2: 2 * 4095 / 5 = 1638 = 0x666.
    # The manual's example starts 01 06 66 for kp 2, kd 2, the same gain ranges.
    cmd = MitCommand(kp=2.0, kd=2.0)
    assert bytes(V3.encode_command(104, cmd).data)[:3] == hexbytes("01 06 66")


def test_v3_origin_frame():
    # Mode 5: ID 0x500 | id, one byte: 0 temporary, 1 permanent.
    temp = V3.zero_frame(3)
    assert (temp.arbitration_id, temp.is_extended_id, bytes(temp.data)) == (0x503, True, b"\x00")
    assert bytes(V3.zero_frame(3, permanent=True).data) == b"\x01"


def test_v3_reply_decoded_by_hand():
    # ID 0x2901. D0-1 = 0x0384 = 900 -> 90.0° = π/2 rad.
    # D2-3 = 0xFCB8 = -840 -> -8400 ERPM -> / (14 pole pairs x 6) = -100 rpm -> -10.472 rad/s.
    # D4-5 = 0x00FA = 250 -> 2.50 A.  D6 = 0x1E = 30 °C.  D7 = 2 -> over-current.
    msg = can.Message(
        arbitration_id=0x2901, is_extended_id=True, data=hexbytes("03 84 FC B8 00 FA 1E 02")
    )
    reply = V3.decode_reply(msg)
    assert reply is not None
    assert reply.motor_id == 1
    assert reply.position_rad == pytest.approx(math.pi / 2)
    assert reply.velocity_rad_s == pytest.approx(-100 * 2 * math.pi / 60)
    assert reply.current_a == pytest.approx(2.5)
    assert reply.torque_nm is None
    assert reply.temperature_c == 30.0
    assert (reply.error, reply.error_name) == (2, "over_current")


def test_v3_reply_negative_temperature_and_lockup():
    # D6 = 0xEC as int8 = -20 °C; D7 = 7 -> motor lock-up (V3 only).
    msg = can.Message(
        arbitration_id=0x2902, is_extended_id=True, data=hexbytes("00 00 00 00 00 00 EC 07")
    )
    reply = V3.decode_reply(msg)
    assert reply is not None
    assert (reply.temperature_c, reply.error_name) == (-20.0, "motor_lockup")


def test_v3_is_not_legacy():
    # A legacy reply (standard ID 0) means nothing to the V3 codec, and vice versa.
    legacy_reply = can.Message(
        arbitration_id=0, is_extended_id=False, data=hexbytes("01 7F FF 7F F7 FF 19 00")
    )
    assert V3.decode_reply(legacy_reply) is None
    v3_reply = can.Message(arbitration_id=0x2901, is_extended_id=True, data=bytes(8))
    assert LEGACY.decode_reply(v3_reply) is None


# ---- legacy --------------------------------------------------------------------------------
def test_legacy_zero_command():
    # p 0: 12.5 * 65535 / 25 = 32767.5 -> 0x7FFF;  v 0: 45 * 4095 / 90 = 2047.5 -> 0x7FF;
    # kp 0, kd 0; t 0: 15 * 4095 / 30 = 2047.5 -> 0x7FF.
    # D0 D1 = 7F FF, D2 = 0x7F, D3 = 0xF0 | kp >> 8 = 0xF0, D4 = 0x00, D5 = 0x00,
    # D6 = 0x0 << 4 | 0x7 = 0x07, D7 = 0xFF.
    msg = LEGACY.encode_command(1, MitCommand())
    assert bytes(msg.data) == hexbytes("7F FF 7F F0 00 00 07 FF")
    assert (msg.arbitration_id, msg.is_extended_id) == (1, False)


def test_legacy_mid_values():
    # p 6.25: 18.75 * 65535 / 25 = 49151.25 -> 0xBFFF.  v -22.5: 22.5 * 4095 / 90 = 1023.75
    # -> 0x3FF.  kp 125: 1023.75 -> 0x3FF.  kd 1.25: 1023.75 -> 0x3FF.
    # t 7.5: 22.5 * 4095 / 30 = 3071.25 -> 0xBFF.
    # D0 D1 = BF FF, D2 = 0x3F, D3 = 0xF0 | 0x3 = 0xF3, D4 = 0xFF, D5 = 0x3F,
    # D6 = 0xF0 | 0xB = 0xFB, D7 = 0xFF.
    cmd = MitCommand(position_rad=6.25, velocity_rad_s=-22.5, kp=125.0, kd=1.25, torque_nm=7.5)
    assert bytes(LEGACY.encode_command(5, cmd).data) == hexbytes("BF FF 3F F3 FF 3F FB FF")


def test_legacy_range_ends():
    # Minimum everywhere: codes 0 -> 00 x 8.
    low = MitCommand(position_rad=-12.5, velocity_rad_s=-45.0, torque_nm=-15.0)
    assert bytes(LEGACY.encode_command(1, low).data) == bytes(8)
    # Maximum everywhere: all ones would end FF FF ... FF; torque 15 -> 0xFFF, last byte 0xFF
    # (not a special frame: those end FC, FD, FE).
    high = MitCommand(position_rad=12.5, velocity_rad_s=45.0, kp=500.0, kd=5.0, torque_nm=15.0)
    assert bytes(LEGACY.encode_command(1, high).data) == hexbytes("FF" * 8)


def test_legacy_command_never_reads_as_a_special_frame():
    # t code 0xFFD (t = 0xFFD * 30 / 4095 - 15 = 14.985 N·m) with every other field at its
    # maximum would be FF x 7 FD = exit motor mode: the encoder steps t down to 0xFFB.
    t = 0xFFD * 30 / 4095 - 15 + 1e-9
    cmd = MitCommand(position_rad=12.5, velocity_rad_s=45.0, kp=500.0, kd=5.0, torque_nm=t)
    data = bytes(LEGACY.encode_command(1, cmd).data)
    assert data == hexbytes("FF FF FF FF FF FF FF FB")
    assert LEGACY.decode(LEGACY.encode_command(1, cmd)).kind == "command"


def test_legacy_special_frames():
    enter, exit_ = LEGACY.enable_frames(7)[-1], LEGACY.disable_frames(7)[-1]
    assert bytes(enter.data) == hexbytes("FF FF FF FF FF FF FF FC")
    assert bytes(exit_.data) == hexbytes("FF FF FF FF FF FF FF FD")
    assert bytes(LEGACY.zero_frame(7).data) == hexbytes("FF FF FF FF FF FF FF FE")
    assert {enter.arbitration_id, exit_.arbitration_id} == {7}
    assert not enter.is_extended_id
    # Enable is zero-then-enter, disable zero-then-exit (no kick from a remembered command).
    assert bytes(LEGACY.enable_frames(7)[0].data) == hexbytes("7F FF 7F F0 00 00 07 FF")
    assert bytes(LEGACY.disable_frames(7)[0].data) == hexbytes("7F FF 7F F0 00 00 07 FF")


def test_legacy_reply_decoded_by_hand():
    # ID 0, D0 = motor 1. p = 0x7FFF = 32767 -> 32767 * 25 / 65535 - 12.5 = -0.000190738 rad.
    # v = 0x7F << 4 | 0xF = 0x7FF -> 2047 * 90 / 4095 - 45 = -0.010989 rad/s.
    # t = 0x7 << 8 | 0xFF = 0x7FF -> 2047 * 30 / 4095 - 15 = -0.003663 N·m.
    # D6 = 0x19 = 25 °C (raw), D7 = 0.
    msg = can.Message(
        arbitration_id=0, is_extended_id=False, data=hexbytes("01 7F FF 7F F7 FF 19 00")
    )
    reply = LEGACY.decode_reply(msg)
    assert reply is not None
    assert reply.motor_id == 1
    assert reply.position_rad == pytest.approx(32767 * 25 / 65535 - 12.5)
    assert reply.velocity_rad_s == pytest.approx(2047 * 90 / 4095 - 45)
    assert reply.torque_nm == pytest.approx(2047 * 30 / 4095 - 15)
    assert reply.current_a is None
    assert (reply.temperature_c, reply.error, reply.error_name) == (25.0, 0, "none")


def test_legacy_six_byte_reply_and_its_error_names():
    # Older firmware: DLC 6, no temperature or error byte. p = 0xFFFF -> +12.5 rad.
    msg = can.Message(arbitration_id=0, is_extended_id=False, data=hexbytes("03 FF FF 7F F7 FF"))
    reply = LEGACY.decode_reply(msg)
    assert reply is not None
    assert (reply.motor_id, reply.temperature_c, reply.error) == (3, None, None)
    assert reply.position_rad == pytest.approx(12.5)
    # Code 6 differs between variants.
    assert LEGACY.error_name(6) == "phase_current_unbalance"
    assert V3.error_name(6) == "mosfet_over_temperature"
    assert V3.error_name(42) == "unknown_42"


# ---- decode_frame kinds --------------------------------------------------------------------
@pytest.mark.parametrize(
    ("protocol", "arbitration_id", "extended", "data", "kind", "motor_id"),
    [
        ("mit-v3", 0x801, True, "00 00 00 7F FF 7F F7 FF", "command", 1),
        ("mit-v3", 0x2902, True, "00 00 00 00 00 00 19 00", "reply", 2),
        ("mit-v3", 0x503, True, "01", "origin", 3),
        ("mit-v3", 0x103, True, "00 00 0F A0", "servo", 3),  # servo current mode, 4 A
        ("mit-v3", 0x001, False, "00 00 00 7F FF 7F F7 FF", "unknown", None),
        ("mit-legacy", 0x001, False, "FF FF FF FF FF FF FF FC", "enter", 1),
        ("mit-legacy", 0x002, False, "FF FF FF FF FF FF FF FD", "exit", 2),
        ("mit-legacy", 0x003, False, "FF FF FF FF FF FF FF FE", "zero", 3),
        ("mit-legacy", 0x004, False, "7F FF 7F F0 00 00 07 FF", "command", 4),
        ("mit-legacy", 0x000, False, "04 7F FF 7F F7 FF 19 00", "reply", 4),
        ("mit-legacy", 0x801, True, "00 00 00 7F FF 7F F7 FF", "unknown", None),
    ],
)
def test_decode_frame_kinds(protocol, arbitration_id, extended, data, kind, motor_id):
    msg = can.Message(arbitration_id=arbitration_id, is_extended_id=extended, data=hexbytes(data))
    frame = decode_frame(msg, protocol)
    assert (frame.kind, frame.motor_id) == (kind, motor_id)
    record = frame.as_dict()
    assert record["arbitration_id"] == arbitration_id
    if kind == "command":
        assert set(record) >= {"position_rad", "velocity_rad_s", "kp", "kd", "torque_nm"}
    if kind == "reply" and protocol == "mit-v3":
        assert {"current_a", "temperature_c", "error"} <= set(record)
        assert "torque_nm" not in record


def test_unknown_protocol_and_model_are_rig_errors():
    with pytest.raises(RigError, match=r"did you mean 'mit-v3'"):
        codec_for("mit-v4")
    with pytest.raises(RigError, match=r"AK60-6"):
        ranges_for("AK60-9", "mit-legacy")
    with pytest.raises(RigError, match="motor CAN ID 0"):
        V3.encode_command(0, MitCommand())


def test_ranges_are_overridable():
    ranges = ranges_for("AK60-6", "mit-v3", v_max_rad_s=50.0)
    codec = V3MitCodec(ranges)
    # v 6 under ±50: (56) * 4095 / 100 = 2293.2 -> 2293 = 0x8F5: D5 = 0x8F, D6 high nibble 5.
    data = bytes(codec.encode_command(104, MitCommand(velocity_rad_s=6.0, kd=2.0)).data)
    assert data[5] == 0x8F
    assert data[6] >> 4 == 0x5
    with pytest.raises(RigError, match="did you mean 'v_max_rad_s'"):
        ranges_for("AK60-6", "mit-v3", v_max_rad=50.0)


def test_nan_is_refused_not_packed():
    with pytest.raises(LimitError, match="not finite"):
        V3.encode_command(1, MitCommand(torque_nm=math.nan))

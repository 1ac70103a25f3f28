"""Properties of both codecs: round trips within one quantum, fields that never overflow."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchrig.devices import MitCommand, MotorReply, codec_for
from benchrig.devices.ak60.codec import KD_BITS, KP_BITS, P_BITS, T_BITS, V_BITS, V3MitCodec
from benchrig.devices.ak60.packing import field_spec, float_to_uint, pack_codes
from benchrig.errors import LimitError

PROTOCOLS = ("mit-v3", "mit-legacy")
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


def _in_range(codec, protocol):
    r = codec.ranges
    return st.builds(
        MitCommand,
        position_rad=st.floats(-r.p_max_rad, r.p_max_rad),
        velocity_rad_s=st.floats(-r.v_max_rad_s, r.v_max_rad_s),
        kp=st.floats(0.0, r.kp_max),
        kd=st.floats(0.0, r.kd_max),
        torque_nm=st.floats(-r.t_max_nm, r.t_max_nm),
    )


@pytest.mark.parametrize("protocol", PROTOCOLS)
@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_command_round_trip_within_one_quantum(protocol, data):
    codec = codec_for(protocol)
    cmd = data.draw(_in_range(codec, protocol))
    msg = codec.encode_command(1, cmd)
    back = codec.decode(msg)
    assert back.kind == "command"
    quanta = codec.quanta()
    for key, value in cmd.as_dict().items():
        decoded = back.fields[key]
        # Truncation: the decoded value is at most one quantum below, never above (+ rounding).
        assert decoded <= value + 1e-9
        assert value - decoded <= quanta[key] * (1 + 1e-9)


@pytest.mark.parametrize("protocol", PROTOCOLS)
@settings(max_examples=150, deadline=None)
@given(p=finite, v=finite, kp=finite, kd=finite, t=finite)
def test_fields_never_overflow(protocol, p, v, kp, kd, t):
    codec = codec_for(protocol)
    cmd = MitCommand(p, v, kp, kd, t)
    codes = codec.pack_fields(cmd)
    for code, bits in zip(codes, (P_BITS, V_BITS, KP_BITS, KD_BITS, T_BITS), strict=True):
        assert 0 <= code <= (1 << bits) - 1
    msg = codec.encode_command(1, cmd)
    assert msg.dlc == 8
    decoded = codec.decode_command(bytes(msg.data))
    r = codec.ranges
    assert -r.p_max_rad <= decoded.position_rad <= r.p_max_rad + 1e-9
    assert -r.t_max_nm <= decoded.torque_nm <= r.t_max_nm + 1e-9
    assert 0 <= decoded.kp <= r.kp_max + 1e-9
    # Clamping is monotone: a value beyond an end packs as that end.
    if p >= r.p_max_rad:
        assert codes[0] == 0xFFFF
    if p <= -r.p_max_rad:
        assert codes[0] == 0


@pytest.mark.parametrize("protocol", PROTOCOLS)
@settings(max_examples=100, deadline=None)
@given(
    position=st.floats(-12.0, 12.0),
    velocity=st.floats(-40.0, 40.0),
    amps=st.floats(-50.0, 50.0),
    temperature=st.integers(0, 120),
    error=st.integers(0, 7),
)
def test_reply_round_trip(protocol, position, velocity, amps, temperature, error):
    codec = codec_for(protocol)
    legacy = protocol == "mit-legacy"
    torque = max(min(amps * 0.78, 14.9), -14.9)
    reply = MotorReply(
        motor_id=9,
        position_rad=position,
        velocity_rad_s=velocity,
        current_a=None if legacy else amps,
        torque_nm=torque if legacy else None,
        temperature_c=float(temperature),
        error=error,
    )
    msg = codec.encode_reply(reply)
    assert codec.reply_motor_id(msg) == 9
    back = codec.decode_reply(msg)
    assert back is not None
    if legacy:
        q = codec.quanta()
        assert back.position_rad == pytest.approx(position, abs=q["position_rad"])
        assert back.velocity_rad_s == pytest.approx(velocity, abs=q["velocity_rad_s"])
        assert back.torque_nm == pytest.approx(torque, abs=q["torque_nm"])
    else:
        # V3: 0.1° position, 10 ERPM speed, 0.01 A current, each truncated towards zero.
        assert back.position_rad == pytest.approx(position, abs=math.radians(0.1))
        assert isinstance(codec, V3MitCodec)
        assert back.velocity_rad_s == pytest.approx(velocity, abs=codec.erpm_to_rad_s(10.0))
        assert back.current_a == pytest.approx(amps, abs=0.01 + 1e-9)
    assert (back.temperature_c, back.error) == (float(temperature), error)


@settings(max_examples=200, deadline=None)
@given(
    x=st.one_of(finite, st.sampled_from([-12.5, 12.5, 0.0, 500.0, -0.0])),
    x_min=st.floats(-100.0, 0.0),
    span=st.floats(1e-3, 600.0),
    bits=st.sampled_from([12, 16]),
)
def test_the_loops_packer_packs_as_float_to_uint(x, x_min, span, bits):
    """The precomputed packer of the control loop gives float_to_uint's code, bit for bit."""
    x_max = x_min + span
    assert pack_codes((x,), (field_spec(x_min, x_max, bits),)) == [
        float_to_uint(x, x_min, x_max, bits)
    ]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_the_loops_packer_refuses_a_value_that_is_not_finite(bad):
    with pytest.raises(LimitError, match="not finite"):
        pack_codes((0.0, bad), (field_spec(-1.0, 1.0, 12),) * 2)


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_pack_fields_follows_a_replaced_range(protocol):
    """The packing constants are cached per ranges object: a codec given new ranges packs
    with them."""
    codec = codec_for(protocol)
    cmd = MitCommand(position_rad=1.0)
    before = codec.pack_fields(cmd)[0]
    codec.ranges = codec.ranges.with_overrides(p_max_rad=codec.ranges.p_max_rad * 2)
    after = codec.pack_fields(cmd)[0]
    r = codec.ranges
    assert after == float_to_uint(1.0, -r.p_max_rad, r.p_max_rad, P_BITS) != before

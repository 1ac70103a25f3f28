"""Any frame at all, both MIT variants: the classifiers, decoders, the driver's dispatcher and
the twins never raise, and only a well-formed frame is ever decoded.

Frames are arbitrary ``can.Message``s: any id (biased towards the ids the motors use), remote,
error and FD flags, DLC 0-8 (and beyond) with a payload of any length, as an interface or a
fuzzer could hand them over.
"""

from __future__ import annotations

import json
import time
from typing import Any

import can
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchrig.devices import (
    FRAME_KINDS,
    IGNORE_REASONS,
    Ak60Motor,
    CanDispatcher,
    codec_for,
    make_safe_together,
)
from benchrig.sim import SimulatedBench, SlcanTwin

PROTOCOLS = ("mit-v3", "mit-legacy")
MOTOR_IDS = (1, 2)
_INTERESTING_EXT = [
    (mode << 8) | motor for mode in (0, 1, 4, 5, 6, 7, 8, 0x29, 0x2A) for motor in (0, 1, 2, 3)
]
_INTERESTING_STD = [0, 1, 2, 3, 0x7FF]


@st.composite
def frames(draw: st.DrawFn, max_payload: int = 9) -> can.Message:
    """An arbitrary frame; ``check=False`` lets DLC and payload disagree, as they can."""
    extended = draw(st.booleans())
    if extended:
        ident = draw(st.sampled_from(_INTERESTING_EXT) | st.integers(0, 0x1FFFFFFF))
    else:
        ident = draw(st.sampled_from(_INTERESTING_STD) | st.integers(0, 0x7FF))
    remote = draw(st.booleans())
    error = draw(st.integers(0, 9)) == 0
    fd = draw(st.integers(0, 9)) == 0
    dlc = draw(st.integers(0, 8) | st.integers(9, 15))
    data = draw(st.binary(max_size=max_payload) | st.just(bytes.fromhex("ffffffffffffff")))
    if draw(st.booleans()):
        data = data[:dlc]  # a consistent frame half the time
    return can.Message(
        arbitration_id=ident,
        is_extended_id=extended,
        is_remote_frame=remote,
        is_error_frame=error,
        is_fd=fd,
        dlc=dlc,
        data=data,
        check=False,
        timestamp=1.0,
    )


@pytest.mark.parametrize("protocol", PROTOCOLS)
@settings(max_examples=600, deadline=None)
@given(msg=frames())
def test_classify_then_decode_never_raises(protocol, msg):
    codec = codec_for(protocol)
    frame = codec.classify(msg)
    assert frame.kind in FRAME_KINDS
    assert frame.reason is None or frame.reason in IGNORE_REASONS
    decoded = codec.decode(msg)
    record = decoded.as_dict()
    json.dumps(record, allow_nan=False)  # every record is plain JSON
    assert record["kind"] == frame.kind
    assert record["dlc"] == msg.dlc
    # A flag or a length the variant does not send is never decoded.
    if msg.is_error_frame:
        assert frame.reason == "error_frame"
    elif msg.is_remote_frame:
        assert frame.reason == "remote"
        assert frame.kind == "remote"
    elif msg.is_fd or len(msg.data) != msg.dlc or msg.dlc > 8:
        assert frame.reason in ("fd_frame", "wrong_length", "unknown_id", "unknown_mode")
    if frame.reason is not None:
        assert set(decoded.fields) <= {"mode"}  # the id's mode at most, no payload field
        assert codec.decode_reply(msg) is None
        assert codec.reply_motor_id(msg) is None
    else:
        assert not (msg.is_remote_frame or msg.is_error_frame or msg.is_fd)
        assert len(msg.data) == msg.dlc <= 8
    if frame.kind == "command" and frame.well_formed:
        assert {"position_rad", "velocity_rad_s", "kp", "kd", "torque_nm"} <= set(record)
    if frame.kind == "reply":
        reply = codec.decode_reply(msg)
        assert reply is not None and frame.motor_id is not None
        assert reply.motor_id == frame.motor_id >= 1


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_what_benchrig_and_the_twins_send_is_well_formed(protocol):
    """Every frame the encoders build classifies as well-formed for its motor; the same frame
    as a remote request, or with its payload cut short, does not."""
    from benchrig.devices import MitCommand, MotorReply

    codec = codec_for(protocol)
    legacy = protocol == "mit-legacy"
    reply = MotorReply(3, 0.5, 1.0, None if legacy else 1.0, 0.7 if legacy else None, 30.0, 0)
    sent = [
        *codec.enable_frames(3),
        *codec.disable_frames(3),
        codec.zero_frame(3),
        codec.encode_command(3, MitCommand(0.1, 0.2, 10.0, 0.5, 1.0)),
        codec.encode_reply(reply),
    ]
    for msg in sent:
        frame = codec.classify(msg)
        assert frame.well_formed and frame.motor_id == 3, msg
        remote = can.Message(
            arbitration_id=msg.arbitration_id,
            is_extended_id=msg.is_extended_id,
            is_remote_frame=True,
            dlc=msg.dlc,
        )
        assert codec.classify(remote).kind == "remote"
        if msg.dlc > 1:
            short = can.Message(
                arbitration_id=msg.arbitration_id,
                is_extended_id=msg.is_extended_id,
                data=bytes(msg.data)[:-1],
                dlc=msg.dlc,
                check=False,
            )
            assert codec.classify(short).reason == "wrong_length"


@pytest.fixture(params=PROTOCOLS)
def rig(request):
    """The drivers of two motors on a twin bus, and a second node to inject from."""
    with SimulatedBench(protocol=request.param, instant=True) as bench:
        bus = bench.open_bus()
        injector = bench.open_bus()
        motors = [Ak60Motor(bus, i, name=f"M{i}", protocol=request.param) for i in MOTOR_IDS]
        try:
            for motor in motors:
                motor.enable()
            yield bench, motors, injector
        finally:
            for motor in motors:
                motor.clear_fault()
                motor.close()
            injector.shutdown()
            bus.shutdown()


def test_the_driver_survives_any_frame_and_still_makes_the_motors_safe(rig):
    bench, motors, injector = rig
    dispatcher = motors[0]._dispatcher
    codec = motors[0].codec

    @settings(max_examples=250, deadline=None)
    @given(msg=frames())
    def feed(msg):
        for motor in motors:
            motor.clear_fault()
        before = dispatcher.counters.listener_errors
        dispatcher.on_message_received(msg)  # what python-can's Notifier thread does
        assert dispatcher.counters.listener_errors == before
        frame = codec.classify(msg)
        if frame.commands_motor and frame.motor_id in MOTOR_IDS and msg.is_rx:
            # A command another node sent one of our motors: a latched fault, not a crash.
            assert motors[MOTOR_IDS.index(frame.motor_id)].fault is not None

    feed()
    # Frames of the same kinds through the real Notifier thread, sent by another node.
    for seed in range(400):
        injector.send(_sample(seed))
    _settle(bench, dispatcher)
    assert dispatcher.counters.listener_errors == 0
    assert dispatcher.counters.receive_errors == 0
    assert sum(dispatcher.counters.ignored.values()) > 0
    # The twins' node survived every frame too, and the transmit path works: the safe state
    # goes out, is verified and answered (through the Notifier), and the twins got it last.
    assert bench.node.handler_errors == 0, bench.node.last_handler_error
    assert bench.node.failure is None
    for motor in motors:
        motor.clear_fault()
    states = make_safe_together(motors, ack_timeout_s=0.5)
    for safe in states:
        assert safe.verified and safe.path == "bus", safe.describe()
        assert safe.acknowledged, safe.describe()
    _settle(bench, dispatcher)
    for joint, motor_id in zip(("A", "D"), MOTOR_IDS, strict=True):
        last = bench.twins[joint].last_frame()
        assert last.data_hex == bytes(codec.disable_frames(motor_id)[-1].data).hex()


def _sample(seed: int) -> can.Message:
    """A random frame that commands none of our motors (those are a fault, tested above)."""
    import random

    from benchrig.devices import classify_legacy, classify_v3

    rng = random.Random(seed)
    while True:
        extended = rng.random() < 0.6
        ident = rng.choice(_INTERESTING_EXT if extended else _INTERESTING_STD)
        if rng.random() < 0.3:
            ident = rng.randrange(0x1FFFFFFF if extended else 0x7FF)
        remote = rng.random() < 0.3
        msg = can.Message(
            arbitration_id=ident,
            is_extended_id=extended,
            is_remote_frame=remote,
            is_error_frame=rng.random() < 0.02,
            dlc=rng.randrange(9),
            data=b"" if remote else bytes(rng.randrange(256) for _ in range(rng.randrange(9))),
            check=False,
        )
        if not any(
            c.commands_motor and c.motor_id in MOTOR_IDS
            for c in (classify_v3(msg), classify_legacy(msg))
        ):
            return msg


def _settle(bench: SimulatedBench, dispatcher: CanDispatcher) -> None:
    """Wait until the twins' node and the rig's Notifier took every frame sent so far."""
    deadline = time.monotonic() + 3.0
    time.sleep(0.02)
    node_bus: Any = bench.node.bus  # python-can's VirtualBus: its receive queue
    inner_bus: Any = dispatcher.bus.inner
    while not (node_bus.queue.empty() and inner_bus.queue.empty()):
        assert time.monotonic() < deadline, "the bus did not drain"
        time.sleep(0.005)
    time.sleep(0.03)


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_a_twin_never_raises_and_answers_only_well_formed_frames(protocol):
    with SimulatedBench(protocol=protocol, instant=True) as bench:
        twin = bench.twins["A"]
        codec = twin.codec

        @settings(max_examples=400, deadline=None)
        @given(msg=frames())
        def handle(msg):
            frame = codec.classify(msg)
            before = twin.counters.received
            reply = twin.handle(msg)
            if reply is not None:
                assert frame.well_formed and frame.motor_id == twin.motor_id
                assert codec.classify(reply).kind == "reply"
            if not frame.well_formed:
                assert reply is None
                assert twin.counters.received == before  # never decoded, never obeyed

        handle()
        assert sum(twin.counters.rejected.values()) > 0


@settings(max_examples=300, deadline=None)
@given(msg=frames())
def test_slcan_lines_of_any_frame_parse_back(msg):
    """What the adapter twin writes for a frame is what it reads back: remote frames as
    ``r``/``R`` lines with their DLC and no data."""
    if msg.is_error_frame or msg.is_fd or msg.dlc > 8:
        return  # the adapter forwards neither error nor FD frames
    line = SlcanTwin.format_frame(msg)
    assert line.endswith(b"\r")
    text = line[:-1].decode("ascii")
    if msg.is_remote_frame:
        assert text[0] == ("R" if msg.is_extended_id else "r")
        assert text[-1] == str(msg.dlc)
    else:
        assert text[0] == ("T" if msg.is_extended_id else "t")
    if msg.is_remote_frame or len(msg.data) == msg.dlc:
        back = SlcanTwin._parse_frame(text)
        assert (back.arbitration_id, back.is_extended_id, back.is_remote_frame, back.dlc) == (
            msg.arbitration_id,
            msg.is_extended_id,
            msg.is_remote_frame,
            msg.dlc,
        )
        assert bytes(back.data) == (b"" if msg.is_remote_frame else bytes(msg.data))


def test_the_slcan_twin_answers_any_line():
    twin = SlcanTwin("slcan-fuzz-test")  # its line handler, on a real pty and virtual bus
    try:
        assert twin.handle("O") == b"\r"

        @settings(max_examples=300, deadline=None)
        @given(line=st.text(alphabet="tTrRSOCVNx0123456789abcdefABCDEF#\x07 ", max_size=30))
        def answer(line):
            assert twin.handle(line) in (b"\r", b"\a", b"z\r", b"Z\r", b"V1013\r", b"NSIM0\r")

        answer()
    finally:
        twin.close()

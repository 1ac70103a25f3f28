"""The AK60-6 driver against the firmware twin, both MIT variants, on a python-can virtual bus."""

from __future__ import annotations

import time

import can
import pytest
from twinkit import settled, wait_until

from benchrig.devices import (
    Ak60Motor,
    CanDispatcher,
    MitCommand,
    MotorLimits,
    codec_for,
)
from benchrig.errors import DeviceError, DeviceTimeout, LimitError, RigError
from benchrig.sim import SimulatedBench


def motors(bus, protocol, **kw):
    a = Ak60Motor(bus, 1, name="A", protocol=protocol, **kw)
    d = Ak60Motor(bus, 2, name="D", protocol=protocol, **kw)
    return a, d


def assert_left_safe(bench, protocol, joints=("A", "D")):
    """The last frame each twin received leaves it safe: zero torque (V3) or exited (legacy)."""
    settled(bench)
    for twin in (bench.twins[j] for j in joints):
        last = twin.last_frame()
        assert last is not None
        if protocol == "mit-v3":
            assert last.kind == "command"
            assert last.fields["kp"] == 0.0
            assert last.fields["kd"] == 0.0
            assert abs(last.fields["torque_nm"]) < 0.01
        else:
            assert last.kind == "exit"
    # The zero code 0x7FF decodes to -half a quantum (-0.0029 N·m on V3): the firmware's zero.
    quantum = codec_for(protocol).quanta()["torque_nm"]
    for joint in joints:
        assert abs(bench.world.joints[joint].firmware_torque_nm) <= quantum


def test_enable_ramp_hold_and_close(bench, bus, protocol):
    a, d = motors(bus, protocol)
    assert a._dispatcher is d._dispatcher  # one Notifier for the bus
    state = a.enable()
    d.enable()
    assert state.motor_id == 1
    assert state.error == 0
    assert abs(state.position_rad) < 0.01
    # Ramp A to 0.3 rad over 0.15 s, a command every ~2 ms.
    for i in range(1, 76):
        a.command(position_rad=0.3 * i / 75, kp=30.0, kd=1.0)
        d.command(position_rad=0.0, kp=30.0, kd=1.0)
        time.sleep(0.002)
    for _ in range(60):
        state = a.command(position_rad=0.3, kp=30.0, kd=1.0)
        time.sleep(0.002)
    assert state.position_rad == pytest.approx(0.3, abs=0.02)
    held = a.hold(kp=30.0, kd=1.0)
    assert held.position_rad == pytest.approx(0.3, abs=0.02)
    # The link moved by the calibration: q_A = offset + direction * motor position.
    q_a, _ = bench.world.link_angles()
    cal = bench.world.calibration["A"]
    assert q_a == pytest.approx(cal.offset_rad + cal.direction * held.position_rad, abs=0.01)
    a.close()
    d.close()
    a.close()  # idempotent
    assert_left_safe(bench, protocol)


def test_enable_sequence_on_the_bus(bench, bus, protocol):
    a = Ak60Motor(bus, 1, name="A", protocol=protocol)
    a.enable()
    kinds = [f.kind for f in bench.twins["A"].received]
    assert kinds == (["command"] if protocol == "mit-v3" else ["command", "enter"])
    assert not bench.twins["D"].received
    a.close()


def _pull_then_crash(bus, protocol):
    with (
        Ak60Motor(bus, 1, name="A", protocol=protocol) as a,
        Ak60Motor(bus, 2, name="D", protocol=protocol) as d,
    ):
        a.enable()
        d.enable()
        a.torque(1.0)
        d.torque(-1.0)
        raise RuntimeError("boom")


def test_exception_path_leaves_motors_safe(bench, bus, protocol):
    with pytest.raises(RuntimeError, match="boom"):
        _pull_then_crash(bus, protocol)
    assert_left_safe(bench, protocol)


def test_timeout_when_a_motor_stops_answering(bench, bus, protocol):
    a, d = motors(bus, protocol, reply_timeout_s=0.03)
    a.enable()
    d.enable()
    bench.arm_fault("motor_silent=A")
    with pytest.raises(DeviceTimeout, match=r"motor A \(CAN ID 1, mit-") as info:
        a.torque(0.5)
    assert "did not answer" in str(info.value)
    assert d.torque(0.5) is not None  # the other motor still answers
    # The runner's cleanup after the fault: every motor is disabled; the silent one still hears.
    mark = bench.world.now_s()
    a.disable()
    d.disable()
    settled(bench)
    for joint in ("A", "D"):
        kinds = [f.kind for f in bench.twins[joint].frames_since(mark)]
        assert kinds == (["command"] if protocol == "mit-v3" else ["command", "exit"])
    a.close()
    d.close()
    assert_left_safe(bench, protocol)


def test_a_command_over_the_limits_at_a_stale_state_blames_the_silence(bench, bus, protocol):
    limits = MotorLimits(current_a=4.0, torque_nm=5.0)
    a = Ak60Motor(bus, 1, name="A", protocol=protocol, limits=limits, reply_timeout_s=0.03)
    a.enable()
    a.torque(0.1)
    # Fresh state: the MIT law's torque over the limit is the command's fault.
    with pytest.raises(LimitError, match=r"predicted by the MIT law"):
        a.command(position_rad=0.9, kp=100.0, kd=0.1)
    bench.arm_fault("motor_silent=A")
    with pytest.raises(DeviceTimeout):
        a.torque(0.1)
    time.sleep(0.05)  # older than the reply timeout
    # The same command at a state no reply has renewed: the silence is the fault.
    with pytest.raises(DeviceTimeout, match=r"motor A .*stopped answering: its last reply is"):
        a.command(position_rad=0.9, kp=100.0, kd=0.1)
    # A command inside the limits at that state is not refused for its age.
    a.send_command(MitCommand(position_rad=0.0, kp=1.0, kd=0.1), kind="mit")
    a.close()


def test_never_answering_motor_times_out_on_enable(bench, bus, protocol):
    ghost = Ak60Motor(bus, 9, name="ghost", protocol=protocol, reply_timeout_s=0.02)
    with pytest.raises(DeviceTimeout, match="never answered"):
        ghost.enable()
    ghost.close()


def test_fault_code_latches_and_names_the_error(bench, bus, protocol):
    a, d = motors(bus, protocol)
    a.enable()
    d.enable()
    d.torque(1.0)
    bench.arm_fault("over_temperature=D")
    expected = "motor_over_temperature" if protocol == "mit-v3" else "over_temperature"
    with pytest.raises(DeviceError, match=rf"motor D .*reports {expected} \(error 1"):
        d.torque(1.0)
    assert d.state is not None
    assert d.state.error == 1
    assert d.fault is not None
    with pytest.raises(DeviceError, match=expected):  # latched: the next command is refused
        d.torque(0.5)
    assert bench.world.joints["D"].actual_torque_nm == 0.0  # the firmware cut the torque
    d.close()  # disable still goes through
    a.close()
    assert_left_safe(bench, protocol)


def test_refuses_commands_above_its_limits(bench, bus, protocol):
    limits = MotorLimits(current_a=4.0, torque_nm=5.0, position_rad=(-1.0, 1.0))
    a = Ak60Motor(bus, 1, name="A", protocol=protocol, limits=limits)
    a.enable()
    before = bench.twins["A"].counters.received
    with pytest.raises(LimitError, match=r"torque 6 N·m outside the allowed range \[-5, 5\] N·m"):
        a.torque(6.0)
    with pytest.raises(LimitError, match=r"current 4\.5 A .*outside the allowed range \[-4, 4\] A"):
        a.current(4.5)
    # 3.5 N·m at 0.78 N·m/A is 4.49 A: the current limit refuses a torque under the torque limit.
    with pytest.raises(LimitError, match=r"current 4\.487 A \(3\.5 N·m at 0\.78 N·m/A\)"):
        a.torque(3.5)
    with pytest.raises(LimitError, match=r"position 1\.5 rad outside .*\[-1, 1\] rad"):
        a.command(position_rad=1.5, kp=5.0, kd=0.1)
    with pytest.raises(LimitError, match=r"predicted by the MIT law"):
        a.command(position_rad=0.9, kp=100.0, kd=0.1)  # 100 N·m/rad x 0.9 rad = 90 N·m
    with pytest.raises(LimitError, match=r"the mit-.* range"):
        a.command(velocity_rad_s=80.0, kd=0.1)
    with pytest.raises(LimitError, match="not a number"):
        a.torque(float("nan"))
    assert bench.twins["A"].counters.received == before  # nothing reached the motor
    assert a.torque(3.0) is not None  # 3.85 A: inside both limits
    a.close()


def test_current_command_uses_the_torque_constant(bench, bus, protocol):
    seen = []
    a = Ak60Motor(bus, 1, name="A", protocol=protocol, on_command=seen.append)
    a.enable()
    state = a.current(1.0)
    quantum = codec_for(protocol).quanta()["torque_nm"]
    sent = bench.twins["A"].last_frame()
    assert sent.fields["torque_nm"] == pytest.approx(0.78, abs=quantum)
    assert seen[-1].kind == "current"
    assert seen[-1].current_a == 1.0
    assert seen[-1].torque_nm == pytest.approx(0.78)
    # The reply's current (V3) or torque (legacy) maps back through the same Kt.
    assert state.current_a == pytest.approx(1.0, abs=0.02)
    assert state.torque_nm == pytest.approx(0.78, abs=0.02)
    a.close()


def test_on_state_callback_and_taps_see_both_directions(bench, bus, protocol):
    states, frames = [], []
    a = Ak60Motor(bus, 1, name="A", protocol=protocol, on_state=states.append)
    a._dispatcher.add_tap(lambda msg, direction: frames.append((direction, msg.arbitration_id)))
    a.enable()
    a.torque(0.2)
    settled(bench)
    # One state per reply: V3 enable is one frame, legacy enable two (zero, enter); then torque.
    expected = [1, 2] if protocol == "mit-v3" else [1, 2, 3]
    assert [s.seq for s in states] == expected
    assert states[-1].name == "A"
    directions = {d for d, _ in frames}
    assert directions == {"rx", "tx"}
    reply_id = 0x2901 if protocol == "mit-v3" else 0x000
    assert ("rx", reply_id) in frames
    a.close()


def test_set_zero(bench, bus, protocol):
    a = Ak60Motor(bus, 1, name="A", protocol=protocol, zero_settle_s=0.0)
    a.enable()
    for _ in range(100):
        a.command(position_rad=0.2, kp=40.0, kd=1.0)
        time.sleep(0.002)
    q_before, _ = bench.world.link_angles()
    state = a.set_zero()
    assert abs(state.position_rad) < 0.01
    q_after, _ = bench.world.link_angles()
    assert q_after == pytest.approx(q_before, abs=0.01)  # the link did not move
    kind = "origin" if protocol == "mit-v3" else "zero"
    assert kind in bench.twins["A"].counters.by_kind
    a.close()


def test_legacy_zero_pauses_control():
    with SimulatedBench(protocol="mit-legacy", legacy_zero_pause_s=0.1) as bench:
        bus = bench.open_bus()
        a = Ak60Motor(bus, 1, name="A", protocol="mit-legacy", zero_settle_s=0.0)
        try:
            a.enable()
            # No settling: the ping lands inside the firmware's pause and is not answered.
            with pytest.raises(DeviceTimeout, match="did not answer the zero"):
                a.set_zero()
            settled(bench)
            assert bench.twins["A"].counters.ignored == 1
            a.zero_settle_s = 0.15
            assert abs(a.set_zero().position_rad) < 0.01
        finally:
            a.close()
            bus.shutdown()


def test_two_motors_with_one_id_are_refused(bench, bus, protocol):
    a = Ak60Motor(bus, 1, name="A", protocol=protocol)
    with pytest.raises(RigError, match="two motors with CAN ID 1"):
        Ak60Motor(bus, 1, name="A2", protocol=protocol)
    a.close()
    assert CanDispatcher._registry == {}


def test_bus_error_frames_are_counted_not_fatal(bench, bus, protocol):
    a = Ak60Motor(bus, 1, name="A", protocol=protocol)
    a.enable()
    bench.arm_fault("bus_errors=5")
    deadline = time.monotonic() + 1.0
    while a._dispatcher.error_frames < 5 and time.monotonic() < deadline:
        time.sleep(0.005)
    assert a._dispatcher.error_frames == 5
    assert a.torque(0.1) is not None
    a.close()


def test_a_dead_bus_is_a_device_error(bench, protocol):
    bus = bench.open_bus()
    a = Ak60Motor(bus, 1, name="A", protocol=protocol)
    a.enable()
    a.torque(0.1)  # the last frame that reached the motor commands torque
    bus.shutdown()  # the adapter is unplugged under the Notifier
    wait_until(lambda: a._dispatcher.counters.receive_errors > 0)
    assert "closed bus" in (a._dispatcher.counters.last_receive_error or "")
    # The receive side's failure does not gate sending: the send itself is tried and fails.
    with pytest.raises(DeviceError, match=r"cannot send on CAN bus .*closed bus"):
        a.torque(0.1)
    safe = a.make_safe()
    assert not safe.verified
    assert safe.attempts == 3  # once through the wrapper, twice straight to the interface
    assert "raw bus" in safe.errors[-1] and "closed bus" in safe.errors[-1]
    assert "safe sequence not sent in 3 tries" in safe.describe()
    torque_id = "0x00000801 [8]" if protocol == "mit-v3" else "0x001 [8]"
    assert safe.last_frames[-1].startswith(torque_id)  # the torque command
    a.close()


def test_measured_temperature_limit(bench, bus, protocol):
    a = Ak60Motor(bus, 1, name="A", protocol=protocol, limits=MotorLimits(temperature_c=60.0))
    a.enable()
    bench.world.force_temperature("A", 70.0)  # hot, below the firmware's trip
    with pytest.raises(LimitError, match=r"temperature 70 °C above its limit 60 °C"):
        a.torque(0.1)
    a.close()
    assert_left_safe(bench, protocol, joints=("A",))


def test_temperature_rises_with_current_squared(protocol):
    from benchrig.sim import WorldParams

    params = WorldParams(thermal_time_constant_s=0.05, thermal_rise_c_per_a2=2.0)
    with SimulatedBench(protocol=protocol, instant=True, world_params=params) as bench:
        bench.operator.clamp()
        bus = bench.open_bus()
        a = Ak60Motor(bus, 1, name="A", protocol=protocol)
        a.enable()
        a.current(2.0)
        time.sleep(0.3)
        state = a.current(2.0)
        # Steady state: 25 °C + 2 °C/A² x (2 A)² = 33 °C (the byte is whole degrees).
        assert state.temperature_c == pytest.approx(33.0, abs=1.01)
        a.close()
        bus.shutdown()


def test_query_mode_one_reply_per_command(bench, bus, protocol):
    replies = []
    a = Ak60Motor(bus, 1, name="A", protocol=protocol, on_state=replies.append)
    a.enable()
    time.sleep(0.05)
    n = len(replies)
    time.sleep(0.05)
    assert len(replies) == n  # nothing unasked
    for _ in range(10):
        a.torque(0.0)
    assert len(replies) == n + 10
    a.close()


def test_motor_reports_quantised_fields(bench, bus, protocol):
    a = Ak60Motor(bus, 1, name="A", protocol=protocol)
    a.enable()
    bench.world.joints["A"].position_rad = 0.123456789
    state = a.torque(0.0)
    if protocol == "mit-v3":
        # 0.123456789 rad = 7.0735° -> 70.735 tenths, truncated to 70 -> 7.0° = 0.1221730 rad.
        assert state.position_rad == pytest.approx(0.1221730476, abs=1e-9)
    else:
        q = codec_for(protocol).quanta()["position_rad"]
        assert state.position_rad != 0.123456789
        assert state.position_rad == pytest.approx(0.123456789, abs=q)
    a.close()


def test_plain_virtual_bus_send_receive_wire(protocol):
    """The frames are real CAN frames: a raw python-can bus sees the standard/extended IDs."""
    with SimulatedBench(protocol=protocol, instant=True) as bench:
        raw = bench.open_bus()
        raw.send(codec_for(protocol).encode_command(1, MitCommand()))
        reply = raw.recv(1.0)
        raw.shutdown()
    assert reply is not None
    assert reply.is_extended_id is (protocol == "mit-v3")
    assert reply.arbitration_id == (0x2901 if protocol == "mit-v3" else 0)


def test_open_bus_errors():
    from benchrig.devices import open_bus

    with pytest.raises(RigError, match=r"unknown CAN interface 'virtul' \(did you mean 'virtual'"):
        open_bus("virtul", "x")
    with pytest.raises(RigError, match="socketcan"):
        open_bus("socketcan", "vcan0", 1_000_000)  # no PF_CAN in this kernel
    bus = open_bus("virtual", "open-bus-test")
    assert isinstance(bus, can.BusABC)
    bus.shutdown()

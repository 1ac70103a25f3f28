"""Crane-scale drivers: the indicator line format, a serial stream (loop:// and the twin's pty),
and the operator typing the display."""

from __future__ import annotations

import math
import time

import pytest
import serial

from benchrig.devices import (
    STANDARD_GRAVITY_M_S2,
    ManualScale,
    MitCommand,
    SerialScale,
    format_scale_line,
    parse_scale_line,
)
from benchrig.errors import DeviceError, DeviceTimeout, RigError
from benchrig.sim import ScaleParams, SimulatedBench


@pytest.mark.parametrize(
    ("line", "value", "unit", "newtons", "stable", "overload", "mode"),
    [
        ("ST,GS,+0010.6kg\r\n", 10.6, "kg", 10.6 * 9.80665, True, False, "gross"),
        ("US,NT,-0001.2kg\r\n", -1.2, "kg", -1.2 * 9.80665, False, False, "net"),
        ("ST,GS, 0010.6kg\r\n", 10.6, "kg", 10.6 * 9.80665, True, False, "gross"),  # space sign
        ("ST,GS,+0023.4lb\r\n", 23.4, "lb", 23.4 * 0.45359237 * 9.80665, True, False, "gross"),
        ("ST,GS,+00104.0N\r\n", 104.0, "N", 104.0, True, False, "gross"),
        ("ST,GS,+10600g\r\n", 10600.0, "g", 10.6 * 9.80665, True, False, "gross"),
        ("OL,GS,+9999.9kg\r\n", 9999.9, "kg", 9999.9 * 9.80665, False, True, "gross"),
    ],
)
def test_parse_lines(line, value, unit, newtons, stable, overload, mode):
    reading = parse_scale_line(line)
    assert (reading.value, reading.unit) == (pytest.approx(value), unit)
    assert reading.force_n == pytest.approx(newtons)
    assert (reading.stable, reading.overload, reading.mode) == (stable, overload, mode)
    assert reading.raw == line.strip()
    assert reading.source == "serial"


def test_overload_without_a_number_and_garbage():
    assert math.isnan(parse_scale_line("OL,GS,").value)
    for bad in ("", "ST,GS", "hello", "XX,GS,+0010.6kg", "ST,GS,+0010.6oz", "ST,GS,"):
        with pytest.raises(DeviceError, match="scale line"):
            parse_scale_line(bad)


def test_format_is_the_indicator_layout():
    assert format_scale_line(10.6) == b"ST,GS,+0010.6kg\r\n"
    assert format_scale_line(-1.25, stable=False, net=True) == b"US,NT,-0001.2kg\r\n"
    assert format_scale_line(301.0, overload=True) == b"OL,GS,+0301.0kg\r\n"
    assert parse_scale_line(format_scale_line(58.3)).value == pytest.approx(58.3)


def test_serial_scale_on_loop_url():
    scale = SerialScale("loop://", silence_timeout_s=0.2)
    port = scale._port
    port.write(b"0.6kg\r\nST,GS,+0010.6kg\r\nUS,GS,+0011.0kg\r\nST,GS,+0011.1kg\r\n")
    first = scale.read()  # the partial line is skipped
    assert first.value == pytest.approx(10.6)
    stable = scale.read_stable(timeout_s=1.0, fresh=False)
    assert stable.value == pytest.approx(11.1)
    with pytest.raises(DeviceTimeout, match=r"sent no complete line for 0\.2 s"):
        scale.read()
    scale.close()
    scale.close()
    with pytest.raises(DeviceError, match="closed"):
        scale.read()


def test_serial_scale_gives_up_on_a_stream_of_garbage():
    scale = SerialScale("loop://", silence_timeout_s=0.2, max_bad_lines=2)
    scale._port.write(b"a\nb\nc\nd\n")
    with pytest.raises(DeviceError, match=r"no readable lines: last b'c\\n'"):
        scale.read()
    scale.close()


def test_unopenable_port_is_a_rig_error():
    with pytest.raises(RigError, match="cannot open the scale port"):
        SerialScale("/dev/does-not-exist")


def test_serial_scale_reads_the_twin_cable_tension():
    params = ScaleParams(settle_time_constant_s=0.0, noise_n=0.0, rate_hz=50.0)
    with SimulatedBench(scale_params=params) as bench:
        world = bench.world
        world.clamp()
        # Torques with the signs that give +F_x at this pose (the cable's side).
        world.command("A", MitCommand(torque_nm=1.0))
        world.command("D", MitCommand(torque_nm=1.0))
        fx, _ = world.foot_force_n()
        assert fx > 0
        samples = []
        with SerialScale(bench.scale_port, on_sample=samples.append) as scale:
            reading = scale.read_stable(timeout_s=2.0)
        expected_kg = round(fx / STANDARD_GRAVITY_M_S2, 1)
        assert reading.value == pytest.approx(expected_kg, abs=0.051)
        assert reading.force_n == pytest.approx(fx, abs=0.1 * STANDARD_GRAVITY_M_S2)
        assert samples[-1] is reading
        assert reading.stable


def test_the_twin_settles_and_flags_unstable_while_moving():
    params = ScaleParams(settle_time_constant_s=0.2, noise_n=0.0, rate_hz=50.0)
    with SimulatedBench(scale_params=params) as bench:
        bench.world.clamp()
        with SerialScale(bench.scale_port) as scale:
            scale.flush()
            bench.world.command("A", MitCommand(torque_nm=2.0))
            bench.world.command("D", MitCommand(torque_nm=2.0))
            lines = [scale.read() for _ in range(40)]
        values = [r.value for r in lines]
        assert not lines[1].stable  # the display is still climbing
        assert values[-1] > values[2] > 0  # first-order approach
        assert lines[-1].stable


def _read_many(scale, count):
    for _ in range(count):
        scale.read()


def test_silent_and_disconnected_scale():
    with (
        SimulatedBench(instant=True) as bench,
        SerialScale(bench.scale_port, silence_timeout_s=0.3) as scale,
    ):
        scale.read()
        bench.scale.silent = True
        with pytest.raises(DeviceTimeout, match="sent no complete line"):
            _read_many(scale, 10)
        bench.scale.silent = False
        scale.read()
        bench.arm_fault("scale_disconnect=0.0")
        with pytest.raises(DeviceError, match="disconnected"):
            _read_many(scale, 20)


def test_manual_scale_parses_what_is_typed():
    answers = iter(["10.6", "23 lb", " 104 N ", "5kg"])
    prompts = []

    def ask(prompt):
        prompts.append(prompt)
        return next(answers)

    scale = ManualScale(ask)
    first = scale.read()
    assert first.force_n == pytest.approx(10.6 * STANDARD_GRAVITY_M_S2)
    assert (first.source, first.stable, first.raw) == ("manual", True, "10.6")
    assert scale.read().force_n == pytest.approx(23 * 0.45359237 * STANDARD_GRAVITY_M_S2)
    assert scale.read_stable().force_n == pytest.approx(104.0)
    assert scale.read().unit == "kg"
    assert "(kg)" in prompts[0]


def test_manual_scale_asks_again_then_gives_up():
    answers = iter(["ten", "", "10.6"])
    prompts = []

    def ask(prompt):
        prompts.append(prompt)
        return next(answers)

    assert ManualScale(ask).read().value == pytest.approx(10.6)
    assert "'ten' is not a scale reading" in prompts[1]
    with pytest.raises(DeviceError, match="no scale reading after 2 attempts"):
        ManualScale(lambda _: "??", max_attempts=2).read()


def test_manual_scale_with_the_simulated_operator():
    with SimulatedBench(scale_params=ScaleParams(settle_time_constant_s=0.0, noise_n=0.0)) as b:
        b.world.clamp()
        b.world.command("A", MitCommand(torque_nm=1.5))
        b.world.command("D", MitCommand(torque_nm=1.5))
        time.sleep(0.35)
        reading = ManualScale(b.operator.ask).read()
        assert reading.force_n == pytest.approx(b.world.cable_tension_n(), abs=0.06 * 9.81)
        assert b.operator.transcript[-1][1].endswith(" kg")


def test_pyserial_is_the_transport():
    # The driver is plain pyserial: a loop:// port opened by serial_for_url.
    scale = SerialScale("loop://")
    assert isinstance(scale._port, serial.SerialBase)
    scale.close()

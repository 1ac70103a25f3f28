"""The ESP32 stage and capstan driver against the firmware twin on a pty."""

from __future__ import annotations

import pytest

from benchrig.devices import (
    DEFAULT_AXES,
    AxisConfig,
    AxisStatusLine,
    Esp32Link,
    Esp32Stage,
)
from benchrig.errors import DeviceError, DeviceTimeout, LimitError, RigError
from benchrig.sim import PtyPort, SimulatedBench
from benchrig.sim.esp32_twin import Esp32Twin
from benchrig.sim.world import SimWorld


@pytest.fixture
def bench():
    with SimulatedBench(instant=True) as b:
        yield b


def test_hello_status_and_moves_change_the_world(bench):
    seen = []
    with Esp32Stage(bench.esp32_port, poll_s=0.005, on_status=seen.append) as stage:
        assert stage.banner.startswith("benchrig-esp32 1")
        n = stage.axis("N").status()
        assert n.position_mm == pytest.approx(100.0)  # baseline L_N = 10 cm
        done = stage.axis("N").move_to(150.0)
        assert (done.position_mm, done.moving) == (pytest.approx(150.0), False)
        assert bench.world.lengths.N == pytest.approx(0.150)
        stage.axis("B").move_to(150.0)
        stage.axis("C").move_to(150.0)
        assert (bench.world.lengths.B, bench.world.lengths.C) == (
            pytest.approx(0.15),
            pytest.approx(0.15),
        )
        assert seen[-1].axis == "C"
    # The wire spoke steps: 150 mm on N at 640 steps/mm from 0 mm is MOVE N 96000;
    # B at 100 steps/mm from its home at 64 mm: (150 - 64) x 100 = 8600.
    assert "MOVE N 96000" in bench.esp32.requests
    assert "MOVE B 8600" in bench.esp32.requests


def test_travel_limits_are_enforced_before_sending(bench):
    with Esp32Stage(bench.esp32_port) as stage:
        with pytest.raises(
            LimitError, match=r"axis N: target 250 mm outside its travel \[0, 200\]"
        ):
            stage.axis("N").move_to(250.0)
        with pytest.raises(
            LimitError, match=r"axis B: target 50 mm outside its travel \[64, 273\]"
        ):
            stage.axis("B").move_to(50.0)
        with pytest.raises(RigError, match="no stage axis 'E'"):
            stage.axis("E")
    assert not any(r.startswith("MOVE") for r in bench.esp32.requests)


def test_firmware_refusals_become_errors(bench):
    with Esp32Stage(bench.esp32_port) as stage:
        with pytest.raises(DeviceError, match=r"err 1 \(unknown_command\)"):
            stage.link.request("JUMP N")
        with pytest.raises(DeviceError, match=r"err 3 \(unknown_axis\)"):
            stage.link.request("MOVE Q 5")
        with pytest.raises(LimitError, match=r"err 4 \(out_of_travel\)"):
            stage.link.request("MOVE N 999999")  # the firmware's own limit, behind ours
        bench.operator.clamp()
        with pytest.raises(DeviceError, match=r"err 6 \(blocked\) blocked: the foot is clamped"):
            stage.axis("N").move_to(120.0)
        bench.operator.release()
        stage.axis("N").move_to(120.0)


def test_timed_move_and_wait():
    world = SimWorld()
    twin = Esp32Twin(world, speed_mm_s=200.0)
    twin.start()
    try:
        with Esp32Stage(twin.path, poll_s=0.005) as stage:
            started = stage.axis("N").move_to(110.0, wait=False)
            assert started.moving
            done = stage.axis("N").wait_idle(timeout_s=2.0)  # 10 mm at 200 mm/s: 50 ms
            assert done.position_mm == pytest.approx(110.0)
            stage.axis("N").move_to(190.0, wait=False)
            with pytest.raises(DeviceTimeout, match=r"still moving after 0\.01 s"):
                stage.axis("N").wait_idle(timeout_s=0.01)
            assert not stage.axis("N").status().moving  # stopped on the timeout
    finally:
        twin.close()


def test_not_homed_until_home():
    world = SimWorld()
    twin = Esp32Twin(world, homed=False, instant=True)
    twin.start()
    try:
        with Esp32Stage(twin.path, poll_s=0.005) as stage:
            with pytest.raises(DeviceError, match=r"err 5 \(not_homed\)"):
                stage.axis("N").move_to(50.0)
            homed = stage.axis("N").home()
            assert (homed.homed, homed.position_mm) == (True, 0.0)
            assert world.lengths.N == 0.0
            assert stage.axis("N").move_to(50.0).position_mm == pytest.approx(50.0)
    finally:
        twin.close()


def test_silent_device_times_out_and_others_are_refused():
    port = PtyPort()  # nothing answers on it
    try:
        with pytest.raises(DeviceTimeout, match=r"did not answer 'HELLO' within 50 ms"):
            Esp32Stage(port.path, reply_timeout_s=0.05)
    finally:
        port.close()


def test_wrong_firmware_is_refused():
    port = PtyPort()
    link = Esp32Link(port.path, reply_timeout_s=0.5)
    try:
        port.write(b"ok grbl 1.1\n")
        with pytest.raises(DeviceError, match="is not a benchrig-esp32"):
            link.hello()
    finally:
        link.close()
        port.close()


def test_axis_config_and_status_line():
    n = DEFAULT_AXES["N"]
    assert n.to_steps(12.5) == 8000
    assert n.to_mm(8000) == 12.5
    with pytest.raises(RigError, match="steps_per_mm must be > 0"):
        AxisConfig("N", 0.0, 0.0, 200.0)
    line = AxisStatusLine("B", 10, 20, True, False, 0)
    assert line.format() == "status B pos=10 target=20 moving=1 homed=0 fault=0"
    assert AxisStatusLine.parse(line.format()) == line
    with pytest.raises(DeviceError, match="malformed ESP32 status line"):
        AxisStatusLine.parse("status B pos=x")

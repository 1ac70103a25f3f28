"""The simulated bench as a whole: endpoints, the operator, counters, clean shutdown."""

from __future__ import annotations

import os
import threading

import pytest

from benchrig.devices import Ak60Motor, Esp32Stage, SerialScale
from benchrig.errors import DeviceError, GeometryError, InputError
from benchrig.sim import SimulatedBench


def test_endpoints_and_clean_close():
    threads_before = set(threading.enumerate())
    bench = SimulatedBench(instant=True).start()
    ends = bench.endpoints
    assert ends.can_interface == "virtual"
    assert ends.can_channel.startswith("benchrig-sim-")
    assert os.path.exists(ends.scale_port)
    assert os.path.exists(ends.esp32_port)
    assert ends.slcan_port is None
    assert ends.motor_ids == {"A": 1, "D": 2}
    assert len(set(threading.enumerate()) - threads_before) >= 3
    bench.close()
    bench.close()  # idempotent
    assert not [t for t in set(threading.enumerate()) - threads_before if t.is_alive()]
    assert not os.path.exists(ends.scale_port)


def test_two_benches_do_not_share_a_channel():
    with SimulatedBench(instant=True) as one, SimulatedBench(instant=True) as two:
        assert one.can_channel != two.can_channel
        bus = two.open_bus()
        motor = Ak60Motor(bus, 1, name="A")
        motor.enable()
        motor.close()
        bus.shutdown()
        assert one.counters()["A"]["received"] == 0
        assert two.counters()["A"]["received"] == 2  # enable, then disable on close


def test_operator_actions():
    with SimulatedBench(instant=True) as bench:
        op = bench.operator
        assert op.clamp().startswith("clamped: foot held at (0.0500, -0.2000) m")
        assert bench.world.clamped
        with pytest.raises(DeviceError, match="release it"):
            op.set_lengths(B="15 cm")
        assert op.release() == "released"
        assert op.set_lengths(B="15 cm", C=0.15) == "done: B=0.150 m, C=0.150 m"
        assert (bench.world.lengths.B, bench.world.lengths.C) == (0.15, 0.15)
        assert op.perform("read_scale") == "0.0 kg"
        assert op.ask("Type the crane scale reading (kg): ") == "0.0 kg"
        assert op.ask("Press enter when ready") == "ok"
        with pytest.raises(InputError, match=r"cannot 'clam' \(did you mean 'clamp'\?\)"):
            op.perform("clam")
        with pytest.raises(GeometryError, match="unknown link 'Q'"):
            op.set_lengths(Q=0.1)
        assert len(op.transcript) >= 5


def test_a_whole_rig_on_the_bench():
    """Two motors, the scale and the stage axes on one bench: a clamped pull shows on the scale."""
    with SimulatedBench(instant=True) as bench:
        bus = bench.open_bus()
        a = Ak60Motor(bus, 1, name="A")
        d = Ak60Motor(bus, 2, name="D")
        with (
            SerialScale(bench.scale_port) as scale,
            Esp32Stage(bench.esp32_port, poll_s=0.005) as stage,
        ):
            stage.axis("N").move_to(120.0)
            bench.operator.clamp()
            a.enable()
            d.enable()
            a.torque(1.0)
            d.torque(1.0)
            reading = scale.read_stable(timeout_s=2.0)
            assert reading.force_n == pytest.approx(bench.world.cable_tension_n(), abs=2.0)
            assert reading.force_n > 5.0
            a.close()
            d.close()
        bus.shutdown()
        counts = bench.counters()
        assert counts["A"]["by_kind"]["command"] >= 3
        assert counts["node"]["frames_seen"] == counts["A"]["seen"]

"""Fault specs: the syntax `benchrig run --sim-fault` passes, and what each fault does."""

from __future__ import annotations

import pytest

from benchrig.errors import InputError
from benchrig.sim import Fault, FaultSpecError, SimulatedBench, parse_fault


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ("weak_motor=0.7", Fault("weak_motor", None, 0.7, 0.0, "weak_motor=0.7")),
        ("weak_motor=A:0.7", Fault("weak_motor", "A", 0.7, 0.0, "weak_motor=A:0.7")),
        ("motor_silent=A@2.0", Fault("motor_silent", "A", None, 2.0, "motor_silent=A@2.0")),
        ("motor_silent=d", Fault("motor_silent", "D", None, 0.0, "motor_silent=d")),
        (
            "scale_disconnect=3.0",
            Fault("scale_disconnect", None, None, 3.0, "scale_disconnect=3.0"),
        ),
        (
            "over_temperature=D@1.0",
            Fault("over_temperature", "D", None, 1.0, "over_temperature=D@1.0"),
        ),
        ("bus_errors=20@1.5", Fault("bus_errors", None, 20.0, 1.5, "bus_errors=20@1.5")),
        (
            "torque_constant_error=0.9",
            Fault("torque_constant_error", None, 0.9, 0.0, "torque_constant_error=0.9"),
        ),
        ("friction=0.05", Fault("friction", None, 0.05, 0.0, "friction=0.05")),
    ],
)
def test_specs_parse(spec, expected):
    assert parse_fault(spec) == expected


@pytest.mark.parametrize(
    ("spec", "item", "value"),
    [
        ("length_error=C:+2mm", "C", 0.002),
        ("length_error=n:-0.5 cm", "N", -0.005),
        ("offset_error=A:0.5deg", "A", 0.5 * 3.141592653589793 / 180),
        ("offset_error=D:-0.01", "D", -0.01),  # bare numbers are SI, as in protocols
    ],
)
def test_as_built_specs_parse_with_units(spec, item, value):
    fault = parse_fault(spec)
    assert (fault.name, fault.motor, fault.text) == (spec.partition("=")[0], item, spec)
    assert fault.value == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("motor_silnt=A@2", r"unknown fault 'motor_silnt' \(did you mean 'motor_silent'\?\)"),
        ("weak=0.7", r"did you mean 'weak_motor'"),
        ("weak_motor", r"needs a value: weak_motor=\[A:\|D:\]FACTOR"),
        ("weak_motor=B:0.7", r"motor 'B' unknown; motors are A, D"),
        ("weak_motor=seven", r"value 'seven' is not a number"),
        ("motor_silent=A@-1", r"time -1 s must be >= 0"),
        ("bus_errors=2.5", r"whole number"),
        ("torque_constant_error=0", r"outside \(0, 2\]"),
        ("length_error=+2mm", r"give a link and a signed length, length_error=LINK:±LENGTH"),
        ("length_error=X:2mm", r"links are A, B, C, D, E, N"),
        ("length_error=C:2 deg", r"'2 deg' is a angle, expected a length"),
        ("offset_error=B:1deg", r"give a motor and a signed angle.*motors are A, D"),
        ("offset_error=A:1 furlong", r"unknown unit 'furlong'"),
    ],
)
def test_bad_specs_are_input_errors(spec, message):
    with pytest.raises(FaultSpecError, match=message) as info:
        parse_fault(spec)
    assert isinstance(info.value, InputError)
    assert info.value.exit_code == 2


def test_faults_given_at_start_apply_to_the_world():
    faults = ["weak_motor=A:0.7", "friction=0.05", "torque_constant_error=0.9"]
    with SimulatedBench(instant=True, faults=faults) as bench:
        joints = bench.world.joints
        assert (joints["A"].weak_factor, joints["D"].weak_factor) == (0.7, 1.0)
        assert joints["A"].friction_nm == joints["D"].friction_nm == 0.05
        assert bench.world.params.torque_constant_error == 0.9


def test_as_built_faults_apply_to_the_world():
    from benchrig.model import Calibration

    faults = ["length_error=C:+2mm", "offset_error=A:0.5deg"]
    nominal = Calibration(-1.0, -1)
    calibration = {"A": nominal, "D": Calibration(0.0, 1)}
    with SimulatedBench(instant=True, faults=faults, calibration=calibration) as bench:
        assert bench.world.lengths.C == pytest.approx(0.202)
        assert bench.world.calibration["A"].offset_rad == pytest.approx(-1.0 + 0.0087266, 1e-6)
        assert bench.world.calibration["A"].direction == -1


def test_timed_faults_count_from_the_start():
    with SimulatedBench(
        instant=True, faults=["motor_silent=A@2.0", "over_temperature=D@0.05"]
    ) as b:
        assert b.twins["A"].silent_from_s == pytest.approx(2.0, abs=0.05)
        import time

        time.sleep(0.15)
        assert b.world.reading("D").error == 1
    with pytest.raises(FaultSpecError, match="did you mean"):
        SimulatedBench(faults=["scale_disconect=1"])

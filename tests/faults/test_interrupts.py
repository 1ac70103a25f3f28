"""Ctrl-C, a second Ctrl-C, SIGTERM and an exception in a step: the motors end safe, the log
says why, and the exit code tells which."""

from __future__ import annotations

import os
import signal
import threading

import numpy as np
import pytest

from benchrig.plan import RampCurrentStep
from benchrig.runner.executor import StepExecutor

QUANTUM_NM = 24.0 / 4095  # one step of the V3 torque field


def _signal_during_ramp(signum: int, delays_s: tuple[float, ...]):
    """An ``on_step`` hook that sends ``signum`` to this process during the first ramp up."""
    sent = threading.Event()

    def on_step(step) -> None:
        if not isinstance(step, RampCurrentStep) or sent.is_set():
            return
        if not any(step.params.current_a.values()):
            return
        sent.set()
        for delay in delays_s:
            threading.Timer(delay, os.kill, (os.getpid(), signum)).start()

    return on_step


def _last_frame_is_off(twin) -> None:
    last = twin.received[-1]
    assert last.fields["kp"] == 0
    assert last.fields["kd"] == 0
    assert abs(last.fields["torque_nm"]) <= QUANTUM_NM


def _ramp_torques(twin) -> np.ndarray:
    """|torque| of the current-mode commands (kp = 0, kd > 0) the motor received, in order."""
    return np.array(
        [
            abs(f.fields["torque_nm"])
            for f in twin.received
            if f.kind == "command" and f.fields["kp"] == 0 and f.fields["kd"] > 0
        ]
    )


def _ended(run) -> dict:
    lifecycle = run.log.table("/run/lifecycle")
    return lifecycle[lifecycle["event"] == "ended"].iloc[0].to_dict()


def test_ctrl_c_once_ramps_the_current_down_then_exits_130(run_on_twin):
    run = run_on_twin("one_pull.yaml", on_step=_signal_during_ramp(signal.SIGINT, (0.2,)))
    assert run.result.outcome == "interrupted"
    assert run.result.exit_code == 130
    ended = _ended(run)
    assert ended["outcome"] == "interrupted"
    assert "Ctrl-C" in ended["reason"]
    assert ended["exit_code"] == 130
    for twin in run.sim.twins.values():
        _last_frame_is_off(twin)
        # After the peak, the torque came down through intermediate values (a ramp), not a jump.
        torques = _ramp_torques(twin)
        peak = int(np.argmax(torques))
        tail = torques[peak:]
        intermediate = tail[(tail > 0.2 * tail[0]) & (tail < 0.8 * tail[0])]
        assert intermediate.size >= 10, "no ramp down after Ctrl-C"
    steps = run.log.table("/protocol/step")
    ends = steps[steps["event"] == "end"]
    assert not ends["ok"].iloc[-1]  # the step in progress was ended, and says so
    assert "KeyboardInterrupt" in ends["detail"].iloc[-1]


def test_a_second_ctrl_c_goes_straight_to_the_safe_state(run_on_twin):
    run = run_on_twin("one_pull.yaml", on_step=_signal_during_ramp(signal.SIGINT, (0.2, 0.25)))
    assert run.result.exit_code == 130
    for twin in run.sim.twins.values():
        _last_frame_is_off(twin)
        torques = _ramp_torques(twin)
        peak = int(np.argmax(torques))
        tail = torques[peak:]
        intermediate = tail[(tail > 0.2 * tail[0]) & (tail < 0.8 * tail[0])]
        # The 0.3 s ramp (about 150 cycles) was cut short by the second Ctrl-C.
        assert intermediate.size < 100


def test_sigterm_is_handled_like_ctrl_c(run_on_twin):
    run = run_on_twin("one_pull.yaml", on_step=_signal_during_ramp(signal.SIGTERM, (0.2,)))
    assert run.result.outcome == "interrupted"
    assert run.result.exit_code == 130
    assert "SIGTERM" in _ended(run)["reason"]
    for twin in run.sim.twins.values():
        _last_frame_is_off(twin)


def test_an_exception_in_a_step_aborts_safely_with_the_traceback_logged(run_on_twin, monkeypatch):
    def broken_hold(self, step):
        raise RuntimeError("a bug in a step")

    monkeypatch.setattr(StepExecutor, "_do_hold", broken_hold)
    run = run_on_twin("one_pull.yaml")
    assert run.result.outcome == "aborted"
    assert run.result.exit_code == 3
    ended = _ended(run)
    assert "RuntimeError: a bug in a step" in ended["reason"]
    assert "broken_hold" in ended["traceback"]
    for twin in run.sim.twins.values():
        _last_frame_is_off(twin)


@pytest.fixture(scope="module")
def fault_run(twin_runs):
    """``fault_run(fault)`` -> one_pull on the twin with ``fault``, run once for the module (the
    over-temperature run serves its reason and its detection time)."""
    runs = {}

    def get(fault: str):
        if fault not in runs:
            runs[fault] = twin_runs("one_pull.yaml", [fault])
        return runs[fault]

    return get


@pytest.mark.parametrize(
    ("fault", "reason"),
    [
        ("over_temperature=D@1.5", "temperature"),
        ("bus_errors=40@1.5", "CAN bus fault"),
        ("scale_disconnect=1.0", "scale"),
    ],
)
def test_device_faults_abort_safely_with_the_reason(fault_run, fault, reason):
    run = fault_run(fault)
    assert run.result.outcome == "aborted", run.result.reason
    assert run.result.exit_code == 3
    assert reason in run.result.reason
    assert reason in _ended(run)["reason"]
    for twin in run.sim.twins.values():
        _last_frame_is_off(twin)


def test_over_temperature_is_detected_within_one_tenth_of_a_second(fault_run):
    run = fault_run("over_temperature=D@1.5")  # the run the reason was asserted on above
    assert run.result.outcome == "aborted", run.result.reason
    for twin in run.sim.twins.values():
        assert twin.received[-1].at_s - 1.5 < 0.1

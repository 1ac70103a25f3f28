"""Synthetic run logs for the report tests, written with the real Recorder from a real plan.

The plan comes from the planner (a small protocol on the built-in simulated rig); the log holds
what the runner would write: step events, motor states at the planned pose with the planned
currents, scale samples chosen by the test, live predictions. So every expected number is
known by construction.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from benchrig.plan import MOTORS, Plan, PoseStep, RampCurrentStep, SampleScaleStep
from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan
from benchrig.record import Recorder

STATE_PERIOD_NS = 10_000_000  # motor states at 100 Hz
SAMPLE_PERIOD_NS = 100_000_000  # scale at 10 Hz
STEP_NS = 200_000_000  # steps without samples last 0.2 s
#: Names that would run script or break markup if any output failed to escape them.
HOSTILE_PROTOCOL = '<script>alert("protocol")</script>'
HOSTILE_CONFIG = "<img src=x onerror=alert(1)> & \"quote\" 'tick' $\\frac{a}{b}$ | *em* ]]> \x07"
#: A stable reading logged during each ramp, outside every sampled window (must not count).
OUTSIDE_WINDOW_N = 777.0

PROTOCOL = """\
protocol: {protocol}
configurations:
{configurations}
steps:
  - set_geometry: {{}}
  - pose: {{foot: [48 mm, -142 mm]}}
  - repeat:
      times: {repeats}
      steps:
        - clamp: {{}}
        - ramp_current: {{to: 1 A, duration: 0.2 s}}
        - sample_scale: {{samples: 2}}
        - ramp_current: {{to: 0 A, duration: 0.1 s}}
        - release: {{}}
expectations:
  default: {{abs: 2 N, rel: 10 %}}
  marginal_band: 20 %
published:
{published}
"""


def protocol_text(
    configurations: Sequence[tuple[str, str]],
    repeats: int = 3,
    protocol: str = "synth",
    published: Mapping[str, tuple[float, float]] | None = None,
) -> str:
    """A protocol YAML: ``configurations`` as (name, preset); names are quoted YAML strings."""
    configs = "\n".join(
        f"  - name: {json.dumps(name)}\n    preset: {preset}" for name, preset in configurations
    )
    pubs = "\n".join(
        f"  {json.dumps(name)}: {{force: {force} N, uncertainty: {u} N}}"
        for name, (force, u) in (published or {}).items()
    )
    return PROTOCOL.format(
        protocol=json.dumps(protocol),
        configurations=configs,
        repeats=repeats,
        published=pubs or "  {}",
    ).replace("published:\n  {}", "published: {}")


@dataclass
class Synthetic:
    """A planned protocol and what to write for it."""

    plan: Plan
    protocol_raw: bytes
    rig_raw: bytes
    #: (configuration, repeat) -> the scale readings of that repeat's window, N
    samples: dict[tuple[str, int], list[float]] = field(default_factory=dict)
    #: factor on the logged currents (1.0: as planned)
    current_factor: float = 1.0

    def predicted_scale_n(self, configuration: str) -> float:
        """The planner's prediction for the configuration's ramp (at the planned pose)."""
        step = next(
            s
            for s in self.plan.steps
            if s.configuration == configuration
            and isinstance(s, RampCurrentStep)
            and s.params.predicted_scale_n > 0
        )
        return float(step.params.predicted_scale_n)


def plan_protocol(tmp_path: Path, text: str, rig_path: Path | None = None) -> Synthetic:
    """Plan ``text`` on the built-in simulated rig (or the rig file ``rig_path``)."""
    path = tmp_path / "protocol.yaml"
    path.write_text(text, encoding="utf-8")
    protocol, rig = load_protocol(path), load_rig(rig_path)
    return Synthetic(make_plan(protocol, rig), protocol.source.raw, rig.source.raw)


def _metadata(plan: Plan) -> dict[str, dict[str, str]]:
    return {
        "benchrig": {
            "version": "0.1.0",
            "git_describe": "synthetic",
            "host": "test",
            "operator": "pytest",
            "rig_name": plan.rig,
            "simulated": "true",
            "start_time": "2026-01-01T00:00:00+00:00",
            "protocol_name": plan.protocol,
            "protocol_path": "protocol.yaml",
            "protocol_sha256": "0" * 64,
            "rig_path": "<built-in>",
            "rig_sha256": "1" * 64,
        },
        "model": plan.model_record(),
    }


class _Writer:
    def __init__(self, recorder: Recorder, start_ns: int) -> None:
        self.recorder = recorder
        self.t = start_ns
        self.position = {"A": 0.0, "D": 0.0}
        self.current = {"A": 0.0, "D": 0.0}
        self.sample_index = 0

    def states(self, duration_ns: int) -> None:
        end = self.t + duration_ns
        while self.t < end:
            for i, motor in enumerate(MOTORS):
                self.recorder.write(
                    f"/motor/{motor}/state",
                    {
                        "motor_id": 104 + i,
                        "position_rad": self.position[motor],
                        "velocity_rad_s": 0.0,
                        "current_a": self.current[motor],
                        "torque_nm": 0.78 * self.current[motor],
                        "temperature_c": 25.0,
                        "error": 0,
                        "error_name": "none",
                        "joint_angle_rad": None,
                    },
                    log_time_ns=self.t + i,
                )
            self.t += STATE_PERIOD_NS

    def step(
        self,
        index: int,
        kind: str,
        config: str,
        repeat: int | None,
        event: str,
        ok: bool | None = None,
        detail: str = "",
    ) -> None:
        self.recorder.write(
            "/protocol/step",
            {
                "event": event,
                "index": index,
                "kind": kind,
                "label": kind,
                "configuration": config,
                "repeat": repeat,
                "ok": ok,
                "detail": detail,
            },
            log_time_ns=self.t,
        )
        self.t += 1000

    def scale(self, force_n: float, stable: bool, live: dict[str, Any] | None) -> None:
        self.states(SAMPLE_PERIOD_NS)
        self.recorder.write(
            "/scale/sample",
            {
                "raw": f"ST,GS,+{force_n / 9.80665:07.1f}kg",
                "value": force_n / 9.80665,
                "unit": "kg",
                "force_n": force_n,
                "stable": stable,
                "overload": False,
                "mode": "gross",
                "source": "serial",
            },
            log_time_ns=self.t,
        )
        if live is not None and stable:
            self.recorder.write(
                "/model/prediction",
                {**live, "sample_index": self.sample_index, "measured_n": force_n},
                log_time_ns=self.t + 500,
            )
            self.sample_index += 1
        self.t += 1000


def write_log(
    path: Path,
    synthetic: Synthetic,
    *,
    abort_at_step: int | None = None,
    unstable_outlier_n: float | None = 999.0,
) -> Path:
    """Write the synthetic run to ``path``. ``abort_at_step``: that step fails and the run
    aborts there. Each window starts with an unstable reading of ``unstable_outlier_n`` (which
    the report must leave out: the steps wait for stable readings)."""
    plan = synthetic.plan
    recorder = Recorder(path)
    recorder.start(
        _metadata(plan),
        [
            ("protocol.yaml", "application/yaml", synthetic.protocol_raw),
            ("rig.yaml", "application/yaml", synthetic.rig_raw),
            ("plan.json", "application/json", plan.to_json()),
        ],
        protocol=plan.protocol,
        rig=plan.rig,
        simulated=True,
    )
    writer = _Writer(recorder, time.time_ns() + 1_000_000)
    live: dict[str, Any] | None = None
    outcome, reason = "completed", "all steps done"
    for step in plan.steps:
        writer.step(step.index, step.kind, step.configuration, step.repeat, "start")
        if step.index == abort_at_step:
            writer.states(STEP_NS // 2)
            writer.step(
                step.index,
                step.kind,
                step.configuration,
                step.repeat,
                "end",
                False,
                "DeviceTimeout: synthetic fault",
            )
            outcome, reason = "aborted", "DeviceTimeout: synthetic fault"
            break
        if isinstance(step, PoseStep):
            writer.position = dict(step.params.pose.motor_position_rad)
        if isinstance(step, RampCurrentStep):
            writer.states(STEP_NS // 2)
            writer.scale(OUTSIDE_WINDOW_N, True, None)  # stable but outside any window
            writer.current = {
                m: synthetic.current_factor * step.params.motor_current_a[m] for m in MOTORS
            }
            live = {
                "configuration": step.configuration,
                "repeat": step.repeat,
                "fx_n": step.params.predicted_fx_n,
                "fy_n": step.params.predicted_fy_n,
                # The runner's live prediction: F = J^-T tau from the currents, no friction.
                "scale_force_n": max(synthetic.plan.scale_sign * step.params.predicted_fx_n, 0.0),
                "q_a_rad": 0.0,
                "q_d_rad": 0.0,
                "tau_a_nm": 0.0,
                "tau_d_nm": 0.0,
                "condition_number": None,
            }
        if isinstance(step, SampleScaleStep):
            readings = synthetic.samples.get((step.configuration, step.repeat or 0), [])
            if unstable_outlier_n is not None:
                writer.scale(unstable_outlier_n, False, None)
            for value in readings:
                writer.scale(value, True, live)
            writer.states(STATE_PERIOD_NS)
        else:
            writer.states(STEP_NS // 2)
        writer.step(step.index, step.kind, step.configuration, step.repeat, "end", True, "ok")
    writer.states(STEP_NS)  # after the window: must not count
    recorder.close(outcome, reason, None, 0 if outcome == "completed" else 3)
    return path

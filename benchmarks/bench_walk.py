"""Walking benchmarks: what the rail under a walking foot costs the twin (CPU per simulated
second with the foot on the carriage, against the same world with the foot in the air, measured
in the same run), and the report of a drag's log (the analysis with its walking checks, and the
HTML with the walk's figures; not with --quick, which runs no twin).

The world is driven on its own clock (no threads), the leg held at a drag stance by stiff MIT
gains and stepped at the twin's reply rate (1 kHz of advances).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from benchrig.devices import MitCommand
from benchrig.model import LinkLengths, inverse_kinematics
from benchrig.sim import SimWorld, WorldParams
from benchrig.sim.ground import GroundParams, Load

HERE = Path(__file__).resolve().parent
RESCUE = LinkLengths(A=0.1, B=0.18, C=0.18, D=0.1, E=0.05, N=0.13)


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _world_cpu_s(seconds: float, on_ground: bool) -> float:
    """CPU seconds to advance the twin's world ``seconds`` of its time at 1 kHz."""
    clock = _Clock()
    world = SimWorld(RESCUE, params=WorldParams(scale_sign=-1), clock=clock, ground=GroundParams())
    pose = inverse_kinematics(RESCUE, 0.12, -0.15, "-+")
    world.set_link_angles(float(pose.q_a), float(pose.q_d))
    for joint in ("A", "D"):
        here = world.joints[joint].position_rad
        world.command(joint, MitCommand(here, 0.5, 160.0, 1.2, 0.0))  # creeping along
    if on_ground:
        world.engage_ground(-0.147, Load(2.268, 1.2, 1.1))
    started = time.process_time()
    for _ in range(round(seconds * 1000)):
        clock.t += 1e-3
        world.advance()
    return time.process_time() - started


def _report_s(log: Path) -> tuple[float, float]:
    """Seconds to analyse a drag's log (walking checks included) and to render its HTML."""
    from benchrig.report import build_report
    from benchrig.report.render_html import render_html

    started = time.perf_counter()
    report = build_report([log])
    built = time.perf_counter()
    render_html(report)
    return built - started, time.perf_counter() - built


def _drag_log(out: Path) -> Path:
    from benchrig.protocol import load_protocol, load_rig
    from benchrig.protocol.planner import make_plan
    from benchrig.runner import RunOptions, run_plan

    protocol = load_protocol(HERE.parent / "fixtures" / "protocols" / "quick_drag.yaml")
    rig = load_rig(None)
    result = run_plan(
        make_plan(protocol, rig), protocol, rig, lambda t, a: "yes", RunOptions(out_dir=out)
    )
    return result.log_path


def run(quick: bool = False) -> dict[str, object]:
    """The figures (the rail's cost as a ratio to the air walk's world)."""
    seconds = 0.5 if quick else 2.0
    air = _world_cpu_s(seconds, on_ground=False)
    rail = _world_cpu_s(seconds, on_ground=True)
    figures: dict[str, object] = {
        "world_cpu_ms_per_simulated_s_air": round(1000 * air / seconds, 1),
        "world_cpu_ms_per_simulated_s_on_rail": round(1000 * rail / seconds, 1),
        "rail_over_air_ratio": round(rail / air, 2),
    }
    if not quick:
        with tempfile.TemporaryDirectory() as tmp:
            analyse_s, html_s = _report_s(_drag_log(Path(tmp)))
        figures["drag_report_analysis_s"] = round(analyse_s, 3)
        figures["drag_report_html_s"] = round(html_s, 3)
    return figures

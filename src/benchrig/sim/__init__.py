"""The simulated rig: twins that speak the bench's real wire protocols, and the world they share.

May import ``benchrig.model`` and the codecs and line formats of ``benchrig.devices``; the
drivers cannot tell a twin from the hardware. Runtime code reaches this package only through
``benchrig.runner.rigs`` and ``benchrig.cli``.
"""

from benchrig.sim.ak60_twin import Ak60Twin, CanTwinNode, ReceivedFrame, TwinCounters
from benchrig.sim.bench import (
    DEFAULT_MOTOR_IDS,
    BenchEndpoints,
    SimOperator,
    SimulatedBench,
)
from benchrig.sim.esp32_twin import Esp32Twin
from benchrig.sim.faults import FAULTS, Fault, FaultSpecError, parse_fault, parse_faults
from benchrig.sim.pty_port import PtyPort
from benchrig.sim.scale_twin import ScaleParams, ScaleTwin
from benchrig.sim.slcan_twin import SlcanTwin
from benchrig.sim.world import (
    DEFAULT_CALIBRATION,
    JOINTS,
    JointReading,
    SimWorld,
    WorldParams,
)

__all__ = [
    "DEFAULT_CALIBRATION",
    "DEFAULT_MOTOR_IDS",
    "FAULTS",
    "JOINTS",
    "Ak60Twin",
    "BenchEndpoints",
    "CanTwinNode",
    "Esp32Twin",
    "Fault",
    "FaultSpecError",
    "JointReading",
    "PtyPort",
    "ReceivedFrame",
    "ScaleParams",
    "ScaleTwin",
    "SimOperator",
    "SimWorld",
    "SimulatedBench",
    "SlcanTwin",
    "TwinCounters",
    "WorldParams",
    "parse_fault",
    "parse_faults",
]

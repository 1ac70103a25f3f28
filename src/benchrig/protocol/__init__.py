"""Protocol and rig files: schemas, the loader with positions, and the planner."""

from benchrig.protocol.loader import Loaded, load_protocol, load_rig
from benchrig.protocol.rig_schema import Rig
from benchrig.protocol.schema import Protocol

__all__ = ["Loaded", "Protocol", "Rig", "load_protocol", "load_rig"]

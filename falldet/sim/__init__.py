"""The simulator layer: the block-diagram framework, the simulator, the blocks of the
standing scenario (plant and contact, controller, disturbance, fall monitor, logger, online detector)
and the scenario that wires them. Depends on :mod:`falldet.robots.model` and :mod:`falldet.schema` only.
"""

from falldet.errors import DiagramError
from falldet.schema import ContactMode
from falldet.sim.compliant_contact import CompliantContact
from falldet.sim.controller import PDController
from falldet.sim.detector import DetectorRecord, FallDetector, StreamingDetector
from falldet.sim.disturbance import Disturbance, Pulse
from falldet.sim.framework import Context, Diagram, DiagramBuilder, System
from falldet.sim.logger import Logger
from falldet.sim.monitor import FallMonitor, MonitorState
from falldet.sim.plant import BipedPlant
from falldet.sim.rigid_contact import RigidContact
from falldet.sim.simulator import Simulator

__all__ = [
    "BipedPlant", "CompliantContact", "ContactMode", "Context", "DetectorRecord", "Diagram", "DiagramBuilder",
    "DiagramError", "Disturbance", "FallDetector", "FallMonitor", "Logger", "MonitorState", "PDController", "Pulse",
    "RigidContact", "Simulator", "StreamingDetector", "System",
]

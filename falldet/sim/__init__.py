"""The simulator layer: ``engine/`` (the block-diagram framework and the simulator), ``contact/`` (foot-ground
contact), ``blocks/`` (plant, controller, disturbance, sensors, fall monitor, logger, online detector), the
scenario's config (:mod:`~falldet.sim.config`), the diagram that wires it (:mod:`~falldet.sim.scenario`) and the one
:class:`~falldet.sim.trajectory.Trajectory` type. Depends on :mod:`falldet.robots` and the base only.
"""

from falldet.errors import DiagramError
from falldet.schema import ContactMode
from falldet.sim.blocks.controller import PDController
from falldet.sim.blocks.detector import DetectorRecord, FallDetector, StreamingDetector
from falldet.sim.blocks.disturbance import Disturbance, Pulse
from falldet.sim.blocks.logger import Logger
from falldet.sim.blocks.monitor import FallMonitor, MonitorState
from falldet.sim.blocks.plant import BipedPlant
from falldet.sim.contact.compliant import CompliantContact
from falldet.sim.contact.rigid import RigidContact
from falldet.sim.engine.framework import Context, Diagram, DiagramBuilder, System
from falldet.sim.engine.simulator import Simulator

__all__ = [
    "BipedPlant", "CompliantContact", "ContactMode", "Context", "DetectorRecord", "Diagram", "DiagramBuilder",
    "DiagramError", "Disturbance", "FallDetector", "FallMonitor", "Logger", "MonitorState", "PDController", "Pulse",
    "RigidContact", "Simulator", "StreamingDetector", "System",
]

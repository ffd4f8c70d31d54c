"""Block-diagram systems: the framework and the blocks of the standing scenario."""

from falldet.systems.contact import CompliantContact, ContactMode, RigidContact
from falldet.systems.controller import PDController
from falldet.systems.disturbance import Disturbance, Pulse
from falldet.systems.framework import Context, Diagram, DiagramBuilder, DiagramError, Simulator, System
from falldet.systems.logger import SAMPLE_COLUMNS, Logger
from falldet.systems.monitor import FallMonitor, MonitorState
from falldet.systems.plant import BipedPlant

__all__ = [
    "BipedPlant", "CompliantContact", "ContactMode", "Context", "Diagram", "DiagramBuilder", "DiagramError",
    "Disturbance", "FallMonitor", "Logger", "MonitorState", "PDController", "Pulse", "RigidContact",
    "SAMPLE_COLUMNS", "Simulator", "System",
]

"""The simulated autopilot: a MAVLink 2 surface boat (ArduPilot Rover or PX4) on UDP.

`SimulatedAutopilot` runs it on an asyncio loop, `SimulatedAutopilotThread` on a thread of its
own; `Vehicle` is the socket-free core underneath. See docs/simulator.md.
"""

from asv_agent.sim.autopilot import SimulatedAutopilot, SimulatedAutopilotThread
from asv_agent.sim.config import Endpoint, SimConfig
from asv_agent.sim.faults import FaultConfig, load_faults
from asv_agent.sim.kinematics import BoatParams
from asv_agent.sim.mission import MissionItem
from asv_agent.sim.modes import Flavour, Mode
from asv_agent.sim.vehicle import Vehicle
from asv_agent.sim.water_field import WaterField

__all__ = [
    "BoatParams",
    "Endpoint",
    "FaultConfig",
    "Flavour",
    "MissionItem",
    "Mode",
    "SimConfig",
    "SimulatedAutopilot",
    "SimulatedAutopilotThread",
    "Vehicle",
    "WaterField",
    "load_faults",
]

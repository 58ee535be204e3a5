"""pfoa — potential field obstacle avoidance with a grid certainty map and a minimum histogram.

The navigation library of pfoa-soccer.  numpy only: no Zenoh, no pymunk, so the same planner
runs in-process, in a service, or on a real robot.
"""

from pfoa.apf import PotentialFieldParams, PotentialFieldPlanner
from pfoa.command import Command, Diagnostics, SteeringMode
from pfoa.geometry import StaticMap
from pfoa.grid import CertaintyGrid
from pfoa.histogram import PolarHistogram
from pfoa.interface import PlannerProtocol
from pfoa.kinematics import KiwiDrive
from pfoa.params import PFOAParams
from pfoa.peers import Peer, PeerParams
from pfoa.planner import Planner
from pfoa.registry import make_planner, planner_names
from pfoa.robot import RobotParams

__all__ = [
    "CertaintyGrid",
    "Command",
    "Diagnostics",
    "KiwiDrive",
    "PFOAParams",
    "Peer",
    "PeerParams",
    "Planner",
    "PlannerProtocol",
    "PolarHistogram",
    "PotentialFieldParams",
    "PotentialFieldPlanner",
    "RobotParams",
    "StaticMap",
    "SteeringMode",
    "make_planner",
    "planner_names",
]

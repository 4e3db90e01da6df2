"""Flight: the paper's action control module, dynamics, collisions and reward table.

Collision geometry itself is in :mod:`uavdqn.world.sweep` (the planner needs it too); this
package decides what a step does with it.
"""

from uavdqn.sim.actions import ACTION_NAMES, NUM_ACTIONS, Action
from uavdqn.sim.config import FlightConfig, RewardConfig
from uavdqn.sim.core import FlightSim, StepResult
from uavdqn.sim.reward import EVENT_NAMES

__all__ = ["ACTION_NAMES", "EVENT_NAMES", "NUM_ACTIONS", "Action", "FlightConfig", "FlightSim",
           "RewardConfig", "StepResult"]

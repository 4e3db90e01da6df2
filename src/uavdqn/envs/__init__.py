"""Gymnasium faces of the simulator (the paper's Xitari + ALE wrap).

Registered on ``import uavdqn``:

- ``uavdqn/PaperCity-v0``: the paper's task: the fixed ``paper`` city, fixed start and
  destination, gray 84x84 first-person pixels.
- ``uavdqn/RandomCity-v0``: a new ``medium`` city, start and destination every episode; a Dict
  observation with the camera image and the goal vector (``difficulty=`` picks another preset).
- ``uavdqn/TinyCity-v0``: the ``tiny`` city, for tests and smoke runs.

Each has a ``vector_entry_point``: ``gymnasium.make_vec(id, num_envs=N)`` builds the native
batched :class:`UAVVectorEnv`.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from uavdqn.envs.config import EnvConfig
from uavdqn.envs.single import UAVCityEnv
from uavdqn.envs.vector import UAVVectorEnv

#: Registered ids and their default options.
ENV_IDS: dict[str, dict] = {
    "uavdqn/PaperCity-v0": {"city": "paper", "max_steps": 400},
    "uavdqn/RandomCity-v0": {"difficulty": "medium", "goal_vector": True, "max_steps": 400},
    "uavdqn/TinyCity-v0": {"city": "tiny", "max_steps": 100},
}


def register_envs() -> None:
    """Register the uavdqn environments with Gymnasium (idempotent)."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id in registry:
            continue
        register(id=env_id, entry_point="uavdqn.envs.single:UAVCityEnv",
                 vector_entry_point="uavdqn.envs.vector:UAVVectorEnv", kwargs=dict(kwargs),
                 disable_env_checker=False)


__all__ = ["ENV_IDS", "EnvConfig", "UAVCityEnv", "UAVVectorEnv", "register_envs"]

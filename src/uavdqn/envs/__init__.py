"""Gymnasium faces of the simulator (the paper's Xitari + ALE wrap).

Registered on ``import uavdqn``:

- ``uavdqn/PaperCity-v0``: the paper's task: the fixed ``paper`` city, fixed start and
  destination, gray 84x84 first-person pixels.
- ``uavdqn/RandomCity-v0``: a new ``medium`` city, start and destination every episode; a Dict
  observation with the camera image and the goal vector (``difficulty=`` picks another preset).
- ``uavdqn/TinyCity-v0``: the ``tiny`` city, for tests and smoke runs.

Each has a ``vector_entry_point``: ``gymnasium.make_vec(id, num_envs=N)`` builds the native
batched :class:`UAVVectorEnv`.

Episode length follows Gymnasium's convention, one limit: ``gymnasium.make(id)`` wraps the env
in ``TimeLimit`` at the id's :data:`MAX_STEPS` (``gymnasium.make(id, max_episode_steps=N)``
sets another), and the env has no limit of its own unless ``max_steps`` is given; the native
vector env, which Gymnasium does not wrap, truncates at ``max_steps``, by default the id's
:data:`MAX_STEPS`.

A process that did not import uavdqn (a worker of a notebook's multiprocessing, ``python -c``)
finds the ids by Gymnasium's module syntax: ``gymnasium.make("uavdqn:uavdqn/TinyCity-v0")``.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from uavdqn.envs.config import EnvConfig
from uavdqn.envs.single import UAVCityEnv
from uavdqn.envs.vector import UAVVectorEnv

#: Registered ids and their default options.
ENV_IDS: dict[str, dict] = {
    "uavdqn/PaperCity-v0": {"city": "paper"},
    "uavdqn/RandomCity-v0": {"difficulty": "medium", "goal_vector": True},
    "uavdqn/TinyCity-v0": {"city": "tiny"},
}
#: Each id's episode step limit (``TimeLimit`` of a single env, ``max_steps`` of the native
#: vector env).
MAX_STEPS: dict[str, int] = {"uavdqn/PaperCity-v0": 400, "uavdqn/RandomCity-v0": 400,
                             "uavdqn/TinyCity-v0": 100}


def register_envs() -> None:
    """Register the uavdqn environments with Gymnasium (idempotent)."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id in registry:
            continue
        register(id=env_id, entry_point="uavdqn.envs.single:UAVCityEnv",
                 vector_entry_point="uavdqn.envs.vector:UAVVectorEnv",
                 kwargs=dict(kwargs), max_episode_steps=MAX_STEPS[env_id],
                 disable_env_checker=False)


__all__ = ["ENV_IDS", "MAX_STEPS", "EnvConfig", "UAVCityEnv", "UAVVectorEnv", "register_envs"]

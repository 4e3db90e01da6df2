"""uavdqn: small UAVs learn, with Deep Q-Networks, to fly through 3D cities without colliding.

Importing the package registers the Gymnasium environments ``uavdqn/PaperCity-v0``,
``uavdqn/RandomCity-v0`` and ``uavdqn/TinyCity-v0``.

Example:
    >>> import gymnasium as gym
    >>> import uavdqn
    >>> env = gym.make("uavdqn/TinyCity-v0")
    >>> env.unwrapped.city.name
    'tiny'

Importing also makes Numba choose a fork-safe threading layer unless you chose one
(:func:`uavdqn.runtime.choose_fork_safe_layer`), so a process may fork after flying an env.
Thread counts are set when a command or :func:`train` starts (:func:`configure_threads`),
never at import.
"""

from uavdqn.envs import ENV_IDS, UAVCityEnv, UAVVectorEnv, register_envs
from uavdqn.runtime import configure_threads
from uavdqn.world.city import City, CityFormatError

__version__ = "0.2.0.dev0"

register_envs()

__all__ = ["ENV_IDS", "City", "CityFormatError", "UAVCityEnv", "UAVVectorEnv", "__version__",
           "configure_threads", "load_agent", "load_pilot", "make_sb3_vec_env"]


def __getattr__(name: str):
    """``uavdqn.load_pilot``, ``uavdqn.load_agent`` and ``uavdqn.make_sb3_vec_env``, imported
    on first use (they bring in PyTorch or Stable-Baselines3, which ``import uavdqn`` alone
    does not)."""
    if name == "load_pilot":
        from uavdqn.dqn.pilot import load_pilot

        return load_pilot
    if name == "load_agent":
        from uavdqn.dqn.loading import load_agent

        return load_agent
    if name == "make_sb3_vec_env":
        from uavdqn.envs.sb3 import make_sb3_vec_env

        return make_sb3_vec_env
    raise AttributeError(f"module 'uavdqn' has no attribute {name!r}")

"""uavdqn: small UAVs learn, with Deep Q-Networks, to fly through 3D cities without colliding.

Importing the package registers the Gymnasium environments ``uavdqn/PaperCity-v0``,
``uavdqn/RandomCity-v0`` and ``uavdqn/TinyCity-v0``.

Example:
    >>> import gymnasium as gym
    >>> import uavdqn
    >>> env = gym.make("uavdqn/TinyCity-v0")
    >>> env.unwrapped.city.name
    'tiny'
"""

from uavdqn.runtime import configure_threads
from uavdqn.world.city import City, CityFormatError

__version__ = "0.1.0"

configure_threads()

from uavdqn.envs import ENV_IDS, UAVCityEnv, UAVVectorEnv, register_envs  # noqa: E402

register_envs()

__all__ = ["ENV_IDS", "City", "CityFormatError", "UAVCityEnv", "UAVVectorEnv", "__version__",
           "configure_threads"]

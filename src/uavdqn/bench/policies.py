"""``POLICY`` arguments of ``uavdqn bench``, each made into a
:class:`~uavdqn.bench.suite.BenchPolicy`.

- a run folder, checkpoint, ensemble or ``pretrained:NAME``: the trained pilot, with its own
  sensors (:data:`~uavdqn.envs.config.SENSOR_OPTIONS`) on every task;
- ``planner`` or ``random``: the baselines;
- a Stable-Baselines3 ``.zip`` (DQN, PPO, A2C or QR-DQN): its ``predict``, deterministic, on
  the observations it was trained on (the latest frame, or the frame stack when its image has
  as many channels as ``--frame-stack``);
- ``module:function``: a callable from a batch of observations (a dict of ``image`` (N, H, W, 1)
  uint8 and ``goal`` (N, G), or the image alone) to N actions; the module is imported from the
  current directory or the Python path.

``--set KEY=VALUE`` options reach every task's env (what an external policy needs to see, such
as ``observation=inverse_depth``); the task's own options win where both are given.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from uavdqn.bench.suite import Task
from uavdqn.dqn.loading import greedy_policy
from uavdqn.dqn.pilot import check_overrides, load_pilot, sensor_env_kwargs
from uavdqn.errors import MissingExtraError
from uavdqn.evaluation.baselines import BASELINES, baseline


class PilotPolicy:
    """A trained pilot: its sensors, then the task's options."""

    def __init__(self, source: str, options: dict[str, Any]) -> None:
        self.pilot = load_pilot(source)
        check_overrides(self.pilot.config, options)
        self.label, self.options = source, options
        self.sensors = sensor_env_kwargs(self.pilot.config)

    def for_task(self, task: Task):
        """(greedy policy, env options, frame stack) for ``task``."""
        kwargs = {**self.sensors, **self.options, **task.options}
        return greedy_policy(self.pilot.agent), kwargs, self.pilot.config.frame_stack


class BaselinePolicy:
    """The planner's autopilot or random actions."""

    def __init__(self, name: str, options: dict[str, Any]) -> None:
        self.label, self.options = name, options

    def for_task(self, task: Task):
        """(a fresh baseline, env options, frame stack 4) for ``task``."""
        return baseline(self.label), {**self.options, **task.options}, 4


class ObservationPolicy:
    """A function of raw batched observations (an SB3 model's ``predict`` or a user's
    callable), flown through the rollout's frame stacks."""

    def __init__(self, label: str, act: Callable[[Any], Any], options: dict[str, Any],
                 frame_stack: int, stacked: bool) -> None:
        self.label, self.act, self.options = label, act, options
        self.frame_stack, self.stacked = frame_stack, stacked

    def for_task(self, task: Task):
        """(a policy of frame stacks and goals, env options, frame stack) for ``task``."""
        def policy(stacks: np.ndarray, goals: np.ndarray | None) -> np.ndarray:
            image = np.ascontiguousarray(stacks.transpose(0, 2, 3, 1)) if self.stacked \
                else stacks[:, -1, :, :, None]
            obs = image if goals is None else {"image": image, "goal": goals}
            return np.asarray(self.act(obs), dtype=np.int64).reshape(len(stacks))

        return policy, {**self.options, **task.options}, self.frame_stack


def _sb3_model(path: Path):
    """Load an SB3 model whose algorithm is one of the common discrete-action ones."""
    try:
        import stable_baselines3 as sb3
    except ImportError:
        raise MissingExtraError("an SB3 .zip needs stable-baselines3: pip install "
                           "stable-baselines3") from None
    algorithms = [sb3.DQN, sb3.PPO, sb3.A2C]
    try:
        import sb3_contrib

        algorithms.append(sb3_contrib.QRDQN)
    except ImportError:
        pass
    for algorithm in algorithms:
        try:
            return algorithm.load(str(path), device="cpu")
        except Exception:  # the zip holds another algorithm: try the next
            continue
    raise ValueError(f"{path}: not a Stable-Baselines3 DQN, PPO, A2C or QR-DQN model")


def _callable(spec: str) -> Callable[[Any], Any]:
    module_name, _, name = spec.partition(":")
    if str(Path.cwd()) not in sys.path:
        sys.path.insert(0, str(Path.cwd()))
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"{spec}: cannot import module {module_name!r} ({exc}); give "
                         "module:function with the module on the Python path") from None
    fn = getattr(module, name, None)
    if not callable(fn):
        raise ValueError(f"{spec}: module {module_name!r} has no function {name!r}")
    return fn


def make_policy(spec: str, options: dict[str, Any] | None = None,
                frame_stack: int = 4):
    """The :class:`~uavdqn.bench.suite.BenchPolicy` of a ``POLICY`` argument (module
    docstring)."""
    options = dict(options or {})
    if spec in BASELINES:
        return BaselinePolicy(spec, options)
    if spec.endswith(".zip") and Path(spec).is_file():
        model = _sb3_model(Path(spec))
        space = model.observation_space
        image = space["image"] if isinstance(space, gym.spaces.Dict) else space
        stacked = image.shape[-1] == frame_stack and frame_stack > 1
        return ObservationPolicy(spec, lambda obs: model.predict(obs, deterministic=True)[0],
                                 options, frame_stack, stacked)
    if ":" in spec and not spec.startswith("pretrained:") and not Path(spec).exists():
        return ObservationPolicy(spec, _callable(spec), options, frame_stack, stacked=False)
    return PilotPolicy(spec, options)

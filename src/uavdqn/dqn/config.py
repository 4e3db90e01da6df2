"""Training configuration: one dataclass, every field documented, loaded from YAML.

``TrainConfig.load("paper")`` reads ``configs/paper.yaml`` (shipped in the package);
``load("my.yaml")`` reads a file. Overrides are ``key=value`` strings whose value is parsed as
YAML (``lr=1e-4``, ``double_dqn=false``, ``env_kwargs={max_steps: 200}``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import yaml


def coerce_yaml(cls, name: str, value: Any) -> Any:
    """Undo YAML 1.1's surprises for field ``name`` of dataclass ``cls``: it reads ``1e-4`` as
    a string (turned into the field's number type) and ``on``/``off`` as booleans (turned back
    into the words for a text field)."""
    default = next(f for f in dataclasses.fields(cls) if f.name == name).default
    if isinstance(value, bool) and isinstance(default, str):
        return "on" if value else "off"
    if not isinstance(value, str) or isinstance(default, bool) \
            or not isinstance(default, (int, float)):
        return value
    try:
        number = float(value)
    except ValueError:
        return value
    if isinstance(default, int):
        return int(number) if number.is_integer() else value
    return number


class ConfigError(ValueError):
    """A training config (file, field or override) is invalid; the message names the field."""


def parse_key_values(items: list[str], label: str = "override") -> dict[str, Any]:
    """``key=value`` strings as a dict, each value parsed as YAML; ``label`` names the items in
    error messages (``override``, ``--set``)."""
    data: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"{label} {item!r} must look like key=value")
        try:
            data[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            raise ConfigError(f"{label} {item!r}: value is not valid YAML ({exc})") from None
    return data


@dataclass(frozen=True)
class TrainConfig:
    """Every knob of a DQN run (defaults: the paper's task with Nature-DQN settings)."""

    env_id: str = "uavdqn/PaperCity-v0"
    """Gymnasium id of the training environment."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Options passed to ``gymnasium.make_vec`` for training and evaluation envs."""
    eval_env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Extra options for the evaluation envs only (e.g. another difficulty)."""
    num_envs: int = 8
    """UAVs flying in parallel in the batched vector env."""
    total_steps: int = 300_000
    """Environment steps (transitions) to train for."""
    seed: int = 0
    """Seed of envs, network initialisation, exploration and replay sampling."""
    frame_stack: int = 4
    """Gray frames stacked into one state."""
    buffer_size: int = 100_000
    """Replay memory capacity in transitions."""
    learning_starts: int = 5_000
    """Environment steps of random-ish collection before learning starts."""
    batch_size: int = 32
    """Transitions per gradient step."""
    train_frequency: int = 4
    """Environment steps between learning phases."""
    gradient_steps: int = 1
    """Gradient steps per learning phase (the replay ratio is gradient_steps / train_frequency)."""
    gamma: float = 0.99
    """Discount factor."""
    lr: float = 1e-4
    """Adam learning rate."""
    lr_final_fraction: float = 1.0
    """Learning rate at the end of training as a fraction of ``lr``, reached by a linear decay
    from ``learning_starts`` to ``total_steps`` (1: constant rate)."""
    adam_eps: float = 1.5e-4
    """Adam epsilon."""
    max_grad_norm: float = 10.0
    """Gradient clipping by global norm."""
    target_update_interval: int = 2_000
    """Environment steps between hard target-network updates (used when tau = 1)."""
    tau: float = 1.0
    """Target update rate: 1 copies the weights, < 1 is Polyak averaging every gradient step."""
    policy_average: float = 0.0
    """Rate of an exponential moving average of the online weights, updated after every
    gradient step (``avg += policy_average * (online - avg)``). When > 0 the average is the
    agent that is judged: greedy evaluations, ``checkpoints/best``, ``evaluate`` and ``fly``
    use it, while the online network still acts (epsilon-greedy) during training and learns.
    0 (the default) judges the online network itself."""
    epsilon_start: float = 1.0
    """Initial exploration rate."""
    epsilon_end: float = 0.05
    """Final exploration rate."""
    epsilon_fraction: float = 0.3
    """Fraction of total_steps over which epsilon decays linearly."""
    double_dqn: bool = True
    """Double DQN targets (online network picks, target network evaluates)."""
    dueling: bool = True
    """Dueling value/advantage head."""
    n_step: int = 3
    """Length of the multi-step returns."""
    prioritized: bool = False
    """Proportional prioritized replay."""
    per_alpha: float = 0.6
    """Priority exponent."""
    per_beta_start: float = 0.4
    """Initial importance-sampling exponent (annealed to 1 over training)."""
    augment_shift: int = 0
    """Random-shift augmentation of sampled stacks (DrQ): each state and next state of a batch
    moves by up to this many pixels in x and y, edges repeated (:mod:`uavdqn.dqn.augment`).
    0: off."""
    hidden: int = 512
    """Width of the fully connected layer."""
    bf16_convs: str = "auto"
    """Convolutions in bfloat16 (head in float32): ``auto`` where the hardware accelerates it,
    ``on`` or ``off``."""
    eval_interval: int = 25_000
    """Environment steps between greedy evaluations (0: only at the end)."""
    eval_episodes: int = 20
    """Episodes per evaluation."""
    eval_envs: int = 4
    """Parallel envs used for evaluation (separate from the training envs)."""
    stop_success_rate: float = 0.0
    """Stop training once a greedy evaluation reaches this success rate (0: never stop early).
    Whatever the setting, the best evaluated agent so far is kept in ``checkpoints/best``."""
    select_top: int = 0
    """Keep the agents of the ``select_top`` best evaluations as candidates
    (``checkpoints/candidate-*``) and, at the end of training, evaluate each of them and each
    periodic checkpoint again on ``select_episodes`` fresh episodes (from seed 30,000); the
    winner of that second evaluation is copied to
    ``checkpoints/selected`` (the best of many small evaluations flatters its winner; see
    :mod:`uavdqn.dqn.selection`). 0: no candidates, no second evaluation."""
    select_episodes: int = 200
    """Episodes of the second evaluation of each candidate (used when ``select_top`` > 0)."""
    select_ensemble: int = 3
    """After the selection (``select_top`` > 0), also keep the ``select_ensemble`` best agents
    of the second evaluation as one agent that flies their mean Q-values
    (``checkpoints/ensemble``, :mod:`uavdqn.dqn.ensemble`). 0: no ensemble."""
    checkpoint_interval: int = 50_000
    """Environment steps between checkpoints (and one at the end and on Ctrl-C/SIGTERM)."""
    device: str = "cpu"
    """Torch device (``cpu``, ``cuda``, ``auto``)."""
    threads: int = 0
    """Torch/Numba threads (0: all usable cores)."""

    def __post_init__(self) -> None:
        for name in ("num_envs", "total_steps", "frame_stack", "buffer_size", "batch_size",
                     "train_frequency", "gradient_steps", "target_update_interval", "n_step",
                     "eval_episodes", "eval_envs", "checkpoint_interval", "hidden",
                     "select_episodes"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{name} must be a positive integer, got {v!r}")
        for name in ("learning_starts", "eval_interval", "threads", "seed", "select_top",
                     "augment_shift", "select_ensemble"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ConfigError(f"{name} must be an integer >= 0, got {v!r}")
        for name in ("gamma", "epsilon_start", "epsilon_end", "epsilon_fraction", "per_alpha",
                     "per_beta_start", "tau", "stop_success_rate",
                     "lr_final_fraction", "policy_average"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 1:
                raise ConfigError(f"{name} must be a number in [0, 1], got {v!r}")
        for name in ("lr", "adam_eps", "max_grad_norm"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                raise ConfigError(f"{name} must be a positive number, got {v!r}")
        for name in ("double_dqn", "dueling", "prioritized"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name} must be true or false, got {getattr(self, name)!r}")
        if self.tau == 0:
            raise ConfigError("tau must be greater than 0")
        if self.bf16_convs not in ("auto", "on", "off"):
            raise ConfigError(f"bf16_convs must be auto, on or off, got {self.bf16_convs!r}")
        for name in ("env_kwargs", "eval_env_kwargs"):
            if not isinstance(getattr(self, name), dict):
                raise ConfigError(f"{name} must be a mapping of env options")

    # ------------------------------------------------------------------ I/O
    def to_dict(self) -> dict[str, Any]:
        """Plain dict of all fields."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "config") -> TrainConfig:
        """Build from a dict; unknown keys are refused with the list of valid ones."""
        if not isinstance(data, dict):
            raise ConfigError(f"{where}: expected a mapping of fields, got {type(data).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ConfigError(f"{where}: unknown field(s) {unknown}; valid fields are "
                              f"{sorted(names)}")
        data = {k: coerce_yaml(cls, k, v) for k, v in data.items()}
        try:
            return cls(**data)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None

    @classmethod
    def load(cls, name_or_path: str, overrides: list[str] | None = None) -> TrainConfig:
        """Load a shipped config by name (``paper``, ``random-city``, ``tiny``) or a YAML file,
        then apply ``key=value`` overrides."""
        path = Path(name_or_path)
        if path.suffix not in (".yaml", ".yml") and not path.exists():
            res = resources.files("uavdqn") / "configs" / f"{name_or_path}.yaml"
            if not res.is_file():
                shipped = sorted(p.name.removesuffix(".yaml")
                                 for p in (resources.files("uavdqn") / "configs").iterdir()
                                 if p.name.endswith(".yaml"))
                raise ConfigError(f"no config {name_or_path!r}: give a YAML file or one of "
                                  f"{shipped}")
            text, where = res.read_text(), f"configs/{name_or_path}.yaml"
        else:
            if not path.exists():
                raise ConfigError(f"config file {path} does not exist")
            text, where = path.read_text(), str(path)
        try:
            data = yaml.safe_load(text) or {}
        except yaml.YAMLError as exc:
            raise ConfigError(f"{where}: not valid YAML ({exc})") from None
        data = {**data, **parse_key_values(overrides or [])}
        return cls.from_dict(data, where)

    def to_yaml(self) -> str:
        """The config as YAML."""
        return yaml.safe_dump(self.to_dict(), sort_keys=False)

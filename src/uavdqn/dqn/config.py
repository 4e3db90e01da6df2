"""Training configuration: one dataclass, every field documented, loaded from YAML.

``TrainConfig.load("paper")`` reads ``configs/paper.yaml`` (shipped in the package);
``load("my.yaml")`` reads a file. Overrides are ``key=value`` strings whose value is parsed as
YAML (``lr=1e-4``, ``double_dqn=false``, ``env_kwargs={max_steps: 200}``); a dotted key sets
one entry of a mapping field and keeps the others (``env_kwargs.trail=[8, 16, 32, 64]``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from uavdqn.errors import UserError
from uavdqn.validation import (
    boolean,
    checked,
    drop_retired,
    fraction,
    mapping,
    nonnegative_int,
    one_of,
    positive_finite,
    positive_int,
    positive_number,
    validate,
)


def coerce_yaml(cls, name: str, value: Any) -> Any:
    """:func:`coerce_value` for field ``name`` of dataclass ``cls`` (by its default)."""
    return coerce_value(next(f for f in dataclasses.fields(cls) if f.name == name).default,
                        value)


def coerce_value(default: Any, value: Any) -> Any:
    """Undo YAML 1.1's surprises for an option whose default is ``default``: it reads ``1e-4``
    as a string (turned into the option's number type) and ``on``/``off`` as booleans (turned
    back into the words for a text option)."""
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


def check_env_options(env_id: str, options: dict[str, Any], label: str) -> None:
    """Refuse an env id that is not registered, or options its env would refuse, naming them
    (checked when a config is built, before any run folder is touched)."""
    from gymnasium.envs.registration import registry

    from uavdqn.envs import ENV_IDS
    from uavdqn.envs.config import EnvConfig

    if not isinstance(env_id, str) or env_id not in registry:
        raise ConfigError(f"env_id {env_id!r} is not a registered environment; uavdqn's are "
                          f"{sorted(ENV_IDS)}")
    if env_id not in ENV_IDS:
        return  # another package's env: its own constructor checks its options
    try:
        EnvConfig.from_kwargs(**{**ENV_IDS[env_id], **options})
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{label}: {exc}") from None


#: Fields of earlier versions that are gone, the value that meant "off" and the version that
#: removed them: a saved config that holds that value loads as before; any other value is
#: refused with a pointer (why each went: docs/research/README.md).
RETIRED_FIELDS: dict[str, tuple[Any, str]] = {
    "tau": (1.0, "0.2"), "policy_average": (0.0, "0.2"), "augment_shift": (0, "0.2"),
    "env_process": (False, "0.3")}


class ConfigError(UserError, ValueError):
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


def apply_overrides(data: dict[str, Any], overrides: dict[str, Any], where: str) -> dict[str, Any]:
    """``data`` with the parsed overrides applied: ``field`` replaces the field, ``field.key``
    sets one entry of a mapping field (``env_kwargs``, ``eval_env_kwargs``) and keeps the rest."""
    out = dict(data)
    for key, value in overrides.items():
        name, dot, entry = key.partition(".")
        if not dot:
            out[key] = value
            continue
        current = out.get(name, {})
        if not entry or not isinstance(current, dict):
            raise ConfigError(f"{where}: override {key!r}: a dotted key sets one entry of a "
                              f"mapping field, as in env_kwargs.max_steps=200")
        out[name] = {**current, entry: value}
    return out


@dataclass(frozen=True)
class TrainConfig:
    """Every knob of a DQN run (defaults: the paper's task with Nature-DQN settings)."""

    env_id: str = "uavdqn/PaperCity-v0"
    """Gymnasium id of the training environment."""
    env_kwargs: dict[str, Any] = checked(default_factory=dict, check=mapping)
    """Options passed to ``gymnasium.make_vec`` for training and evaluation envs."""
    eval_env_kwargs: dict[str, Any] = checked(default_factory=dict, check=mapping)
    """Extra options for the evaluation envs only (e.g. another difficulty)."""
    num_envs: int = checked(8, positive_int)
    """UAVs flying in parallel in the batched vector env."""
    total_steps: int = checked(300_000, positive_int)
    """Environment steps (transitions) to train for."""
    seed: int = checked(0, nonnegative_int)
    """Seed of envs, network initialisation, exploration and replay sampling."""
    frame_stack: int = checked(4, positive_int)
    """Gray frames stacked into one state."""
    buffer_size: int = checked(100_000, positive_int)
    """Replay memory capacity in transitions."""
    learning_starts: int = checked(5_000, nonnegative_int)
    """Environment steps of random-ish collection before learning starts (``pqn`` learns from
    its first rollout: there this is only where the learning rate's decay starts)."""
    batch_size: int = checked(32, positive_int)
    """Transitions per gradient step."""
    train_frequency: int = checked(4, positive_int)
    """Environment steps between learning phases."""
    gradient_steps: int = checked(1, positive_int)
    """Gradient steps per learning phase (the replay ratio is gradient_steps / train_frequency)."""
    gamma: float = checked(0.99, fraction)
    """Discount factor."""
    lr: float = checked(1e-4, positive_finite)
    """Adam learning rate."""
    lr_final_fraction: float = checked(1.0, fraction)
    """Learning rate at the end of training as a fraction of ``lr``, reached by a linear decay
    from ``learning_starts`` to ``total_steps`` (1: constant rate)."""
    adam_eps: float = checked(1.5e-4, positive_finite)
    """Adam epsilon."""
    max_grad_norm: float = checked(10.0, positive_number)
    """Gradient clipping by global norm."""
    target_update_interval: int = checked(2_000, positive_int)
    """Environment steps between hard target-network updates (copies of the online weights)."""
    epsilon_start: float = checked(1.0, fraction)
    """Initial exploration rate."""
    epsilon_end: float = checked(0.05, fraction)
    """Final exploration rate."""
    epsilon_fraction: float = checked(0.3, fraction)
    """Fraction of total_steps over which epsilon decays linearly."""
    double_dqn: bool = checked(True, boolean)
    """Double DQN targets (online network picks, target network evaluates)."""
    dueling: bool = checked(True, boolean)
    """Dueling value/advantage head."""
    n_step: int = checked(3, positive_int)
    """Length of the multi-step returns."""
    prioritized: bool = checked(False, boolean)
    """Proportional prioritized replay."""
    per_alpha: float = checked(0.6, fraction)
    """Priority exponent."""
    per_beta_start: float = checked(0.4, fraction)
    """Initial importance-sampling exponent (annealed to 1 over training)."""
    hidden: int = checked(512, positive_int)
    """Width of the fully connected layer."""
    layer_norm: bool = checked(False, boolean)
    """Normalise every layer of the network (one-group GroupNorm after each convolution,
    LayerNorm after each hidden fully connected layer): what lets ``pqn`` learn without a
    target network."""
    algorithm: str = checked("dqn", one_of(("dqn", "pqn")))
    """``dqn``: a replay memory and a target network (the fields above). ``pqn``: Q(lambda) on
    the rollouts just flown, with no replay memory and no target network (Gallici et al. 2024,
    :mod:`uavdqn.dqn.pqn`); ``buffer_size``, ``batch_size``, ``train_frequency``,
    ``gradient_steps``, ``target_update_interval``, ``double_dqn``, ``n_step`` and the
    prioritized replay's fields are then unused."""
    q_lambda: float = checked(0.65, fraction)
    """``pqn``: the lambda of the Q(lambda) returns (0: one-step targets)."""
    rollout_steps: int = checked(16, positive_int)
    """``pqn``: steps each env flies between learning phases (``num_envs`` x this many
    transitions per phase)."""
    update_epochs: int = checked(2, positive_int)
    """``pqn``: passes over each rollout's transitions."""
    minibatches: int = checked(4, positive_int)
    """``pqn``: minibatches (gradient steps) per pass."""
    bf16_convs: str = checked("auto", one_of(("auto", "on", "off")))
    """Convolutions in bfloat16 (head in float32): ``auto`` where the hardware accelerates it,
    ``on`` or ``off``."""
    eval_interval: int = checked(25_000, nonnegative_int)
    """Environment steps between greedy evaluations (0: only at the end)."""
    eval_episodes: int = checked(20, positive_int)
    """Episodes per evaluation."""
    eval_envs: int = checked(4, positive_int)
    """Parallel envs used for evaluation (separate from the training envs)."""
    stop_success_rate: float = checked(0.0, fraction)
    """Stop training once a greedy evaluation reaches this success rate (0: never stop early).
    Whatever the setting, the best evaluated agent so far is kept in ``checkpoints/best``."""
    select_top: int = checked(0, nonnegative_int)
    """Keep the agents of the ``select_top`` best evaluations as candidates
    (``checkpoints/candidate-*``) and, at the end of training, evaluate each of them and each
    periodic checkpoint again on ``select_episodes`` fresh episodes (from seed 30,000); the
    winner of that second evaluation is copied to
    ``checkpoints/selected`` (the best of many small evaluations flatters its winner; see
    :mod:`uavdqn.dqn.selection`). 0: no candidates, no second evaluation."""
    select_episodes: int = checked(200, positive_int)
    """Episodes of the second evaluation of each candidate (used when ``select_top`` > 0)."""
    select_ensemble: int = checked(3, nonnegative_int)
    """After the selection (``select_top`` > 0), also keep the ``select_ensemble`` best agents
    of the second evaluation as one agent that flies their mean Q-values
    (``checkpoints/ensemble``, :mod:`uavdqn.dqn.ensemble`). 0: no ensemble."""
    checkpoint_interval: int = checked(50_000, positive_int)
    """Environment steps between checkpoints (and one at the end and on Ctrl-C/SIGTERM)."""
    device: str = "cpu"
    """Torch device (``cpu``, ``cuda``, ``auto``)."""
    threads: int = checked(0, nonnegative_int)
    """Torch/Numba threads (0: all usable cores)."""

    def __post_init__(self) -> None:
        validate(self, ConfigError)
        if self.algorithm == "dqn" and self.batch_size > self.buffer_size:
            raise ConfigError(f"batch_size ({self.batch_size}) must not exceed buffer_size "
                              f"({self.buffer_size}): lower batch_size or raise buffer_size")
        if self.algorithm == "pqn" and self.minibatches > self.num_envs * self.rollout_steps:
            raise ConfigError(f"minibatches ({self.minibatches}) must not exceed the "
                              f"transitions of a rollout (num_envs x rollout_steps = "
                              f"{self.num_envs * self.rollout_steps}): lower minibatches")
        check_env_options(self.env_id, self.env_kwargs, "env_kwargs")
        check_env_options(self.env_id, {**self.env_kwargs, **self.eval_env_kwargs},
                          "eval_env_kwargs")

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
        try:
            data = drop_retired(data, RETIRED_FIELDS)
        except ValueError as exc:
            raise ConfigError(f"{where}: {exc}") from None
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
        then apply ``key=value`` overrides (``field.key=value`` for one entry of a mapping)."""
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
        data = apply_overrides(data, parse_key_values(overrides or []), where)
        return cls.from_dict(data, where)

    def to_yaml(self) -> str:
        """The config as YAML."""
        return yaml.safe_dump(self.to_dict(), sort_keys=False)

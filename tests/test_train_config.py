"""Training configs: shipped configs load and build their envs, bad fields and overrides are
refused naming the field, YAML 1.1's readings are undone, retired fields load only when off."""

from __future__ import annotations

import gymnasium as gym
import pytest

from uavdqn.dqn.config import ConfigError, TrainConfig
from uavdqn.dqn.trainer import linear_lr


def test_config_refuses_unknown_and_bad_fields(tmp_path):
    with pytest.raises(ConfigError, match=r"unknown field\(s\) \['lr_rate'\]"):
        TrainConfig.load("tiny", ["lr_rate=3"])
    with pytest.raises(ConfigError, match="gamma must be a number in"):
        TrainConfig.load("tiny", ["gamma=1.5"])
    with pytest.raises(ConfigError, match="key=value"):
        TrainConfig.load("tiny", ["gamma"])
    with pytest.raises(ConfigError, match="no config 'nope'"):
        TrainConfig.load("nope")
    bad = tmp_path / "bad.yaml"
    bad.write_text("num_envs: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        TrainConfig.load(str(bad))
    with pytest.raises(ConfigError, match="select_top must be an integer >= 0"):
        TrainConfig.load("tiny", ["select_top=-2"])
    with pytest.raises(ConfigError, match=r"num_envs must be a positive integer, got 1\.5"):
        TrainConfig.load("tiny", ["num_envs=1.5"])
    with pytest.raises(ConfigError, match="double_dqn must be true or false"):
        TrainConfig.load("tiny", ["double_dqn=1"])
    with pytest.raises(ConfigError, match=r"batch_size .* must not exceed buffer_size"):
        TrainConfig.load("tiny", ["batch_size=64", "buffer_size=32"])
    # YAML 1.1 reads on/off as booleans
    assert TrainConfig.load("tiny", ["bf16_convs=off"]).bf16_convs == "off"
    assert TrainConfig.load("tiny", ["bf16_convs=on"]).bf16_convs == "on"
    with pytest.raises(ConfigError, match=r"bf16_convs must be one of \['auto', 'on', 'off'\]"):
        TrainConfig.load("tiny", ["bf16_convs=fast"])
    cfg = TrainConfig.load("tiny", ["lr=3e-4", "double_dqn=false", "env_kwargs={max_steps: 9}"])
    assert (cfg.lr, cfg.double_dqn, cfg.env_kwargs) == (3e-4, False, {"max_steps": 9})


def test_dotted_overrides_set_one_env_option_and_keep_the_others():
    base = TrainConfig.load("random-city")
    cfg = TrainConfig.load("random-city", ["env_kwargs.trail=[8, 16]", "env_kwargs.width=44",
                                           "eval_env_kwargs.difficulty=hard"])
    assert cfg.env_kwargs == {**base.env_kwargs, "trail": [8, 16], "width": 44}
    assert len(cfg.env_kwargs) == len(base.env_kwargs) > 10
    assert cfg.eval_env_kwargs == {"difficulty": "hard"}
    assert TrainConfig.load("tiny", ["eval_env_kwargs.max_steps=9"]).eval_env_kwargs == {
        "max_steps": 9}
    for bad in ("lr.x=1", "env_kwargs.=1"):
        with pytest.raises(ConfigError, match="a dotted key sets one entry of a mapping field"):
            TrainConfig.load("tiny", [bad])
    with pytest.raises(ConfigError, match=r"unknown field\(s\) \['nope'\]"):
        TrainConfig.load("tiny", ["nope.x=1"])


def test_retired_fields_load_when_off_and_are_refused_otherwise():
    """Checkpoints of 0.1 carry tau, policy_average and augment_shift: at their 'off' values
    they load as before; a config that turned one on is refused with a pointer."""
    base = TrainConfig().to_dict()
    old = {**base, "tau": 1.0, "policy_average": 0.0, "augment_shift": 0}
    assert TrainConfig.from_dict(old) == TrainConfig()
    for key, value in (("tau", 0.005), ("policy_average", 0.0005), ("augment_shift", 2)):
        with pytest.raises(ConfigError, match=f"{key} was removed"):
            TrainConfig.from_dict({**base, key: value})


def test_learning_rate_decays_linearly_to_its_final_fraction():
    cfg = TrainConfig(lr=1e-3, lr_final_fraction=0.1, learning_starts=1_000, total_steps=11_000)
    assert linear_lr(cfg, 0) == linear_lr(cfg, 1_000) == pytest.approx(1e-3)
    assert linear_lr(cfg, 6_000) == pytest.approx(5.5e-4)
    assert linear_lr(cfg, 11_000) == linear_lr(cfg, 20_000) == pytest.approx(1e-4)
    assert linear_lr(TrainConfig(lr=1e-3), 10**6) == pytest.approx(1e-3)  # default: constant
    with pytest.raises(ConfigError, match="lr_final_fraction must be a number in"):
        TrainConfig(lr_final_fraction=1.5)


@pytest.mark.parametrize("name", ["paper", "paper-fast", "random-city", "tiny"])
def test_shipped_configs_load_and_build_their_envs(name):
    cfg = TrainConfig.load(name)
    for kwargs in (cfg.env_kwargs, {**cfg.env_kwargs, **cfg.eval_env_kwargs}):
        env = gym.make(cfg.env_id, **kwargs)
        obs, _ = env.reset(seed=0)
        assert env.observation_space.contains(obs)
        env.close()

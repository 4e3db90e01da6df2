"""DQN: targets, networks, config, checkpoints (round trip, resume, refusal), SB3, learning,
thread settings."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import torch

from uavdqn.dqn.agent import DQNAgent, FrameStacker, clip_grad_norm, double_dqn_targets
from uavdqn.dqn.checkpoint import CheckpointError
from uavdqn.dqn.config import ConfigError, TrainConfig
from uavdqn.dqn.networks import QNetwork, bf16_is_fast
from uavdqn.dqn.trainer import linear_lr, load_agent, train


def test_double_dqn_target_uses_online_argmax_and_target_value():
    online = torch.tensor([[1.0, 5.0, 2.0], [0.0, -1.0, 3.0]])
    target = torch.tensor([[10.0, 20.0, 30.0], [4.0, 5.0, 6.0]])
    reward = torch.tensor([1.0, 2.0])
    discount = torch.tensor([0.5, 0.0])
    y = double_dqn_targets(online, target, reward, discount, double=True)
    torch.testing.assert_close(y, torch.tensor([1.0 + 0.5 * 20.0, 2.0]))
    y_plain = double_dqn_targets(online, target, reward, discount, double=False)
    torch.testing.assert_close(y_plain, torch.tensor([1.0 + 0.5 * 30.0, 2.0]))


@pytest.mark.parametrize(("dueling", "goal_dim"), [(False, 0), (True, 0), (True, 4)])
def test_q_network_shapes(dueling, goal_dim):
    net = QNetwork(9, 4, (84, 84), goal_dim=goal_dim, dueling=dueling)
    frames = torch.randint(0, 255, (3, 4, 84, 84), dtype=torch.uint8)
    goal = torch.randn(3, 4) if goal_dim else None
    assert net(frames, goal).shape == (3, 9)


def test_bf16_convolutions_are_autocast_exactly_and_close_to_float32():
    torch.manual_seed(0)
    net = QNetwork(9, 4, (84, 84), bf16_convs=True)
    frames = torch.randint(0, 256, (16, 4, 84, 84), dtype=torch.uint8)
    with torch.no_grad():
        fast = net(frames)
        # the reference the fast input path replaces: float32 pixels in [0, 1], autocast
        with torch.autocast("cpu", dtype=torch.bfloat16):
            trunk = net.conv(frames.float() / 255.0)
        reference = net.head(trunk.float())
        net.bf16_convs = False
        full = net(frames)
    assert fast.dtype == torch.float32
    torch.testing.assert_close(fast, reference, rtol=0, atol=0)
    torch.testing.assert_close(fast, full, rtol=0.05, atol=0.02 * float(full.abs().max()))


def test_channels_last_stacks_give_the_same_q_values():
    """The replay memory and the frame stacker hand the network channels-last stacks. Where
    bfloat16 convolutions are what runs (an AMX CPU, as for every published agent), the
    Q-values, and so the greedy choices, are those of ordinary stacks bit for bit; float32
    convolutions sum in another order (differences ~1e-8)."""
    torch.manual_seed(0)
    frames = torch.randint(0, 256, (8, 4, 42, 42), dtype=torch.uint8)
    stacker = FrameStacker(8, 4, (42, 42))
    stacker.frames[:] = frames.numpy()
    assert torch.as_tensor(stacker.frames).is_contiguous(memory_format=torch.channels_last)
    for bf16 in (False, True):
        net = QNetwork(9, 4, (42, 42), dueling=True, bf16_convs=bf16)
        with torch.no_grad():
            fast, plain = net(torch.as_tensor(stacker.frames)), net(frames)
        torch.testing.assert_close(fast, plain, rtol=1e-4, atol=1e-6)
        if bf16 and bf16_is_fast():
            assert torch.equal(fast, plain)


@pytest.mark.parametrize("max_norm", [1e-3, 1e3])
def test_gradient_clipping_is_torchs_bit_for_bit(max_norm):
    """Both regimes: the gradients are scaled (small bound) or left as they are (large)."""
    torch.manual_seed(0)
    nets = [QNetwork(9, 4, (42, 42)) for _ in range(2)]
    nets[1].load_state_dict(nets[0].state_dict())
    frames = torch.randint(0, 256, (4, 4, 42, 42), dtype=torch.uint8)
    for net in nets:
        net(frames).square().sum().backward()
    ours = clip_grad_norm(nets[0].parameters(), max_norm)
    theirs = torch.nn.utils.clip_grad_norm_(nets[1].parameters(), max_norm)
    assert torch.equal(ours, theirs)
    for a, b in zip(nets[0].parameters(), nets[1].parameters(), strict=True):
        assert torch.equal(a.grad, b.grad)
    assert (ours > max_norm) == (max_norm < 1)


def _fixed_batch(rng: np.random.Generator):
    from uavdqn.dqn.replay import Batch

    return Batch(obs=rng.integers(0, 255, (16, 4, 42, 42), dtype=np.uint8),
                 action=rng.integers(0, 9, 16), reward=rng.normal(size=16).astype(np.float32),
                 next_obs=rng.integers(0, 255, (16, 4, 42, 42), dtype=np.uint8),
                 discount=np.zeros(16, np.float32), weights=np.ones(16, np.float32),
                 index=np.arange(16))


@pytest.mark.parametrize(("shift", "bound"), [(0, 0.2), (2, 0.5)])
def test_a_learning_step_fits_a_fixed_batch(shift, bound):
    """Also with randomly shifted stacks (augment_shift): every step then sees other views of
    the batch's noise frames, so the fit is looser but must still be clear."""
    torch.manual_seed(0)
    cfg = TrainConfig(lr=1e-3, dueling=False, augment_shift=shift)
    agent = DQNAgent(cfg, 9, (42, 42))
    b = _fixed_batch(np.random.default_rng(0))
    first = agent.learn(b)["loss"]
    late = [agent.learn(b)["loss"] for _ in range(100)][-10:]
    assert np.mean(late) < bound * first


def test_the_weight_average_follows_the_online_network_at_its_rate():
    """avg <- avg + rate * (online - avg) after each step; it is what judged_q_values uses."""
    rate = 0.25
    agent = DQNAgent(TrainConfig(lr=1e-3, policy_average=rate), 9, (42, 42))
    assert DQNAgent(TrainConfig(), 9, (42, 42)).averaged is None
    b = _fixed_batch(np.random.default_rng(1))
    before = [p.detach().clone() for p in agent.averaged.parameters()]
    agent.learn(b)
    for old, avg, online in zip(before, agent.averaged.parameters(), agent.q.parameters()):
        torch.testing.assert_close(avg, old + rate * (online - old))
    assert any(not torch.equal(a, o) for a, o in zip(agent.averaged.parameters(),
                                                     agent.q.parameters()))
    frames = b.obs[:3]
    with torch.no_grad():
        expected = agent.averaged(torch.as_tensor(frames)).numpy()
    np.testing.assert_allclose(agent.judged_q_values(frames), expected)
    assert not np.allclose(agent.judged_q_values(frames), agent.q_values(frames))
    with pytest.raises(ConfigError, match="policy_average"):
        TrainConfig(policy_average=1.5)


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
    with pytest.raises(ConfigError, match="augment_shift must be an integer >= 0"):
        TrainConfig.load("tiny", ["augment_shift=-2"])
    # YAML 1.1 reads on/off as booleans
    assert TrainConfig.load("tiny", ["bf16_convs=off"]).bf16_convs == "off"
    assert TrainConfig.load("tiny", ["bf16_convs=on"]).bf16_convs == "on"
    with pytest.raises(ConfigError, match="bf16_convs must be auto, on or off"):
        TrainConfig.load("tiny", ["bf16_convs=fast"])
    cfg = TrainConfig.load("tiny", ["lr=3e-4", "double_dqn=false", "env_kwargs={max_steps: 9}"])
    assert (cfg.lr, cfg.double_dqn, cfg.env_kwargs) == (3e-4, False, {"max_steps": 9})
    for name in ("paper", "random-city", "tiny"):
        TrainConfig.load(name)


SMALL = ["total_steps=600", "learning_starts=200", "eval_interval=0", "eval_episodes=2",
         "eval_envs=2", "num_envs=4", "buffer_size=2000", "checkpoint_interval=400"]


def test_learning_rate_decays_linearly_to_its_final_fraction(tmp_path):
    cfg = TrainConfig(lr=1e-3, lr_final_fraction=0.1, learning_starts=1_000, total_steps=11_000)
    assert linear_lr(cfg, 0) == linear_lr(cfg, 1_000) == pytest.approx(1e-3)
    assert linear_lr(cfg, 6_000) == pytest.approx(5.5e-4)
    assert linear_lr(cfg, 11_000) == linear_lr(cfg, 20_000) == pytest.approx(1e-4)
    assert linear_lr(TrainConfig(lr=1e-3), 10**6) == pytest.approx(1e-3)  # default: constant
    with pytest.raises(ConfigError, match="lr_final_fraction must be a number in"):
        TrainConfig(lr_final_fraction=1.5)
    # a run leaves its optimiser at the decayed rate, and the checkpoint keeps it
    run_cfg = TrainConfig.load("tiny", [*SMALL, "lr_final_fraction=0.1"])
    train(run_cfg, tmp_path / "run", progress=False)
    _, _, ckpt = load_agent(tmp_path / "run")
    lr = json.loads((ckpt / "state.json").read_text())["optimizer"]["param_groups"][0]["lr"]
    assert lr == pytest.approx(linear_lr(run_cfg, run_cfg.total_steps), rel=0.05)
    assert lr < 0.15 * run_cfg.lr


def test_checkpoint_round_trip_and_resume_continue_the_step_counter(tmp_path):
    run = tmp_path / "run"
    cfg = TrainConfig.load("tiny", SMALL)
    result = train(cfg, run, progress=False)
    assert result.global_step >= 600
    agent, loaded_cfg, ckpt = load_agent(run)
    assert loaded_cfg == cfg and ckpt.name == f"step-{result.global_step:09d}"
    state = json.loads((ckpt / "state.json").read_text())
    assert state["format"] == "uavdqn.checkpoint/1" and state["updates"] > 0
    frames = np.random.default_rng(0).integers(0, 255, (2, 4, 42, 42), dtype=np.uint8)
    q_saved = agent.q_values(frames)
    # resume to a later total: the counter continues, the weights were restored
    longer = TrainConfig.load("tiny", [*SMALL, "total_steps=900"])
    resumed = train(longer, run, resume=True, progress=False)
    assert 900 <= resumed.global_step < 900 + cfg.num_envs
    rows = [line.split(",") for line in (run / "episodes.csv").read_text().splitlines()[1:]]
    steps = [int(r[1]) for r in rows]
    assert steps == sorted(steps) and steps[-1] > 600
    again, _, _ = load_agent(ckpt)
    np.testing.assert_allclose(again.q_values(frames), q_saved, rtol=1e-5)
    # a run that keeps a weight average saves it, and a loaded agent is judged by it
    averaged = TrainConfig.load("tiny", [*SMALL, "policy_average=0.01"])
    train(averaged, tmp_path / "avg", progress=False)
    agent, _, ckpt = load_agent(tmp_path / "avg")
    from safetensors.torch import load_file
    saved = load_file(ckpt / "model.safetensors")
    assert any(k.startswith("averaged.") for k in saved)
    judged = agent.judged_q_values(frames)
    assert not np.allclose(judged, agent.q_values(frames))
    agent.averaged.load_state_dict({k[len("averaged."):]: v for k, v in saved.items()
                                    if k.startswith("averaged.")})
    np.testing.assert_allclose(agent.judged_q_values(frames), judged, rtol=1e-5)
    with pytest.raises(FileExistsError, match="--resume"):
        train(cfg, run, progress=False)


def test_a_damaged_or_foreign_checkpoint_is_refused(tmp_path):
    run = tmp_path / "run"
    train(TrainConfig.load("tiny", SMALL), run, progress=False)
    _, _, ckpt = load_agent(run)
    model = ckpt / "model.safetensors"
    good = model.read_bytes()
    model.write_bytes(b"\x80\x04not a safetensors file, maybe a pickle")
    with pytest.raises(CheckpointError, match="not a valid safetensors file"):
        load_agent(ckpt)
    model.write_bytes(good)
    state = json.loads((ckpt / "state.json").read_text())
    wide = dict(state, config={**state["config"], "hidden": 64})
    (ckpt / "state.json").write_text(json.dumps(wide))
    with pytest.raises(CheckpointError, match="shape"):
        load_agent(ckpt)
    (ckpt / "state.json").write_text(json.dumps(dict(state, format="something/9")))
    with pytest.raises(CheckpointError, match=r"not a uavdqn\.checkpoint/1 checkpoint"):
        load_agent(ckpt)
    with pytest.raises(CheckpointError, match="neither a run folder"):
        load_agent(tmp_path)


def test_stable_baselines3_dqn_trains_on_our_env():
    from stable_baselines3 import DQN

    env = gym.make("uavdqn/TinyCity-v0", width=42, height=42, max_steps=30)
    model = DQN("CnnPolicy", env, buffer_size=500, learning_starts=100, batch_size=16,
                train_freq=4, verbose=0, seed=0, policy_kwargs={"normalize_images": True})
    model.learn(total_timesteps=300)
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert env.action_space.contains(int(action))


def test_dqn_learns_the_tiny_city(tmp_path):
    """A short real learning run: at least 80% of greedy episodes reach the destination.

    It stops early once an evaluation is perfect; the kept best agent is then judged again on
    episodes it was not selected on.
    """
    from uavdqn.dqn.trainer import greedy_policy
    from uavdqn.evaluation.metrics import evaluate

    run = tmp_path / "run"
    cfg = TrainConfig.load("tiny", ["stop_success_rate=1.0"])
    result = train(cfg, run, progress=False)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["stopped_early"] == result.stopped_early
    if result.stopped_early:
        assert result.global_step < cfg.total_steps
        assert result.final_eval.success_rate == 1.0
    best, _, ckpt = load_agent(run / "checkpoints" / "best")
    kept = json.loads((ckpt / "state.json").read_text())["eval"]
    assert kept["success_rate"] >= result.final_eval.success_rate
    again = evaluate(greedy_policy(best), cfg.env_id, episodes=10, seed=54_321,
                     env_kwargs=cfg.env_kwargs)
    assert again.success_rate >= 0.8, again


@pytest.mark.parametrize("name", ["paper", "random-city", "tiny"])
def test_shipped_configs_load_and_build_their_envs(name):
    cfg = TrainConfig.load(name)
    for kwargs in (cfg.env_kwargs, {**cfg.env_kwargs, **cfg.eval_env_kwargs}):
        env = gym.make(cfg.env_id, **kwargs)
        obs, _ = env.reset(seed=0)
        assert env.observation_space.contains(obs)
        env.close()


def test_uavdqn_threads_caps_torch_imported_after_the_package():
    """UAVDQN_THREADS reaches PyTorch too, though torch is imported after the package (as in
    ``uavdqn evaluate``): several processes sharing the cores then do not oversubscribe them."""
    import os
    import subprocess
    import sys

    code = ("import uavdqn, torch\n"
            "from uavdqn.dqn.agent import DQNAgent\n"
            "from uavdqn.dqn.config import TrainConfig\n"
            "DQNAgent(TrainConfig(), 9, (42, 42))\n"
            "print(torch.get_num_threads())\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env={**os.environ, "UAVDQN_THREADS": "1"}, timeout=300)
    assert out.stdout.split()[-1] == "1", out.stdout

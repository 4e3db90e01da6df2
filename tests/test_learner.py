"""The DQN learner: targets, the Q-network (dueling, goal vector, bfloat16 convolutions,
channels-last stacks, which pixels it reads) and a gradient step that fits a fixed batch."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from uavdqn.dqn.agent import DQNAgent, double_dqn_targets
from uavdqn.dqn.config import TrainConfig
from uavdqn.dqn.networks import (
    QNetwork,
    bf16_is_fast,
    read_extent,
    whole_padding,
)
from uavdqn.envs.rollout import FrameStacker


def test_double_dqn_target_uses_online_argmax_and_target_value():
    online = torch.tensor([[1.0, 5.0, 2.0], [0.0, -1.0, 3.0]])
    target = torch.tensor([[10.0, 20.0, 30.0], [4.0, 5.0, 6.0]])
    reward = torch.tensor([1.0, 2.0])
    discount = torch.tensor([0.5, 0.0])
    y = double_dqn_targets(online, target, reward, discount, double=True)
    torch.testing.assert_close(y, torch.tensor([1.0 + 0.5 * 20.0, 2.0]))
    y_plain = double_dqn_targets(online, target, reward, discount, double=False)
    torch.testing.assert_close(y_plain, torch.tensor([1.0 + 0.5 * 30.0, 2.0]))


@pytest.mark.parametrize(("dueling", "goal_dim"), [(False, 0), (True, 0), (True, 4), (True, 22)])
def test_q_network_shapes(dueling, goal_dim):
    net = QNetwork(9, 4, (84, 84), goal_dim=goal_dim, dueling=dueling)
    frames = torch.randint(0, 255, (3, 4, 84, 84), dtype=torch.uint8)
    goal = torch.randn(3, goal_dim) if goal_dim else None
    assert net(frames, goal).shape == (3, 9)
    if goal_dim:
        # the 4 goal entries are scaled; the action memory's one-hot codes pass as they are
        scale = [0.01, 1.0, 1.0, 0.05, *[1.0] * (goal_dim - 4)]
        assert net.goal_scale.tolist() == pytest.approx(scale)


def _pixels_read(net: QNetwork, size: int) -> tuple[list[int], list[int]]:
    """Rows and columns of a (size x size) frame with a nonzero gradient of the trunk."""
    frame = torch.rand(1, 1, size, size, requires_grad=True)
    net.conv(net._padded(frame)).pow(2).sum().backward()
    seen = frame.grad[0, 0].abs() > 0
    return (seen.any(dim=1).nonzero().flatten().tolist(),
            seen.any(dim=0).nonzero().flatten().tolist())


def test_the_pixels_the_trunk_reads_match_its_gradients():
    """read_extent against a brute-force reference: the pixels with a nonzero gradient of the
    unpadded trunk's output (42x42 frames lose their last 6 rows and columns; 44 and 84 are
    read whole), and with whole_padding every pixel of every size has one."""
    for size in (36, 40, 42, 43, 44, 50, 52, 84):
        torch.manual_seed(size)
        rows, cols = _pixels_read(QNetwork(9, 1, (size, size)), size)
        assert rows == cols == list(range(read_extent(size))), size
        pad = whole_padding((size, size))
        rows, cols = _pixels_read(QNetwork(9, 1, (size, size), pad=pad), size)
        assert rows == cols == list(range(size)), (size, pad)
    assert (read_extent(42), read_extent(44), read_extent(84)) == (36, 44, 84)
    assert whole_padding((42, 42)) == (1, 1, 1, 1)
    assert whole_padding((84, 84)) == (0, 0, 0, 0)
    assert whole_padding((84, 43)) == (0, 1, 0, 0)


def test_a_new_agent_reads_every_pixel_and_records_it(tmp_path):
    """Training pads 42x42 frames to 44x44 and records the padding in the checkpoint, so the
    agent loads with it; agents recorded before the padding load unpadded."""
    from uavdqn.dqn.loading import load_agent
    from uavdqn.dqn.trainer import train

    short = ["total_steps=300", "learning_starts=200", "eval_interval=0", "select_top=0",
             "eval_episodes=2"]
    train(TrainConfig.load("tiny", short), tmp_path / "run", progress=False)
    agent, _, _ = load_agent(tmp_path / "run")
    assert agent.pad == (1, 1, 1, 1) and agent.q.pad == (1, 1, 1, 1)
    old, _, _ = load_agent("pretrained:paper")
    assert all(m.pad == (0, 0, 0, 0) for m in old.members)


def test_learning_from_the_first_step_waits_for_the_first_complete_transition(tmp_path):
    from uavdqn.dqn.trainer import train

    # learning_starts=0 with 5-step returns: the first gradient step is owed before any
    # transition has its 5 steps; the learner waits for one instead of failing the run
    cfg = TrainConfig.load("tiny", ["total_steps=200", "learning_starts=0", "n_step=5",
                                    "num_envs=4", "train_frequency=4", "eval_interval=0",
                                    "select_top=0", "eval_episodes=2", "buffer_size=1000"])
    result = train(cfg, tmp_path / "run", progress=False)
    ckpt = tmp_path / "run" / "checkpoints" / f"step-{result.global_step:09d}"
    updates = json.loads((ckpt / "state.json").read_text())["updates"]
    # every step after the first 5 UAV steps of each of the 4 UAVs owes a quarter update
    assert (result.global_step - 5 * 4) // 4 - 1 <= updates <= result.global_step // 4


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


def _channels_last_and_plain(bf16: bool) -> tuple[torch.Tensor, torch.Tensor]:
    torch.manual_seed(0)
    frames = torch.randint(0, 256, (8, 4, 42, 42), dtype=torch.uint8)
    stacker = FrameStacker(8, 4, (42, 42))
    stacker.frames[:] = frames.numpy()
    assert torch.as_tensor(stacker.frames).is_contiguous(memory_format=torch.channels_last)
    net = QNetwork(9, 4, (42, 42), dueling=True, bf16_convs=bf16)
    with torch.no_grad():
        return net(torch.as_tensor(stacker.frames)), net(frames)


@pytest.mark.parametrize("bf16", [False, True])
def test_channels_last_stacks_give_close_q_values(bf16):
    """The replay memory and the frame stacker hand the network channels-last stacks; the
    convolutions may sum in another order (differences ~1e-8). In bfloat16 a different order
    can move an activation by one bfloat16 step where the CPU has no AMX, so there the bound is
    one step (2**-8) of the largest Q-value; a wrong layout (frames transposed or their order
    reversed) moves the Q-values by about 15% of it."""
    fast, plain = _channels_last_and_plain(bf16)
    if bf16:
        torch.testing.assert_close(fast, plain, rtol=0, atol=2**-8 * float(plain.abs().max()))
    else:
        torch.testing.assert_close(fast, plain, rtol=1e-4, atol=1e-6)


@pytest.mark.skipif(not bf16_is_fast(), reason="bfloat16 convolutions are not what runs on a "
                    "CPU without AMX: the published agents' bit-identity cannot be checked here")
def test_channels_last_stacks_give_the_same_q_values_bit_for_bit_in_bfloat16():
    """Where bfloat16 convolutions run (an AMX CPU, as for every published agent), the Q-values,
    and so the greedy choices, are those of ordinary stacks bit for bit."""
    fast, plain = _channels_last_and_plain(True)
    assert torch.equal(fast, plain)


def _fixed_batch(rng: np.random.Generator):
    from uavdqn.dqn.replay import Batch

    return Batch(obs=rng.integers(0, 255, (16, 4, 42, 42), dtype=np.uint8),
                 action=rng.integers(0, 9, 16), reward=rng.normal(size=16).astype(np.float32),
                 next_obs=rng.integers(0, 255, (16, 4, 42, 42), dtype=np.uint8),
                 discount=np.zeros(16, np.float32), weights=np.ones(16, np.float32),
                 index=np.arange(16))


def test_a_learning_step_fits_a_fixed_batch():
    torch.manual_seed(0)
    agent = DQNAgent(TrainConfig(lr=1e-3, dueling=False), 9, (42, 42))
    b = _fixed_batch(np.random.default_rng(0))
    first = agent.learn(b)["loss"]
    late = [agent.learn(b)["loss"] for _ in range(100)][-10:]
    assert np.mean(late) < 0.2 * first


def test_gradients_are_clipped_to_the_configured_norm():
    torch.manual_seed(0)
    agent = DQNAgent(TrainConfig(lr=1e-9, max_grad_norm=1e-3), 9, (42, 42))
    b = _fixed_batch(np.random.default_rng(2))
    b.reward[:] = 100.0  # a large error: the raw gradient is far above the bound
    agent.learn(b)
    norm = torch.linalg.vector_norm(torch.stack(
        [torch.linalg.vector_norm(p.grad) for p in agent.q.parameters()]))
    assert float(norm) == pytest.approx(1e-3, rel=1e-3)


def test_target_sync_copies_the_online_weights():
    agent = DQNAgent(TrainConfig(lr=1e-2), 9, (42, 42))
    agent.learn(_fixed_batch(np.random.default_rng(3)))
    differ = [not torch.equal(a, b) for a, b in zip(agent.q.parameters(),
                                                    agent.target.parameters())]
    assert any(differ)
    agent.sync_target()
    assert all(torch.equal(a, b) for a, b in zip(agent.q.parameters(),
                                                 agent.target.parameters()))

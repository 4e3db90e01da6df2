"""Checkpoints: round trip, resume continues the counters, the network's shape is recorded,
damaged or foreign checkpoints are refused."""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest

from uavdqn.dqn.checkpoint import CheckpointError
from uavdqn.dqn.config import TrainConfig
from uavdqn.dqn.loading import load_agent
from uavdqn.dqn.trainer import linear_lr, train

SMALL = ["total_steps=600", "learning_starts=200", "eval_interval=0", "eval_episodes=2",
         "eval_envs=2", "num_envs=4", "buffer_size=2000", "checkpoint_interval=400"]


def test_checkpoint_round_trip_and_resume_continue_the_step_counter(tmp_path):
    run = tmp_path / "run"
    cfg = TrainConfig.load("tiny", [*SMALL, "lr_final_fraction=0.1"])
    result = train(cfg, run, progress=False)
    # the loop stops within one batch of UAV steps past the target
    assert 0 <= result.global_step - cfg.total_steps < cfg.num_envs
    agent, loaded_cfg, ckpt = load_agent(run)
    assert loaded_cfg == cfg and ckpt.name == f"step-{result.global_step:09d}"
    state = json.loads((ckpt / "state.json").read_text())
    assert state["format"] == "uavdqn.checkpoint/1" and state["updates"] > 0
    assert state["network"] == {"n_actions": 9, "frame": [42, 42], "goal_dim": 0,
                                "pad": [1, 1, 1, 1]}
    # the optimiser's learning rate is saved where the schedule left it
    lr = state["optimizer"]["param_groups"][0]["lr"]
    assert lr == pytest.approx(linear_lr(cfg, cfg.total_steps), rel=0.05)
    frames = np.random.default_rng(0).integers(0, 255, (2, 4, 42, 42), dtype=np.uint8)
    q_saved = agent.q_values(frames)
    # resume to a later total: the counter continues, the weights were restored
    longer = TrainConfig.load("tiny", [*SMALL, "lr_final_fraction=0.1", "total_steps=900"])
    resumed = train(longer, run, resume=True, progress=False)
    assert 900 <= resumed.global_step < 900 + cfg.num_envs
    rows = [line.split(",") for line in (run / "episodes.csv").read_text().splitlines()[1:]]
    steps = [int(r[1]) for r in rows]
    assert steps == sorted(steps) and steps[-1] > 600
    again, _, _ = load_agent(ckpt)
    np.testing.assert_allclose(again.q_values(frames), q_saved, rtol=1e-5)
    with pytest.raises(FileExistsError, match="--resume"):
        train(cfg, run, progress=False)
    # checkpoint folders and files get the usual permissions (0777 / 0666 less the umask),
    # so a group sharing the run folder can read them
    mode = 0o777 & ~_umask()
    for path in (ckpt, *ckpt.iterdir()):
        expected = mode if path.is_dir() else mode & 0o666
        assert stat.S_IMODE(path.stat().st_mode) == expected, path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_checkpoint_without_a_network_record_is_measured_on_its_env(tmp_path):
    """Checkpoints of 0.1 did not record the network's shape: it comes from the env. (They
    predate the padding too: 44x44 frames, which the trunk reads whole, need none.)"""
    run = tmp_path / "run"
    train(TrainConfig.load("tiny", [*SMALL, "env_kwargs.width=44", "env_kwargs.height=44"]),
          run, progress=False)
    agent, _, ckpt = load_agent(run)
    state = json.loads((ckpt / "state.json").read_text())
    del state["network"]
    (ckpt / "state.json").write_text(json.dumps(state))
    old, _, _ = load_agent(ckpt)
    frames = np.random.default_rng(1).integers(0, 255, (2, 4, 44, 44), dtype=np.uint8)
    np.testing.assert_array_equal(old.q_values(frames), agent.q_values(frames))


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

"""The agents shipped in the package: loaded by name wherever a run or checkpoint is, and
flying as recorded."""

from __future__ import annotations

import json

import pytest

import uavdqn
from uavdqn.cli import main
from uavdqn.dqn.checkpoint import CheckpointError
from uavdqn.dqn.loading import greedy_policy, pretrained_names, resolve_pretrained
from uavdqn.evaluation.metrics import evaluate


def test_the_shipped_agents_are_listed_and_small():
    names = pretrained_names()
    assert {"paper", "random-city", "quadrotor-city"} <= set(names)
    size = sum(p.stat().st_size for n in names for p in resolve_pretrained(n).rglob("*")
               if p.is_file())
    assert size <= 10 * 2**20


def test_an_unknown_name_is_refused_listing_the_shipped_ones():
    with pytest.raises(CheckpointError, match="pretrained:random-city"):
        uavdqn.load_agent("pretrained:nope")


def test_the_random_city_agent_flies_unseen_cities():
    """It reaches the destination in most of 20 cities it never saw (judged at 97% on 100)."""
    agent, cfg, _ = uavdqn.load_agent("pretrained:random-city")
    result = evaluate(greedy_policy(agent), cfg.env_id, episodes=20, num_envs=4, seed=20_000,
                      frame_stack=cfg.frame_stack, env_kwargs={**cfg.env_kwargs,
                                                               **cfg.eval_env_kwargs})
    recorded = json.loads((resolve_pretrained("random-city") / "pretrained.json").read_text())
    assert recorded["judged"]["episodes"] == 100
    assert result.success_rate >= 0.8, result.outcomes


def test_the_quadrotor_agent_flies_unseen_cities_in_gusts():
    """On the quadrotor model in gusts of 2 m/s, the conditions it was judged in (94% of 100),
    it reaches the destination in most of 20 unseen cities."""
    agent, cfg, _ = uavdqn.load_agent("pretrained:quadrotor-city")
    judged = json.loads((resolve_pretrained("quadrotor-city") / "pretrained.json").read_text())
    assert judged["judged"]["env_options"]["wind_gust_std"] == 2.0
    assert cfg.env_kwargs["dynamics"] == "quadrotor"
    result = evaluate(greedy_policy(agent), cfg.env_id, episodes=20, num_envs=4, seed=20_000,
                      frame_stack=cfg.frame_stack,
                      env_kwargs={**cfg.env_kwargs, **cfg.eval_env_kwargs,
                                  **judged["judged"]["env_options"]})
    assert result.success_rate >= 0.8, result.outcomes


def test_collision_prevention_guards_the_quadrotor_agent():
    """The same 20 cities with the flight controller's collision prevention (1.5 m) under the
    pilot (judged at 98% of 100, 1 collision): none of them ends in a collision (without it,
    one does), and it arrives in nearly all."""
    agent, cfg, _ = uavdqn.load_agent("pretrained:quadrotor-city")
    judged = json.loads((resolve_pretrained("quadrotor-city") / "pretrained.json").read_text())
    result = evaluate(greedy_policy(agent), cfg.env_id, episodes=20, num_envs=4, seed=20_000,
                      frame_stack=cfg.frame_stack,
                      env_kwargs={**cfg.env_kwargs, **cfg.eval_env_kwargs,
                                  **judged["judged"]["env_options"],
                                  "collision_prevention": 1.5})
    assert result.failure_rate == 0.0 and result.success_rate >= 0.9, result.outcomes


def test_the_paper_agent_reaches_the_destination():
    """Judged at 2% failure on 100 episodes; 10 of them here, from the jittered start."""
    agent, cfg, _ = uavdqn.load_agent("pretrained:paper")
    result = evaluate(greedy_policy(agent), cfg.env_id, episodes=10, num_envs=2, seed=20_000,
                      frame_stack=cfg.frame_stack, env_kwargs={**cfg.env_kwargs,
                                                               **cfg.eval_env_kwargs})
    assert result.success_rate >= 0.8, result.outcomes


def test_evaluate_and_fly_take_a_pretrained_name(tmp_path, capsys):
    assert main(["evaluate", "pretrained:random-city", "--episodes", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 2
    video = tmp_path / "flight.gif"
    assert main(["fly", "pretrained:random-city", "--video", str(video)]) == 0
    assert video.stat().st_size > 10_000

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


def _record(name: str) -> dict:
    """The shipped agent's ``pretrained.json``: where it came from and how it was judged."""
    return json.loads((resolve_pretrained(name) / "pretrained.json").read_text())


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
    recorded = _record("random-city")
    assert recorded["judged"]["episodes"] == 100
    assert result.success_rate >= 0.8, result.outcomes


def test_the_quadrotor_agent_flies_unseen_cities_in_gusts():
    """On the quadrotor model in gusts of 2 m/s, the conditions it was judged in, with the
    flight controller's collision prevention turned off (91% of 100), it reaches the
    destination in most of 20 unseen cities."""
    agent, cfg, _ = uavdqn.load_agent("pretrained:quadrotor-city")
    judged = _record("quadrotor-city")
    assert judged["judged"]["env_options"]["wind_gust_std"] == 2.0
    assert cfg.env_kwargs["dynamics"] == "quadrotor"
    result = evaluate(greedy_policy(agent), cfg.env_id, episodes=20, num_envs=4, seed=20_000,
                      frame_stack=cfg.frame_stack,
                      env_kwargs={**cfg.env_kwargs, **cfg.eval_env_kwargs,
                                  **judged["judged"]["env_options"],
                                  "collision_prevention": 0.0})
    assert result.success_rate >= 0.8, result.outcomes


def test_shipped_pilots_fly_with_their_recorded_options_by_name():
    """Loaded by name, a shipped pilot flies with the options it was judged with (its
    record's ``flies_with``: the quadrotor pilot's guard, both pilots' goal horizon); loaded
    from its folder, it does not, and ``make_env``'s overrides still win."""
    pilot = uavdqn.load_pilot("pretrained:quadrotor-city")
    assert pilot.env_kwargs["collision_prevention"] == 1.5
    assert pilot.make_env().unwrapped.config.flight.collision_prevention == 1.5
    off = pilot.make_env(collision_prevention=0.0)
    assert off.unwrapped.config.flight.collision_prevention == 0.0
    _, cfg, _ = uavdqn.load_agent(resolve_pretrained("quadrotor-city"))
    assert "collision_prevention" not in {**cfg.env_kwargs, **cfg.eval_env_kwargs}
    judged = _record("quadrotor-city")
    assert judged["judged"]["env_options"]["collision_prevention"] == 1.5
    assert uavdqn.load_pilot("pretrained:random-city").env_kwargs["goal_horizon"] == 250.0
    assert "goal_horizon" not in uavdqn.load_pilot(resolve_pretrained("random-city")).env_kwargs


def test_collision_prevention_guards_the_quadrotor_agent():
    """The same 20 cities as the shipped quadrotor pilot flies them by name, with the flight
    controller's collision prevention (1.5 m) under the pilot (judged at 99% of 100, no
    collision): none of them ends in a collision, and it arrives in nearly all."""
    pilot = uavdqn.load_pilot("pretrained:quadrotor-city")
    judged = _record("quadrotor-city")
    result = evaluate(greedy_policy(pilot.agent), pilot.env_id, episodes=20, num_envs=4,
                      seed=20_000, frame_stack=pilot.config.frame_stack,
                      env_kwargs={**pilot.env_kwargs, **judged["judged"]["env_options"]})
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


def test_the_goal_horizon_flies_the_shipped_pilot_down_a_long_route():
    """The benchmark's first Helsinki route (1-1.4 km, 4-5 times longer than any it trained
    on): by name, with its goal horizon, `pretrained:random-city` arrives; with the raw goal
    vector it hovers where it starts."""
    from uavdqn.dqn.pilot import sensor_env_kwargs

    pilot = uavdqn.load_pilot("pretrained:random-city")
    task = {"city": "helsinki", "route": "random", "max_steps": 500}
    flown = evaluate(greedy_policy(pilot.agent), "uavdqn/PaperCity-v0", episodes=1,
                     num_envs=1, seed=20_000, frame_stack=pilot.config.frame_stack,
                     env_kwargs={**sensor_env_kwargs(pilot.config), **task})
    assert flown.outcomes == ["destination"], flown.outcomes
    raw = evaluate(greedy_policy(pilot.agent), "uavdqn/PaperCity-v0", episodes=1, num_envs=1,
                   seed=20_000, frame_stack=pilot.config.frame_stack,
                   env_kwargs={**sensor_env_kwargs(pilot.config), **task, "max_steps": 60,
                               "goal_horizon": None})
    assert raw.outcomes == ["timeout"] and raw.mean_path_length < 5.0, raw.outcomes


@pytest.mark.parametrize("record, match", [
    ('{"flies_with": [1, 2]}', "'flies_with' must map env options"),
    ("{not json", "not a readable record"),
    ('{"flies_with": {"goal_horizon": 5}}', "goal_horizon must be None or a distance"),
])
def test_a_damaged_shipped_record_is_refused_in_one_line(tmp_path, monkeypatch, record, match):
    import shutil

    from uavdqn.dqn import loading

    copy = tmp_path / "quadrotor-city"
    shutil.copytree(resolve_pretrained("quadrotor-city"), copy)
    (copy / "pretrained.json").write_text(record)
    monkeypatch.setattr(loading, "resolve_pretrained", lambda name: copy)
    with pytest.raises(ValueError, match=match) as err:
        uavdqn.load_agent("pretrained:quadrotor-city")
    assert "\n" not in str(err.value)

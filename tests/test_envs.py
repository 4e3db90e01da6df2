"""The Gymnasium faces: checkers, info contract, determinism, vector == single."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import uavdqn
from run_record import assert_same as _same
from uavdqn import City, UAVCityEnv, UAVVectorEnv
from uavdqn.envs.rollout import FrameStacker
from uavdqn.envs.task import inverse_depth_bytes
from uavdqn.world.geometry import obstacle_clearance

INFO_KEYS = {"position", "yaw", "distance_to_goal", "event", "collided_with", "steps"}


@pytest.mark.parametrize("env_id", sorted(uavdqn.ENV_IDS))
def test_gymnasium_env_checker(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=False)


@pytest.mark.parametrize("env_id", sorted(uavdqn.ENV_IDS))
def test_stable_baselines3_env_checker_without_warnings(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(gym.make(env_id).unwrapped, warn=True)


@pytest.mark.parametrize("kwargs", [{"observation": "rgb"}, {"observation": "depth"},
                                    {"observation": "nearness"},
                                    {"observation": "inverse_depth"},
                                    {"goal_vector": True}, {"camera": "chase"},
                                    {"goal_vector": True, "action_memory": 3},
                                    {"goal_vector": True, "trail": [2, 5]},
                                    {"dynamics": "inertial", "wind_gust_std": 1.0,
                                     "position_noise_std": 0.05},
                                    {"dynamics": "quadrotor", "wind_gust_std": 2.0,
                                     "wind_speed": 3.0, "randomize_airframe": 0.2,
                                     "randomize_wind": True, "goal_vector": True,
                                     "goal_velocity": True, "trail": [2],
                                     "observation": "inverse_depth", "realism": "field"},
                                    {"route": "random"}])
def test_variants_pass_the_checker(kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("uavdqn/TinyCity-v0", **kwargs).unwrapped)


@pytest.mark.parametrize("observation", ["nearness", "inverse_depth"])
def test_depth_byte_observations_encode_the_depth_image(observation):
    """nearness is 255 * (1 - d / range), inverse_depth 255 * min(1, scale / d), pixel by pixel
    of the same flight's depth image (boundary walls included)."""
    kw = {"width": 24, "height": 16, "fov_deg": 120, "visible_bounds": True,
          "nearness_range": 30.0, "inverse_depth_scale": 3.0}
    depth_env = gym.make("uavdqn/RandomCity-v0", observation="depth", **kw)
    byte_env = gym.make("uavdqn/RandomCity-v0", observation=observation, **kw)
    (d, _), (b, _) = depth_env.reset(seed=5), byte_env.reset(seed=5)
    for action in [7, 7, 5, 8, 0, 8]:  # turns and a climb: no collision ends it
        depth = d["image"][..., 0].astype(np.float64)
        if observation == "nearness":
            want = 255 * np.clip(1 - depth / 30.0, 0, 1)
        else:
            want = 255 * np.minimum(1.0, 3.0 / depth)
        got = b["image"][..., 0]
        assert got.dtype == np.uint8
        assert np.abs(got - want).max() <= 0.5 + 1e-6
        d, *_ = depth_env.step(action)
        b, *_ = byte_env.step(action)
    # what the bytes are for: a near obstacle is far brighter than a far one
    near, far = (inverse_depth_bytes(np.array([x], np.float32), 2.0)[0]
                 for x in (2.5, 25.0))
    assert near == 204 and far == 20


def test_registered_tasks_are_what_they_say():
    paper = gym.make("uavdqn/PaperCity-v0")
    assert paper.observation_space.shape == (84, 84, 1)
    assert paper.observation_space.dtype == np.uint8
    assert paper.action_space.n == 9
    paper.reset(seed=0)
    assert paper.unwrapped.city.name == "paper"
    rand = gym.make("uavdqn/RandomCity-v0")
    assert set(rand.observation_space.spaces) == {"image", "goal"}
    rand.reset(seed=0)
    first = rand.unwrapped.city
    rand.reset()
    assert rand.unwrapped.city is not first and rand.unwrapped.city != first


def test_every_step_info_has_the_design_keys(tiny):
    env = gym.make("uavdqn/TinyCity-v0")
    _, info = env.reset(seed=3)
    np.testing.assert_allclose(info["position"], tiny.start.position)
    rng = np.random.default_rng(0)
    for _ in range(60):
        _, _reward, terminated, truncated, info = env.step(int(rng.integers(9)))
        assert set(info) >= INFO_KEYS
        assert info["event"] in {"closer", "farther", "idle", "collision", "destination"}
        assert info["collided_with"] in {None, "building", "tree", "ground", "ceiling", "boundary"}
        assert (info["collided_with"] is None) == (info["event"] != "collision")
        if terminated or truncated:
            _, info = env.reset()
            np.testing.assert_allclose(info["position"], tiny.start.position)  # restart


def test_truncation_at_the_step_limit():
    env = gym.make("uavdqn/TinyCity-v0", max_steps=7)
    env.reset(seed=0)
    for k in range(7):
        _, _, terminated, truncated, _info = env.step(0)
        assert not terminated
        assert truncated == (k == 6)


def _rollout(env, seed, n_steps, action_seed):
    rng = np.random.default_rng(action_seed)
    obs, info = env.reset(seed=seed)
    out = [(obs, info)]
    for _ in range(n_steps):
        obs, r, te, tr, info = env.step(int(rng.integers(9)))
        out.append((obs, r, te, tr, info))
        if te or tr:
            obs, info = env.reset()
            out.append((obs, info))
    return out


@pytest.mark.parametrize("env_id", ["uavdqn/RandomCity-v0", "uavdqn/TinyCity-v0"])
def test_same_seed_same_trajectory(env_id):
    kw = {"dynamics": "inertial", "wind_gust_std": 0.8} if "Tiny" in env_id else {}
    a = _rollout(gym.make(env_id, **kw), 11, 80, 5)
    b = _rollout(gym.make(env_id, **kw), 11, 80, 5)
    _same(a, b)


@pytest.mark.parametrize(("env_id", "kwargs"), [
    ("uavdqn/TinyCity-v0", {"dynamics": "inertial", "wind_gust_std": 1.0, "max_steps": 15}),
    ("uavdqn/RandomCity-v0", {"max_steps": 12}),
    ("uavdqn/RandomCity-v0", {"max_steps": 7, "action_memory": 2}),
    ("uavdqn/RandomCity-v0", {"max_steps": 9, "action_memory": 1, "trail": [1, 4]}),
    ("uavdqn/PaperCity-v0", {"max_steps": 10, "start_jitter": 3.0, "yaw_jitter_deg": 20.0,
                             "start_on_path": 0.5}),
])
def test_vector_env_equals_single_envs_with_next_step_autoreset(env_id, kwargs):
    n, seed, steps = 3, 21, 40
    envs = gym.make_vec(env_id, num_envs=n, **kwargs)
    assert isinstance(envs.unwrapped, UAVVectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    singles = [gym.make(env_id, **kwargs) for _ in range(n)]
    obs, infos = envs.reset(seed=seed)
    single_obs = [s.reset(seed=seed + i) for i, s in enumerate(singles)]
    for i in range(n):
        _same(_index(obs, i), single_obs[i][0])
    rng = np.random.default_rng(0)
    done = np.zeros(n, dtype=bool)
    for _ in range(steps):
        actions = rng.integers(0, 9, n)
        obs, rewards, term, trunc, infos = envs.step(actions)
        for i, s in enumerate(singles):
            if done[i]:  # the autoreset step: a reset, not a transition
                o, info = s.reset()
                assert rewards[i] == 0 and not term[i] and not trunc[i]
                assert not infos["_event"][i]
            else:
                o, r, te, tr, info = s.step(int(actions[i]))
                assert (r, te, tr) == (rewards[i], term[i], trunc[i])
                assert infos["event"][i] == info["event"]
                assert infos["collided_with"][i] == info["collided_with"]
            _same(_index(obs, i), o)
            np.testing.assert_array_equal(infos["position"][i], info["position"])
            assert infos["steps"][i] == info["steps"]
        done = term | trunc


@pytest.mark.parametrize("env_id, kwargs", [("uavdqn/RandomCity-v0", {"difficulty": "mixed"}),
                                             ("uavdqn/PaperCity-v0", {})])
def test_cities_prepared_in_threads_are_the_ones_drawn_in_one(monkeypatch, env_id, kwargs):
    """Reset draws the new cities (and their cost-to-go fields) of several slots in threads;
    each slot's generator alone decides its city, so the episodes are the same. In the fixed
    city every slot expands the one shared field, from several threads at once."""
    import uavdqn.envs.task as task

    def run(threads):
        monkeypatch.setattr(task.numba, "get_num_threads", lambda: threads)
        envs = gym.make_vec(env_id, num_envs=6, max_steps=4, progress="path", **kwargs)
        obs, _ = envs.reset(seed=3)
        out = [obs]
        rng = np.random.default_rng(1)
        for _ in range(9):  # every slot resets at least twice (all at once at 4 and 8 steps)
            out.append(envs.step(rng.integers(0, 9, 6))[:2])
        return out, envs.unwrapped.cities

    one, cities_one = run(1)
    four, cities_four = run(4)
    _same(one, four)
    assert [c.buildings for c in cities_one] == [c.buildings for c in cities_four]


def _index(obs, i):
    return {k: v[i] for k, v in obs.items()} if isinstance(obs, dict) else obs[i]


@pytest.mark.parametrize("shaping", ["table", "difference"])
def test_path_progress_rewards_follow_the_planner_cost_to_go(shaping):
    """Each closer/farther step's reward, checked against the planner's cost-to-go field."""
    from uavdqn.world.planner import cost_to_go
    env = gym.make("uavdqn/RandomCity-v0", difficulty="easy", progress="path",
                   reward_shaping=shaping, reward_idle=-0.5, width=16, height=16)
    rng = np.random.default_rng(3)
    checked = 0
    for episode in range(3):
        _, info = env.reset(seed=episode)
        field = cost_to_go(env.unwrapped.city, 0.5)
        before = field(np.array([info["position"]]))[0]
        for _ in range(60):
            _, reward, term, trunc, info = env.step(int(rng.choice([1, 1, 2, 3, 4, 7])))
            after = field(np.array([info["position"]]))[0]
            if info["event"] in ("closer", "farther") and np.isfinite(before + after):
                gained = before - after
                want = gained / 3.0 if shaping == "difference" else (
                    1.0 if gained > 0 else -2.0)
                assert reward == pytest.approx(want)
                checked += 1
            elif info["event"] == "idle":
                assert reward == -0.5
            before = after
            if term or trunc:
                break
    assert checked > 20


def test_start_jitter_draws_free_starts_near_the_start_and_is_off_by_default():
    city = City.preset("paper")
    nominal = np.array(city.start.position)
    env = gym.make("uavdqn/PaperCity-v0", start_jitter=4.0, yaw_jitter_deg=15.0)
    starts, yaws = [], []
    for seed in range(40):
        _, info = env.reset(seed=seed)
        starts.append(info["position"])
        yaws.append(info["yaw"])
    starts = np.array(starts)
    offsets = starts - nominal
    assert np.all(offsets[:, 2] == 0)
    assert np.all(np.linalg.norm(offsets[:, :2], axis=1) <= 4.0 + 1e-9)
    assert len({tuple(p) for p in starts}) > 30  # really drawn, not the nominal start
    dyaw = np.degrees(np.array(yaws)) - city.start.yaw_deg
    assert np.all(np.abs((dyaw + 180) % 360 - 180) <= 15.0 + 1e-9)
    # A drawn start is reachable from the nominal one without touching anything, so the UAV
    # never starts inside or behind an obstacle (the paper city's start is 2 m from a wall).
    for p in starts:
        d, _, _ = obstacle_clearance(city, p)
        assert d >= 0.5
    _, again = env.reset(seed=7)
    np.testing.assert_array_equal(again["position"], starts[7])
    _, info = gym.make("uavdqn/PaperCity-v0").reset(seed=3)
    np.testing.assert_array_equal(info["position"], nominal)
    with pytest.raises(ValueError, match="start_jitter"):
        gym.make("uavdqn/PaperCity-v0", start_jitter=-1.0)


def test_start_on_path_starts_on_the_planner_path_heading_along_it():
    from uavdqn.world.planner import shortest_path
    from uavdqn.world.sweep import segment_point_distance

    city = City.preset("paper")
    path = shortest_path(city)
    a, b = path.waypoints[:-1], path.waypoints[1:]
    env = gym.make("uavdqn/PaperCity-v0", start_on_path=1.0)
    goal = np.array(city.destination.position)
    for seed in range(25):
        _, info = env.reset(seed=seed)
        p = info["position"]
        gaps = segment_point_distance(a, b, np.repeat(p[None], len(a), 0))
        k = int(np.argmin(gaps))
        assert gaps[k] < 1e-6  # on the path
        assert np.linalg.norm(p - goal) > city.destination.radius  # not already arrived
        heading = b[k, :2] - a[k, :2]
        assert abs(math.remainder(info["yaw"] - math.atan2(heading[1], heading[0]),
                                  2 * math.pi)) < 1e-9
        assert obstacle_clearance(city, p)[0] >= 0.5 - 1e-6
    with pytest.raises(ValueError, match=r"start_on_path must be a number in \[0, 1\]"):
        gym.make("uavdqn/PaperCity-v0", start_on_path=1.5)


def test_same_step_autoreset_reports_the_final_observation():
    envs = gym.make_vec("uavdqn/TinyCity-v0", num_envs=2, autoreset_mode="same_step",
                        max_steps=3)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    envs.reset(seed=0)
    for _ in range(2):
        envs.step(np.array([0, 0]))
    _obs, _, _, trunc, infos = envs.step(np.array([0, 0]))
    assert trunc.all() and infos["_final_obs"].all()
    assert infos["final_info"]["steps"][0] == 3 and infos["final_info"]["_steps"].all()
    # the layout of Gymnasium's own sync vector env
    sync = gym.make_vec("uavdqn/TinyCity-v0", num_envs=2, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP}, max_steps=3)
    sync.reset(seed=0)
    for _ in range(2):
        sync.step(np.array([0, 0]))
    _, _, _, _, theirs = sync.step(np.array([0, 0]))
    assert set(theirs) == set(infos)
    assert set(theirs["final_info"]) == set(infos["final_info"])
    assert infos["final_obs"].dtype == theirs["final_obs"].dtype == object
    assert envs.unwrapped._task.sim.steps.tolist() == [0, 0]  # already reset


def test_action_memory_appends_the_last_actions_newest_first_and_resets_with_the_episode():
    k, steps = 3, 30
    plain = gym.make("uavdqn/RandomCity-v0", max_steps=12)
    mem = gym.make("uavdqn/RandomCity-v0", max_steps=12, action_memory=k)
    assert mem.observation_space["goal"].shape == (4 + 9 * k,)
    rng = np.random.default_rng(3)
    obs_p, _ = plain.reset(seed=8)
    obs_m, _ = mem.reset(seed=8)
    taken: list[int] = []
    for _ in range(steps):
        # the same flight: images and the 4 goal entries as without the memory
        np.testing.assert_array_equal(obs_m["image"], obs_p["image"])
        np.testing.assert_array_equal(obs_m["goal"][:4], obs_p["goal"])
        expected = np.zeros((k, 9), np.float32)
        for age, a in enumerate(reversed(taken[-k:])):
            expected[age, a] = 1.0
        np.testing.assert_array_equal(obs_m["goal"][4:], expected.ravel())
        assert mem.observation_space.contains(obs_m)
        a = int(rng.integers(9))
        obs_p, _, te, tr, _ = plain.step(a)
        obs_m, _, te_m, tr_m, _ = mem.step(a)
        assert (te, tr) == (te_m, tr_m)
        taken.append(a)
        if te or tr:
            obs_p, _ = plain.reset()
            obs_m, _ = mem.reset()
            taken = []
    assert steps > 12  # at least one reset happened on the way


def test_action_memory_needs_the_goal_vector_and_a_small_integer():
    with pytest.raises(ValueError, match=r"action_memory needs the goal vector.*goal_vector=True"):
        gym.make("uavdqn/TinyCity-v0", action_memory=2)
    for bad in (-1, 17, 2.5, True):
        with pytest.raises(ValueError, match="action_memory must be an integer"):
            gym.make("uavdqn/RandomCity-v0", action_memory=bad)


def _reference_trail(positions: list[np.ndarray], yaw: float, lags: list[int],
                     scale: float) -> np.ndarray:
    """Where the UAV was k steps ago (its start before that), from its current pose."""
    now, out = positions[-1], []
    for k in lags:
        d = positions[max(0, len(positions) - 1 - k)] - now
        forward = d[0] * math.cos(yaw) + d[1] * math.sin(yaw)
        left = -d[0] * math.sin(yaw) + d[1] * math.cos(yaw)
        out += [v / (scale + abs(v)) for v in (forward, left, d[2])]
    return np.array(out, np.float32)


def test_trail_gives_past_positions_in_the_uavs_frame_and_restarts_with_the_episode():
    lags, scale = [1, 3, 6], 20.0
    plain = gym.make("uavdqn/RandomCity-v0", max_steps=10, action_memory=2)
    env = gym.make("uavdqn/RandomCity-v0", max_steps=10, action_memory=2, trail=lags,
                   trail_scale=scale)
    assert env.observation_space["goal"].shape == (4 + 18 + 9,)
    rng = np.random.default_rng(5)
    obs_p, _ = plain.reset(seed=4)
    obs, info = env.reset(seed=4)
    positions = [info["position"]]
    resets = 0
    for _ in range(40):
        # the same flight, the first entries as without the trail
        np.testing.assert_array_equal(obs["image"], obs_p["image"])
        np.testing.assert_array_equal(obs["goal"][:22], obs_p["goal"])
        np.testing.assert_allclose(obs["goal"][22:],
                                   _reference_trail(positions, info["yaw"], lags, scale),
                                   atol=1e-6)
        assert env.observation_space.contains(obs)
        a = int(rng.integers(9))
        obs_p, _, te, tr, _ = plain.step(a)
        obs, _, te, tr, info = env.step(a)
        positions.append(info["position"])
        if te or tr:
            obs_p, _ = plain.reset()
            obs, info = env.reset()
            positions, resets = [info["position"]], resets + 1
    assert resets >= 2
    assert np.abs(obs["goal"][22:]).max() < 1.0


def test_bad_trails_are_refused_naming_the_fix():
    with pytest.raises(ValueError, match=r"trail needs the goal vector.*goal_vector=True"):
        gym.make("uavdqn/TinyCity-v0", trail=[4])
    for bad in ([0], [257], [2, 2], [1.5], "8", [True], list(range(1, 18))):
        with pytest.raises(ValueError, match="trail must be a list of at most 16 distinct"):
            gym.make("uavdqn/RandomCity-v0", trail=bad)
    with pytest.raises(ValueError, match="trail_scale must be a positive finite number"):
        gym.make("uavdqn/RandomCity-v0", trail=[4], trail_scale=0)


def test_retired_options_load_when_off_and_are_refused_when_on():
    """``mix_weights`` (not kept, 0.3) is accepted as None, so saved configs load, and refused
    with its version otherwise; likewise the trainer's ``env_process``."""
    from uavdqn.dqn.config import ConfigError, TrainConfig

    a, _ = gym.make("uavdqn/RandomCity-v0", mix_weights=None).reset(seed=3)
    b, _ = gym.make("uavdqn/RandomCity-v0").reset(seed=3)
    np.testing.assert_array_equal(a["image"], b["image"])
    with pytest.raises(ValueError, match=r"^mix_weights was removed in uavdqn 0\.3 .*drop it"):
        gym.make("uavdqn/RandomCity-v0", difficulty="mixed", mix_weights={"walls": 1})
    assert TrainConfig.from_dict({"env_process": False}) == TrainConfig()
    with pytest.raises(ConfigError, match=r"env_process was removed in uavdqn 0\.3"):
        TrainConfig.from_dict({"env_process": True})


def test_options_reach_the_env_and_bad_ones_are_named():
    env = gym.make("uavdqn/TinyCity-v0", speed=2.0, width=64, height=48, yaw_step_deg=45.0)
    obs, info = env.reset(seed=0)
    assert obs.shape == (48, 64, 1)
    _, _, _, _, info = env.step(1)
    assert info["position"][0] == pytest.approx(5.0 + 2.0 * 0.5)
    with pytest.raises(ValueError, match=r"unknown environment option.*'sped'"):
        gym.make("uavdqn/TinyCity-v0", sped=3.0)
    with pytest.raises(ValueError, match="observation must be one of"):
        gym.make("uavdqn/TinyCity-v0", observation="infrared")
    with pytest.raises(ValueError, match="speed must be a positive"):
        gym.make("uavdqn/TinyCity-v0", speed=-1.0)
    with pytest.raises(ValueError, match="difficulty"):
        gym.make("uavdqn/RandomCity-v0", difficulty="insane")
    with pytest.raises(ValueError, match="action must be an integer"):
        env.step(9)


def test_a_city_object_or_file_can_be_flown(tmp_path, tiny):
    path = tiny.save(tmp_path / "mine.json")
    for city in (tiny, str(path)):
        env = UAVCityEnv(city=city)
        env.reset(seed=0)
        assert env.city == tiny


def test_render_shows_the_agent_view_beside_a_chase_view():
    env = gym.make("uavdqn/TinyCity-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (240, 240 + 4 + 320, 3)
    assert frame[:, :240].std() > 5 and frame[:, 244:].std() > 5
    envs = gym.make_vec("uavdqn/TinyCity-v0", num_envs=2, render_mode="rgb_array")
    envs.reset(seed=0)
    frames = envs.render()
    assert len(frames) == 2 and frames[0].shape == frame.shape


def test_destination_beacon_is_the_brightest_thing_in_view():
    city = City.preset("tiny")
    env = UAVCityEnv(city=city)
    env.reset(seed=0)
    env.unwrapped._task.sim.position[0] = [28.0, 25.0, 4.0]  # past the building, facing it
    obs = env.unwrapped._task.observe()[0]
    assert obs.max() >= 230
    centre = obs[36:48, 36:48]
    assert centre.max() >= 230, "the beacon should be straight ahead"


def test_gymnasium_play_flies_the_env_headless(monkeypatch):
    """``gymnasium.utils.play.play(env)`` runs (SDL's dummy video driver) and turns keys into
    actions; the window is closed after a few frames."""
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    import pygame
    from gymnasium.utils.play import play

    env = gym.make("uavdqn/TinyCity-v0", render_mode="rgb_array")
    taken = []

    def callback(obs_t, obs_tp1, action, reward, terminated, truncated, info):
        taken.append(action)
        if len(taken) == 3:
            pygame.event.post(pygame.event.Event(pygame.QUIT))

    play(env, fps=1000, callback=callback)
    assert taken == [0, 0, 0]  # no key pressed: hover


def test_a_random_city_before_the_first_reset_is_a_clear_error():
    env = gym.make("uavdqn/RandomCity-v0")
    envs = gym.make_vec("uavdqn/RandomCity-v0", num_envs=2)
    for get in (lambda: env.unwrapped.city, lambda: envs.unwrapped.city,
                lambda: envs.unwrapped.cities):
        with pytest.raises(gym.error.ResetNeeded, match=r"call env\.reset\(\) first"):
            get()
    env.reset(seed=0)
    envs.reset(seed=0)
    assert env.unwrapped.city.name == envs.unwrapped.cities[0].name == "medium"
    assert gym.make("uavdqn/TinyCity-v0").unwrapped.city.name == "tiny"  # fixed: no reset


def test_goal_horizon_reads_a_far_destination_as_a_waypoint_on_the_line_to_it():
    """Within the horizon the goal vector is unchanged; beyond it the distance is the horizon
    and the height difference shrinks in proportion, the bearing as it was; the flight and
    the rewards are the same."""
    horizon = 20.0  # the tiny city's route is 30 m
    plain = gym.make("uavdqn/TinyCity-v0", max_steps=30, goal_vector=True)
    near = gym.make("uavdqn/TinyCity-v0", max_steps=30, goal_vector=True, goal_horizon=horizon)
    rng = np.random.default_rng(2)
    obs_p, _ = plain.reset(seed=6)
    obs_h, _ = near.reset(seed=6)
    seen_far = seen_near = 0
    for _ in range(60):
        g, h = obs_p["goal"], obs_h["goal"]
        np.testing.assert_array_equal(obs_h["image"], obs_p["image"])
        np.testing.assert_array_equal(h[1:3], g[1:3])
        if g[0] <= horizon:
            np.testing.assert_array_equal(h, g)
            seen_near += 1
        else:
            np.testing.assert_allclose(h[0], horizon, rtol=1e-6)
            np.testing.assert_allclose(h[3], g[3] * horizon / g[0], rtol=1e-5, atol=1e-5)
            seen_far += 1
        a = 1 if rng.uniform() < 0.6 else int(rng.integers(9))  # mostly toward it
        obs_p, r_p, te, tr, _ = plain.step(a)
        obs_h, r_h, te_h, tr_h, _ = near.step(a)
        assert (r_p, te, tr) == (r_h, te_h, tr_h)
        if te or tr:
            obs_p, _ = plain.reset()
            obs_h, _ = near.reset()
    assert seen_far and seen_near


def test_bad_goal_horizons_are_refused_naming_the_fix():
    with pytest.raises(ValueError, match=r"goal_horizon needs the goal vector.*goal_vector=True"):
        gym.make("uavdqn/TinyCity-v0", goal_horizon=100.0)
    for bad in (5.0, 3000, -1, float("nan"), "far", True):
        with pytest.raises(ValueError, match=r"goal_horizon must be None or a distance in"):
            gym.make("uavdqn/RandomCity-v0", goal_vector=True, goal_horizon=bad)


@pytest.mark.parametrize("stack", [1, 2, 4])
def test_frame_stacks_take_the_newest_frame_last_and_restart_at_a_reset(stack):
    """The acting side's stacks against a plain (N, stack, H, W) reference, through pushes and
    resets of random subsets of the sub-envs (the frames given as the env's strided view)."""
    rng = np.random.default_rng(stack)
    stacker, reference = FrameStacker(6, stack, (5, 7)), np.zeros((6, stack, 5, 7), np.uint8)
    for _ in range(40):
        envs = np.flatnonzero(rng.random(6) < 0.6)
        frames = rng.integers(0, 256, size=(len(envs), 5, 7, 1), dtype=np.uint8)[..., 0]
        if rng.random() < 0.2:
            stacker.reset(envs, frames)
            reference[envs] = frames[:, None]
        else:
            stacker.push(envs, frames)
            reference[envs] = np.concatenate([reference[envs, 1:], frames[:, None]], axis=1)
        np.testing.assert_array_equal(stacker.frames, reference)

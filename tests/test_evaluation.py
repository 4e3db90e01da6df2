"""Evaluation: rates add up, each collision is blamed on its action, SPL, the baselines on the
same episodes, city files, the kept agent judged by default, valid JSON."""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import replace

import numpy as np
import pytest

from uavdqn.cli import main
from uavdqn.evaluation.baselines import PlannerPolicy, RandomPolicy
from uavdqn.evaluation.metrics import Episode, evaluate, evaluate_cities, summarise
from uavdqn.sim.actions import ACTION_NAMES, Action
from uavdqn.world import City, generate_city, shortest_path


def test_collisions_are_counted_by_the_action_that_led_into_them():
    def forward(frames, goal):
        return np.full(len(frames), Action.FORWARD)

    # the tiny city's straight line is blocked: flying straight on always hits the building
    result = evaluate(forward, "uavdqn/TinyCity-v0", episodes=4, num_envs=2)
    assert result.failure_rate == 1.0
    assert result.collision_actions == {"forward": 4}

    rng = np.random.default_rng(0)

    def random(frames, goal):
        return rng.integers(0, len(ACTION_NAMES), len(frames))

    result = evaluate(random, "uavdqn/TinyCity-v0", episodes=12, num_envs=3,
                      env_kwargs={"max_steps": 60})
    failures = round(result.failure_rate * result.episodes)
    assert sum(result.collision_actions.values()) == sum(result.collided_with.values()) \
        == failures
    assert set(result.collision_actions) <= set(ACTION_NAMES)
    # each flight's record says what it hit and with which action; the counts add up to them
    assert [f["outcome"] for f in result.flights] == result.outcomes
    crashed = [f for f in result.flights if f["outcome"] == "collision"]
    assert all(f["collided_with"] and f["fatal_action"] in ACTION_NAMES for f in crashed)
    assert all(f["collided_with"] is None and f["fatal_action"] is None
               for f in result.flights if f["outcome"] != "collision")
    for action, count in result.collision_actions.items():
        assert sum(f["fatal_action"] == action for f in crashed) == count
    total = result.success_rate + result.failure_rate + result.timeout_rate
    assert abs(total - 1) < 1e-9


# ---------------------------------------------------------------------- SPL, baselines, cities


def test_spl_is_success_weighted_by_path_length():
    """Anderson et al.: mean of S * l / max(p, l); a failure scores 0, a flight shorter than
    the (grid) shortest path scores 1, unreachable episodes are left out."""
    records = [Episode("destination", 10, 30.0, 1.5, 20.0),   # 20 / 30
               Episode("destination", 10, 18.0, 1.0, 20.0),   # 1
               Episode("collision", 5, 5.0, None, 20.0),      # 0
               Episode("timeout", 50, 90.0, None, math.inf)]  # left out
    assert summarise(records).spl == pytest.approx((20 / 30 + 1 + 0) / 3)
    assert math.isnan(summarise([Episode("timeout", 5, 1.0, None, math.inf)]).spl)


def test_planner_spl_against_each_episodes_own_start(tiny):
    result = evaluate(PlannerPolicy(), "uavdqn/TinyCity-v0", episodes=3, num_envs=3,
                      env_kwargs={"start_jitter": 2.0}, record=True)
    assert result.success_rate == 1.0
    expected = []
    for traj in result.trajectories:
        flown = sum(math.dist(a, b) for a, b in itertools.pairwise(traj))
        best = shortest_path(tiny, 0.5, start=traj[0]).length
        expected.append(best / max(flown, best))
    assert result.spl == pytest.approx(float(np.mean(expected)), rel=1e-6)
    assert 0.5 < result.spl <= 1.0


def test_an_evaluation_seeded_as_before_plans_nothing_again(tiny, monkeypatch):
    """The planner lengths are kept across evaluations (a training run's, a selection's
    candidates): the same seed gives the same figures without one search; another start or
    destination in the same map is planned anew."""
    import uavdqn.evaluation.metrics as metrics

    searches = []
    plan = metrics.shortest_path
    monkeypatch.setattr(metrics, "shortest_path",
                        lambda *a, **k: searches.append(k["start"]) or plan(*a, **k))
    monkeypatch.setattr(metrics, "_planned", type(metrics._planned)())
    kw = {"start_jitter": 2.0}
    first = evaluate(PlannerPolicy(), "uavdqn/TinyCity-v0", episodes=3, num_envs=3, seed=5,
                     env_kwargs=kw)
    assert len(searches) == 4  # three starts and the file's own (the path ratio)
    again = evaluate(PlannerPolicy(), "uavdqn/TinyCity-v0", episodes=3, num_envs=3, seed=5,
                     env_kwargs=kw)
    assert len(searches) == 4 and again.to_dict() == first.to_dict()
    evaluate(PlannerPolicy(), "uavdqn/TinyCity-v0", episodes=3, num_envs=3, seed=6,
             env_kwargs=kw)
    assert len(searches) == 5  # sub-envs seeded 6 and 7 flew before: one new start
    moved = tiny.with_route(tiny.start, replace(tiny.destination, radius=2.0))
    assert metrics.geometry_key(moved) == metrics.geometry_key(tiny)
    far = tiny.with_route(tiny.start, replace(tiny.destination, position=(
        tiny.destination.position[0] - 1.0, *tiny.destination.position[1:])))
    assert metrics.planned_length(far, 0.5) == shortest_path(far, 0.5).length
    assert len(searches) == 6


def test_baselines_fly_the_same_episodes_for_the_same_seed():
    a = evaluate(RandomPolicy(), "uavdqn/TinyCity-v0", episodes=4, seed=3)
    b = evaluate(RandomPolicy(), "uavdqn/TinyCity-v0", episodes=4, seed=3)
    c = evaluate(RandomPolicy(), "uavdqn/TinyCity-v0", episodes=4, seed=4)
    assert (a == b and a.outcomes != c.outcomes) or a.mean_steps != c.mean_steps


def test_the_planner_reaches_the_destination_in_random_cities():
    """The autopilot baseline arrives wherever the planner finds a path (it used to dither in
    yaw in some cities)."""
    for difficulty in ("medium", "hard"):
        result = evaluate(PlannerPolicy(), "uavdqn/RandomCity-v0", episodes=12, num_envs=4,
                          seed=20_000, env_kwargs={"difficulty": difficulty, "width": 16,
                                                   "height": 16})
        assert result.success_rate == 1.0, (difficulty, result.outcomes)


def test_the_planner_flies_the_quadrotor_in_gusts_and_the_old_one_could_not():
    """Planning through the flight model (braking, margins for the gusts) arrives in random
    cities where greedy kinematic steps, blind to momentum, crash."""
    kwargs = {"difficulty": "medium", "width": 16, "height": 16, "dynamics": "quadrotor",
              "wind_gust_std": 2.0}
    result = evaluate(PlannerPolicy(), "uavdqn/RandomCity-v0", episodes=12, num_envs=4,
                      seed=20_000, env_kwargs=kwargs)
    assert result.success_rate == 1.0, result.outcomes

    class Blind(PlannerPolicy):
        def bind(self, envs, seed):
            super().bind(envs, seed)
            self.envs.flight_state = lambda i: None  # plan as if the UAV stopped dead

    blind = evaluate(Blind(), "uavdqn/RandomCity-v0", episodes=12, num_envs=4, seed=20_000,
                     env_kwargs=kwargs)
    assert blind.success_rate < 0.9, blind.outcomes


def test_city_files_are_flown_from_their_own_start(tmp_path, capsys):
    cities = [generate_city("easy", seed=s) for s in (1, 2)]
    result = evaluate_cities(PlannerPolicy(), "uavdqn/PaperCity-v0", cities, episodes=3,
                             env_kwargs={"width": 16, "height": 16}, record=True)
    assert result.episodes == 3
    starts = [tuple(np.round(t[0], 6)) for t in result.trajectories]
    assert starts.count(tuple(np.round(cities[0].start.position, 6))) == 2
    assert starts.count(tuple(np.round(cities[1].start.position, 6))) == 1
    assert [f["city"] for f in result.flights] == [0, 0, 1]
    assert all(f["shortest"] > 0 and f["path_length"] > 0 for f in result.flights)
    for k, city in enumerate(cities):
        city.save(tmp_path / f"c{k}.json")
    assert main(["evaluate", "--policy", "planner", "--cities", str(tmp_path),
                 "--episodes", "2", "--set", "width=16", "--set", "height=16"]) == 0
    assert "files not reached       none" in capsys.readouterr().out
    # three steps reach no destination: both files are named with what became of their flights
    assert main(["evaluate", "--policy", "random", "--cities", str(tmp_path), "--episodes", "4",
                 "--set", "max_steps=3", "--set", "width=16", "--set", "height=16"]) == 0
    missed = capsys.readouterr().out.split("files not reached")[1]
    assert "c0.json: " in missed and "c1.json: " in missed
    assert main(["evaluate", "--policy", "planner", "--cities", str(tmp_path / "none*")]) == 2


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A tiny run with a selection (its kept agent named in selection.json)."""
    from uavdqn.dqn.config import TrainConfig
    from uavdqn.dqn.trainer import train

    run = tmp_path_factory.mktemp("runs") / "tiny"
    train(TrainConfig.load("tiny", ["total_steps=600", "learning_starts=200", "num_envs=4",
                                    "eval_interval=300", "eval_episodes=2", "eval_envs=2",
                                    "buffer_size=2000", "checkpoint_interval=300",
                                    "select_top=2", "select_episodes=2",
                                    "select_ensemble=2"]), run, progress=False)
    return run


def test_evaluate_judges_the_kept_agent_on_the_judged_seeds(tiny_run, capsys):
    kept = json.loads((tiny_run / "selection.json").read_text())["kept"]
    assert main(["evaluate", str(tiny_run), "--episodes", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["checkpoint"] == str(tiny_run / "checkpoints" / kept)
    assert out["seed"] == 20_000 and "spl" in out
    assert [f["outcome"] for f in out["flights"]] == out["outcomes"] and len(out["flights"]) == 2
    # a baseline prints the same keys, with null where a value is undefined (valid JSON)
    assert main(["evaluate", "--policy", "random", "--env", "uavdqn/TinyCity-v0",
                 "--episodes", "2", "--json"]) == 0
    text = capsys.readouterr().out
    base = json.loads(text)
    assert set(base) == set(out) and base["checkpoint"] is None
    assert "NaN" not in text


def test_the_evaluations_log_spl(tiny_run):
    import csv

    rows = list(csv.DictReader((tiny_run / "evals.csv").open()))
    assert rows and all(0.0 <= float(r["spl"]) <= 1.0 for r in rows)
    summary = json.loads((tiny_run / "summary.json").read_text())
    assert "spl" in summary["final_eval"]
    assert all("spl" in row for row in json.loads(
        (tiny_run / "selection.json").read_text())["rows"])


def test_a_city_object_round_trips_through_evaluate_cities(tiny):
    result = evaluate_cities(PlannerPolicy(), "uavdqn/TinyCity-v0", [City.from_dict(
        tiny.to_dict())], episodes=1)
    assert result.outcomes == ["destination"]


def test_late_swing_against_hand_computed_figures(tmp_path):
    """The second half of the steps, its range and standard deviation, and the sampling
    standard deviation sqrt(p (1 - p) / n) at their mean."""
    from uavdqn.evaluation.figures import late_swing

    rates = [0.1, 0.5, 0.8, 0.9, 0.7, 0.9]  # steps 100 ... 600: the last four are late
    lines = ["env_step,success_rate"] + [f"{100 * (i + 1)},{r}" for i, r in enumerate(rates)]
    (tmp_path / "evals.csv").write_text("\n".join(lines) + "\n")
    swing = late_swing(tmp_path, episodes=50)
    late = np.array([0.8, 0.9, 0.7, 0.9])
    assert (swing.evaluations, swing.low, swing.high) == (4, 0.7, 0.9)
    assert swing.sd == pytest.approx(late.std(ddof=1))
    assert swing.sampling_sd == pytest.approx(math.sqrt(0.825 * 0.175 / 50))
    assert "70.0-90.0% (range 20.0 points)" in swing.describe()
    (tmp_path / "evals.csv").write_text("env_step,success_rate\n100,0.5\n")
    assert late_swing(tmp_path, episodes=50) is None


def test_selection_swing_reads_the_second_half_of_the_selected_checkpoints(tmp_path):
    """The checkpoints of selection.json from half the last one's step on, their range and
    standard deviation, and the sampling standard deviation of the selection's episodes."""
    from uavdqn.evaluation.figures import selection_swing

    assert selection_swing(tmp_path) is None
    rows = [{"checkpoint": f"step-{s}", "global_step": s, "success_rate": r}
            for s, r in [(100, 0.2), (250, 0.6), (300, 0.85), (450, 0.9), (600, 0.95)]]
    (tmp_path / "selection.json").write_text(json.dumps({"episodes": 200, "rows": rows}))
    swing = selection_swing(tmp_path)
    late = np.array([0.85, 0.9, 0.95])
    assert (swing.evaluations, swing.low, swing.high) == (3, 0.85, 0.95)
    assert swing.sd == pytest.approx(late.std(ddof=1))
    assert swing.sampling_sd == pytest.approx(math.sqrt(0.9 * 0.1 / 200))
    assert swing.describe().startswith("late checkpoints on the selection's 200 episodes (second")
    (tmp_path / "selection.json").write_text('{"rows": [')
    with pytest.raises(ValueError, match=r"is not a selection table.*uavdqn select"):
        selection_swing(tmp_path)

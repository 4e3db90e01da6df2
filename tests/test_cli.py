"""The uavdqn command."""

from __future__ import annotations

import json

import numpy as np

from uavdqn import City
from uavdqn.cli import main


def test_map_generate_then_show(tmp_path, capsys):
    out = tmp_path / "city.json"
    assert main(["map", "generate", "--preset", "medium", "--seed", "3", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["name"] == "medium-3"
    assert "shortest path" in capsys.readouterr().out
    png = tmp_path / "city.png"
    assert main(["map", "show", str(out), "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_demo_flies_the_tiny_city_to_the_destination(tmp_path, capsys):
    assert main(["demo", "--city", "tiny", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "outcome destination" in text
    assert (tmp_path / "map.png").stat().st_size > 10_000
    assert (tmp_path / "views.png").stat().st_size > 10_000


def test_bad_city_file_gives_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    doc = City.preset("tiny").to_dict()
    doc["buildings"][0]["height"] = -3
    bad.write_text(json.dumps(doc))
    assert main(["map", "show", str(bad), "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "buildings[0].height: must be greater than 0" in err
    assert not (tmp_path / "x.png").exists()


def test_train_evaluate_report_on_the_tiny_city(tmp_path, capsys):
    run = tmp_path / "run"
    small = ["total_steps=600", "learning_starts=200", "eval_interval=300", "eval_episodes=2",
             "eval_envs=2", "num_envs=4", "buffer_size=2000",
             "env_kwargs={max_steps: 60, width: 42, height: 42, start_on_path: 1.0}",
             "eval_env_kwargs={start_on_path: 0.0}"]
    assert main(["train", "--config", "tiny", "--out", str(run), "--no-progress", *small]) == 0
    out = capsys.readouterr().out
    assert "greedy evaluation over 2 episodes" in out and f"saved in {run}" in out
    assert main(["evaluate", str(run), "--episodes", "3", "--envs", "2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["episodes"] == 3
    assert abs(result["success_rate"] + result["failure_rate"] + result["timeout_rate"] - 1) < 1e-9
    assert (run / "eval_episodes.json").exists()
    assert main(["evaluate", str(run), "--episodes", "2", "--envs", "2", "--json",
                 "--set", "start_jitter=0.5", "--set", "yaw_jitter_deg=5"]) == 0
    jittered = json.loads(capsys.readouterr().out)
    assert jittered["env_options"] == {"start_jitter": 0.5, "yaw_jitter_deg": 5}
    assert main(["evaluate", str(run), "--set", "start_jiter=1"]) == 2
    assert "'start_jiter' is not an environment option" in capsys.readouterr().err
    assert main(["evaluate", str(run / "checkpoints" / "best"), "--episodes", "1",
                 "--envs", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 1
    # training episodes start on the planner's path; what the agent is judged on (evaluate,
    # fly) uses the evaluation options: the start pose
    video = tmp_path / "flight.gif"
    assert main(["fly", str(run), "--video", str(video)]) == 0
    capsys.readouterr()
    flight = json.loads(video.with_suffix(".flights.json").read_text())["flights"][0]
    np.testing.assert_allclose(flight["positions"][0], City.preset("tiny").start.position)
    assert main(["report", str(run), "--interval", "5"]) == 0
    capsys.readouterr()
    for name in ("figure4_success_per_interval", "figure5_failure_rate", "learning_curves"):
        assert (run / "figures" / f"{name}.png").stat().st_size > 5_000
    # continuing the run: the step counter goes on
    assert main(["train", "--out", str(run), "--resume", "--no-progress", "total_steps=800"]) == 0
    out = capsys.readouterr().out
    assert "done: 80" in out, out
    assert out.startswith("resuming with total_steps=800 (was "), out  # said, not silent


def test_evaluate_refuses_what_is_not_a_checkpoint(tmp_path, capsys):
    assert main(["evaluate", str(tmp_path)]) == 2
    assert "neither a run folder" in capsys.readouterr().err


def test_an_agent_flown_on_another_env_keeps_its_camera_not_its_task():
    from uavdqn.dqn.config import TrainConfig
    from uavdqn.dqn.pilot import pilot_env_kwargs as _eval_env_kwargs

    cfg = TrainConfig.load("random-city")
    paper = _eval_env_kwargs(cfg, "uavdqn/PaperCity-v0")
    assert paper["observation"] == "inverse_depth" and paper["projection"] == "cylindrical"
    assert paper["fov_deg"] == 180 and paper["visible_bounds"] is True
    assert paper["goal_vector"] is True and paper["action_memory"] == 4
    assert "progress" not in paper and "max_steps" not in paper  # the task is the paper's
    assert _eval_env_kwargs(cfg, cfg.env_id)["progress"] == "path"
    import dataclasses

    from uavdqn.envs.config import PART_OPTIONS, SENSOR_OPTIONS, EnvConfig
    keywords = {f.name for f in dataclasses.fields(EnvConfig)} | set(PART_OPTIONS)
    assert set(SENSOR_OPTIONS) <= keywords  # every carried option is an env keyword


def test_user_errors_are_one_line_and_bugs_keep_their_traceback(monkeypatch, capsys):
    """Every error class of bad input is a UserError; main prints those (and OSError,
    ValueError) as one line, while a KeyError or RuntimeError from a bug propagates."""
    import pytest

    import uavdqn.cli.parser as parser
    from uavdqn.dqn.checkpoint import CheckpointError, TrainingDivergedError
    from uavdqn.dqn.config import ConfigError
    from uavdqn.dqn.rundir import RunLockedError
    from uavdqn.errors import GenerationError, MissingExtraError, UserError
    from uavdqn.world.city import CityFormatError
    from uavdqn.world.osm import OSMImportError

    for cls in (CheckpointError, TrainingDivergedError, ConfigError, RunLockedError,
                GenerationError, MissingExtraError, CityFormatError, OSMImportError):
        assert issubclass(cls, UserError), cls

    def bug(args):
        raise KeyError("a bug")

    monkeypatch.setattr(parser, "cmd_envs", bug)
    with pytest.raises(KeyError):
        main(["envs"])

    def user(args):
        raise GenerationError("could not place a route; lower the density")

    monkeypatch.setattr(parser, "cmd_envs", user)
    assert main(["envs"]) == 2
    assert capsys.readouterr().err == "uavdqn: error: could not place a route; lower the density\n"

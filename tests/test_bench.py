"""uavdqn bench: a frozen suite (its hash), the planner and random baselines, a user's
module:function and an SB3 model on the same table, and the outputs."""

from __future__ import annotations

import json

import pytest

from uavdqn.bench import load_suite
from uavdqn.cli import main


def test_the_shipped_suites_are_frozen_by_their_hash():
    v1, smoke = load_suite("v1"), load_suite("smoke")
    assert [t.name for t in v1.tasks] == ["medium", "hard", "downtown", "forest", "walls",
                                          "paper", "helsinki", "quadrotor-gusts",
                                          "quadrotor-field"]
    assert v1.hash == load_suite("v1").hash != smoke.hash and len(v1.hash) == 16
    with pytest.raises(ValueError, match="unknown suite 'v9'"):
        load_suite("v9")


def test_planner_and_random_on_the_smoke_suite_with_json_and_files(tmp_path, capsys):
    assert main(["bench", "planner", "--suite", "smoke", "--json", "--out",
                 str(tmp_path / "p")]) == 0
    planner = json.loads(capsys.readouterr().out.strip())
    assert planner["suite_hash"] == load_suite("smoke").hash
    assert all(t["success_rate"] == 1.0 for t in planner["tasks"].values()), planner
    assert json.loads((tmp_path / "p" / "results.json").read_text()) == planner
    assert "| tiny | 100% |" in (tmp_path / "p" / "results.md").read_text()
    assert main(["bench", "random", "--suite", "smoke", "--tasks", "tiny", "--json"]) == 0
    random = json.loads(capsys.readouterr().out.strip())
    assert list(random["tasks"]) == ["tiny"] and random["tasks"]["tiny"]["success_rate"] < 1
    assert main(["bench", "random", "--suite", "smoke", "--tasks", "nope"]) == 2
    assert "no task(s) ['nope']" in capsys.readouterr().err


def test_a_users_function_and_an_sb3_model_go_on_the_same_table(tmp_path, monkeypatch,
                                                                capsys):
    (tmp_path / "mypolicy.py").write_text(
        "import numpy as np\n"
        "def forward(obs):\n"
        "    image = obs['image'] if isinstance(obs, dict) else obs\n"
        "    assert image.ndim == 4 and image.shape[-1] == 1\n"
        "    return np.ones(len(image), dtype=int)\n")
    monkeypatch.chdir(tmp_path)
    assert main(["bench", "mypolicy:forward", "--suite", "smoke", "--tasks", "tiny",
                 "--json"]) == 0
    mine = json.loads(capsys.readouterr().out.strip())
    assert mine["policy"] == "mypolicy:forward" and mine["tasks"]["tiny"]["episodes"] == 4

    from stable_baselines3 import DQN

    import uavdqn

    env = uavdqn.make_sb3_vec_env("uavdqn/TinyCity-v0", 2, width=42, height=42)
    model = DQN("CnnPolicy", env, buffer_size=500, learning_starts=50, seed=0,
                policy_kwargs={"normalize_images": True}, device="cpu")
    model.learn(120)
    model.save(tmp_path / "dqn.zip")
    assert main(["bench", str(tmp_path / "dqn.zip"), "--suite", "smoke", "--tasks", "tiny",
                 "--set", "width=42", "--set", "height=42", "--frame-stack", "1",
                 "--json"]) == 0
    sb3 = json.loads(capsys.readouterr().out.strip())
    assert sb3["tasks"]["tiny"]["episodes"] == 4
    assert main(["bench", "nomodule:fn", "--suite", "smoke"]) == 2
    assert "cannot import module 'nomodule'" in capsys.readouterr().err

"""Kept-agent selection: candidates are the top evaluations, the winner of a second
evaluation on fresh episodes is copied to checkpoints/selected, the best few become one
ensemble agent (mean Q-values), nothing else is touched."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uavdqn.cli import main
from uavdqn.dqn.agent import DQNAgent
from uavdqn.dqn.checkpoint import CheckpointError, CheckpointWriter
from uavdqn.dqn.config import TrainConfig
from uavdqn.dqn.loading import greedy_policy, judged_env_kwargs, load_agent
from uavdqn.dqn.selection import candidates, keep_candidate
from uavdqn.dqn.trainer import train
from uavdqn.evaluation.metrics import EvalResult, evaluate, rank_key
from uavdqn.evaluation.seeds import SELECTION_SEED as SELECT_SEED

SMALL = ["total_steps=800", "learning_starts=200", "eval_interval=200", "eval_episodes=2",
         "eval_envs=2", "num_envs=4", "buffer_size=2000", "checkpoint_interval=400"]


def _result(success: float, failure: float) -> EvalResult:
    return EvalResult(episodes=10, success_rate=success, failure_rate=failure,
                      timeout_rate=1 - success - failure, mean_steps=1.0, mean_path_length=1.0,
                      path_ratio=1.0, collided_with={}, collision_actions={})


def test_candidates_are_the_top_evaluations_and_a_tie_keeps_the_earlier(tmp_path):
    cfg = TrainConfig.load("tiny")
    agent = DQNAgent(cfg, 9, (42, 42), 0, "cpu")
    rng = np.random.default_rng(0)
    scores = [(0.5, 0.5), (0.7, 0.1), (0.7, 0.2), (0.2, 0.0), (0.7, 0.2), (0.9, 0.0)]
    kept = []
    for step, (s, f) in enumerate(scores, start=1):
        writer = CheckpointWriter(tmp_path, agent, cfg.to_dict(), rng)
        path = keep_candidate(writer, {"global_step": step * 100}, _result(s, f), top=2)
        kept.append(path is not None)
    # 0.5 in (first), 0.7/0.1 in, 0.7/0.2 pushes 0.5 out, 0.2 stays out, the second 0.7/0.2
    # ties the last kept one and loses to the earlier, 0.9 pushes the first 0.7/0.2 out
    assert kept == [True, True, True, False, False, True]
    names = sorted(p.name for p in candidates(tmp_path))
    assert names == ["candidate-000000200", "candidate-000000600"]


def test_a_run_selects_its_agent_on_fresh_episodes_and_keeps_best(tmp_path):
    run = tmp_path / "run"
    cfg = TrainConfig.load("tiny", [*SMALL, "select_top=2", "select_episodes=4",
                                    "select_ensemble=2"])
    result = train(cfg, run, progress=False)
    found = candidates(run)
    kept = sorted((run / "checkpoints").glob("candidate-*"))
    periodic = sorted((run / "checkpoints").glob("step-*"))
    assert len(kept) == 2 and len(periodic) >= 2
    # every saved agent is offered once: a candidate of the same step as a periodic
    # checkpoint (the final agent) is the same agent
    steps = [json.loads((p / "state.json").read_text())["global_step"] for p in found]
    assert steps == sorted(set(steps))
    assert {json.loads((p / "state.json").read_text())["global_step"]
            for p in kept + periodic} == set(steps)
    table = json.loads((run / "selection.json").read_text())
    assert table["seed"] == SELECT_SEED and table["episodes"] == 4
    assert [r["checkpoint"] for r in table["rows"]] == [p.name for p in found]
    best_row = max(table["rows"], key=lambda r: (r["success_rate"], -r["failure_rate"]))
    assert table["winner"] == best_row["checkpoint"] == result.selection.winner
    summary = json.loads((run / "summary.json").read_text())
    assert summary["selection"]["winner"] == table["winner"]
    # the copy is the winner: same weights, and its state records the second evaluation
    frames = np.random.default_rng(1).integers(0, 255, (3, 4, 42, 42), dtype=np.uint8)
    chosen, _, ckpt = load_agent(run / "checkpoints" / "selected")
    source, _, _ = load_agent(run / "checkpoints" / table["winner"])
    np.testing.assert_array_equal(chosen.q_values(frames), source.q_values(frames))
    state = json.loads((ckpt / "state.json").read_text())
    assert state["selection"]["from"] == table["winner"]
    # the selection's figure is reproducible: the same episodes give the same rates
    again = evaluate(greedy_policy(chosen), cfg.env_id, 4, 4, seed=SELECT_SEED,
                     env_kwargs=judged_env_kwargs(cfg))
    assert again.success_rate == best_row["success_rate"]
    assert again.failure_rate == best_row["failure_rate"]
    assert (run / "checkpoints" / "best" / "state.json").exists()
    # the ensemble: the two best rows of the table, flying the mean of their Q-values
    ensemble, _, _ = load_agent(run / "checkpoints" / "ensemble")
    ranked = sorted(table["rows"], key=lambda r: rank_key(r["success_rate"],
                                                          r["failure_rate"]), reverse=True)
    assert ensemble.names == [r["checkpoint"] for r in ranked[:2]]
    assert ensemble.names[0] == table["winner"]
    members = [load_agent(run / "checkpoints" / n)[0] for n in ensemble.names]
    np.testing.assert_allclose(ensemble.q_values(frames),
                               np.mean([m.q_values(frames) for m in members], axis=0),
                               rtol=1e-6)
    assert not list((run / "checkpoints" / "ensemble").rglob("optimizer.safetensors"))
    # it flew the same episodes, and the kept agent is the better of the two
    again = evaluate(greedy_policy(ensemble), cfg.env_id, 4, 4, seed=SELECT_SEED,
                     env_kwargs=judged_env_kwargs(cfg))
    assert table["ensemble"]["members"] == ensemble.names
    assert table["ensemble"]["failure_rate"] == again.failure_rate
    better = rank_key(again.success_rate, again.failure_rate) > rank_key(
        best_row["success_rate"], best_row["failure_rate"])
    assert table["kept"] == ("ensemble" if better else "selected")
    assert result.selection.kept.name == table["kept"]


def test_select_on_a_run_without_candidates_takes_every_checkpoint(tmp_path, capsys):
    run = tmp_path / "run"
    train(TrainConfig.load("tiny", [*SMALL, "eval_interval=300", "select_top=0"]), run,
          progress=False)
    names = [p.name for p in candidates(run)]
    periodic = sorted(p.name for p in (run / "checkpoints").glob("step-*"))
    best_step = json.loads((run / "checkpoints" / "best" / "state.json").read_text())[
        "global_step"]
    assert not list((run / "checkpoints").glob("candidate-*"))
    assert [n for n in names if n != "best"] == periodic and len(periodic) >= 2
    assert ("best" in names) == all(int(n[5:]) != best_step for n in periodic)
    best_before = (run / "checkpoints" / "best" / "model.safetensors").read_bytes()
    assert main(["select", str(run), "--episodes", "2", "--seed", "777"]) == 0
    out = capsys.readouterr().out
    assert "selected" in out and all(n in out for n in names)
    table = json.loads((run / "selection.json").read_text())
    assert table["seed"] == 777 and len(table["rows"]) == len(names)
    assert (run / "checkpoints" / "best" / "model.safetensors").read_bytes() == best_before
    # select keeps an ensemble of the 3 best by default; `uavdqn ensemble` rebuilds it
    assert len(json.loads((run / "checkpoints" / "ensemble" / "ensemble.json").read_text())[
        "members"]) == min(3, len(names))
    assert main(["ensemble", str(run), "--members", "1"]) == 0
    one, _, _ = load_agent(run / "checkpoints" / "ensemble")
    winner, _, _ = load_agent(run / "checkpoints" / table["winner"])
    frames = np.random.default_rng(2).integers(0, 255, (2, 4, 42, 42), dtype=np.uint8)
    assert one.names == [table["winner"]]
    np.testing.assert_array_equal(one.q_values(frames), winner.q_values(frames))
    manifest = run / "checkpoints" / "ensemble" / "ensemble.json"
    good = manifest.read_text()
    for bad, message in (('{"format": "other"}', "not a uavdqn.ensemble/1"),
                         ('{"format": "uavdqn.ensemble/1", "members": []}', "non-empty"),
                         ('{"format": "uavdqn.ensemble/1", "members": ["../best"]}',
                          "non-empty"), ("{", "unreadable")):
        manifest.write_text(bad)
        with pytest.raises(CheckpointError, match=message):
            load_agent(manifest.parent)
    manifest.write_text(good)
    (run / "selection.json").unlink()
    assert main(["ensemble", str(run)]) == 2
    assert "uavdqn select" in capsys.readouterr().err
    assert main(["select", str(run), "--episodes", "0"]) == 2
    assert "--episodes: must be at least 1, got 0" in capsys.readouterr().err
    with pytest.raises(CheckpointError, match="no checkpoints folder"):
        candidates(tmp_path)


def test_select_flies_its_episodes_under_the_options_it_is_given(tmp_path, capsys):
    """``uavdqn select --set`` chooses among the agents under other env options (the guard
    they will fly with, say): the options are flown and recorded; one that changes what the
    network reads is refused before anything is written."""
    run = tmp_path / "run"
    train(TrainConfig.load("tiny", [*SMALL, "select_top=0"]), run, progress=False)
    assert main(["select", str(run), "--episodes", "2", "--ensemble", "0"]) == 0
    plain = json.loads((run / "selection.json").read_text())
    assert plain["env_options"] == {}
    assert main(["select", str(run), "--episodes", "2", "--ensemble", "0",
                 "--set", "max_steps=1"]) == 0
    assert "with {'max_steps': 1}" in capsys.readouterr().out
    table = json.loads((run / "selection.json").read_text())
    assert table["env_options"] == {"max_steps": 1}
    # one step from the start reaches no destination: every agent times out
    assert [r["timeout_rate"] for r in table["rows"]] == [1.0] * len(plain["rows"])
    state = json.loads((run / "checkpoints" / "selected" / "state.json").read_text())
    assert state["selection"]["env_options"] == {"max_steps": 1}
    before = (run / "selection.json").read_bytes()
    assert main(["select", str(run), "--episodes", "2", "--set", "width=84"]) == 2
    err = capsys.readouterr().err
    assert "width=84 changes what this agent's network reads" in err and err.count("\n") == 1
    assert (run / "selection.json").read_bytes() == before

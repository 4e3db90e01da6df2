"""Hostile but realistic input: every refusal is one line naming the problem, checked before
anything is created or replaced, and run folders survive kills, resumes and a second trainer."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

from uavdqn import City, CityFormatError
from uavdqn.cli import main
from uavdqn.dqn.checkpoint import CheckpointError, read_state, resolve_checkpoint
from uavdqn.dqn.config import TrainConfig
from uavdqn.dqn.loading import load_agent
from uavdqn.dqn.rundir import lock_run
from uavdqn.dqn.trainer import train
from uavdqn.sim.actions import Action

SMALL = ["total_steps=400", "learning_starts=100", "eval_interval=200", "eval_episodes=2",
         "eval_envs=2", "num_envs=4", "buffer_size=1000", "checkpoint_interval=200"]


@pytest.fixture
def run(tmp_path):
    path = tmp_path / "run"
    train(TrainConfig.load("tiny", SMALL), path, progress=False)
    return path


# ---------------------------------------------------------------------- run folders

def test_a_refused_resume_override_leaves_config_yaml_alone(run, capsys):
    before = (run / "config.yaml").read_text()
    assert main(["train", "--out", str(run), "--resume", "--no-progress", "hidden=256"]) == 2
    assert "shape" in capsys.readouterr().err
    assert (run / "config.yaml").read_text() == before
    assert main(["train", "--out", str(run), "--resume", "--no-progress",
                 "total_steps=600"]) == 0  # the run can still be resumed


def test_best_survives_a_resume(run):
    best = read_state(run / "checkpoints" / "best")
    latest = read_state(resolve_checkpoint(run))
    assert latest["best_key"] == best["best_key"]  # every checkpoint knows the best so far
    train(TrainConfig.load("tiny", [*SMALL, "total_steps=600"]), run, resume=True,
          progress=False)
    after = read_state(run / "checkpoints" / "best")
    evals = list(csv.DictReader((run / "evals.csv").open()))
    top = max(evals, key=lambda r: (float(r["success_rate"]), -float(r["failure_rate"])))
    assert (after["eval"]["success_rate"], after["eval"]["failure_rate"]) == \
        (float(top["success_rate"]), float(top["failure_rate"]))


def test_resumed_logs_agree_with_the_checkpoint(run):
    """Rows of the stretch after the checkpoint (lost by a kill) are dropped on resume."""
    step = read_state(resolve_checkpoint(run))["global_step"]
    with (run / "episodes.csv").open("a") as fh:
        fh.write(f"1.0,{step + 50},0,1.0,5,timeout,,3.0\n")
    with (run / "evals.csv").open("a") as fh:
        fh.write(f"1.0,{step + 50},0.5,0.5,0.0,5,5,1.0,0.5\n")
    train(TrainConfig.load("tiny", [*SMALL, "total_steps=600"]), run, resume=True,
          progress=False)
    for name in ("episodes.csv", "evals.csv"):
        steps = [int(r["env_step"]) for r in csv.DictReader((run / name).open())]
        assert step + 50 not in steps and steps == sorted(steps)


def test_a_second_trainer_on_the_same_folder_is_refused_until_the_first_ends(run):
    holder = lock_run(run)
    try:
        with pytest.raises(RuntimeError, match="is being trained by process"):
            train(TrainConfig.load("tiny", [*SMALL, "total_steps=600"]), run, resume=True,
                  progress=False)
    finally:
        holder.close()
    # a lock left by a killed process does not block: the kernel drops it with the process
    code = (f"from uavdqn.dqn.rundir import lock_run; import os, pathlib\n"
            f"lock_run(pathlib.Path({str(run)!r})); os._exit(0)\n")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
    lock_run(run).close()


def test_a_folder_whose_first_checkpoint_never_completed_can_start_afresh(tmp_path):
    path = tmp_path / "run"
    (path / "checkpoints" / ".step-000000200.abc").mkdir(parents=True)  # a torn write
    (path / "evals.csv").write_text("")  # killed before its header reached the disk
    with pytest.raises(FileNotFoundError, match="no complete checkpoint"):
        train(TrainConfig.load("tiny", SMALL), path, resume=True, progress=False)
    train(TrainConfig.load("tiny", SMALL), path, progress=False)
    assert not any(p.name.startswith(".") for p in (path / "checkpoints").iterdir())
    assert next(csv.reader((path / "evals.csv").open()))[:2] == ["wall_time", "env_step"]


def test_a_full_disk_mid_run_is_one_line_and_the_run_resumes_once_there_is_room(
        tmp_path, monkeypatch, capsys):
    """The disk fills while the second checkpoint is written: one line, the first checkpoint
    stays the loadable latest, no torn folder is left, and the run resumes afterwards."""
    import errno

    import uavdqn.dqn.checkpoint as checkpoint

    real_save = checkpoint.save_file
    path = tmp_path / "run"

    def filling_disk(tensors, filename, metadata=None):
        if (path / "checkpoints" / "latest").exists():  # the first step checkpoint fitted
            raise OSError(errno.ENOSPC, "No space left on device", filename)
        return real_save(tensors, filename, metadata=metadata)

    monkeypatch.setattr(checkpoint, "save_file", filling_disk)
    argv = ["train", "--config", "tiny", "--out", str(path), "--no-progress", *SMALL]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err
    assert f"({path / 'checkpoints' / 'step-'}" in err and "/." not in err, err  # not a stand-in
    first = resolve_checkpoint(path)
    assert read_state(first)["global_step"] < 400  # the checkpoint of about step 200
    assert not any(p.name.startswith(".") for p in (path / "checkpoints").iterdir())
    monkeypatch.setattr(checkpoint, "save_file", real_save)  # room again
    assert main(["train", "--out", str(path), "--resume", "--no-progress"]) == 0
    assert read_state(resolve_checkpoint(path))["global_step"] >= 400


def test_damaged_counters_and_weights_are_refused(run):
    ckpt = resolve_checkpoint(run)
    state = json.loads((ckpt / "state.json").read_text())
    for bad in (-5, 1.5, "many"):
        (ckpt / "state.json").write_text(json.dumps({**state, "global_step": bad}))
        with pytest.raises(CheckpointError, match="global_step must be a whole number"):
            load_agent(ckpt)
    (ckpt / "state.json").write_text(json.dumps(state))
    from safetensors.torch import load_file, save_file

    tensors = load_file(ckpt / "model.safetensors")
    name = next(iter(tensors))
    tensors[name] = tensors[name].clone().fill_(float("nan"))
    save_file(tensors, ckpt / "model.safetensors")
    with pytest.raises(CheckpointError, match="NaN or infinite"):
        load_agent(ckpt)


# ---------------------------------------------------------------------- one-line errors

@pytest.mark.parametrize("argv", [
    ["train", "--config", "tiny", "env_kwargs={sped: 3}"],
    ["train", "--config", "tiny", "env_id=uavdqn/Nope-v0"],
    ["train", "--config", "tiny", "device=cuda:7"],
    ["train", "--config", "tiny", "batch_size=64", "buffer_size=32"],
    ["evaluate", "--episodes", "0"],
    ["evaluate", "--policy", "planner", "--seed", "-1"],
    ["report", "RUN", "--window", "0"],
    ["fly", "--policy", "planner", "--fps", "0", "--video", "x.gif"],
    ["select", "RUN", "--ensemble", "-1"],
])
def test_bad_arguments_are_one_line_errors_and_create_nothing(argv, tmp_path, capsys,
                                                              monkeypatch):
    monkeypatch.chdir(tmp_path)
    try:
        code = main([*argv[:1], *(["--out", "out"] if argv[0] == "train" else []), *argv[1:]])
    except SystemExit as exc:  # argparse's refusal: usage and one error line, exit 2
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err and "Traceback" not in "\n".join(err)
    assert err[-1].startswith("uavdqn")
    assert not (tmp_path / "out").exists() and not (tmp_path / "runs").exists()


def test_out_under_a_file_and_a_read_only_folder_are_one_line_errors(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    assert main(["train", "--config", "tiny", "--out", str(tmp_path / "file" / "run"),
                 "--no-progress", *SMALL]) == 2
    assert "Not a directory" in capsys.readouterr().err
    if os.geteuid() != 0:  # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        assert main(["train", "--config", "tiny", "--out", str(ro / "run"), "--no-progress",
                     *SMALL]) == 2


def test_a_refused_selection_replaces_nothing(run):
    from uavdqn.dqn.selection import select

    select(run, 2, ensemble=0)
    before = (run / "checkpoints" / "selected" / "state.json").read_text()
    with pytest.raises(ValueError, match="ensemble size"):
        select(run, 2, ensemble=-1)
    assert (run / "checkpoints" / "selected" / "state.json").read_text() == before


def test_a_malformed_flights_file_is_a_one_line_error(tmp_path, capsys):
    for text in ("{not json", json.dumps({"format": "uavdqn.flights/1", "flights": [{}]}),
                 json.dumps({"format": "uavdqn.flights/1", "flights": [
                     {"city": City.preset("tiny").to_dict(), "positions": [[1, 2]]}]})):
        path = tmp_path / "f.flights.json"
        path.write_text(text)
        assert main(["view", str(path), "--out", str(tmp_path / "v.html")]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("uavdqn: error:") and "\n" not in err
        assert not (tmp_path / "v.html").exists()


# ---------------------------------------------------------------------- city files

def test_city_files_refuse_misspelt_and_missing_keys_and_other_encodings(tmp_path, tiny):
    doc = tiny.to_dict()
    with pytest.raises(CityFormatError, match=r"unknown top-level key\(s\) \['buldings'\]"):
        City.from_dict({**doc, "buldings": doc.pop("buildings")})
    doc = tiny.to_dict()
    del doc["trees"]
    with pytest.raises(CityFormatError, match="trees: missing"):
        City.from_dict(doc)
    assert City.from_dict({**tiny.to_dict(), "trees": []}).trees == ()
    path = tmp_path / "latin1.json"
    path.write_bytes(json.dumps({**tiny.to_dict(), "name": "caf\u00e9"},
                                ensure_ascii=False).encode("latin-1"))
    with pytest.raises(CityFormatError, match=r"latin1\.json: not UTF-8"):
        City.load(path)


@pytest.mark.parametrize("name", ["flight.gif", "flight.mp4"])
def test_fly_to_a_full_disk_is_one_line_and_the_old_video_survives(
        tmp_path, monkeypatch, capsys, name):
    """The disk is full when the video is saved: one line (no imageio traceback at exit),
    exit 2, the video that was there is unchanged and no temporary file is left."""
    import errno

    old = tmp_path / name
    old.write_bytes(b"the earlier flight")
    real_fdopen = os.fdopen

    class FullDisk:
        def __init__(self, fd, *args, **kwargs):
            self.inner = real_fdopen(fd, *args, **kwargs)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.inner.close()

        def write(self, data):
            raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fdopen", FullDisk)
    assert main(["fly", "--policy", "planner", "--video", str(old)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err, err
    assert old.read_bytes() == b"the earlier flight"
    assert [p.name for p in tmp_path.iterdir()] == [name]


def test_an_mp4_ffmpeg_did_not_finish_is_refused_not_saved(tmp_path, monkeypatch):
    """imageio does not check ffmpeg's exit: a file it left unfinished (here: cut short) must
    not become the video."""
    import imageio.v3 as iio

    from uavdqn.viz.video import write_video

    real = iio.imwrite

    def cut_short(uri, image, **kwargs):
        real(uri, image, **kwargs)
        with open(uri, "r+b") as fh:
            fh.truncate(100)

    monkeypatch.setattr(iio, "imwrite", cut_short)
    with pytest.raises(OSError, match="ffmpeg could not finish the video"):
        write_video([np.zeros((16, 16, 3), np.uint8)] * 4, tmp_path / "v.mp4")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("option", ["width=64", "height=30", "observation=gray",
                                    "action_memory=2", "trail=[8]", "goal_velocity=true"])
def test_evaluate_refuses_options_that_change_what_the_network_reads(option, capsys):
    """These used to end in PyTorch's shape errors (``mat1 and mat2 shapes cannot be
    multiplied``, ``The size of tensor a (34) must match``) or, for ``observation``, a silent
    judgement of an agent looking at pictures it never learned."""
    key = option.split("=")[0]
    assert main(["evaluate", "pretrained:random-city", "--episodes", "1",
                 "--set", option]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--set {key}=" in err and "it was trained with" in err, err


def test_the_same_value_noise_and_the_flight_model_stay_free():
    from uavdqn import load_pilot
    from uavdqn.dqn.pilot import NewEyesError

    pilot = load_pilot("pretrained:random-city")
    pilot.make_env(width=42, trail=[8, 16, 32, 64], realism="field",
                   dynamics="quadrotor").close()
    with pytest.raises(NewEyesError, match="make_env: fov_deg=90"):
        pilot.make_env(fov_deg=90)


def test_write_errors_name_the_file_asked_for_not_its_temporary_stand_in(tmp_path, monkeypatch):
    import errno

    import uavdqn.fileio as fileio

    def refuse(src, dst):
        raise OSError(errno.EROFS, "Read-only file system", src)

    monkeypatch.setattr(fileio.os, "replace", refuse)
    with pytest.raises(OSError) as err:
        fileio.atomic_write_text(tmp_path / "city.json", "{}")
    assert err.value.filename == str(tmp_path / "city.json") and err.value.errno == errno.EROFS
    assert list(tmp_path.iterdir()) == []


def test_make_refuses_routes_no_uav_can_fly(tiny):
    doc = tiny.to_dict()
    b = doc["buildings"][0]
    near = {**doc, "start": {"position": [b["center"][0] - b["size"][0] / 2 - 0.2,
                                          b["center"][1], 4.0], "yaw_deg": 0.0}}
    with pytest.raises(ValueError, match="closer than the UAV's radius"):
        gym.make("uavdqn/TinyCity-v0", city=City.from_dict(near))
    inside = {**doc, "start": {"position": doc["destination"]["position"], "yaw_deg": 0.0}}
    with pytest.raises(ValueError, match="inside the destination"):
        gym.make("uavdqn/TinyCity-v0", city=City.from_dict(inside))
    # a wall across the whole map, up to the ceiling: the destination cannot be reached
    sx, sy, sz = doc["size"]
    wall = {**doc, "buildings": [{"center": [sx / 2, sy / 2], "size": [1.0, sy], "height": sz}]}
    with pytest.raises(ValueError, match="finds no path"):
        gym.make("uavdqn/TinyCity-v0", city=City.from_dict(wall))


# ---------------------------------------------------------------------- stepping

def test_stepping_before_reset_or_after_the_end_is_refused():
    envs = gym.make_vec("uavdqn/TinyCity-v0", num_envs=2)
    with pytest.raises(gym.error.ResetNeeded):
        envs.step(np.zeros(2, dtype=np.int64))
    env = gym.make("uavdqn/TinyCity-v0", max_steps=3)  # the env's own limit
    env.reset(seed=0)
    for _ in range(3):
        *_, truncated, _ = env.step(0)
    assert truncated
    with pytest.raises(gym.error.ResetNeeded, match="episode has ended"):
        env.step(0)
    env = gym.make("uavdqn/TinyCity-v0")
    env.reset(seed=0)
    terminated = False
    while not terminated:  # straight on into the building
        _, _, terminated, _, info = env.step(1)
    assert info["event"] == "collision"
    with pytest.raises(gym.error.ResetNeeded, match="episode has ended"):
        env.step(1)


def test_one_step_limit_gymnasiums_max_episode_steps():
    for limit in (None, 150):
        env = gym.make("uavdqn/TinyCity-v0", **({"max_episode_steps": limit} if limit else {}))
        env.reset(seed=0)
        steps = 0
        while True:
            *_, terminated, truncated, _ = env.step(0)
            steps += 1
            if terminated or truncated:
                break
        assert steps == (limit or 100)
    envs = gym.make_vec("uavdqn/TinyCity-v0", num_envs=2)
    assert envs.unwrapped.config.max_steps == 100


def test_action_meanings_and_keys_for_gymnasium_play():
    env = gym.make("uavdqn/TinyCity-v0").unwrapped
    assert env.get_action_meanings() == ["hover", "forward", "backward", "left", "right", "up",
                                         "down", "yaw_cw", "yaw_ccw"]
    keys = env.get_keys_to_action()
    assert sorted(keys.values()) == list(range(1, 9)) and keys[("w",)] == 1
    assert int(Action.HOVER) == 0  # play's noop: no key pressed hovers



# ---------------------------------------------------------------------- round three

def test_a_diverging_run_stops_with_one_line_and_keeps_its_finite_checkpoints(tmp_path, capsys,
                                                                             monkeypatch):
    """Weights that become NaN (as lr=1e3 or adam_eps=1e-30 can make them) stop the run with a
    clear error; what was saved before stays finite and loadable; lr=inf is refused."""
    import torch

    from uavdqn.dqn.agent import DQNAgent

    learn = DQNAgent.learn

    def poisoned(self, batch):
        out = learn(self, batch)
        if self.updates >= 60:
            with torch.no_grad():
                next(self.q.parameters()).fill_(float("nan"))
            out["loss"] = float("nan")
        return out

    monkeypatch.setattr(DQNAgent, "learn", poisoned)
    run = tmp_path / "run"
    args = ["train", "--config", "tiny", "--out", str(run), "--no-progress", *SMALL,
            "total_steps=1000"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "training diverged" in err[0] and "lower lr" in err[0]
    agent, _, _ = load_agent(run)  # the last checkpoint: finite
    assert all(bool(torch.isfinite(p).all()) for p in agent.q.parameters())
    assert main(["train", "--config", "tiny", "--out", str(tmp_path / "b"), "lr=inf"]) == 2
    assert "lr must be a positive finite number" in capsys.readouterr().err


def test_a_checkpoint_whose_dtypes_were_rewritten_is_refused(run, capsys):
    path = resolve_checkpoint(run) / "model.safetensors"
    raw = bytearray(path.read_bytes())
    n = int.from_bytes(raw[:8], "little")
    header = raw[8:8 + n].replace(b'"F32"', b'"I32"')
    path.write_bytes(bytes(raw[:8]) + bytes(header) + bytes(raw[8 + n:]))
    with pytest.raises(CheckpointError, match=r"stored as torch\.int32"):
        load_agent(run)


@pytest.mark.parametrize("where, change, words", [
    ("destination", {"raduis": 8}, "destination: unknown key(s) ['raduis']"),
    ("start", {"yaw": 90}, "start: unknown key(s) ['yaw']"),
    ("building", {"heigth": 3}, "buildings[0]: unknown key(s) ['heigth']"),
    ("crown", {"center_z": 4}, "trees[0].crown: unknown key(s) ['center_z']"),
])
def test_misspelt_nested_city_keys_are_refused(where, change, words):
    data = City.preset("paper").to_dict()
    target = {"destination": data["destination"], "start": data["start"],
              "building": data["buildings"][0], "crown": data["trees"][0]["crown"]}[where]
    if where == "crown" and target["shape"] == "sphere":
        change = {"base_z": 4}
        words = "trees[0].crown: unknown key(s) ['base_z']"
    target.update(change)
    with pytest.raises(CityFormatError) as err:
        City.from_dict(data)
    assert words in str(err.value)


def test_an_unknown_env_id_is_one_line_naming_the_ids(capsys):
    assert main(["evaluate", "--policy", "planner", "--env", "Bogus-v0", "--episodes", "1"]) \
        == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Bogus" in err[0] and "uavdqn/PaperCity-v0" in err[0]


def test_a_fifo_in_place_of_the_weights_is_refused_not_waited_on(run):
    path = resolve_checkpoint(run) / "model.safetensors"
    path.unlink()
    os.mkfifo(path)
    with pytest.raises(CheckpointError, match="not a regular file"):
        load_agent(run)


def test_report_reads_past_a_torn_last_row_of_the_logs(run, capsys):
    for name in ("evals.csv", "episodes.csv"):
        text = (run / name).read_text()
        (run / name).write_text(text + text.splitlines()[-1][:5])  # a kill mid-row
    assert main(["report", str(run)]) == 0
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.parametrize("seeds, words", [("0,,x", "each seed must be a whole number"),
                                          ("1e3", "each seed must be a whole number"),
                                          ("0,0", "a seed is given twice")])
def test_bad_sweep_seeds_are_one_usage_line(seeds, words, tmp_path, capsys):
    assert main(["sweep", "--config", "tiny", "--seeds", seeds, "--out",
                 str(tmp_path / "sw")]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err and not (tmp_path / "sw").exists()


@pytest.mark.parametrize("grid", ["hidden=64,64", "bf16_convs=on,true"])
def test_a_grid_value_given_twice_is_refused(grid, tmp_path, capsys):
    assert main(["sweep", "--config", "tiny", "--grid", grid, "--out",
                 str(tmp_path / "sw")]) == 2
    assert "comes twice" in capsys.readouterr().err and not (tmp_path / "sw").exists()


def test_a_hostile_selection_json_is_one_line_and_never_followed_elsewhere(tmp_path, capsys):
    """Case 13 (``[]``, a ``kept`` outside the run) and case 18 (the kept folder missing, as a
    selection killed between its renames leaves it): one line naming the fix, never a
    traceback nor a silent judge of another agent."""
    from uavdqn.dqn.loading import kept_agent

    run = tmp_path / "run"
    (run / "checkpoints" / "selected").mkdir(parents=True)
    cases = [("[]", "is not a selection table"), ("{", "is not readable JSON"),
             ('{"kept": "/etc"}', "'kept' must name a folder in"),
             ('{"kept": "../../etc"}', "'kept' must name a folder in"),
             ('{"kept": 3}', "'kept' must name a folder in"),
             ('{"kept": "ensemble"}', "keeps 'ensemble', but .* is missing")]
    for text, message in cases:
        (run / "selection.json").write_text(text)
        with pytest.raises(CheckpointError, match=message):
            kept_agent(str(run))
        assert main(["evaluate", str(run), "--episodes", "1"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "uavdqn select" in err, err
    (run / "selection.json").write_text('{"kept": "selected"}')
    assert kept_agent(str(run)) == str(run / "checkpoints" / "selected")


@pytest.mark.parametrize(("field", "value"), [
    ("numpy_rng", "abc"), ("numpy_rng", {"state": 1}), ("torch_rng", "abc"),
    ("torch_rng", [300]), ("best_key", "x"), ("best_key", [[1]]),
    ("network", {"n_actions": 9, "frame": "42x42", "goal_dim": 0}),
    ("network", {"n_actions": 9, "frame": [42, 42], "goal_dim": 0, "pad": [1, 1]}),
    ("network", [9])])
def test_a_damaged_state_record_is_one_line_on_evaluate_and_resume(tmp_path, capsys, field,
                                                                     value):
    """Case 12: a state.json record of the wrong shape (the generators' states, the best key,
    the network's shape) is refused by name before anything runs, not a TypeError."""
    import shutil

    from uavdqn.dqn.loading import resolve_pretrained

    ckpt = tmp_path / "ckpt"
    shutil.copytree(resolve_pretrained("quadrotor-city"), ckpt)
    state = json.loads((ckpt / "state.json").read_text())
    state[field] = value
    (ckpt / "state.json").write_text(json.dumps(state))
    with pytest.raises(CheckpointError, match=f"{field} must be .*the checkpoint is damaged"):
        read_state(ckpt)
    assert main(["evaluate", str(ckpt), "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{field} must be" in err, err


def test_resuming_a_finished_run_is_refused_and_logs_no_second_final_row(run, capsys):
    """Case 10: each --resume of a finished run used to append another final evaluation row
    (which ``report`` counted); now it is one line naming what to do, and nothing changes."""
    evals = (run / "evals.csv").read_text()
    latest = (run / "checkpoints" / "latest").read_text()
    assert main(["train", "--out", str(run), "--resume", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "has finished its" in err and "total_steps=N" in err, err
    assert (run / "evals.csv").read_text() == evals
    assert (run / "checkpoints" / "latest").read_text() == latest


def test_evaluate_of_a_read_only_run_shows_its_result_then_says_what_was_not_saved(
        run, capsys, monkeypatch):
    """Case 6: writing ``eval_episodes.json`` fails (a read-only run folder): the result is
    printed all the same, then one line says what could not be saved; exit 0."""
    import uavdqn.fileio as fileio

    def read_only(path, text):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(fileio, "atomic_write_text", read_only)
    assert main(["evaluate", str(run), "--episodes", "2", "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["episodes"] == 2
    assert err.count("\n") == 1 and "could not save the flights" in err
    assert "Permission denied" in err and "the result above stands" in err


def test_ctrl_c_outside_the_training_loop_is_one_line_and_exit_130(capsys, monkeypatch):
    """Case 17: Ctrl-C during start-up or an evaluation: no KeyboardInterrupt traceback."""
    import uavdqn.evaluation.metrics as metrics

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(metrics, "evaluate", interrupted)
    assert main(["evaluate", "--policy", "random", "--env", "uavdqn/TinyCity-v0",
                 "--episodes", "1"]) == 130
    assert capsys.readouterr().err == "uavdqn: interrupted\n"


def test_a_sweep_whose_trials_did_not_all_finish_is_not_called_a_success(tmp_path, capsys,
                                                                         monkeypatch):
    """Case 1: Ctrl-C after the first checkpoint, or every trial failing, gave exit 0 and
    "2 trials in SW"; now exit 2 and one line saying how many did not finish."""
    import uavdqn.sweep.tune as tune

    def half_done(spec, out, address=None, resume=False):
        return {"trials": [{"kept": {"success_rate": 1.0}}, {"kept": None}]}

    monkeypatch.setattr(tune, "run_sweep", half_done)
    out = tmp_path / "SW"
    assert main(["sweep", "--config", "tiny", "--seeds", "0,1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "1 of 2 trials did not finish" in err
    assert f"uavdqn sweep --out {out} --resume" in err


def test_safetensors_own_full_disk_error_is_one_line(tmp_path, monkeypatch, capsys):
    """Case 14: safetensors reports a full disk as a SafetensorError, not an OSError; it is
    the same one line as any full disk."""
    from safetensors import SafetensorError

    import uavdqn.dqn.checkpoint as checkpoint

    def full(tensors, filename, metadata=None):
        raise SafetensorError('Error while serializing: IoError(Os { code: 28, kind: '
                              'StorageFull, message: "No space left on device" })')

    monkeypatch.setattr(checkpoint, "save_file", full)
    argv = ["train", "--config", "tiny", "--out", str(tmp_path / "run"), "--no-progress",
            *SMALL]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err, err


def test_a_selection_killed_between_its_renames_gets_its_old_kept_agent_back(tmp_path):
    """Case 18: ``replace_dir`` moves the old folder aside, then the new one in; a kill
    between the two left ``checkpoints/selected`` missing. The old one, which selection.json
    still describes, is put back (by the next load or the next replace), never another agent
    judged silently."""
    from uavdqn.dqn.loading import kept_agent
    from uavdqn.fileio import replace_dir

    root = tmp_path / "run" / "checkpoints"
    (root / "selected").mkdir(parents=True)
    (root / "selected" / "state.json").write_text("old")
    (tmp_path / "run" / "selection.json").write_text('{"kept": "selected"}')
    aside = root / ".selected.old.x1"
    aside.mkdir()
    os.replace(root / "selected", aside / "selected")  # killed here, before the new went in
    assert kept_agent(str(tmp_path / "run")) == str(root / "selected")
    assert (root / "selected" / "state.json").read_text() == "old"
    assert not aside.exists()
    new = tmp_path / "new"
    new.mkdir()
    (new / "state.json").write_text("new")
    aside.mkdir()
    os.replace(root / "selected", aside / "selected")  # and once more, then a new selection
    replace_dir(new, root / "selected")
    assert (root / "selected" / "state.json").read_text() == "new"
    assert [p.name for p in root.iterdir()] == ["selected"]

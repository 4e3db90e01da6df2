"""``uavdqn sweep``: the statistics on hand-made numbers, the grid and its refusals, a 2-trial
sweep on a local Ray, its resume, and the report."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uavdqn.cli import main
from uavdqn.sweep.stats import bootstrap_ci, iqm, summarise_runs
from uavdqn.sweep.tune import SweepSpec, parse_grid

TINY = ["total_steps=300", "learning_starts=100", "eval_interval=150", "eval_episodes=2",
        "eval_envs=2", "num_envs=4", "buffer_size=1000", "checkpoint_interval=150"]


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm([1, 2, 3, 4, 5, 6, 7, 8]) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert iqm([8, 1, 100, 2, 3, 4, 5, 6]) == pytest.approx(4.5)  # order and outliers
    assert iqm([0.8, 0.9, 0.85]) == pytest.approx(0.85)  # with 3 runs nothing is cut
    assert iqm([0.5, 0.7, 0.9, 0.1]) == pytest.approx(0.6)  # the middle two of four


def test_the_bootstrap_interval_covers_the_runs_and_narrows_with_more():
    assert bootstrap_ci([0.7, 0.7, 0.7]) == pytest.approx((0.7, 0.7))
    low, high = bootstrap_ci([0.6, 0.8, 0.9], reps=4000)
    assert 0.6 <= low < iqm([0.6, 0.8, 0.9]) < high <= 0.9
    rng = np.random.default_rng(0)
    few, many = rng.normal(0.5, 0.1, 5), rng.normal(0.5, 0.1, 200)
    assert np.diff(bootstrap_ci(many)) < np.diff(bootstrap_ci(few))
    s = summarise_runs([0.8, float("nan"), 0.9, 0.85])
    assert s["n"] == 3 and s["mean"] == pytest.approx(0.85)


def test_the_grid_makes_every_setting_for_every_seed():
    spec = SweepSpec(config="tiny", seeds=[0, 1], grid=parse_grid(["lr=1e-4,3e-4",
                                                                  "double_dqn=true,false"]))
    trials = spec.trials()
    assert len(trials) == 8 and len({t["name"] for t in trials}) == 8
    assert "seed=1" in trials[1]["overrides"] and "threads=1" in trials[0]["overrides"]
    with pytest.raises(ValueError, match="key=v1,v2"):
        parse_grid(["lr"])
    with pytest.raises(ValueError, match="gamma must be a number in"):
        SweepSpec(config="tiny", seeds=[0], grid={"gamma": [2.0]}).check()


def test_a_bad_grid_is_refused_before_anything_is_written(tmp_path, capsys):
    assert main(["sweep", "--config", "tiny", "--seeds", "0", "--grid", "gamma=3",
                 "--out", str(tmp_path / "sw")]) == 2
    assert "gamma must be" in capsys.readouterr().err
    assert not (tmp_path / "sw").exists()


def test_a_two_trial_sweep_runs_resumes_and_reports(tmp_path, capsys):
    pytest.importorskip("ray", reason="the sweep extra (pip install -e '.[sweep]') is not "
                        "installed; .ci/run installs it")
    out = tmp_path / "sw"
    argv = ["sweep", "--config", "tiny", "--seeds", "0,1", "--out", str(out),
            "--judged-episodes", "2", *TINY]
    assert main(argv) == 0
    data = json.loads((out / "sweep.json").read_text())
    assert [t["seed"] for t in data["trials"]] == [0, 1]
    for t in data["trials"]:
        assert {"success_rate", "failure_rate", "spl"} <= set(t["kept"]) and t["final"]
        assert (tmp_path / "sw" / "trials" / f"base-seed{t['seed']}" / "summary.json").exists()
    agg = data["aggregate"]["base"]["kept_success_rate"]
    assert agg["n"] == 2 and set(agg) == {"n", "mean", "iqm", "ci95"}
    assert (out / "results.md").read_text().startswith("| setting | runs |")
    # resume: a finished trial is not run again, an unfinished one continues
    done = out / "trials" / "base-seed0" / "episodes.csv"
    before = done.read_text()
    unfinished = out / "trials" / "base-seed1"
    (unfinished / "summary.json").unlink()
    (unfinished / "judged.json").unlink()
    assert main(["sweep", "--config", "tiny", "--out", str(out), "--resume"]) == 0
    assert done.read_text() == before
    assert (unfinished / "summary.json").exists()
    assert main(argv) == 2  # the same folder without --resume is refused
    capsys.readouterr()
    assert main(["report", str(out)]) == 0
    assert (out / "figures" / "learning_curves.png").stat().st_size > 5_000


def test_a_dead_cluster_address_is_one_line_and_writes_nothing(tmp_path, capsys):
    """Ray itself retries a dead ``--address`` for minutes, then blames authentication."""
    pytest.importorskip("ray", reason="the sweep extra (pip install -e '.[sweep]') is not "
                        "installed; .ci/run installs it")
    import socket

    with socket.socket() as s:  # a port on which nothing listens once it is closed
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "sw"
    assert main(["sweep", "--config", "tiny", "--seeds", "0", "--out", str(out),
                 "--address", f"127.0.0.1:{port}"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"no Ray cluster answers at --address 127.0.0.1:{port}" \
        in err and "ray start --head" in err, err
    assert not out.exists()
    assert main(["sweep", "--config", "tiny", "--seeds", "0", "--out", str(out),
                 "--address", "nowhere"]) == 2
    assert "--address must be auto or HOST:PORT" in capsys.readouterr().err


def test_sigterm_stops_a_sweep_as_ctrl_c_does():
    import os
    import signal
    import time

    from uavdqn.sweep.tune import terminate_as_interrupt

    before = signal.getsignal(signal.SIGTERM)
    # Python's own Ctrl-C handler (an earlier test's Ray may have left its own in place; in a
    # sweep, Ray Tune's handler is the one the SIGINT reaches)
    ctrl_c = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt), terminate_as_interrupt():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)  # the handler interrupts this
    finally:
        signal.signal(signal.SIGINT, ctrl_c)
    assert signal.getsignal(signal.SIGTERM) is before

"""Threads: importing the package starts no thread; a fork survives, before and after flying;
UAVDQN_THREADS caps torch and Numba once an agent is built; a bad UAVDQN_THREADS is a one-line
error."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest


def _run(code: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, **env}, timeout=600)


def test_uavdqn_threads_caps_torch_imported_after_the_package():
    """UAVDQN_THREADS reaches PyTorch too, though torch is imported after the package (as in
    ``uavdqn evaluate``): several processes sharing the cores then do not oversubscribe them."""
    code = ("import uavdqn, torch\n"
            "from uavdqn.dqn.agent import DQNAgent\n"
            "from uavdqn.dqn.config import TrainConfig\n"
            "DQNAgent(TrainConfig(), 9, (42, 42))\n"
            "import numba\n"
            "print(torch.get_num_threads(), numba.get_num_threads())\n")
    out = _run(code, UAVDQN_THREADS="1")
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-2:] == ["1", "1"], out.stdout


def test_import_starts_no_thread_pool():
    code = ("import uavdqn, sys\n"
            "from numba.np.ufunc import parallel\n"
            "print(parallel._is_initialized)\n")
    out = _run(code)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-1] == "False", out.stdout


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork on this platform")
def test_a_forked_child_flies_after_import():
    """The issue's reproduction: Gymnasium's async vector env forks after ``import uavdqn``."""
    code = ("import gymnasium as gym, uavdqn\n"
            "envs = gym.make_vec('uavdqn/TinyCity-v0', num_envs=2, vectorization_mode='async',"
            " vector_kwargs={'context': 'fork'}, width=42, height=42)\n"
            "obs, _ = envs.reset(seed=0)\n"
            "obs, reward, *_ = envs.step([1, 1])\n"
            "envs.close()\n"
            "print(obs.shape, reward.tolist())\n")
    out = _run(code)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("(2, 42, 42, 1) [1.0, 1.0]"), out.stdout


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork on this platform")
def test_a_forked_child_flies_after_the_parent_flew_and_chose_threads():
    """Forking after the parent ran the parallel renderer: GNU OpenMP, Numba's default layer
    where installed, kills such children; the layer the package picks does not."""
    code = ("import multiprocessing as mp, gymnasium as gym, numba, uavdqn\n"
            "def fly(seed):\n"
            "    env = gym.make('uavdqn/TinyCity-v0', width=42, height=42)\n"
            "    env.reset(seed=seed)\n"
            "    return float(env.step(1)[1])\n"
            "uavdqn.configure_threads(2)\n"
            "fly(0)\n"
            "with mp.get_context('fork').Pool(2) as pool:\n"
            "    print(numba.threading_layer(), pool.map(fly, [1, 2]))\n")
    out = _run(code)
    assert out.returncode == 0, out.stderr
    layer, rewards = out.stdout.strip().split(" ", 1)
    assert layer != "omp" and rewards == "[1.0, 1.0]", out.stdout


def test_a_threading_layer_the_user_chose_is_kept():
    out = _run("import uavdqn, numba; print(numba.config.THREADING_LAYER)",
               NUMBA_THREADING_LAYER="workqueue")
    assert out.stdout.split()[-1] == "workqueue", out.stderr
    out = _run("import numba; numba.config.THREADING_LAYER = 'safe'\n"
               "import uavdqn; print(numba.config.THREADING_LAYER)")
    assert out.stdout.split()[-1] == "safe", out.stderr


def test_a_bad_uavdqn_threads_is_a_one_line_error():
    out = _run("from uavdqn.cli import main; raise SystemExit(main(['envs']))",
               UAVDQN_THREADS="abc")
    assert out.returncode == 2
    assert out.stderr.strip() == "uavdqn: error: UAVDQN_THREADS must be an integer, got 'abc'"

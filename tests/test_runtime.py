"""Threads: importing the package configures nothing and survives a fork; UAVDQN_THREADS caps
torch and Numba once an agent is built; a bad UAVDQN_THREADS is a one-line error."""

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


def test_a_bad_uavdqn_threads_is_a_one_line_error():
    out = _run("from uavdqn.cli import main; raise SystemExit(main(['envs']))",
               UAVDQN_THREADS="abc")
    assert out.returncode == 2
    assert out.stderr.strip() == "uavdqn: error: UAVDQN_THREADS must be an integer, got 'abc'"

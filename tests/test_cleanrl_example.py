"""Someone else's algorithm on our env: the CleanRL-style DQN example learns the tiny city."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "cleanrl_dqn_tinycity.py"


def _example():
    spec = importlib.util.spec_from_file_location("cleanrl_dqn_tinycity", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while it loads
    spec.loader.exec_module(module)
    return module


def test_the_cleanrl_style_dqn_learns_the_tiny_city():
    """20,000 steps with its defaults (Huber loss, 3-step returns, jittered starts): at least
    50% greedy success on 20 episodes from jittered starts (measured: 100%, 70%, 70% on seeds
    1, 2 and 3; a network that learned nothing reaches none)."""
    example = _example()
    assert example.main(example.parse_args(["--seed", "2"])) >= 0.5


def test_its_arguments_parse_like_cleanrls():
    example = _example()
    args = example.parse_args(["--loss", "mse", "--n-step", "1", "--total-timesteps", "500"])
    assert (args.loss, args.n_step, args.total_timesteps) == ("mse", 1, 500)

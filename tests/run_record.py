"""What two training runs must share to count as the same run: the weights of a checkpoint and
the episode log without its wall-clock column; and two flights: every observation, reward and
info. Only for tests."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def checkpoint_weights(run: Path, name: str | None = None) -> dict[str, np.ndarray]:
    """The network weights of checkpoint ``name`` of ``run`` (its latest when None)."""
    from safetensors.numpy import load_file

    name = name or (run / "checkpoints" / "latest").read_text().strip()
    return load_file(str(run / "checkpoints" / name / "model.safetensors"))


def episode_rows(run: Path) -> list[dict[str, str]]:
    """The rows of ``run``'s ``episodes.csv`` without ``wall_time``."""
    return [{k: v for k, v in r.items() if k != "wall_time"}
            for r in csv.DictReader((run / "episodes.csv").open())]


def same_weights(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    """Whether two sets of weights hold the same tensors, bit for bit."""
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def assert_same(a, b) -> None:
    """Assert two flights' records equal, bit for bit, through nested dicts, tuples, lists and
    arrays (infos hold object arrays of names)."""
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            assert_same(a[k], b[k])
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert_same(x, y)
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b)
    else:
        assert a == b

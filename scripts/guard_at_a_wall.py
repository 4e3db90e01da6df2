"""How often gusts push a UAV that the collision guard holds at a wall into it.

Flies the flights of ``tests/test_prevention.py`` (its wall city and its helper, so that this
figure and the test measure the same thing): 150 seeded starts 10-50 m in front of a long wall,
``forward`` held for 40 steps (20 s), the guard keeping D metres, in gusts of S m/s. Prints, per
(D, S), how many flights touched the wall and the median gap the others were left with
(the figures, and the first guard's on the same flights: docs/flight-model.md).

Usage: python scripts/guard_at_a_wall.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from test_prevention import _held_at_the_wall
from uavdqn.runtime import configure_threads

#: The (kept distance D in m, gust strength S in m/s) pairs flown.
CASES = ((1.0, 2.0), (1.5, 2.0), (3.0, 2.0), (1.5, 1.0))


def main() -> None:
    """Fly the 150 starts for each case and print the counts."""
    configure_threads(1)
    rng = np.random.default_rng(12345)
    starts = [(rng.uniform(10, 50), rng.uniform(30, 70), rng.uniform(-0.3, 0.3))
              for _ in range(150)]
    for keep, gusts in CASES:
        flown = [_held_at_the_wall(keep, gusts, x, y, yaw, 1000 + k)
                 for k, (x, y, yaw) in enumerate(starts)]
        gaps = [gap for touched, gap in flown if not touched]
        print(f"keep {keep:g} m, gusts {gusts:g} m/s: {sum(t for t, _ in flown)} of "
              f"{len(flown)} touched the wall; median gap left {np.median(gaps):.2f} m")


if __name__ == "__main__":
    main()

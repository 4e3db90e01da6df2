"""Regenerate the shipped ``paper`` city file from the generator (run once; the file is kept).

Usage: python scripts/make_presets.py [--seed 7]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from uavdqn.world.generator import PAPER_SPEC, generate_city
from uavdqn.world.planner import shortest_path

OUT = Path(__file__).resolve().parents[1] / "src" / "uavdqn" / "world" / "data" / "paper.json"


def main() -> None:
    """Generate, report and save the paper city."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    city = generate_city(PAPER_SPEC, seed=args.seed, name="paper")
    path = shortest_path(city)
    print(f"{len(city.buildings)} buildings, {len(city.trees)} trees; start {city.start.position} "
          f"-> destination {city.destination.position}; straight {city.start_to_destination:.1f} m,"
          f" planner {path.length:.1f} m")
    city.save(OUT)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()

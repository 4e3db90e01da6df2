"""Write a set of city files in the styles the random difficulties do not make (``downtown``,
``forest``, ``walls``; see ``uavdqn.world.generator.STYLES``), for judging a pilot's robustness
to layout style with ``uavdqn evaluate AGENT --cities DIR``.

Seeds start at 90,000, far from every seed training or evaluation draws cities from, so no
file is a city an agent trained on. Usage:

    python scripts/make_style_cities.py --out cities/styles [--per-style 10]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from uavdqn.world.generator import STYLES, generate_city

FIRST_SEED = 90_000


def main() -> None:
    """Generate ``--per-style`` cities of each style into ``--out``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--per-style", type=int, default=10, help="cities per style")
    args = parser.parse_args()
    out = Path(args.out)
    for style in STYLES:
        for k in range(args.per_style):
            seed = FIRST_SEED + k
            generate_city(style, seed=seed).save(out / f"{style}-{seed}.json")
    print(f"wrote {len(STYLES) * args.per_style} cities to {out}")


if __name__ == "__main__":
    main()

"""Argument types and parsers that several ``uavdqn`` commands share."""

from __future__ import annotations

import argparse
from pathlib import Path


def city_arg(value: str, seed: int | None = None):
    from uavdqn.world import resolve_city

    return resolve_city(value, seed=seed)


def cities_arg(pattern: str) -> list[tuple[str, object]]:
    """(name, City) of each city file in a folder (``*.json``) or matching a glob pattern."""
    import glob

    from uavdqn.world import City

    root = Path(pattern)
    paths = sorted(root.glob("*.json")) if root.is_dir() else \
        sorted(Path(p) for p in glob.glob(pattern))
    if not paths:
        raise ValueError(f"--cities {pattern!r}: no city files there (give a folder of .json "
                         "files or a glob such as 'cities/*.json')")
    return [(p.name, City.load(p)) for p in paths]


def count(text: str) -> int:
    """An argparse type: a whole number >= 1 (``--episodes 0`` is refused at parse time)."""
    value = whole_number(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def seed_int(text: str) -> int:
    """An argparse type: a whole number >= 0 (seeds, ensemble sizes)."""
    value = whole_number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more, got {value}")
    return value


def seed_list(text: str) -> list[int]:
    """An argparse type: comma-separated distinct seeds, each a whole number >= 0."""
    parts = [p.strip() for p in text.split(",")]
    seeds = []
    for p in parts:
        if not p.isdigit():
            raise argparse.ArgumentTypeError(
                f"{text!r}: each seed must be a whole number >= 0, comma-separated (got {p!r})")
        seeds.append(int(p))
    if len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"{text!r}: a seed is given twice; each trial needs "
                                         "its own seed")
    return seeds


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be greater than 0, got {text}")
    return value


def whole_number(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None


def parse_env_options(items: list[str]) -> dict:
    """``KEY=VALUE`` environment options (values parsed as YAML, numbers by the option's type)
    as a dict; an unknown option is refused with the list of valid ones."""

    from uavdqn.dqn.config import coerce_value, parse_key_values
    from uavdqn.envs.config import EnvConfig

    valid = EnvConfig.options()
    options = parse_key_values(items, label="--set")
    for key in options:
        if key not in valid:
            raise ValueError(f"--set: {key!r} is not an environment option; valid options "
                             f"are {sorted(valid)}")
    return {k: coerce_value(valid[k], v) for k, v in options.items()}

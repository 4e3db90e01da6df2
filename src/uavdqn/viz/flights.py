"""The flights file (``uavdqn.flights/1``): what ``uavdqn fly`` records and ``uavdqn view``
draws, and the flights ``uavdqn evaluate`` keeps in a run folder.

A flights file is JSON: ``{"format": "uavdqn.flights/1", "env_id", "policy", "flights": [...]}``,
each flight a :class:`~uavdqn.viz.video.Flight` as a dict (``positions`` a list of [x, y, z],
``outcome``, ``steps``, ``path_length``) with its ``city`` (a city file's dict).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from uavdqn.fileio import atomic_write_text
from uavdqn.world import City, CityFormatError

#: The format tag of a flights file.
FLIGHTS_FORMAT = "uavdqn.flights/1"


def write_flights(path: str | Path, env_id: str, policy: str, flights: list) -> Path:
    """Write ``flights`` (:class:`~uavdqn.viz.video.Flight`) as a flights file, atomically."""
    path = Path(path)
    atomic_write_text(path, json.dumps({
        "format": FLIGHTS_FORMAT, "env_id": env_id, "policy": policy,
        "flights": [{**fl.to_dict(), "city": fl.city.to_dict()} for fl in flights]}))
    return path


def is_flights_file(path: Path) -> dict[str, Any] | None:
    """The parsed file when ``path`` is a flights file, None when it is another file.

    Raises:
        ValueError: a ``.json`` file that is not JSON.
    """
    if path.suffix != ".json" or not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a JSON file ({exc})") from None
    return data if isinstance(data, dict) and data.get("format") == FLIGHTS_FORMAT else None


def read_flights(path: Path, data: dict[str, Any], max_flights: int
                 ) -> tuple[City, list[dict], str]:
    """(city, flights in that city, title) of a flights file's ``data``, refused in one line
    when a field is missing or malformed."""
    try:
        flights = data["flights"]
        if not isinstance(flights, list) or not flights:
            raise ValueError("it holds no flights")
        city = City.from_dict(flights[0]["city"])
        same = [f for f in flights if f["city"] == flights[0]["city"]]
        for k, f in enumerate(same):
            positions = np.asarray(f["positions"], dtype=float)
            if positions.ndim != 2 or positions.shape[1] != 3 or len(positions) == 0:
                raise ValueError(f"flights[{k}].positions must be a list of [x, y, z]")
    except (KeyError, TypeError, IndexError) as exc:
        raise ValueError(f"{path}: not a valid {FLIGHTS_FORMAT} file (missing or malformed "
                         f"{exc})") from None
    except (ValueError, CityFormatError) as exc:
        raise ValueError(f"{path}: not a valid {FLIGHTS_FORMAT} file ({exc})") from None
    return city, same[:max_flights], f"{city.name}: {data.get('policy')} flights"


def run_flights(run_dir: Path, max_flights: int) -> tuple[City, list[dict], str]:
    """(city, flights, title) of a run folder of a fixed city: the flights of its last
    ``uavdqn evaluate`` (``eval_episodes.json``), or none yet."""
    from uavdqn.dqn.config import TrainConfig
    from uavdqn.envs import ENV_IDS
    from uavdqn.world.presets import resolve_city

    if not (run_dir / "config.yaml").exists():
        raise ValueError(f"{run_dir} is not a run folder (no config.yaml)")
    cfg = TrainConfig.load(str(run_dir / "config.yaml"))
    options = {**ENV_IDS.get(cfg.env_id, {}), **cfg.env_kwargs}
    if options.get("difficulty"):
        raise ValueError("this run flies a new random city every episode: record flights "
                         "with uavdqn fly and view the .flights.json file")
    city = resolve_city(options["city"] if isinstance(options.get("city"), str) else "paper")
    flights = []
    episodes = run_dir / "eval_episodes.json"
    if episodes.exists():
        data = json.loads(episodes.read_text())
        flights = [{"positions": p, "outcome": o}
                   for p, o in zip(data.get("trajectories", []), data.get("outcomes", []))]
    return city, flights[:max_flights], f"{run_dir.name}: evaluation flights"

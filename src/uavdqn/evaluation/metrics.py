"""Greedy evaluation: success, failure (collision) and timeout rates, steps, path length, path
length relative to the planner's shortest path, and SPL.

:func:`evaluate` flies a policy on fresh envs of one id through the shared rollout loop;
:func:`evaluate_cities` flies it on a list of city files (start and destination from each
file), the episodes spread over the files. A policy is either a function of the frame stacks
and goal vectors (a trained agent, :func:`uavdqn.dqn.loading.greedy_policy`) or an
:class:`EnvPolicy` that reads the envs themselves (the baselines of
:mod:`uavdqn.evaluation.baselines`); both fly the same episodes for the same seed.

SPL is success weighted by path length (Anderson et al. 2018, "On evaluation of embodied
navigation agents"): the mean over episodes of ``S_i * l_i / max(p_i, l_i)``, where ``S_i`` is
1 for an episode that reached the destination, ``l_i`` the planner's shortest path from that
episode's start (the UAV's radius kept clear) and ``p_i`` the path flown.

The planner's lengths are kept (:func:`planned_length`): an evaluation seeded as an earlier
one flies from the same starts in the same cities (each of a training run's evaluations, the
candidates of a selection, the pilots of a benchmark), and plans none of them again.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import gymnasium as gym
import numpy as np

from uavdqn.envs.rollout import Rollout
from uavdqn.sim.actions import ACTION_NAMES
from uavdqn.world.city import City
from uavdqn.world.planner import shortest_path

#: How many planner lengths :func:`planned_length` keeps (the least recently used go first).
PLANNED_KEPT = 1024
_planned: OrderedDict[tuple, float] = OrderedDict()
_planned_lock = threading.Lock()  # evaluations may run in threads (the search runs outside it)


def geometry_key(city: City) -> tuple:
    """What the planner's answer depends on besides the start: the map and the destination
    (equal for equal cities, whatever objects hold them)."""
    return city.size, city.buildings, city.trees, city.destination.position


def planned_length(city: City, radius: float, start: Sequence[float] | None = None) -> float:
    """The planner's shortest path length (:func:`~uavdqn.world.planner.shortest_path`) for
    a UAV of ``radius`` from ``start`` (default the city's) to the destination, kept for the
    next call with an equal city, radius and start."""
    start = tuple(float(v) for v in (city.start.position if start is None else start))
    here = (geometry_key(city), float(radius), start)
    with _planned_lock:
        length = _planned.get(here)
        if length is not None:
            _planned.move_to_end(here)
            return length
    length = shortest_path(city, radius, start=np.array(start)).length
    with _planned_lock:
        _planned[here] = length
        if len(_planned) > PLANNED_KEPT:
            _planned.popitem(last=False)
    return length


#: A policy maps (frame stacks (N, stack, H, W), goal vectors or None) to N actions.
Policy = Callable[[np.ndarray, np.ndarray | None], np.ndarray]


class EnvPolicy:
    """A policy that needs the envs (the planner's autopilot, random actions): :meth:`bind` is
    called with the vector env before the first step, :meth:`act` with each step's info."""

    def bind(self, envs: gym.vector.VectorEnv, seed: int) -> None:
        """Start on these envs (``seed``: the evaluation's first seed)."""

    def act(self, info: dict[str, Any]) -> np.ndarray:
        """N actions from the envs' state and the last (batched) info."""
        raise NotImplementedError


@dataclass
class EvalResult:
    """Outcome of an evaluation over ``episodes`` episodes."""

    episodes: int
    success_rate: float
    failure_rate: float
    timeout_rate: float
    mean_steps: float
    mean_path_length: float
    path_ratio: float
    """Mean over successful episodes of flown length / planner's shortest path from the city's
    start pose."""
    collided_with: dict[str, int] = field(default_factory=dict)
    collision_actions: dict[str, int] = field(default_factory=dict)
    """How many collisions each action led into (e.g. ``left``: a sidestep the forward camera
    could not see)."""
    outcomes: list[str] = field(default_factory=list)
    flights: list[dict] = field(default_factory=list, repr=False)
    """One record per episode, in the order of ``outcomes``: ``outcome``, ``steps``,
    ``path_length`` and ``shortest`` (m), ``collided_with`` and ``fatal_action`` (null unless
    it collided) and ``city`` (the index of the flown city file, null for generated cities)."""
    trajectories: list[list[list[float]]] = field(default_factory=list, repr=False)
    spl: float = float("nan")
    """Success weighted by path length, against the planner's shortest path from each
    episode's own start (nan when no episode had a reachable destination)."""

    def to_dict(self, trajectories: bool = False) -> dict:
        """JSON-ready dict (trajectories only when asked); NaN becomes None (JSON null)."""
        d = asdict(self)
        if not trajectories:
            d.pop("trajectories")
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in d.items()}


@dataclass
class Episode:
    """One evaluated episode."""

    outcome: str
    steps: int
    length: float
    """Path flown (m)."""
    nominal_ratio: float | None
    """Flown length / shortest path from the city's start pose (successes only)."""
    shortest: float
    """The planner's shortest path from this episode's start (inf if unreachable)."""
    collided_with: str | None = None
    fatal_action: str | None = None
    trajectory: list[list[float]] | None = None
    city: int | None = None
    """Index of the city file flown (:func:`evaluate_cities`), None for generated cities."""

    def flight(self) -> dict:
        """The JSON-ready record of this episode in :attr:`EvalResult.flights`."""
        return {"outcome": self.outcome, "steps": self.steps, "path_length": self.length,
                "shortest": self.shortest if math.isfinite(self.shortest) else None,
                "collided_with": self.collided_with, "fatal_action": self.fatal_action,
                "city": self.city}


def rank_key(success_rate: float, failure_rate: float) -> tuple[float, float]:
    """How evaluations are ranked (the larger key is the better agent): success rate first,
    then fewer collisions. Used for ``checkpoints/best``, the candidates and the selection."""
    return (float(success_rate), -float(failure_rate))


def best_first(rows: list[dict]) -> list[dict]:
    """Evaluation rows (with ``success_rate`` and ``failure_rate``) from best to worst by
    :func:`rank_key`; rows that tie keep their order, so the earlier agent wins a tie."""
    return sorted(rows, key=lambda r: rank_key(r["success_rate"], r["failure_rate"]),
                  reverse=True)


def evaluate(policy: Policy | EnvPolicy, env_id: str, episodes: int = 100, num_envs: int = 4,
             seed: int = 10_000, frame_stack: int = 4, env_kwargs: dict | None = None,
             record: bool = False) -> EvalResult:
    """Run ``episodes`` greedy episodes of ``policy`` on fresh envs and summarise them.

    Every sub-env plays the same number of episodes (no bias towards short ones); seeds start at
    ``seed``, away from training seeds, so random-city evaluations use unseen cities.
    """
    return summarise(fly(policy, env_id, episodes, num_envs, seed, frame_stack, env_kwargs,
                         record))


def evaluate_cities(policy: Policy | EnvPolicy, env_id: str, cities: Sequence[City],
                    episodes: int, num_envs: int = 4, seed: int = 10_000, frame_stack: int = 4,
                    env_kwargs: dict | None = None, record: bool = False) -> EvalResult:
    """Fly ``episodes`` episodes spread over ``cities`` (the first ``episodes % len(cities)``
    cities get one more), each from the file's start to its destination, and summarise them
    together. City k's envs are seeded from ``seed + 1000 * k``."""
    if not cities:
        raise ValueError("no cities to fly")
    records: list[Episode] = []
    base = {**(env_kwargs or {}), "difficulty": None, "route": "fixed"}
    for k, city in enumerate(cities):
        share = episodes // len(cities) + (1 if k < episodes % len(cities) else 0)
        if share:
            flown = fly(policy, env_id, share, num_envs, seed + 1000 * k, frame_stack,
                        {**base, "city": city}, record)
            records += [replace(r, city=k) for r in flown]
    return summarise(records)


def fly(policy: Policy | EnvPolicy, env_id: str, episodes: int, num_envs: int, seed: int,
        frame_stack: int, env_kwargs: dict | None, record: bool) -> list[Episode]:
    """The episodes of :func:`evaluate`, in the order they ended."""
    num_envs = max(1, min(num_envs, episodes))
    per_env = [episodes // num_envs + (1 if i < episodes % num_envs else 0)
               for i in range(num_envs)]
    envs = gym.make_vec(env_id, num_envs=num_envs, **(env_kwargs or {}))
    radius = envs.unwrapped.config.flight.radius
    rollout = Rollout(envs, frame_stack)
    _, info = rollout.reset(seed=seed)
    if isinstance(policy, EnvPolicy):
        policy.bind(envs, seed)
    done_count = np.zeros(num_envs, dtype=int)
    records: list[Episode] = []
    trajs: list[list] = [[list(p)] for p in info["position"]]
    try:
        while (done_count < per_env).any():
            if isinstance(policy, EnvPolicy):
                actions = np.asarray(policy.act(info), dtype=np.int64)
            else:
                actions = np.asarray(policy(rollout.stacks, rollout.goals), dtype=np.int64)
            out = rollout.step(actions)
            info = out.info
            for i in range(num_envs):
                if not out.stepped[i]:
                    trajs[i] = [list(info["position"][i])]
                    continue
                if record:
                    trajs[i].append(list(info["position"][i]))
                if not out.done[i] or done_count[i] >= per_env[i]:
                    continue
                done_count[i] += 1
                records.append(_episode(out, i, envs.unwrapped.cities[i], trajs[i], record,
                                        radius))
    finally:
        envs.close()
    return records


def _episode(out, i: int, city: City, traj: list, record: bool, radius: float) -> Episode:
    """Sub-env i's ended episode (its city is still the episode's: the reset comes next); the
    planner's lengths come from :func:`planned_length`."""
    info = out.info
    outcome = out.outcome(i)
    length = float(info["path_length"][i])
    ratio = length / planned_length(city, 0.5) if outcome == "destination" else None
    shortest = planned_length(city, radius, traj[0])
    collision = outcome == "collision"
    return Episode(outcome=outcome, steps=int(info["steps"][i]), length=length,
                   nominal_ratio=ratio, shortest=shortest,
                   collided_with=info["collided_with"][i] if collision else None,
                   fatal_action=ACTION_NAMES[out.actions[i]] if collision else None,
                   trajectory=traj if record else None)


def summarise(records: Sequence[Episode]) -> EvalResult:
    """The :class:`EvalResult` of some episodes."""
    n = len(records)
    outcomes = [r.outcome for r in records]
    hits: dict[str, int] = {}
    fatal: dict[str, int] = {}
    for r in records:
        if r.outcome == "collision":
            hits[r.collided_with] = hits.get(r.collided_with, 0) + 1  # type: ignore[index]
            fatal[r.fatal_action] = fatal.get(r.fatal_action, 0) + 1  # type: ignore[index]
    ratios = [r.nominal_ratio for r in records if r.nominal_ratio is not None]
    scored = [r for r in records if math.isfinite(r.shortest)]
    spl = float(np.mean([(r.outcome == "destination") * r.shortest / max(r.length, r.shortest)
                         for r in scored])) if scored else float("nan")
    return EvalResult(
        episodes=n,
        success_rate=outcomes.count("destination") / n,
        failure_rate=outcomes.count("collision") / n,
        timeout_rate=outcomes.count("timeout") / n,
        mean_steps=float(np.mean([r.steps for r in records])),
        mean_path_length=float(np.mean([r.length for r in records])),
        path_ratio=float(np.mean(ratios)) if ratios else float("nan"),
        collided_with=hits, collision_actions=fatal, outcomes=outcomes,
        flights=[r.flight() for r in records],
        trajectories=[r.trajectory for r in records if r.trajectory is not None],
        spl=spl)

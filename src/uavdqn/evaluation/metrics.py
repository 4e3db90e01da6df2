"""Greedy evaluation: success, failure (collision) and timeout rates, steps, path length, and
path length relative to the planner's shortest path."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import gymnasium as gym
import numpy as np

from uavdqn.envs.rollout import Rollout
from uavdqn.sim.actions import ACTION_NAMES
from uavdqn.world.planner import shortest_path

#: A policy maps (frame stacks (N, stack, H, W), goal vectors or None) to N actions.
Policy = Callable[[np.ndarray, np.ndarray | None], np.ndarray]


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
    """Mean over successful episodes of flown length / planner's shortest path."""
    collided_with: dict[str, int] = field(default_factory=dict)
    collision_actions: dict[str, int] = field(default_factory=dict)
    """How many collisions each action led into (e.g. ``left``: a sidestep the forward camera
    could not see)."""
    outcomes: list[str] = field(default_factory=list)
    trajectories: list[list[list[float]]] = field(default_factory=list, repr=False)

    def to_dict(self, trajectories: bool = False) -> dict:
        """JSON-ready dict (trajectories only when asked)."""
        d = asdict(self)
        if not trajectories:
            d.pop("trajectories")
        return d


def rank_key(success_rate: float, failure_rate: float) -> tuple[float, float]:
    """How evaluations are ranked (the larger key is the better agent): success rate first,
    then fewer collisions. Used for ``checkpoints/best``, the candidates and the selection."""
    return (float(success_rate), -float(failure_rate))


def best_first(rows: list[dict]) -> list[dict]:
    """Evaluation rows (with ``success_rate`` and ``failure_rate``) from best to worst by
    :func:`rank_key`; rows that tie keep their order, so the earlier agent wins a tie."""
    return sorted(rows, key=lambda r: rank_key(r["success_rate"], r["failure_rate"]),
                  reverse=True)


def evaluate(policy: Policy, env_id: str, episodes: int = 100, num_envs: int = 4,
             seed: int = 10_000, frame_stack: int = 4, env_kwargs: dict | None = None,
             record: bool = False) -> EvalResult:
    """Run ``episodes`` greedy episodes of ``policy`` on fresh envs and summarise them.

    Every sub-env plays the same number of episodes (no bias towards short ones); seeds start at
    ``seed``, away from training seeds, so random-city evaluations use unseen cities.
    """
    num_envs = max(1, min(num_envs, episodes))
    per_env = [episodes // num_envs + (1 if i < episodes % num_envs else 0)
               for i in range(num_envs)]
    envs = gym.make_vec(env_id, num_envs=num_envs, **(env_kwargs or {}))
    rollout = Rollout(envs, frame_stack)
    _, info = rollout.reset(seed=seed)
    done_count = np.zeros(num_envs, dtype=int)
    outcomes, steps, lengths, ratios = [], [], [], []
    hits: dict[str, int] = {}
    fatal: dict[str, int] = {}
    trajs: list[list] = [[list(p)] for p in info["position"]]
    finished: list[list] = []
    planner_cache: dict[int, float] = {}
    while (done_count < per_env).any():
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
            outcome = out.outcome(i)
            outcomes.append(outcome)
            steps.append(int(info["steps"][i]))
            lengths.append(float(info["path_length"][i]))
            if outcome == "collision":
                key = info["collided_with"][i]
                hits[key] = hits.get(key, 0) + 1
                name = ACTION_NAMES[actions[i]]
                fatal[name] = fatal.get(name, 0) + 1
            if outcome == "destination":
                city = envs.unwrapped.cities[i]  # still this episode's city
                if id(city) not in planner_cache:
                    planner_cache[id(city)] = shortest_path(city).length
                ratios.append(lengths[-1] / planner_cache[id(city)])
            if record:
                finished.append(trajs[i])
    envs.close()
    n = len(outcomes)
    return EvalResult(
        episodes=n,
        success_rate=outcomes.count("destination") / n,
        failure_rate=outcomes.count("collision") / n,
        timeout_rate=outcomes.count("timeout") / n,
        mean_steps=float(np.mean(steps)),
        mean_path_length=float(np.mean(lengths)),
        path_ratio=float(np.mean(ratios)) if ratios else float("nan"),
        collided_with=hits, collision_actions=fatal, outcomes=outcomes, trajectories=finished)

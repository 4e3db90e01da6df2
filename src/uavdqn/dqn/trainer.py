"""The training loop: collect from the batched env, learn from replay, evaluate, log, save.

Read top to bottom, :func:`train` is the whole algorithm (in the spirit of CleanRL's
``dqn_atari.py``): epsilon-greedy actions for all N UAVs in one forward pass, one vector env
step, the transitions into the frame-deduplicating replay memory, ``gradient_steps`` updates
every ``train_frequency`` env steps after ``learning_starts``, target updates, greedy
evaluation every ``eval_interval`` steps on separate envs, and checkpoints; with
``select_top`` > 0, a second evaluation of the best few evaluated agents (and of the periodic
checkpoints) at the end (:mod:`uavdqn.dqn.selection`).

Outputs in the run folder: ``config.yaml``, ``episodes.csv`` (one row per training episode),
``evals.csv`` (one row per evaluation), TensorBoard scalars and the hyper-parameter table under
``tb/``, ``checkpoints/``, ``selection.json`` (with ``select_top``) and ``summary.json`` at the
end.
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import signal
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

import uavdqn  # noqa: F401  (registers the envs)
from uavdqn.dqn.agent import DQNAgent, FrameStacker
from uavdqn.dqn.checkpoint import (
    load_weights,
    read_state,
    resolve_checkpoint,
    restore_rngs,
    save_checkpoint,
)
from uavdqn.dqn.config import TrainConfig
from uavdqn.dqn.ensemble import EnsembleAgent, is_ensemble, load_ensemble
from uavdqn.dqn.replay import ReplayMemory
from uavdqn.dqn.selection import Selection, keep_candidate, select
from uavdqn.evaluation.metrics import EvalResult, evaluate, rank_key
from uavdqn.runtime import configure_threads
from uavdqn.world.city import atomic_write_text

EPISODE_FIELDS = ["wall_time", "env_step", "env", "return", "length", "outcome",
                  "collided_with", "path_length"]
EVAL_FIELDS = ["wall_time", "env_step", "success_rate", "failure_rate", "timeout_rate",
               "mean_steps", "mean_path_length", "path_ratio"]


@dataclass
class TrainResult:
    """What :func:`train` returns."""

    run_dir: Path
    global_step: int
    wall_time: float
    final_eval: EvalResult | None
    interrupted: bool
    stopped_early: bool = False
    """True when an evaluation reached ``stop_success_rate`` before ``total_steps``."""
    selection: Selection | None = None
    """The end-of-training selection of the kept agent (with ``select_top`` > 0)."""


def _linear(start: float, end: float, progress: float) -> float:
    """``start`` at progress 0, ``end`` at 1 and beyond, linear in between."""
    return end + (start - end) * (1.0 - min(1.0, max(0.0, progress)))


def linear_epsilon(cfg: TrainConfig, step: int) -> float:
    """Epsilon decays linearly from start to end over ``epsilon_fraction`` of training."""
    span = max(1.0, cfg.epsilon_fraction * cfg.total_steps)
    return _linear(cfg.epsilon_start, cfg.epsilon_end, step / span)


def linear_lr(cfg: TrainConfig, step: int) -> float:
    """Learning rate decays linearly from ``lr`` at ``learning_starts`` to
    ``lr * lr_final_fraction`` at ``total_steps``."""
    span = max(1.0, cfg.total_steps - cfg.learning_starts)
    return _linear(cfg.lr, cfg.lr * cfg.lr_final_fraction, (step - cfg.learning_starts) / span)


def _split(obs) -> tuple[np.ndarray, np.ndarray | None]:
    if isinstance(obs, dict):
        return obs["image"][..., 0], obs["goal"]
    return obs[..., 0], None


class _Interrupt:
    """Turns SIGINT/SIGTERM into a flag so the loop can save a checkpoint and stop cleanly."""

    def __init__(self) -> None:
        self.flag = False
        self._old: dict[int, Any] = {}

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            with contextlib.suppress(ValueError):  # not the main thread: no handler
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        self.flag = True

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


class _Logs:
    """CSV files (appended, flushed each row) and TensorBoard scalars."""

    def __init__(self, run_dir: Path, cfg: TrainConfig, resume: bool) -> None:
        self.episodes_file = (run_dir / "episodes.csv").open("a" if resume else "w", newline="")
        self.evals_file = (run_dir / "evals.csv").open("a" if resume else "w", newline="")
        self.episodes = csv.DictWriter(self.episodes_file, EPISODE_FIELDS)
        self.evals = csv.DictWriter(self.evals_file, EVAL_FIELDS)
        if not resume:
            self.episodes.writeheader()
            self.evals.writeheader()
        self.tb = None
        try:
            from torch.utils.tensorboard import SummaryWriter

            self.tb = SummaryWriter(str(run_dir / "tb"))
            if not resume:
                table = "|field|value|\n|-|-|\n" + "\n".join(
                    f"|{k}|{v}|" for k, v in cfg.to_dict().items())
                self.tb.add_text("hyperparameters", table)
        except ImportError:  # tensorboard is optional
            self.tb = None

    def scalar(self, tag: str, value: float, step: int) -> None:
        if self.tb is not None and value == value:  # skip NaN
            self.tb.add_scalar(tag, value, step)

    def close(self) -> None:
        self.episodes_file.close()
        self.evals_file.close()
        if self.tb is not None:
            self.tb.close()


def train(cfg: TrainConfig, run_dir: str | Path, resume: bool = False,
          progress: bool = True) -> TrainResult:
    """Train a DQN agent as configured; returns where the run was saved and how it ended.

    With ``resume`` the run folder's latest checkpoint restores the networks, the optimiser,
    the counters (the step counter continues) and the RNGs. The replay memory is not saved (it
    would be gigabytes), so a resumed run refills it for ``learning_starts`` steps first.
    """
    # Tiny second moments in Adam go denormal, which x86 computes ~10x slower: flush them to
    # zero while training, and give the process its IEEE behaviour back afterwards (other
    # code, hypothesis for one, relies on subnormal floats).
    torch.set_flush_denormal(True)
    try:
        return _train(cfg, Path(run_dir), resume, progress)
    finally:
        torch.set_flush_denormal(False)


def _train(cfg: TrainConfig, run_dir: Path, resume: bool, progress: bool) -> TrainResult:
    configure_threads(cfg.threads or None)
    device = ("cuda" if torch.cuda.is_available() else "cpu") if cfg.device == "auto" \
        else cfg.device
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    counters = {"global_step": 0, "episodes": 0, "wall_time": 0.0, "seed_offset": 0}
    state = None
    if resume:
        state = read_state(resolve_checkpoint(run_dir))
        counters.update({k: state[k] for k in counters if k in state})
    elif run_dir.exists() and (run_dir / "checkpoints").exists():
        raise FileExistsError(f"{run_dir} already holds a run; pass --resume to continue it or "
                              "choose another --out")
    run_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(run_dir / "config.yaml", cfg.to_yaml())

    envs = gym.make_vec(cfg.env_id, num_envs=cfg.num_envs, **cfg.env_kwargs)
    frame_shape = envs.single_observation_space["image"].shape[:2] \
        if isinstance(envs.single_observation_space, gym.spaces.Dict) \
        else envs.single_observation_space.shape[:2]
    goal_dim = 4 if isinstance(envs.single_observation_space, gym.spaces.Dict) else 0
    agent = DQNAgent(cfg, envs.single_action_space.n, frame_shape, goal_dim, device)
    if state is not None:
        load_weights(agent, resolve_checkpoint(run_dir))
        restore_rngs(state, rng)
    memory = ReplayMemory(cfg.buffer_size, cfg.num_envs, frame_shape, cfg.frame_stack,
                          cfg.n_step, cfg.gamma, goal_dim, cfg.prioritized, cfg.per_alpha,
                          cfg.per_beta_start, seed=int(rng.integers(2**31)))
    logs = _Logs(run_dir, cfg, resume)

    # a resumed run re-seeds its envs past the seeds already used
    env_seed = cfg.seed + 1000 * (counters["seed_offset"] + (1 if resume else 0))
    counters["seed_offset"] += 1 if resume else 0
    obs, info = envs.reset(seed=env_seed)
    frames, goals = _split(obs)
    memory.start(frames, goals)
    stacker = FrameStacker(cfg.num_envs, cfg.frame_stack, frame_shape)
    stacker.reset(np.arange(cfg.num_envs), frames)
    reset_step = np.zeros(cfg.num_envs, dtype=bool)
    ep_return = np.zeros(cfg.num_envs)
    recent: list[str] = []
    recent_returns: list[float] = []
    step0 = counters["global_step"]
    next_eval = _next_multiple(step0, cfg.eval_interval)
    next_ckpt = _next_multiple(step0, cfg.checkpoint_interval)
    next_target = _next_multiple(step0, cfg.target_update_interval)
    learn_debt = 0.0
    t_start = time.perf_counter()
    wall0 = counters["wall_time"]
    last = {"loss": math.nan, "q_mean": math.nan}
    final_eval = None
    last_eval: EvalResult | None = None
    best_key = tuple(state.get("best_key", ())) if state is not None else ()
    solved = False
    bar = _Progress(progress, cfg.total_steps, step0)

    def evaluate_now(step: int) -> EvalResult:
        """Evaluate, log, and keep the agent as ``checkpoints/best`` if it is the best yet."""
        nonlocal best_key, last_eval
        result = _evaluate_and_log(agent, cfg, logs, step, wall())
        last_eval = result
        key = rank_key(result.success_rate, result.failure_rate)
        counters["wall_time"] = wall()
        if not best_key or key > best_key:
            best_key = key
            save_checkpoint(run_dir, agent, counters, cfg.to_dict(), rng, name="best",
                            extra={"best_key": list(key), "eval": result.to_dict()})
        if cfg.select_top:
            keep_candidate(run_dir, agent, counters, cfg.to_dict(), rng, result,
                           cfg.select_top)
        return result

    def wall() -> float:
        return wall0 + time.perf_counter() - t_start

    with _Interrupt() as stop:
        while counters["global_step"] < cfg.total_steps and not stop.flag and not solved:
            step = counters["global_step"]
            eps = linear_epsilon(cfg, step)
            if step - step0 < cfg.learning_starts and state is None:
                actions = rng.integers(0, agent.n_actions, cfg.num_envs)
            else:
                actions = agent.act(stacker.frames, goals, eps, rng)
            obs, rewards, term, trunc, info = envs.step(actions)
            frames, goals = _split(obs)
            memory.add(actions, rewards, term, trunc, frames, goals, reset_step)
            idx = np.arange(cfg.num_envs)
            stacker.reset(idx[reset_step], frames[reset_step])
            stacker.push(idx[~reset_step], frames[~reset_step])
            stepped = ~reset_step
            ep_return[reset_step] = 0.0
            ep_return[stepped] += rewards[stepped]
            done = (term | trunc) & stepped
            for i in np.flatnonzero(done):
                outcome = info["event"][i] if term[i] else "timeout"
                logs.episodes.writerow({
                    "wall_time": round(wall(), 3), "env_step": step + int(stepped.sum()),
                    "env": int(i), "return": float(ep_return[i]),
                    "length": int(info["steps"][i]), "outcome": outcome,
                    "collided_with": info["collided_with"][i] or "",
                    "path_length": round(float(info["path_length"][i]), 2)})
                counters["episodes"] += 1
                recent.append(outcome)
                recent_returns.append(float(ep_return[i]))
            if done.any():
                logs.episodes_file.flush()
                recent, recent_returns = recent[-100:], recent_returns[-100:]
            reset_step = term | trunc
            counters["global_step"] = step = step + int(stepped.sum())
            lr = linear_lr(cfg, step)

            if step - step0 >= cfg.learning_starts:
                learn_debt += int(stepped.sum()) * cfg.gradient_steps / cfg.train_frequency
                if memory.prioritized:
                    memory.beta = _linear(cfg.per_beta_start, 1.0, step / cfg.total_steps)
                if learn_debt >= 1.0:
                    agent.set_lr(lr)
                while learn_debt >= 1.0:
                    batch = memory.sample(cfg.batch_size)
                    out = agent.learn(batch)
                    memory.update_priorities(batch.index, out["td_error"])
                    last = out
                    learn_debt -= 1.0
                if cfg.tau >= 1.0 and step >= next_target:
                    agent.sync_target()
                    next_target = _next_multiple(step, cfg.target_update_interval)
            if done.any() or step % 1000 < cfg.num_envs:
                sr = recent.count("destination") / len(recent) if recent else math.nan
                sps = (step - step0) / max(1e-9, time.perf_counter() - t_start)
                for tag, value in (("train/success_rate", sr),
                                   ("train/collision_rate", recent.count("collision") / len(recent)
                                    if recent else math.nan),
                                   ("train/timeout_rate", recent.count("timeout") / len(recent)
                                    if recent else math.nan),
                                   ("train/return", float(np.mean(recent_returns))
                                    if recent_returns else math.nan),
                                   ("train/epsilon", eps), ("train/lr", lr),
                                   ("train/loss", last["loss"]),
                                   ("train/q_mean", last["q_mean"]), ("perf/steps_per_s", sps)):
                    logs.scalar(tag, value, step)
                bar.update(step, eps, sr, float(np.mean(recent_returns)) if recent_returns
                           else math.nan, sps)
            if cfg.eval_interval and step >= next_eval and step < cfg.total_steps:
                result = evaluate_now(step)
                next_eval = _next_multiple(step, cfg.eval_interval)
                solved = 0 < cfg.stop_success_rate <= result.success_rate
            if step >= next_ckpt and step < cfg.total_steps and not solved:
                counters["wall_time"] = wall()
                save_checkpoint(run_dir, agent, counters, cfg.to_dict(), rng)
                next_ckpt = _next_multiple(step, cfg.checkpoint_interval)
        interrupted = stop.flag
    bar.close()
    counters["wall_time"] = wall()
    save_checkpoint(run_dir, agent, counters, cfg.to_dict(), rng,
                    extra={"best_key": list(best_key)})
    if solved:
        final_eval = last_eval  # the evaluation that stopped the run: no need to repeat it
    elif not interrupted:
        final_eval = evaluate_now(counters["global_step"])
    logs.close()
    envs.close()
    selection = select(run_dir, cfg.select_episodes, ensemble=cfg.select_ensemble) \
        if cfg.select_top and not interrupted else None
    summary = {"global_step": counters["global_step"], "episodes": counters["episodes"],
               "wall_time_s": round(counters["wall_time"], 1), "interrupted": interrupted,
               "stopped_early": solved,
               "final_eval": final_eval.to_dict() if final_eval else None,
               "selection": selection.to_dict() if selection else None}
    atomic_write_text(run_dir / "summary.json", json.dumps(summary, indent=1))
    return TrainResult(run_dir, counters["global_step"], counters["wall_time"], final_eval,
                       interrupted, solved, selection)


def _next_multiple(step: int, every: int) -> int:
    return (step // every + 1) * every if every else 1 << 62


def greedy_policy(agent: DQNAgent | EnsembleAgent):
    """A policy function for :func:`uavdqn.evaluation.metrics.evaluate`."""
    def policy(frames: np.ndarray, goal: np.ndarray | None) -> np.ndarray:
        return agent.judged_q_values(frames, goal).argmax(axis=1)
    return policy


def judged_env_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """Options of the envs an agent of this config is judged on (its evaluation envs)."""
    return {**cfg.env_kwargs, **cfg.eval_env_kwargs}


def _evaluate_and_log(agent: DQNAgent, cfg: TrainConfig, logs: _Logs, step: int,
                      wall: float) -> EvalResult:
    result = evaluate(greedy_policy(agent), cfg.env_id, cfg.eval_episodes, cfg.eval_envs,
                      seed=10_000 + cfg.seed, frame_stack=cfg.frame_stack,
                      env_kwargs=judged_env_kwargs(cfg))
    row = {"wall_time": round(wall, 3), "env_step": step,
           **{k: getattr(result, k) for k in EVAL_FIELDS[2:]}}
    logs.evals.writerow(row)
    logs.evals_file.flush()
    for k in EVAL_FIELDS[2:]:
        logs.scalar(f"eval/{k}", float(getattr(result, k)), step)
    return result


class _Progress:
    """A rich progress bar (or nothing)."""

    def __init__(self, enabled: bool, total: int, start: int) -> None:
        self.bar = None
        if not enabled:
            return
        try:
            from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
        except ImportError:
            return
        self.bar = Progress(TextColumn("[bold]train"), BarColumn(),
                            TextColumn("{task.completed:,}/{task.total:,} steps"),
                            TextColumn("{task.fields[info]}"), TimeRemainingColumn())
        self.bar.start()
        self.task = self.bar.add_task("train", total=total, completed=start, info="")

    def update(self, step: int, eps: float, success: float, ret: float, sps: float) -> None:
        if self.bar is not None:
            self.bar.update(self.task, completed=step,
                            info=f"{sps:,.0f} steps/s  eps {eps:.2f}  success {success:.0%}  "
                                 f"return {ret:.1f}")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def load_agent(path: str | Path, device: str = "cpu"
               ) -> tuple[DQNAgent | EnsembleAgent, TrainConfig, Path]:
    """The trained agent of a run folder (latest checkpoint), a checkpoint folder or an
    ensemble folder (:mod:`uavdqn.dqn.ensemble`).

    Returns (agent, its config, the checkpoint folder). Refuses, with
    :class:`~uavdqn.dqn.checkpoint.CheckpointError`, anything that is not a valid checkpoint.
    """
    if is_ensemble(path):
        return load_ensemble(path, device)
    ckpt = resolve_checkpoint(path)
    state = read_state(ckpt)
    cfg = TrainConfig.from_dict(state["config"], where=str(ckpt / "state.json"))
    env = gym.make(cfg.env_id, **cfg.env_kwargs)
    space = env.observation_space
    env.close()
    image = space["image"] if isinstance(space, gym.spaces.Dict) else space
    goal_dim = 4 if isinstance(space, gym.spaces.Dict) else 0
    agent = DQNAgent(cfg, 9, image.shape[:2], goal_dim, device)
    load_weights(agent, ckpt, optimizer=False)
    return agent, cfg, ckpt

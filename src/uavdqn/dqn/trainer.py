"""The training loop: collect from the batched env, learn from replay, evaluate, log, save.

Read top to bottom, :func:`train` is the whole algorithm (in the spirit of CleanRL's
``dqn_atari.py``): epsilon-greedy actions for all N UAVs in one forward pass, one step of the
rollout (:class:`~uavdqn.envs.rollout.Rollout`: the vector env, frame stacks, goal vectors),
the transitions into the frame-deduplicating replay memory, ``gradient_steps`` updates every
``train_frequency`` env steps after ``learning_starts``, hard target updates, greedy evaluation
every ``eval_interval`` steps on separate envs, and checkpoints; with ``select_top`` > 0, a
second evaluation of the best few evaluated agents (and of the periodic checkpoints) at the end
(:mod:`uavdqn.dqn.selection`). With ``algorithm: pqn`` the replay memory is the rollout just
flown (:mod:`uavdqn.dqn.pqn`): every ``rollout_steps`` steps the agent fits its Q(lambda)
returns for ``update_epochs`` passes of ``minibatches`` minibatches, with no target network.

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
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from uavdqn.dqn.agent import DQNAgent
from uavdqn.dqn.checkpoint import (
    CheckpointWriter,
    TrainingDivergedError,
    check_finite,
    load_weights,
    read_state,
    resolve_checkpoint,
    restore_rngs,
)
from uavdqn.dqn.config import ConfigError, TrainConfig
from uavdqn.dqn.loading import greedy_policy, judged_env_kwargs
from uavdqn.dqn.pqn import RolloutMemory
from uavdqn.dqn.replay import ReplayMemory
from uavdqn.dqn.rundir import clean_leftovers, has_checkpoint, lock_run, trim_logs
from uavdqn.dqn.selection import Selection, keep_candidate, select
from uavdqn.envs import register_envs
from uavdqn.envs.rollout import Rollout, RolloutStep
from uavdqn.evaluation.metrics import EvalResult, evaluate, rank_key
from uavdqn.evaluation.seeds import TRAINING_EVAL_SEED
from uavdqn.fileio import atomic_write_text
from uavdqn.runtime import configure_threads

#: Told each greedy evaluation: (env step, its result).
EvalHook = Callable[[int, EvalResult], None]

EPISODE_FIELDS = ["wall_time", "env_step", "env", "return", "length", "outcome",
                  "collided_with", "path_length"]
EVAL_FIELDS = ["wall_time", "env_step", "success_rate", "failure_rate", "timeout_rate",
               "mean_steps", "mean_path_length", "path_ratio", "spl"]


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


@dataclass
class Counters:
    """The run's counters, saved in every checkpoint and restored by ``--resume``."""

    global_step: int = 0
    """Environment steps (transitions) so far."""
    episodes: int = 0
    """Training episodes finished so far."""
    wall_time: float = 0.0
    """Seconds of training so far, over all sessions of the run."""
    seed_offset: int = 0
    """How many times the run was resumed (each resume seeds its envs afresh)."""

    def to_dict(self) -> dict[str, Any]:
        """The dict a checkpoint's ``state.json`` holds them in."""
        return asdict(self)


@dataclass
class RunState:
    """What changes as the loop runs, beside the networks and the replay memory."""

    counters: Counters
    step0: int
    """The step this session started at (0, or the resumed checkpoint's step)."""
    resumed: bool
    best_key: tuple = ()
    """Rank key (:func:`~uavdqn.evaluation.metrics.rank_key`) of the best evaluation so far."""
    last_eval: EvalResult | None = None
    solved: bool = False
    """An evaluation reached ``stop_success_rate``."""
    ep_return: np.ndarray = field(default_factory=lambda: np.zeros(0))
    recent: list[str] = field(default_factory=list)
    """Outcomes of the last 100 training episodes."""
    recent_returns: list[float] = field(default_factory=list)
    loss: float = math.nan
    q_mean: float = math.nan
    learn_debt: float = 0.0
    """Gradient steps owed (fractional: ``gradient_steps / train_frequency`` per env step)."""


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


def train(cfg: TrainConfig, run_dir: str | Path, resume: bool = False,
          progress: bool = True, on_eval: EvalHook | None = None) -> TrainResult:
    """Train a DQN agent as configured; returns where the run was saved and how it ended.

    With ``resume`` the run folder's latest checkpoint restores the networks, the optimiser,
    the counters (the step counter continues) and the RNGs. The replay memory is not saved (it
    would be gigabytes), so a resumed run refills it for ``learning_starts`` steps first.
    ``on_eval(step, result)`` is told each greedy evaluation (a sweep reports it to Ray Tune).
    """
    # Tiny second moments in Adam go denormal, which x86 computes ~10x slower: flush them to
    # zero while training, and give the process its IEEE behaviour back afterwards (other
    # code, hypothesis for one, relies on subnormal floats).
    torch.set_flush_denormal(True)
    try:
        return _train(cfg, Path(run_dir), resume, progress, on_eval)
    finally:
        torch.set_flush_denormal(False)


def _train(cfg: TrainConfig, run_dir: Path, resume: bool, progress: bool,
           on_eval: EvalHook | None) -> TrainResult:
    # Everything is checked (device, the run folder, env options, the checkpoint's fit) before
    # anything is created or replaced in the run folder.
    configure_threads(cfg.threads or None)
    register_envs()
    device = resolve_device(cfg.device)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    saved = _saved_state(run_dir, resume)
    counters = Counters(**{k: saved[k] for k in asdict(Counters()) if k in saved}) \
        if saved is not None else Counters()

    rollout = Rollout(gym.make_vec(cfg.env_id, num_envs=cfg.num_envs, **cfg.env_kwargs),
                      cfg.frame_stack)
    try:
        space = rollout.single_observation_space
        goal_dim = int(space["goal"].shape[0]) if isinstance(space, gym.spaces.Dict) else 0
        agent = DQNAgent(cfg, int(rollout.single_action_space.n), rollout.frame_shape, goal_dim,
                         device)
        if saved is not None:
            load_weights(agent, resolve_checkpoint(run_dir))
            restore_rngs(saved, rng)
            _refuse_finished(run_dir, saved, cfg.total_steps)
        memory: ReplayMemory | RolloutMemory
        if cfg.algorithm == "pqn":
            memory = RolloutMemory(cfg.rollout_steps, cfg.num_envs, cfg.frame_stack,
                                   rollout.frame_shape, goal_dim)
        else:
            memory = ReplayMemory(cfg.buffer_size, cfg.num_envs, rollout.frame_shape,
                                  cfg.frame_stack, cfg.n_step, cfg.gamma, goal_dim,
                                  cfg.prioritized, cfg.per_alpha, cfg.per_beta_start,
                                  seed=int(rng.integers(2**31)))
        run_dir.mkdir(parents=True, exist_ok=True)
        lock = lock_run(run_dir)
    except BaseException:
        rollout.close()
        raise
    try:
        clean_leftovers(run_dir)
        if saved is not None:
            trim_logs(run_dir, counters.global_step)
        atomic_write_text(run_dir / "config.yaml", cfg.to_yaml())
        writer = CheckpointWriter(run_dir, agent, cfg.to_dict(), rng)
        logs = _Logs(run_dir, cfg, saved is not None)
        try:
            # a resumed run re-seeds its envs past the seeds already used
            if resume:
                counters.seed_offset += 1
            frames, _ = rollout.reset(seed=cfg.seed + 1000 * counters.seed_offset)
            if isinstance(memory, ReplayMemory):
                memory.start(frames, rollout.goals)
            run = RunState(counters, step0=counters.global_step, resumed=saved is not None,
                           best_key=tuple(saved.get("best_key", ())) if saved else (),
                           ep_return=np.zeros(cfg.num_envs))
            loop = _Loop(cfg, agent, rollout, memory, writer, logs, run, rng, on_eval)
            interrupted = loop.run(progress)
            final_eval = loop.finish(interrupted)
        finally:
            logs.close()
        selection = select(run_dir, cfg.select_episodes, ensemble=cfg.select_ensemble) \
            if cfg.select_top and not interrupted else None
        summary = {"global_step": counters.global_step, "episodes": counters.episodes,
                   "wall_time_s": round(counters.wall_time, 1), "interrupted": interrupted,
                   "stopped_early": run.solved,
                   "final_eval": final_eval.to_dict() if final_eval else None,
                   "selection": selection.to_dict() if selection else None}
        atomic_write_text(run_dir / "summary.json", json.dumps(summary, indent=1))
    finally:
        rollout.close()
        lock.close()
    return TrainResult(run_dir, counters.global_step, counters.wall_time, final_eval,
                       interrupted, run.solved, selection)


def resolve_device(name: str) -> str:
    """The torch device of a config's ``device`` (``auto``: CUDA when there is one), refused
    with a one-line reason when it is not there."""
    if name == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    try:
        device = torch.device(name)
    except RuntimeError:
        raise ConfigError(f"device {name!r} is not a torch device; use cpu, cuda or auto") \
            from None
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"device {name!r} is not available on this machine (no CUDA GPU); "
                          "use device=cpu or device=auto")
    if device.type not in ("cpu", "cuda"):
        raise ConfigError(f"device {name!r} is not supported; use cpu, cuda or auto")
    return name


def _refuse_finished(run_dir: Path, state: dict[str, Any], total_steps: int) -> None:
    """A resume of a run that finished (its summary says so) with nothing left to train would
    only evaluate it again and log a second final row: refuse it, naming what to do instead.
    A run stopped at the end (during its final evaluation or selection) resumes to finish."""
    summary = run_dir / "summary.json"
    if state["global_step"] < total_steps or not summary.is_file():
        return
    try:
        finished = not json.loads(summary.read_text()).get("interrupted", True)
    except (OSError, ValueError, AttributeError):
        return
    if finished:
        raise ConfigError(f"{run_dir} has finished its {state['global_step']:,} steps: give "
                          f"total_steps=N with N > {total_steps} to train on, or use "
                          f"`uavdqn evaluate {run_dir}` or `uavdqn select {run_dir}`")


def _saved_state(run_dir: Path, resume: bool) -> dict[str, Any] | None:
    """The latest checkpoint's state when resuming; for a new run, a refusal if the folder
    already holds a run (one whose first checkpoint never completed may be started afresh)."""
    if resume:
        if not has_checkpoint(run_dir):
            raise FileNotFoundError(f"{run_dir} holds no complete checkpoint to resume from; "
                                    "start it afresh without --resume")
        return read_state(resolve_checkpoint(run_dir))
    if run_dir.is_file():
        raise FileExistsError(f"--out {run_dir} is a file; give a folder")
    if has_checkpoint(run_dir):
        raise FileExistsError(f"{run_dir} already holds a run; pass --resume to continue it or "
                              "choose another --out")
    return None


class _Loop:
    """The loop of :func:`train`, in short named steps over one :class:`RunState`."""

    def __init__(self, cfg: TrainConfig, agent: DQNAgent, rollout: Rollout,
                 memory: ReplayMemory | RolloutMemory, writer: CheckpointWriter, logs: _Logs,
                 run: RunState,
                 rng: np.random.Generator, on_eval: EvalHook | None = None) -> None:
        self.cfg, self.agent, self.rollout, self.memory = cfg, agent, rollout, memory
        self.writer, self.logs, self.state, self.rng = writer, logs, run, rng
        self.on_eval = on_eval
        self.t_start = time.perf_counter()
        self.wall0 = run.counters.wall_time
        step0 = run.step0
        self.next_eval = _next_multiple(step0, cfg.eval_interval)
        self.next_ckpt = _next_multiple(step0, cfg.checkpoint_interval)
        self.next_target = _next_multiple(step0, cfg.target_update_interval)

    def wall(self) -> float:
        """Training seconds of the whole run so far."""
        return self.wall0 + time.perf_counter() - self.t_start

    def run(self, progress: bool) -> bool:
        """Train until ``total_steps``, an early stop or a signal; returns whether a signal
        (Ctrl-C, SIGTERM) stopped it."""
        cfg, run = self.cfg, self.state
        bar = _Progress(progress, cfg.total_steps, run.step0)
        try:
            with _Interrupt() as stop:
                while run.counters.global_step < cfg.total_steps and not stop.flag \
                        and not run.solved:
                    step = run.counters.global_step
                    eps = linear_epsilon(cfg, step)
                    out = self.rollout.step(self.choose_actions(step, eps))
                    if isinstance(self.memory, RolloutMemory):
                        self.memory.result(out)
                    else:
                        self.memory.add(out.actions, out.rewards, out.terminated,
                                        out.truncated, out.frames, out.goals, ~out.stepped)
                    self.log_episodes(out, step)
                    new = int(out.stepped.sum())
                    step = run.counters.global_step = step + new
                    lr = linear_lr(cfg, step)
                    self.learn(step, new, lr)
                    if out.done.any() or step % 1000 < cfg.num_envs:
                        self.log_progress(step, eps, lr, bar)
                    if cfg.eval_interval and step >= self.next_eval and step < cfg.total_steps:
                        result = self.evaluate(step)
                        self.next_eval = _next_multiple(step, cfg.eval_interval)
                        run.solved = 0 < cfg.stop_success_rate <= result.success_rate
                    if step >= self.next_ckpt and step < cfg.total_steps and not run.solved:
                        self.save()
                        self.next_ckpt = _next_multiple(step, cfg.checkpoint_interval)
                return stop.flag
        finally:
            bar.close()

    def choose_actions(self, step: int, eps: float) -> np.ndarray:
        """Uniform random actions while a new run fills its replay memory, then
        epsilon-greedy (PQN records what it acted on and the Q-values it saw)."""
        cfg = self.cfg
        if isinstance(self.memory, RolloutMemory):
            stacks, goals = self.rollout.stacks, self.rollout.goals
            q = self.agent.q_values(stacks, goals)
            actions = self.agent.explore(q, eps, self.rng)
            self.memory.act(stacks, goals, q, actions)
            return actions
        if step - self.state.step0 < cfg.learning_starts and not self.state.resumed:
            return self.rng.integers(0, self.agent.n_actions, cfg.num_envs)
        return self.agent.act(self.rollout.stacks, self.rollout.goals, eps, self.rng)

    def log_episodes(self, out: RolloutStep, step: int) -> None:
        """Add up the returns and write a row for each training episode that ended."""
        run = self.state
        run.ep_return[~out.stepped] = 0.0
        run.ep_return[out.stepped] += out.rewards[out.stepped]
        info = out.info
        for i in np.flatnonzero(out.done):
            outcome = out.outcome(i)
            self.logs.episodes.writerow({
                "wall_time": round(self.wall(), 3), "env_step": step + int(out.stepped.sum()),
                "env": int(i), "return": float(run.ep_return[i]),
                "length": int(info["steps"][i]), "outcome": outcome,
                "collided_with": info["collided_with"][i] or "",
                "path_length": round(float(info["path_length"][i]), 2)})
            run.counters.episodes += 1
            run.recent.append(outcome)
            run.recent_returns.append(float(run.ep_return[i]))
        if out.done.any():
            self.logs.episodes_file.flush()
            run.recent, run.recent_returns = run.recent[-100:], run.recent_returns[-100:]

    def learn(self, step: int, new_steps: int, lr: float) -> None:
        """The gradient steps owed after ``learning_starts``, and the target update (PQN:
        the epochs over a full rollout)."""
        cfg, run, memory = self.cfg, self.state, self.memory
        if isinstance(memory, RolloutMemory):
            self.learn_rollout(step, lr)
            return
        # a small learning_starts can come before the first n-step transition is complete
        if step - run.step0 < cfg.learning_starts or not memory.sampleable:
            return
        run.learn_debt += new_steps * cfg.gradient_steps / cfg.train_frequency
        if memory.prioritized:
            memory.beta = _linear(cfg.per_beta_start, 1.0, step / cfg.total_steps)
        if run.learn_debt >= 1.0:
            self.agent.set_lr(lr)
        while run.learn_debt >= 1.0:
            batch = memory.sample(cfg.batch_size)
            out = self.agent.learn(batch)
            self._check(out, step)
            memory.update_priorities(batch.index, out["td_error"])
            run.loss, run.q_mean = out["loss"], out["q_mean"]
            run.learn_debt -= 1.0
        if step >= self.next_target:
            self.agent.sync_target()
            self.next_target = _next_multiple(step, cfg.target_update_interval)

    def learn_rollout(self, step: int, lr: float) -> None:
        """PQN: once the rollout is full, fit Q to its Q(lambda) returns."""
        cfg, run, memory = self.cfg, self.state, self.memory
        assert isinstance(memory, RolloutMemory)
        if not memory.full:
            return
        self.agent.set_lr(lr)
        last_q = self.agent.q_values(self.rollout.stacks, self.rollout.goals)
        for stacks, goals, actions, returns in memory.minibatches(
                last_q, cfg.gamma, cfg.q_lambda, cfg.update_epochs, cfg.minibatches, self.rng):
            out = self.agent.fit(stacks, goals, actions, returns)
            self._check(out, step)
            run.loss, run.q_mean = out["loss"], out["q_mean"]

    def _check(self, out: dict[str, Any], step: int) -> None:
        if not (math.isfinite(out["loss"]) and math.isfinite(out["q_mean"])):
            check_finite(self.agent, step)  # names the tensor if the weights went too
            raise TrainingDivergedError(
                f"training diverged at step {step:,}: the loss became NaN or infinite; "
                "the last checkpoint is finite and was kept; lower lr (or raise "
                "adam_eps) and train again")

    def log_progress(self, step: int, eps: float, lr: float, bar: _Progress) -> None:
        """TensorBoard scalars of the last 100 episodes and the learner, and the progress bar."""
        run = self.state
        recent, returns = run.recent, run.recent_returns

        def rate(outcome: str) -> float:
            return recent.count(outcome) / len(recent) if recent else math.nan

        mean_return = float(np.mean(returns)) if returns else math.nan
        sps = (step - run.step0) / max(1e-9, time.perf_counter() - self.t_start)
        for tag, value in (("train/success_rate", rate("destination")),
                           ("train/collision_rate", rate("collision")),
                           ("train/timeout_rate", rate("timeout")),
                           ("train/return", mean_return),
                           ("train/epsilon", eps), ("train/lr", lr),
                           ("train/loss", run.loss), ("train/q_mean", run.q_mean),
                           ("perf/steps_per_s", sps)):
            self.logs.scalar(tag, value, step)
        bar.update(step, eps, rate("destination"), mean_return, sps)

    def evaluate(self, step: int) -> EvalResult:
        """Evaluate greedily, log, and keep the agent as ``checkpoints/best`` if it is the best
        yet (and as a candidate with ``select_top``)."""
        cfg, run = self.cfg, self.state
        result = evaluate(greedy_policy(self.agent), cfg.env_id, cfg.eval_episodes,
                          cfg.eval_envs, seed=TRAINING_EVAL_SEED + cfg.seed,
                          frame_stack=cfg.frame_stack, env_kwargs=judged_env_kwargs(cfg))
        self.logs.evaluation(result, step, self.wall())
        run.last_eval = result
        key = rank_key(result.success_rate, result.failure_rate)
        run.counters.wall_time = self.wall()
        if not run.best_key or key > run.best_key:
            run.best_key = key
            self.writer.save(self.counters(), name="best", extra={"eval": result.to_dict()})
        if cfg.select_top:
            keep_candidate(self.writer, self.counters(), result, cfg.select_top)
        if self.on_eval is not None:
            self.on_eval(step, result)
        return result

    def counters(self) -> dict[str, Any]:
        """What a checkpoint records of the run: the counters and the best evaluation's key."""
        return {**self.state.counters.to_dict(), "best_key": list(self.state.best_key)}

    def save(self) -> None:
        """A periodic checkpoint (it becomes ``checkpoints/latest``)."""
        self.state.counters.wall_time = self.wall()
        self.writer.save(self.counters())

    def finish(self, interrupted: bool) -> EvalResult | None:
        """The final checkpoint and, unless interrupted, the final evaluation (the one that
        stopped an early-stopped run is not repeated)."""
        self.save()
        if self.state.solved:
            return self.state.last_eval
        if interrupted:
            return None
        return self.evaluate(self.state.counters.global_step)


def _next_multiple(step: int, every: int) -> int:
    return (step // every + 1) * every if every else 1 << 62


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
        self.episodes_file, self.episodes = _csv(run_dir / "episodes.csv", EPISODE_FIELDS,
                                                 resume)
        self.evals_file, self.evals = _csv(run_dir / "evals.csv", EVAL_FIELDS, resume)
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
        """One TensorBoard scalar (NaN, an empty window, is skipped)."""
        if self.tb is not None and value == value:
            self.tb.add_scalar(tag, value, step)

    def evaluation(self, result: EvalResult, step: int, wall: float) -> None:
        """A row of ``evals.csv`` and the ``eval/*`` scalars."""
        row = {"wall_time": round(wall, 3), "env_step": step,
               **{k: getattr(result, k) for k in EVAL_FIELDS[2:]}}
        self.evals.writerow(row)
        self.evals_file.flush()
        for k in EVAL_FIELDS[2:]:
            self.scalar(f"eval/{k}", float(getattr(result, k)), step)

    def close(self) -> None:
        """Close the CSV files and the TensorBoard writer."""
        self.episodes_file.close()
        self.evals_file.close()
        if self.tb is not None:
            self.tb.close()


def _csv(path: Path, fields: list[str], resume: bool) -> tuple[Any, csv.DictWriter]:
    """A CSV log opened for appending rows: a new file (or an empty one a kill left behind)
    gets its header at once, flushed; a resumed run keeps writing the columns its file has
    (a run of an earlier version may have fewer)."""
    header = None
    if resume and path.exists() and path.stat().st_size > 0:
        with path.open(newline="") as fh:
            header = next(csv.reader(fh), None)
    fh = path.open("a" if header else "w", newline="")
    writer = csv.DictWriter(fh, header or fields, extrasaction="ignore")
    if not header:
        writer.writeheader()
        fh.flush()
    return fh, writer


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
        """Show the step, epsilon, recent success and return, and the speed."""
        if self.bar is not None:
            self.bar.update(self.task, completed=step,
                            info=f"{sps:,.0f} steps/s  eps {eps:.2f}  success {success:.0%}  "
                                 f"return {ret:.1f}")

    def close(self) -> None:
        """Stop the bar."""
        if self.bar is not None:
            self.bar.stop()

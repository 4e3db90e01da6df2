"""A :class:`~uavdqn.envs.rollout.Rollout` whose vector env runs in a child process.

The trainer's option ``env_process`` flies through a :class:`RolloutWorker` so that one run
keeps two cores busy: the child renders, checks collisions and plans each new city's
cost-to-go while the parent takes its gradient steps. A thread cannot do this: the Python
around both sides holds the GIL, and a worker thread measured 0.93-1.05x the sequential speed
(``docs/research/README.md``).

The parent sends an action batch with :meth:`RolloutWorker.step_async`, does its own work, and
collects the :class:`~uavdqn.envs.rollout.RolloutStep` with :meth:`RolloutWorker.step_wait`.
The child flies the same :class:`~uavdqn.envs.rollout.Rollout` the parent would, so a worker's
steps are the in-process rollout's, value for value (``tests/test_worker.py``). The parent
keeps its own copy of the frame stacks, in the channels-last layout the networks read fastest.

The child is started with ``spawn`` (it imports uavdqn afresh; nothing the parent holds, a
torch thread pool for one, is forked), ignores Ctrl-C (the parent stops it, after saving its
checkpoint) and dies with the parent.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import signal
import traceback
from typing import Any

import numpy as np

from uavdqn.envs.rollout import FrameStacker, Rollout, RolloutStep, frame_shape_of


class WorkerError(RuntimeError):
    """The env worker failed; the message carries the child's traceback."""


def _serve(conn, env_id: str, num_envs: int, env_kwargs: dict[str, Any], frame_stack: int,
           threads: int) -> None:
    """The child's loop: build the envs, then answer ``reset`` and ``step`` until ``close``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    envs = None
    try:
        import gymnasium as gym

        from uavdqn.envs import register_envs
        from uavdqn.runtime import configure_threads

        configure_threads(threads)
        register_envs()
        envs = gym.make_vec(env_id, num_envs=num_envs, **env_kwargs)
        rollout = Rollout(envs, frame_stack)
        conn.send(("ok", (envs.single_observation_space, envs.single_action_space)))
        while True:
            command, arg = conn.recv()
            if command == "reset":
                frames, info = rollout.reset(seed=arg)
                conn.send(("ok", (frames, info, rollout.stacks, rollout.goals)))
            elif command == "step":
                out = rollout.step(arg)
                conn.send(("ok", (out, rollout.stacks)))
            else:
                break
    except (EOFError, BrokenPipeError):
        pass  # the parent went away
    except BaseException:
        with contextlib.suppress(EOFError, BrokenPipeError, OSError):
            conn.send(("error", traceback.format_exc()))
    finally:
        if envs is not None:
            envs.close()
        conn.close()


class RolloutWorker:
    """A rollout of ``gymnasium.make_vec(env_id, num_envs, **env_kwargs)`` in a child process.

    It answers what the trainer asks of a :class:`~uavdqn.envs.rollout.Rollout`: ``num_envs``,
    ``frame_shape``, ``stacks``, ``goals``, the single spaces, :meth:`reset`, :meth:`step` and
    :meth:`close`, and adds :meth:`step_async` / :meth:`step_wait`.

    Args:
        env_id, num_envs, env_kwargs: the vector env the child builds.
        frame_stack: frames per stack.
        threads: the child's Numba thread count (1 beside a one-thread learner).
    """

    def __init__(self, env_id: str, num_envs: int, env_kwargs: dict[str, Any],
                 frame_stack: int, threads: int = 1) -> None:
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._process = ctx.Process(target=_serve, name="uavdqn-envs", daemon=True,
                                    args=(child, env_id, num_envs, dict(env_kwargs),
                                          frame_stack, threads))
        self._process.start()
        child.close()
        self._waiting = False
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = self._receive()
        self.frame_shape = frame_shape_of(self.single_observation_space)
        self._stacker = FrameStacker(num_envs, frame_stack, self.frame_shape)
        self.goals: np.ndarray | None = None

    @property
    def stacks(self) -> np.ndarray:
        """(N, stack, H, W) uint8: what the policy acts on (as of the last step collected)."""
        return self._stacker.frames

    def _died(self) -> WorkerError:
        self._process.join(timeout=1)
        return WorkerError(f"the env worker process died (exit code {self._process.exitcode})")

    def _send(self, message: tuple) -> None:
        try:
            self._conn.send(message)
        except (BrokenPipeError, ConnectionResetError):
            raise self._died() from None

    def _receive(self) -> Any:
        try:
            status, payload = self._conn.recv()
        except (EOFError, ConnectionResetError):
            raise self._died() from None
        if status == "error":
            raise WorkerError(f"the env worker failed:\n{payload}")
        return payload

    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every sub-env (sub-env i with ``seed + i``); returns (frames, info)."""
        self._send(("reset", seed))
        frames, info, stacks, self.goals = self._receive()
        self._stacker.frames[...] = stacks
        return frames, info

    def step_async(self, actions: np.ndarray) -> None:
        """Send the actions; the child steps while the caller goes on."""
        self._send(("step", np.asarray(actions)))
        self._waiting = True

    def step_wait(self) -> RolloutStep:
        """The step sent by :meth:`step_async`, once the child has flown it."""
        self._waiting = False
        out, stacks = self._receive()
        self._stacker.frames[...] = stacks
        self.goals = out.goals
        return out

    def step(self, actions: np.ndarray) -> RolloutStep:
        """Step all sub-envs and wait for the result."""
        self.step_async(actions)
        return self.step_wait()

    def close(self) -> None:
        """Stop the child (waiting for a step still in flight) and release it."""
        if self._process.is_alive():
            try:
                if self._waiting:
                    self._conn.recv()
                self._conn.send(("close", None))
            except (EOFError, BrokenPipeError, OSError):
                pass
            self._process.join(timeout=10)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()
        self._conn.close()

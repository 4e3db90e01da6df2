"""Thread settings for the compiled kernels and PyTorch, chosen once, deliberately.

On a small machine (this project's reference is 2 cores) Numba's parallel renderer and PyTorch
must not both spawn a thread per core on top of each other: oversubscription halves speed. By
default both use all cores (they run one after the other, not at once); set ``UAVDQN_THREADS``
to cap them (for instance to 1 for each of several processes sharing the cores: a PyTorch
forward pass whose threads wait for cores held by another process runs many times slower).
The count is kept, so that PyTorch, usually imported after the package, gets it too
(:func:`apply_torch_threads`).

No thread starts at import: a thread pool started in a process that later forks (Gymnasium's
async vector env, SB3's ``SubprocVecEnv``, ``multiprocessing``) can kill the child. The
``uavdqn`` command and :func:`uavdqn.dqn.trainer.train` choose the count when they start, and a
DQN agent that is built without a choice made makes the default one
(:func:`ensure_threads`). What runs at import is the choice of Numba's threading layer
(:func:`choose_fork_safe_layer`): GNU OpenMP, which Numba picks by default where it is
installed, kills every child forked after its first parallel kernel, whatever the count.
"""

from __future__ import annotations

import os
import sys

_configured: int | None = None


def choose_fork_safe_layer() -> str:
    """Make Numba pick a fork-safe threading layer (``forksafe``: TBB where installed, else
    its own ``workqueue``) unless the user chose one (``NUMBA_THREADING_LAYER`` or
    ``numba.config.THREADING_LAYER``); returns the setting. Runs when ``uavdqn`` is imported,
    before any parallel kernel, which is when Numba reads it. Speed: docs/design.md."""
    import numba

    if "NUMBA_THREADING_LAYER" not in os.environ and numba.config.THREADING_LAYER == "default":
        numba.config.THREADING_LAYER = "forksafe"
    return numba.config.THREADING_LAYER


choose_fork_safe_layer()


def configure_threads(threads: int | None = None) -> int:
    """Set Numba's (and, if imported, PyTorch's) thread count; returns the count used.

    Args:
        threads: number of threads; default ``$UAVDQN_THREADS`` or the number of usable cores.
    """
    import numba

    if threads is None:
        env = os.environ.get("UAVDQN_THREADS")
        if env:
            try:
                threads = int(env)
            except ValueError:
                raise ValueError(f"UAVDQN_THREADS must be an integer, got {env!r}") from None
        else:
            threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") \
                else (os.cpu_count() or 1)
    global _configured
    threads = max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(threads)
    _configured = threads
    apply_torch_threads()
    return threads


def ensure_threads() -> int:
    """The thread count chosen so far, or the default choice (:func:`configure_threads` with
    no argument) when none was made; PyTorch gets it either way."""
    if _configured is None:
        return configure_threads()
    apply_torch_threads()
    return _configured


def apply_torch_threads() -> None:
    """Give PyTorch, if imported, the thread count :func:`configure_threads` chose (no-op before
    any choice).

    The call is made even when torch already reports that count: an explicit
    ``torch.set_num_threads`` changes how its CPU kernels run: it made uavdqn's training faster
    and Stable-Baselines3's slower (the figures: docs/benchmarks.md, "Measured design choices").
    """
    torch = sys.modules.get("torch")
    if torch is not None and _configured is not None:
        torch.set_num_threads(_configured)

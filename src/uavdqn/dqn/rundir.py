"""The run folder's life cycle: one trainer at a time, nothing half-written left behind, logs
that agree with the checkpoint a resume continues from.

- :func:`lock_run` takes an exclusive ``flock`` on ``RUN/.lock`` for as long as training runs:
  a second trainer on the same ``--out`` is refused, naming the first one's process. The
  kernel drops the lock when its process dies, so a lock left by a killed trainer never
  blocks.
- :func:`clean_leftovers` removes the temporary folders of checkpoint writes that a kill
  interrupted (``checkpoints/.step-*``, ``.best.*``, ...).
- :func:`trim_logs` drops the CSV rows of the stretch after the checkpoint a resume starts
  from: that stretch is flown again, and its rows would otherwise appear twice.
- :func:`has_checkpoint` says whether a folder holds a run that ``--resume`` could continue
  (a folder whose first checkpoint was never completed does not, and may be started afresh).
"""

from __future__ import annotations

import csv
import fcntl
import io
import os
import shutil
from pathlib import Path
from typing import IO

from uavdqn.dqn.checkpoint import CheckpointError, resolve_checkpoint
from uavdqn.errors import UserError
from uavdqn.fileio import atomic_write_text

LOCK_NAME = ".lock"


class RunLockedError(UserError, RuntimeError):
    """Another trainer is writing to this run folder."""


def lock_run(run_dir: Path) -> IO[str]:
    """Hold the run folder for this process; returns the lock file (close it to release)."""
    fh = open(run_dir / LOCK_NAME, "a+")  # noqa: SIM115 - held until training ends
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.seek(0)
        owner = fh.read().strip() or "another process"
        fh.close()
        raise RunLockedError(f"{run_dir} is being trained by {owner}; wait for it to finish "
                             "or choose another --out") from None
    fh.seek(0)
    fh.truncate()
    fh.write(f"process {os.getpid()}\n")
    fh.flush()
    return fh


def has_checkpoint(run_dir: Path) -> bool:
    """Whether ``run_dir`` holds a complete checkpoint (``checkpoints/latest`` resolves)."""
    try:
        resolve_checkpoint(run_dir)
    except CheckpointError:
        return False
    return True


def clean_leftovers(run_dir: Path) -> list[Path]:
    """Remove the temporary folders of interrupted checkpoint writes; returns what went."""
    root = run_dir / "checkpoints"
    gone = []
    if root.is_dir():
        for p in root.iterdir():
            if p.name.startswith(".") and p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
                gone.append(p)
    return gone


def trim_logs(run_dir: Path, global_step: int) -> None:
    """Keep only the rows of ``episodes.csv`` and ``evals.csv`` up to ``global_step`` (the
    step of the checkpoint a resume continues from); rewritten atomically."""
    for name in ("episodes.csv", "evals.csv"):
        path = run_dir / name
        if not path.exists() or path.stat().st_size == 0:
            continue
        with path.open(newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            rows = list(reader)
        if not header or "env_step" not in header:
            continue
        col = header.index("env_step")
        kept = [r for r in rows if len(r) > col and _step(r[col]) <= global_step]
        if len(kept) == len(rows):
            continue
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\r\n")
        writer.writerow(header)
        writer.writerows(kept)
        atomic_write_text(path, out.getvalue())


def _step(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return float("inf")  # a torn last row: drop it

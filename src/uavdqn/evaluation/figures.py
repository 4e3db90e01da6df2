"""The paper's figures from a run's logs, and learning curves.

- Figure 4: successes (destination reached without collision) per fixed interval of training
  wall-clock time (2,500 s in the paper), and per interval of environment steps.
- Figure 5: failure (collision) rate after training, per interval of greedy evaluation
  episodes (``uavdqn evaluate`` writes them), or of the last training episodes if there is none.
- Learning curves: training return and success rate, and the greedy evaluations.
- :func:`late_swing`: how much the greedy evaluations of the second half of training move,
  beside what the evaluations' own sampling noise alone would give; :func:`selection_swing`:
  the same for the second half's checkpoints on the selection's larger, shared episodes.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uavdqn.fileio import save_figure


def read_csv(path: Path) -> list[dict[str, str]]:
    """Complete rows of a CSV file (empty list if missing): a row with fields missing (the torn
    last line a killed run can leave) is left out."""
    if not Path(path).exists():
        return []
    with open(path, newline="") as fh:
        return [row for row in csv.DictReader(fh)
                if None not in row and all(v is not None for v in row.values())]


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def successes_per_interval(values: np.ndarray, success: np.ndarray, interval: float
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bin episodes by ``values`` (wall time or env step): (bin starts, successes, episodes)."""
    if len(values) == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    bins = (values // interval).astype(int)
    n = bins.max() + 1
    succ = np.bincount(bins, weights=success.astype(float), minlength=n)
    count = np.bincount(bins, minlength=n)
    return np.arange(n) * interval, succ, count


def figure4(run_dir: Path, out: Path, seconds: float = 2500.0, steps: float | None = None
            ) -> Path:
    """Successes per wall-clock interval and per env-step interval during training."""
    rows = read_csv(run_dir / "episodes.csv")
    if not rows:
        raise ValueError(f"{run_dir / 'episodes.csv'} has no episodes; train first")
    wall = np.array([float(r["wall_time"]) for r in rows])
    env_step = np.array([float(r["env_step"]) for r in rows])
    ok = np.array([r["outcome"] == "destination" for r in rows])
    steps = steps or max(1000.0, float(10 ** np.floor(np.log10(max(env_step.max(), 10) / 10))))
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=110, layout="constrained")
    for ax, values, width, label in ((axes[0], wall, seconds, f"training time (per {seconds:g} s)"),
                                     (axes[1], env_step, steps, f"env steps (per {steps:,.0f})")):
        start, succ, count = successes_per_interval(values, ok, width)
        ax.bar(start + width / 2, succ, width=width * 0.85, color="#1a9850", label="successes")
        ax2 = ax.twinx()
        rate = np.divide(succ, count, out=np.zeros_like(succ), where=count > 0)
        ax2.plot(start + width / 2, 100 * rate, "o-", color="#2166ac", label="success rate")
        ax2.set_ylim(0, 105)
        ax2.set_ylabel("success rate (%)")
        ax.set_xlabel(label)
        ax.set_ylabel("successes in interval")
    axes[0].set_title("Fig. 4: reaching the target without collision", fontsize=10)
    axes[1].set_title("same, by environment steps", fontsize=10)
    return save_figure(fig, out)


def figure5(run_dir: Path, out: Path, window: int = 20) -> Path:
    """Failure (collision) rate after training, per window of episodes."""
    source = run_dir / "eval_episodes.json"
    if source.exists():
        outcomes = json.loads(source.read_text())["outcomes"]
        label = "greedy evaluation episodes"
    else:
        rows = read_csv(run_dir / "episodes.csv")
        outcomes = [r["outcome"] for r in rows[-10 * window:]]
        label = "last training episodes (no evaluation found)"
    if not outcomes:
        raise ValueError(f"no episodes to plot in {run_dir}")
    fail = np.array([o == "collision" for o in outcomes], dtype=float)
    k = max(1, len(fail) // window)
    chunks = [fail[i * window:(i + 1) * window] for i in range(k)]
    rates = [100 * c.mean() for c in chunks if len(c)]
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4), dpi=110, layout="constrained")
    blocks = np.arange(1, len(rates) + 1)
    bars = ax.bar(blocks, rates, color="#d73027")
    ax.bar_label(bars, labels=[f"{r:.0f}%" for r in rates], fontsize=8)
    ax.set_xticks(blocks)
    ax.axhline(100 * fail.mean(), color="k", ls="--", lw=1,
               label=f"mean {100 * fail.mean():.1f}% over {len(fail)} episodes")
    ax.axhspan(5, 7, color="#fee08b", alpha=0.5, label="paper: 5-7%")
    ax.set_xlabel(f"block of {window} {label}")
    ax.set_ylabel("failure (collision) rate (%)")
    ax.set_ylim(0, max(10, max(rates) * 1.2))
    ax.legend(fontsize=8)
    ax.set_title("Fig. 5: failure rate after training", fontsize=10)
    return save_figure(fig, out)


def learning_curves(run_dir: Path, out: Path, window: int = 50) -> Path:
    """Training return and success rate (moving averages) and greedy evaluations."""
    rows = read_csv(run_dir / "episodes.csv")
    evals = read_csv(run_dir / "evals.csv")
    if not rows:
        raise ValueError(f"{run_dir / 'episodes.csv'} has no episodes; train first")
    step = np.array([float(r["env_step"]) for r in rows])
    ret = np.array([float(r["return"]) for r in rows])
    ok = np.array([r["outcome"] == "destination" for r in rows], dtype=float)
    w = max(1, min(window, len(rows) // 5 or 1))
    kernel = np.ones(w) / w
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=110, layout="constrained")
    axes[0].plot(step, ret, ".", ms=2, alpha=0.3, color="#999999")
    axes[0].plot(step[w - 1:], np.convolve(ret, kernel, "valid"), color="#2166ac")
    axes[0].set_xlabel("env steps")
    axes[0].set_ylabel("episode return")
    axes[1].plot(step[w - 1:], 100 * np.convolve(ok, kernel, "valid"), color="#1a9850",
                 label=f"training (moving average of {w})")
    if evals:
        axes[1].plot([float(e["env_step"]) for e in evals],
                     [100 * float(e["success_rate"]) for e in evals], "o-", color="#000000",
                     label="greedy evaluation")
    axes[1].set_ylim(0, 105)
    for ax in axes:  # 200k, not 200000 run into its neighbours
        ax.xaxis.set_major_formatter(plt.matplotlib.ticker.EngFormatter(sep=""))
    axes[1].set_xlabel("env steps")
    axes[1].set_ylabel("success rate (%)")
    axes[1].legend(fontsize=8)
    fig.suptitle(f"learning curves: {run_dir.name}", fontsize=10)
    return save_figure(fig, out)


@dataclass(frozen=True)
class LateSwing:
    """Greedy success rates of the evaluations in the second half of a run's steps."""

    evaluations: int
    low: float
    high: float
    sd: float
    """Their standard deviation (a fraction, like the rates)."""
    sampling_sd: float
    """The standard deviation one evaluation's episodes give by chance alone at the mean rate,
    ``sqrt(p (1 - p) / episodes)``: a learner that does not change at all swings by this."""
    label: str = "late evaluations"
    """What was evaluated, for :meth:`describe`."""

    def describe(self) -> str:
        """One line for people, in points of success."""
        return (f"{self.label} (second half of training, {self.evaluations}): success "
                f"{100 * self.low:.1f}-{100 * self.high:.1f}% (range "
                f"{100 * (self.high - self.low):.1f} points), standard deviation "
                f"{100 * self.sd:.1f} points; the episodes' sampling alone gives "
                f"{100 * self.sampling_sd:.1f}")


def _swing(steps: list[float], rates: list[float], episodes: int,
           label: str) -> LateSwing | None:
    """The :class:`LateSwing` of the rates whose step is in the second half of ``steps``."""
    if not steps:
        return None
    last = max(steps)
    late = np.array([r for t, r in zip(steps, rates) if t >= last / 2])
    if len(late) < 2:
        return None
    p = float(late.mean())
    return LateSwing(len(late), float(late.min()), float(late.max()), float(late.std(ddof=1)),
                     math.sqrt(p * (1 - p) / episodes), label)


def late_swing(run_dir: Path, episodes: int) -> LateSwing | None:
    """The :class:`LateSwing` of a run's ``evals.csv`` (None with fewer than 2 evaluations in
    the second half). ``episodes``: episodes per evaluation (the run's ``eval_episodes``)."""
    evals = read_csv(Path(run_dir) / "evals.csv")
    return _swing([float(r["env_step"]) for r in evals],
                  [float(r["success_rate"]) for r in evals], episodes, "late evaluations")


def selection_swing(run_dir: Path) -> LateSwing | None:
    """The :class:`LateSwing` of the checkpoints in ``selection.json`` from the second half of
    the run's steps, each flown on the selection's episodes (the same ones for all, and more
    than an in-training evaluation has, so the noise is smaller); None without a selection or
    with fewer than 2 such checkpoints. The half is measured from the last checkpoint's step."""
    path = Path(run_dir) / "selection.json"
    if not path.is_file():
        return None
    try:
        selection = json.loads(path.read_text())
        rows = [r for r in selection["rows"] if r.get("global_step") is not None]
        steps = [float(r["global_step"]) for r in rows]
        rates = [float(r["success_rate"]) for r in rows]
        episodes = int(selection["episodes"])
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f"{path} is not a selection table ({exc!r}): run `uavdqn select "
                         f"{run_dir}` to write it again") from None
    return _swing(steps, rates, episodes,
                  f"late checkpoints on the selection's {episodes} episodes")

"""Learning curves of a sweep: per setting, the IQM of the trials' greedy success rate at each
evaluation step with its 95% stratified bootstrap band (:mod:`uavdqn.sweep.stats`)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from uavdqn.fileio import save_figure
from uavdqn.sweep.stats import bootstrap_ci, iqm


def sweep_curves(sweep_dir: Path, out: Path) -> Path:
    """Draw the curves of ``sweep_dir`` (its ``sweep.json``) to the PNG ``out``."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    data = json.loads((Path(sweep_dir) / "sweep.json").read_text())
    by_setting: dict[str, list[dict[int, float]]] = {}
    for trial in data["trials"]:
        path = Path(trial["run_dir"]) / "evals.csv"
        if path.is_file():
            rows = list(csv.DictReader(path.open()))
            by_setting.setdefault(trial["setting"], []).append(
                {int(r["env_step"]) // 1000 * 1000: float(r["success_rate"]) for r in rows})
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    for setting, curves in by_setting.items():
        steps = sorted(set().union(*curves))
        mid, low, high = [], [], []
        for st in steps:
            vals = [c[st] for c in curves if st in c]
            mid.append(iqm(vals))
            lo, hi = bootstrap_ci(vals, reps=500)
            low.append(lo)
            high.append(hi)
        ax.plot(steps, mid, label=f"{setting} ({len(curves)} runs)")
        ax.fill_between(steps, low, high, alpha=0.25)
    ax.set_xlabel("env steps")
    ax.set_ylabel("greedy success rate (IQM, 95% CI)")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    if by_setting:
        ax.legend(fontsize=8)
    return save_figure(fig, out)


__all__ = ["sweep_curves"]

"""Sound statistics over a few training seeds: the mean, the interquartile mean and a
stratified bootstrap confidence interval, as Agarwal et al. (2021, "Deep Reinforcement Learning
at the Edge of the Statistical Precipice", the rliable library) recommend.

rliable itself does not import with current ``arch`` releases, so its estimators are used
here on SciPy and NumPy: the IQM is rliable's ``aggregate_iqm``, SciPy's ``trim_mean(x, 0.25)``
(the mean after cutting ``int(0.25 n)`` runs at each end; with 3 runs, nothing is cut), and the
95% interval is the percentile interval of the IQM over ``reps`` resamples of the runs with
replacement (stratified by task; a sweep of one env is one task).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def iqm(values: Sequence[float]) -> float:
    """Interquartile mean (rliable's ``aggregate_iqm``): ``scipy.stats.trim_mean(x, 0.25)``."""
    from scipy.stats import trim_mean

    x = np.asarray(values, dtype=np.float64).ravel()
    return float(trim_mean(x, 0.25)) if len(x) else float("nan")


def bootstrap_ci(values: Sequence[float], statistic=iqm, reps: int = 2000,
                 confidence: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic`` over resamples of the runs."""
    x = np.asarray(values, dtype=np.float64).ravel()
    if len(x) == 0:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    stats = np.array([statistic(x[rng.integers(0, len(x), len(x))]) for _ in range(reps)])
    tail = (1.0 - confidence) / 2 * 100
    return float(np.percentile(stats, tail)), float(np.percentile(stats, 100 - tail))


def summarise_runs(values: Sequence[float], reps: int = 2000) -> dict[str, object]:
    """``{"n", "mean", "iqm", "ci95": [low, high]}`` of one metric over runs."""
    x = [float(v) for v in values if v is not None and np.isfinite(v)]
    low, high = bootstrap_ci(x, reps=reps)
    return {"n": len(x), "mean": float(np.mean(x)) if x else float("nan"), "iqm": iqm(x),
            "ci95": [low, high]}

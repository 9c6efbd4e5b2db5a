"""The statistics a campaign is read with: rates with intervals, and paired tests between two.

* Success rate: the Wilson score interval (sound at 0 % and 100 % and for small n, where the
  normal approximation is not).
* Success, paired by seed: the exact McNemar test — only the seeds where one side landed and the
  other did not carry information; under "no change" each way is a fair coin.
* Touchdown error and time to land, paired by seed where both landed: a bootstrap interval of the
  mean difference (resampling seeds), with a fixed generator so a report is reproducible.
* Many cells at once: Holm's step-down correction, so "significant at 5 %" means that over the
  whole comparison, not per cell.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % (by default) Wilson score interval of a binomial proportion."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def mcnemar_exact(only_base: int, only_new: int) -> float:
    """Two-sided exact McNemar p-value from the discordant pairs (base-only and new-only successes)."""
    n = only_base + only_new
    if n == 0:
        return 1.0
    k = min(only_base, only_new)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


@dataclass(frozen=True)
class PairedInterval:
    mean_diff: float
    low: float
    high: float
    n: int
    p_value: float  # two-sided: twice the share of resampled means on the far side of zero

    @property
    def excludes_zero(self) -> bool:
        return self.n > 1 and (self.low > 0.0 or self.high < 0.0)


def paired_bootstrap(
    base: Sequence[float],
    new: Sequence[float],
    confidence: float = 0.95,
    resamples: int = 10000,
    seed: int = 0,
) -> PairedInterval | None:
    """Percentile bootstrap interval of mean(new - base) over paired samples (None if empty)."""
    b = np.asarray(base, np.float64)
    n_ = np.asarray(new, np.float64)
    if b.size == 0 or b.size != n_.size:
        return None
    d = n_ - b
    if d.size == 1 or np.all(d == d[0]):
        return PairedInterval(float(d[0]), float(d[0]), float(d[0]), int(d.size), 1.0)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, d.size, size=(resamples, d.size))
    means = d[idx].mean(axis=1)
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(means, [alpha, 1.0 - alpha])
    far_side = min(float(np.mean(means <= 0.0)), float(np.mean(means >= 0.0)))
    p_value = min(1.0, 2.0 * max(far_side, 0.5 / resamples))
    return PairedInterval(float(d.mean()), float(low), float(high), int(d.size), p_value)


def holm(p_values: Sequence[float], alpha: float) -> list[bool]:
    """Which hypotheses Holm's step-down procedure rejects at family-wise level ``alpha``."""
    order = sorted(range(len(p_values)), key=lambda i: p_values[i])
    reject = [False] * len(p_values)
    m = len(p_values)
    for rank, i in enumerate(order):
        if p_values[i] <= alpha / (m - rank):
            reject[i] = True
        else:
            break
    return reject


def percentile(values: Sequence[float], q: float) -> float | None:
    return float(np.percentile(np.asarray(values, np.float64), q)) if len(values) else None

"""Success statistics: Wilson score intervals and per-set summaries of rollouts."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["wilson_interval", "summarize"]


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (the paper's 95% WCI with z = 1.96).

    Hand-written (six lines) because it takes `z` directly; tests compare it with
    `scipy.stats.binomtest(...).proportion_ci(method="wilson")`.

    Args:
      successes: number of successes, 0 <= successes <= n.
      n: number of trials; n = 0 gives the uninformative (0, 1).
      z: standard-normal quantile of the two-sided level.

    Returns:
      (lo, hi), clipped to [0, 1].
    """
    if n < 0 or not (0 <= successes <= max(n, 0)):
        raise ValueError(f"wilson_interval: need 0 <= successes <= n, got successes={successes}, n={n}")
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n))
    lo = 0.0 if successes == 0 else max(0.0, centre - half)  # exact at the ends (no rounding residue)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def summarize(result, physical: np.ndarray | None = None, z: float = 1.96) -> dict:
    """JSON-ready summary of one start set.

    Args:
      result: a `RolloutResult` of n rollouts.
      physical: `(n,)` bool physical successes, or None when the physics check did not run.
      z: quantile of the Wilson interval.

    Returns:
      {n, successes, sr, wci: [lo, hi], dist_mean, dist_median, collisions, collision_rate,
      physical_successes, physical_sr, physical_wci, out_of_view_frac, steps_mean, closed}, and
      the medians angle_median_deg (rotation error at the stop), lateral_median (m, across the
      bottleneck's approach axis), nearest_median (m, the closest each rollout came) and
      nearest_angle_median_deg (the rotation error there), where the result has them; and
      angle_at_median_deg `{"8cm": ..., ...}` where the result has `angle_at`.
    """
    success = np.asarray(result.success, bool)
    n = int(success.shape[0])
    k = int(success.sum())
    lo, hi = wilson_interval(k, n, z)
    dist = np.asarray(result.distance, np.float64)
    frames = int(np.asarray(result.frames).sum())
    out = {
        "n": n,
        "successes": k,
        "sr": k / n if n else 0.0,
        "wci": [lo, hi],
        "dist_mean": float(dist.mean()) if n else float("nan"),
        "dist_median": float(np.median(dist)) if n else float("nan"),
        "collisions": int(np.asarray(result.collision, bool).sum()),
        "collision_rate": float(np.asarray(result.collision, bool).mean()) if n else 0.0,
        "closed": int(np.asarray(result.closed, bool).sum()),
        "steps_mean": float(np.asarray(result.steps).mean()) if n else 0.0,
        "out_of_view_frac": float(np.asarray(result.out_of_view).sum() / frames) if frames else 0.0,
        "physical_successes": None,
        "physical_sr": None,
        "physical_wci": None,
    }
    # how the stop is oriented and how near the rollouts came (results written before these existed lack them)
    for name, field in (("angle_median_deg", "angle_deg"), ("lateral_median", "lateral"),
                        ("nearest_median", "nearest"), ("nearest_angle_median_deg", "nearest_angle_deg")):
        v = getattr(result, field, None)
        if v is not None and n:
            out[name] = float(np.median(np.asarray(v, np.float64)))
    angle_at = getattr(result, "angle_at", None)
    if angle_at is not None and n:  # the median over the rollouts that came that near (None: none did)
        out["angle_at_median_deg"] = {
            f"{100 * r:g}cm": (float(np.nanmedian(a)) if np.isfinite(a).any() else None) for r, a in angle_at.items()}
    if physical is not None:
        kp = int(np.asarray(physical, bool).sum())
        out["physical_successes"] = kp
        out["physical_sr"] = kp / n if n else 0.0
        out["physical_wci"] = list(wilson_interval(kp, n, z))
    return out

"""Where rollouts stop: the distribution of to-go distances at the close command, per start set.

The paper's success criterion is a knife edge at 1 cm (the gripper closes within 1 cm of the
bottleneck). Whether a method fails by stopping a few millimetres short, or far away, is what
this summary and figure show. They read `eval/results.json` (`<set>.per_rollout.distance`).

`python -m opgen_jax.report.stops runs/*/eval/results.json --out stops.png` prints the summary
of each file and draws their histograms in one figure.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

from opgen_jax.errors import OpgenError
from opgen_jax.report.plots import _plt, save_figure

__all__ = ["stop_distances", "stop_summary", "plot_stop_distances", "SUCCESS_RADIUS_M"]

SUCCESS_RADIUS_M = 0.01  # the paper's criterion: the gripper closes within 1 cm of the bottleneck
START_SETS = ("narrow", "omni")


def stop_distances(results: dict) -> dict[str, np.ndarray]:
    """`{start set: (n,) to-go distances (m)}` of an `eval/results.json` dict.

    Raises:
      OpgenError: a start set lacks `per_rollout.distance` (results written before it existed).
    """
    out = {}
    for which in START_SETS:
        if which not in results:
            continue
        per = results[which].get("per_rollout") or {}
        if "distance" not in per:
            raise OpgenError(f"results: '{which}.per_rollout.distance' is missing; re-run `opgen evaluate`")
        out[which] = np.asarray(per["distance"], np.float64)
    return out


def stop_summary(distances: np.ndarray, radius: float = SUCCESS_RADIUS_M) -> dict:
    """Summary of to-go distances (m): n, mean, median, quartiles and 10/90 % quantiles (cm), the share
    within `radius` (the success criterion), the share just outside it (`radius` to 1.5 `radius`: a
    policy that stops there closes one pose early) and the share beyond 3 `radius` (lost)."""
    d = np.asarray(distances, np.float64)
    if d.size == 0:
        return {"n": 0}
    q = np.quantile(d, [0.1, 0.25, 0.5, 0.75, 0.9]) * 100
    return {
        "n": int(d.size),
        "mean_cm": float(d.mean() * 100),
        "median_cm": float(q[2]),
        "q10_cm": float(q[0]), "q25_cm": float(q[1]), "q75_cm": float(q[3]), "q90_cm": float(q[4]),
        "within": float(np.mean(d < radius)),
        "just_outside": float(np.mean((d >= radius) & (d < 1.5 * radius))),
        "beyond_3x": float(np.mean(d >= 3 * radius)),
    }


def plot_stop_distances(runs: dict[str, dict], path: str | os.PathLike, *, max_cm: float = 6.0,
                        bin_mm: float = 2.5, radius: float = SUCCESS_RADIUS_M) -> Path:
    """Histograms of the stop distances of several runs, one panel per start set.

    Args:
      runs: `{label: results dict}` (`eval/results.json` contents).
      path: PNG to write.
      max_cm: the last bin collects everything beyond it.
      bin_mm: bin width.
      radius: the success radius, drawn as a line.
    """
    plt = _plt()
    fig, axes = plt.subplots(1, len(START_SETS), figsize=(5 * len(START_SETS), 3.4), sharey=True)
    edges = np.arange(0.0, max_cm + 1e-9, bin_mm / 10.0)
    for ax, which in zip(np.atleast_1d(axes), START_SETS, strict=True):
        for label, res in runs.items():
            d = stop_distances(res).get(which)
            if d is None or d.size == 0:
                continue
            s = stop_summary(d, radius)
            ax.hist(np.minimum(d * 100, max_cm - 1e-6), bins=edges, histtype="step", linewidth=1.6,
                    weights=np.full(d.size, 1.0 / d.size),
                    label=f"{label}: {100 * s['within']:.0f}% < {radius * 100:g} cm, median {s['median_cm']:.1f} cm")
        ax.axvline(radius * 100, color="k", linestyle="--", linewidth=1)
        ax.set_title(which.capitalize())
        ax.set_xlabel(f"to-go distance at the stop (cm; last bin: >= {max_cm - bin_mm / 10:g})")
        ax.legend(fontsize=7, loc="upper right")
    np.atleast_1d(axes)[0].set_ylabel("share of rollouts")
    return save_figure(fig, path)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Stop-distance summary and histogram of eval/results.json files.")
    p.add_argument("results", nargs="+", help="eval/results.json files")
    p.add_argument("--out", default="stops.png", help="PNG to write")
    args = p.parse_args(argv)
    runs = {}
    for f in args.results:
        res = json.loads(Path(f).read_text())
        label = f"{res.get('task', '?')}/{res.get('method', '?')}" + (f"/{res['generator']}" if res.get("generator") else "")
        if label in runs:
            label = f"{label} ({Path(f).parent.parent.name})"
        runs[label] = res
        for which, d in stop_distances(res).items():
            print(label, which, json.dumps({k: round(v, 3) if isinstance(v, float) else v
                                            for k, v in stop_summary(d).items()}))
    print(plot_stop_distances(runs, args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

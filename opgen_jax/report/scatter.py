"""The paper's Fig. 6: object SSIM of the generated views against closed-loop success, one point per run."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from opgen_jax.report.plots import _plt, save_figure

__all__ = ["ssim_success_points", "plot_ssim_vs_success"]


def _num(x) -> float | None:
    return float(x) if isinstance(x, (int, float)) and np.isfinite(x) else None


def ssim_success_points(runs: list[dict]) -> list[dict]:
    """One point per run that has both generation metrics and evaluation results.

    Args:
      runs: dicts with `results` (eval/results.json) and `metrics` (generation/metrics.json or None).

    Returns:
      dicts {label, task, ssim, ssim_opposite, narrow, omni}: object SSIM over the whole GT scan
      (falls back to full-image SSIM when the object-masked one is absent), on the side opposite
      the demo (None when absent), and the success rates (None for a missing set).
    """
    pts = []
    for run in runs:
        m, r = run.get("metrics"), run["results"]
        if not m:
            continue
        ssim = _num(m.get("ssim_object"))
        opp = _num(m.get("ssim_object_opposite"))
        if ssim is None:
            ssim, opp = _num(m.get("ssim")), _num(m.get("ssim_opposite"))
        if ssim is None:
            continue
        sr = {w: (r[w]["successes"] / r[w]["n"] if r.get(w) and r[w]["n"] else None) for w in ("narrow", "omni")}
        label = r["method"] + (f" [{r['generator']}]" if r.get("generator") else "")
        pts.append({"label": label, "task": r["task"], "ssim": ssim, "ssim_opposite": opp, **sr})
    return pts


def plot_ssim_vs_success(points: list[dict], path: str | os.PathLike, title: str = "") -> Path:
    """Writes the scatter: one panel per start set (Narrow, Omni); x = object SSIM, y = success %;
    circles = SSIM over the whole scan, triangles = the side opposite the demo, colour = method
    [generator]. A figure with no points says so instead of failing."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), sharey=True)
    labels = sorted({p["label"] for p in points})
    cmap = plt.get_cmap("tab10")
    colour = {lab: cmap(i % 10) for i, lab in enumerate(labels)}
    for ax, which in zip(axes, ("narrow", "omni"), strict=True):
        for lab in labels:
            ps = [p for p in points if p["label"] == lab and p[which] is not None]
            if not ps:
                continue
            y = [100 * p[which] for p in ps]
            ax.scatter([p["ssim"] for p in ps], y, color=colour[lab], marker="o", s=36, label=f"{lab} (all views)")
            po = [(p["ssim_opposite"], yy) for p, yy in zip(ps, y, strict=True) if p["ssim_opposite"] is not None]
            if po:
                ax.scatter(*zip(*po, strict=True), color=colour[lab], marker="^", s=36, facecolors="none",
                           label=f"{lab} (opposite side)")
            for p, yy in zip(ps, y, strict=True):
                ax.annotate(p["task"], (p["ssim"], yy), fontsize=6, xytext=(3, 3), textcoords="offset points")
        ax.set_title(which.capitalize())
        ax.set_xlabel("object SSIM of generated views vs GT")
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
        if not points:
            ax.text(0.5, 0.5, "no runs with generation metrics", ha="center", va="center", transform=ax.transAxes)
    axes[0].set_ylabel("success rate (%)")
    if points:
        handles, names = axes[1].get_legend_handles_labels()
        h0, n0 = axes[0].get_legend_handles_labels()
        seen = dict(zip(n0 + names, h0 + handles, strict=True))
        fig.legend(seen.values(), seen.keys(), loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7)
    fig.suptitle(title or "Success rate vs SSIM (paper Fig. 6)")
    return save_figure(fig, path)

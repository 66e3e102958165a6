"""Matplotlib figures: trajectories around the mesh, SSIM vs success, per-azimuth bars."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from opgen_jax.io import atomic_path

__all__ = ["plot_trajectories_3d", "save_figure"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | os.PathLike, dpi: int = 120) -> Path:
    """Saves a matplotlib figure as PNG atomically and closes it."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format="png")
    _plt().close(fig)
    return path


def plot_trajectories_3d(
    path: str | os.PathLike,
    mesh,
    eef_poses: np.ndarray,
    episode_ends: np.ndarray,
    *,
    anchors: np.ndarray | None = None,
    bottleneck: np.ndarray | None = None,
    max_trajectories: int = 60,
    title: str = "",
) -> Path:
    """Trajectories (lines, coloured by episode) around the mesh (grey), with anchors and the
    camera's look direction every few points, seen from above-side; writes a PNG."""
    plt = _plt()
    fig = plt.figure(figsize=(6.5, 6))
    ax = fig.add_subplot(projection="3d")
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    step = max(1, len(f) // 3000)
    ax.plot_trisurf(v[:, 0], v[:, 1], v[:, 2], triangles=f[::step], color=(0.6, 0.6, 0.6, 0.5), linewidth=0)
    ends = np.asarray(episode_ends)
    starts = np.concatenate([[0], ends[:-1]])
    cmap = plt.get_cmap("viridis")
    chosen = np.linspace(0, len(ends) - 1, min(len(ends), max_trajectories)).round().astype(int)
    for j, e in enumerate(chosen):
        p = eef_poses[starts[e]:ends[e], 4:7]
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=cmap(j / max(1, len(chosen) - 1)), lw=0.9)
        ax.scatter(*p[0], color="k", s=4)
    if anchors is not None and len(anchors):
        a = np.asarray(anchors).reshape(-1, anchors.shape[-1])[:, -3:]
        ax.scatter(a[:, 0], a[:, 1], a[:, 2], color="tab:red", s=3, label="anchors")
        ax.legend(loc="upper left")
    if bottleneck is not None:
        ax.scatter(*np.asarray(bottleneck)[4:7], color="tab:orange", s=40, marker="*")
    lim = np.abs(eef_poses[:, 4:7]).max() * 1.05
    ax.set_xlim(-lim, lim), ax.set_ylim(-lim, lim), ax.set_zlim(0, lim)
    ax.set_box_aspect((1, 1, 0.5))
    ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]"), ax.set_zlabel("z [m]")
    ax.view_init(elev=35, azim=-60)
    ax.set_title(title or f"{len(ends)} trajectories, {len(eef_poses)} points")
    return save_figure(fig, path)

"""Rollout videos: labelled, upscaled frame stacks written as MP4 (OpenCV 'mp4v'), and re-run rollouts of a run's policy."""

from __future__ import annotations

import os
import uuid
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from opgen_jax.report.images import _label

__all__ = ["write_video", "read_video_frame_count", "rollout_videos"]


def write_video(
    frames: np.ndarray,
    path: str | os.PathLike,
    *,
    fps: float = 10.0,
    scale: int = 4,
    labels: Sequence[str] | None = None,
) -> Path:
    """Writes `(T, H, W, 3)` uint8 RGB frames as an MP4, nearest-upscaled by `scale`, atomically.

    Args:
      frames: `(T, H, W, 3)` uint8 RGB, T >= 1.
      path: the `.mp4` to write.
      fps: playback rate.
      scale: integer upscaling so 64x64 wrist views stay legible.
      labels: one text per frame (may hold '\\n'), drawn on a strip at the bottom.

    Returns:
      `path`.
    """
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8 or len(frames) == 0:
        raise ValueError(f"write_video: frames must be (T>=1, H, W, 3) uint8, got {frames.dtype} {frames.shape}")
    if labels is not None and len(labels) != len(frames):
        raise ValueError(f"write_video: {len(labels)} labels for {len(frames)} frames")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # Not io.atomic_path: OpenCV picks the container from the file's extension, so the temporary
    # must end in .mp4 too.
    tmp = path.with_name(f".{path.stem}.tmp-{uuid.uuid4().hex[:8]}{path.suffix or '.mp4'}")
    H, W = frames.shape[1] * scale, frames.shape[2] * scale
    writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), float(fps), (W, H))
    try:
        if not writer.isOpened():
            raise RuntimeError(f"OpenCV could not open a video writer for {path}")
        for i, f in enumerate(frames):
            tile = np.repeat(np.repeat(f, scale, axis=0), scale, axis=1)
            if labels is not None:
                tile = _label(tile, labels[i])
            writer.write(cv2.cvtColor(np.ascontiguousarray(tile), cv2.COLOR_RGB2BGR))
        writer.release()
        os.replace(tmp, path)
    finally:
        writer.release()
        if tmp.exists():
            tmp.unlink()
    return path


def read_video_frame_count(path: str | os.PathLike) -> int:
    """Frames decodable from a video file (0 when OpenCV cannot open it)."""
    cap = cv2.VideoCapture(str(path))
    n = 0
    try:
        while cap.isOpened():
            ok, _ = cap.read()
            if not ok:
                break
            n += 1
    finally:
        cap.release()
    return n


def _gt_simulator(task, demo, device):
    """The GT renderer segmented onto the constant background, as the evaluation stage builds it."""
    from opgen_jax.demo import segment_object
    from opgen_jax.evaluate import Simulator
    from opgen_jax.world.render import build_scene, render

    scene = build_scene(task.mesh, device=device)

    def fn(cams):
        out = render(scene, cams)
        return segment_object(out.rgb, out.mask), out.mask

    return Simulator.from_render_fn(fn, demo.T_eef_cam, demo.intrinsics, mesh=task.mesh, name="gt")


def rollout_videos(
    run_dir: str | os.PathLike,
    out_dir: str | os.PathLike,
    *,
    n_rollouts: int = 2,
    which: Sequence[str] = ("omni",),
    max_steps: int | None = None,
    seed: int = 0,
    device: str | None = None,
    fps: float = 10.0,
    scale: int = 4,
) -> list[Path]:
    """Re-runs a few closed-loop rollouts of a run's policy in the GT simulator and writes one MP4 each.

    The starts are the run's evaluation start set with `n_rollouts` poses (same seed and sampler
    as its evaluation, so not necessarily the same poses). Each frame is labelled with the step,
    the to-go distance to the bottleneck, and, at the end, the outcome.

    Args:
      run_dir: a run directory with `config.yaml`, `demo/demo.zarr` and `policy/`.
      out_dir: where the videos go, named `<run>_<set>_<i>.mp4`.
      n_rollouts: rollouts per start set.
      which: start sets ("narrow", "omni").
      max_steps: step limit; None = the run's `eval.max_steps`.
      seed: PRNG seed of the policy's sampling.
      device: warp device; None = the run's `device` ("auto"/"cuda" -> best available).
      fps: playback rate (the control runs at 20 Hz).
      scale: upscaling of the 64x64 frames.

    Returns:
      The videos written.

    Raises:
      FileNotFoundError: the run has no policy, demo or config (a method without a trained
        policy, or an unfinished run).
    """
    import jax
    from omegaconf import OmegaConf

    from opgen_jax.demo import load_demo
    from opgen_jax.evaluate import EvalConfig, run_start_set
    from opgen_jax.policy import Policy
    from opgen_jax.world.tasks import get_task

    run = Path(run_dir)
    for need in ("config.yaml", "demo/demo.zarr", "policy"):
        if not (run / need).exists():
            raise FileNotFoundError(f"{run / need} does not exist: no rollout video for this run")
    cfg = OmegaConf.to_container(OmegaConf.load(run / "config.yaml"), resolve=True)
    tcfg, ecfg_d = cfg.get("task") or {}, cfg.get("eval") or {}
    if device is None:
        dev = str(cfg.get("device") or "auto")
        device = "cpu" if dev == "cpu" else (dev if dev.startswith("cuda:") else None)
    task = get_task(tcfg["name"], mesh_path=tcfg.get("mesh"), scale=tcfg.get("scale"), seed=int(cfg.get("seed", 0)))
    demo = load_demo(run / "demo" / "demo.zarr")
    sim = _gt_simulator(task, demo, device)
    policy = Policy.load(run / "policy")
    fields = {f for f in EvalConfig.__dataclass_fields__ if f != "physics"}
    ecfg = EvalConfig(**{k: v for k, v in ecfg_d.items() if k in fields})
    ecfg.n_starts, ecfg.record_trajectory, ecfg.device = int(n_rollouts), True, device
    if max_steps is not None:
        ecfg.max_steps = int(max_steps)
    b = np.asarray(task.bottleneck, np.float64)
    key = jax.random.PRNGKey(seed)
    out = []
    for w in which:
        key, k = jax.random.split(key)
        res = run_start_set(policy.act, task, ecfg, w, k, simulator=sim)
        for i in range(len(res.success)):
            poses = res.trajectory[i, : int(res.steps[i]) + 1]
            frames = sim.observe(poses).images
            dist = np.linalg.norm(poses[:, 4:7] - b[4:7], axis=-1)
            labels = [f"{w} #{i} step {s}\nto-go {100 * d:.1f} cm" for s, d in enumerate(dist)]
            outcome = "SUCCESS" if res.success[i] else ("closed, missed" if res.closed[i] else "step limit")
            labels[-1] += f" {outcome}"
            # hold the last frame for a second so the outcome is readable
            hold = int(round(fps))
            frames = np.concatenate([frames, np.repeat(frames[-1:], hold, axis=0)])
            labels += [labels[-1]] * hold
            out.append(write_video(frames, Path(out_dir) / f"{run.name}_{w}_{i}.mp4", fps=fps, scale=scale,
                                   labels=labels))
    return out

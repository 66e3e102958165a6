"""Rollout videos: labelled, upscaled frame stacks written as MP4, from the rollouts a run's evaluation recorded."""

from __future__ import annotations

import contextlib
import os
import uuid
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from opgen_jax.report.images import _label

__all__ = ["write_video", "read_video_frames", "read_video_frame_count", "video_codec", "rollout_videos"]


@contextlib.contextmanager
def _ffmpeg_process():
    """imageio-ffmpeg starts ffmpeg with subprocess (fork + exec at once); JAX warns about any fork
    of its threaded process, which is moot when the child execs right away."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"os\.fork\(\) was called", category=RuntimeWarning)
        yield


def write_video(
    frames: np.ndarray,
    path: str | os.PathLike,
    *,
    fps: float = 10.0,
    scale: int = 4,
    labels: Sequence[str] | None = None,
) -> Path:
    """Writes `(T, H, W, 3)` uint8 RGB frames as an H.264 MP4, nearest-upscaled by `scale`, atomically.

    H.264 in yuv420p with the index at the front (`+faststart`) is what every browser plays
    inline (GitHub, a Markdown preview); the encoder is the ffmpeg binary of the imageio-ffmpeg
    wheel. yuv420p needs even sizes, so an odd frame is padded by one black row/column.

    Args:
      frames: `(T, H, W, 3)` uint8 RGB, T >= 1.
      path: the `.mp4` to write.
      fps: playback rate.
      scale: integer upscaling so 64x64 wrist views stay legible.
      labels: one text per frame (may hold '\\n'), drawn on a strip at the bottom.

    Returns:
      `path`.
    """
    import imageio_ffmpeg

    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8 or len(frames) == 0:
        raise ValueError(f"write_video: frames must be (T>=1, H, W, 3) uint8, got {frames.dtype} {frames.shape}")
    if labels is not None and len(labels) != len(frames):
        raise ValueError(f"write_video: {len(labels)} labels for {len(frames)} frames")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # Not io.atomic_path: ffmpeg picks the container from the file's extension, so the temporary
    # must end in .mp4 too.
    tmp = path.with_name(f".{path.stem}.tmp-{uuid.uuid4().hex[:8]}{path.suffix or '.mp4'}")
    H, W = frames.shape[1] * scale, frames.shape[2] * scale
    H2, W2 = H + H % 2, W + W % 2
    with _ffmpeg_process():
        writer = imageio_ffmpeg.write_frames(str(tmp), (W2, H2), fps=float(fps), codec="libx264", quality=None,
                                             pix_fmt_in="rgb24", pix_fmt_out="yuv420p", macro_block_size=1,
                                             ffmpeg_log_level="error",
                                             output_params=["-crf", "18", "-movflags", "+faststart"])
        writer.send(None)  # starts ffmpeg
    try:
        for i, f in enumerate(frames):
            tile = np.repeat(np.repeat(f, scale, axis=0), scale, axis=1)
            if labels is not None:
                tile = _label(tile, labels[i])
            if (H2, W2) != (H, W):
                tile = np.pad(tile, ((0, H2 - H), (0, W2 - W), (0, 0)))
            writer.send(np.ascontiguousarray(tile))
        writer.close()
        os.replace(tmp, path)
    finally:
        writer.close()
        if tmp.exists():
            tmp.unlink()
    return path


def read_video_frames(path: str | os.PathLike) -> np.ndarray:
    """All frames of a video file as `(T, H, W, 3)` uint8 RGB (decoded by imageio-ffmpeg's ffmpeg).

    Raises:
      OSError: the file cannot be decoded.
    """
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(path), pix_fmt="rgb24")
    with _ffmpeg_process():
        meta = next(gen)
    W, H = meta["size"]
    frames = [np.frombuffer(b, np.uint8).reshape(H, W, 3) for b in gen]
    return np.stack(frames) if frames else np.zeros((0, H, W, 3), np.uint8)


def video_codec(path: str | os.PathLike) -> str:
    """The codec of a video file's stream as ffmpeg names it (e.g. "h264")."""
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(path))
    try:
        with _ffmpeg_process():
            return str(next(gen)["codec"]).split()[0]
    finally:
        gen.close()


def read_video_frame_count(path: str | os.PathLike) -> int:
    """Frames decodable from a video file (0 when it cannot be decoded)."""
    try:
        return len(read_video_frames(path))
    except (OSError, RuntimeError, StopIteration):
        return 0


def rollout_videos(
    run_dir: str | os.PathLike,
    out_dir: str | os.PathLike,
    *,
    n_rollouts: int = 2,
    which: Sequence[str] = ("omni",),
    fps: float = 10.0,
    scale: int = 4,
) -> list[Path]:
    """One video per rollout the run's evaluation recorded (`eval/rollouts.npz`), no re-simulation.

    The frames are the evaluation's own simulator's views at every step of the first rollouts of
    each start set; each is labelled with the step, the to-go distance to the bottleneck, and,
    at the end, the outcome.

    Args:
      run_dir: a run folder whose evaluation has run.
      out_dir: where the videos go, named `<run>_<set>_<i>.mp4`.
      n_rollouts: at most this many rollouts per start set (the evaluation records
        `opgen_jax.stages.RECORDED_ROLLOUTS`).
      which: start sets ("narrow", "omni").
      fps: playback rate (the control runs at 20 Hz).
      scale: upscaling of the 64x64 frames.

    Returns:
      The videos written.

    Raises:
      FileNotFoundError: the run has no recorded rollouts (its evaluation has not run).
    """
    from opgen_jax.rundir import open_run

    run = open_run(run_dir)
    recorded = run.rollouts()
    out = []
    for w in which:
        rec = recorded.get(w)
        if rec is None:
            continue
        for i in range(min(int(n_rollouts), len(rec["steps"]))):
            T = int(rec["steps"][i]) + 1
            frames, dist = rec["frames"][i, :T], rec["distance"][i, :T]
            labels = [f"{w} #{i} step {s}\nto-go {100 * d:.1f} cm" for s, d in enumerate(dist)]
            outcome = "SUCCESS" if rec["success"][i] else ("closed, missed" if rec["closed"][i] else "step limit")
            labels[-1] += f" {outcome}"
            # hold the last frame for a second so the outcome is readable
            hold = int(round(fps))
            frames = np.concatenate([frames, np.repeat(frames[-1:], hold, axis=0)])
            labels += [labels[-1]] * hold
            out.append(write_video(frames, Path(out_dir) / f"{run.root.name}_{w}_{i}.mp4", fps=fps, scale=scale,
                                   labels=labels))
    return out

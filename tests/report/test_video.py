"""MP4 writing (H.264): decodes, right codec, frame count and size, colours survive; videos need recorded rollouts."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from opgen_jax.report.report import write_run_report, write_table_report
from opgen_jax.report.video import (
    read_video_frame_count,
    read_video_frames,
    rollout_videos,
    video_codec,
    write_video,
)
from tests.report._runs import make_run


def test_write_video_is_h264_that_decodes(tmp_path):
    T, H, W, scale = 7, 16, 24, 4
    colours = np.array([[200, 30, 30], [30, 200, 30], [30, 30, 200]], np.uint8)
    frames = np.stack([np.broadcast_to(colours[i % 3], (H, W, 3)) for i in range(T)]).astype(np.uint8)
    p = write_video(frames, tmp_path / "v" / "a.mp4", fps=5, scale=scale)
    assert video_codec(p) == "h264"  # what browsers play inline
    assert p.read_bytes()[4:8] == b"ftyp"  # an MP4 container
    back = read_video_frames(p)
    assert back.shape == (T, H * scale, W * scale, 3) and read_video_frame_count(p) == T
    for i in range(T):
        np.testing.assert_allclose(back[i, 8:-8, 8:-8].reshape(-1, 3).mean(0), colours[i % 3], atol=12)  # lossy
    assert sorted(x.name for x in (tmp_path / "v").iterdir()) == ["a.mp4"]  # no temporary left
    # OpenCV, the other reader people use, plays it too
    cap = cv2.VideoCapture(str(p))
    ok, bgr = cap.read()
    cap.release()
    assert ok and bgr.shape == (H * scale, W * scale, 3)


def test_odd_sizes_are_padded_to_even(tmp_path):
    p = write_video(np.full((2, 5, 7, 3), 255, np.uint8), tmp_path / "o.mp4", scale=1)
    back = read_video_frames(p)
    assert back.shape == (2, 6, 8, 3) and back[:, :5, :7].mean() > 240


def test_write_video_labels_and_errors(tmp_path):
    frames = np.zeros((3, 16, 16, 3), np.uint8)
    p = write_video(frames, tmp_path / "l.mp4", labels=["a", "b", "c"], scale=4)
    rgb = read_video_frames(p)[0]
    assert rgb[-14:].max() > 100 and rgb[:20].max() < 30  # text only in the bottom strip
    with pytest.raises(ValueError, match="labels"):
        write_video(frames, tmp_path / "x.mp4", labels=["a"])
    with pytest.raises(ValueError, match="uint8"):
        write_video(frames.astype(np.float32), tmp_path / "x.mp4")
    assert not (tmp_path / "x.mp4").exists()
    assert read_video_frame_count(tmp_path / "l.png") == 0  # no such file: nothing decodes


def test_rollout_videos_need_recorded_rollouts(tmp_path):
    d = make_run(tmp_path, "r", task="mug", method="no_aug", narrow=(0, 2), demo_frames=10)
    with pytest.raises(FileNotFoundError, match="rollouts"):
        rollout_videos(d, tmp_path / "out")
    # the table report asks only runs with recorded rollouts, so this is no note and no crash
    md = write_table_report(tmp_path, figures=False, videos=3).read_text()
    assert "## Rollout videos" not in md and "## Notes" not in md


def test_run_report_links_videos(tmp_path):
    d = make_run(tmp_path, "r", task="mug", method="op_gen", generator="hull", narrow=(1, 2), omni=(0, 2),
                 metrics={"psnr": 21.0, "ssim": 0.8, "ssim_object": 0.7, "ssim_object_opposite": 0.6})
    write_video(np.zeros((2, 8, 8, 3), np.uint8), d / "report" / "videos" / "r_omni_0.mp4")
    md = write_run_report(d).read_text()
    assert "| mug | op_gen | op | narrow | 1/2 |" in md
    assert "| ssim_object_opposite | 0.600 |" in md
    assert "[r_omni_0.mp4](videos/r_omni_0.mp4)" in md
    (d / "eval" / "results.json").write_text("{broken")
    assert "unreadable" in write_run_report(d).read_text()

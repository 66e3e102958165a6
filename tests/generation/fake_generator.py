"""A tiny stand-in for an outside novel-view model, speaking the `external` folder protocol.

For each query pose it reprojects the input view whose optical axis is closest in direction
(resized to the query size) and writes it as RGBA (alpha = that view's mask). Modes for the
error tests: `--mode fail` exits 3 with a message on stderr, `--mode wrong_count` writes one image
too few, `--mode wrong_size` writes images one pixel too wide.

Usage: python fake_generator.py IN_DIR OUT_DIR [--mode ok|fail|wrong_count|wrong_size]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("in_dir")
    ap.add_argument("out_dir")
    ap.add_argument("--mode", default="ok", choices=["ok", "fail", "wrong_count", "wrong_size"])
    a = ap.parse_args()
    in_dir, out_dir = Path(a.in_dir), Path(a.out_dir)
    if a.mode == "fail":
        print("fake_generator: CUDA out of memory (simulated)", file=sys.stderr)
        return 3
    intr = json.loads((in_dir / "intrinsics.json").read_text())
    poses = np.load(in_dir / "poses.npy")
    queries = np.load(in_dir / "query_poses.npy")
    files = sorted((in_dir / "images").glob("*.png"))
    assert len(files) == len(poses), "one image per input pose"
    images = [cv2.imread(str(f), cv2.IMREAD_COLOR) for f in files]
    masks = [cv2.imread(str(in_dir / "masks" / f.name), cv2.IMREAD_GRAYSCALE) for f in files]
    W, H = intr["queries"]["width"], intr["queries"]["height"]
    if a.mode == "wrong_size":
        W += 1
    n_out = len(queries) - (1 if a.mode == "wrong_count" else 0)
    (out_dir / "images").mkdir(parents=True, exist_ok=True)
    axes_in = poses[:, :3, 2]  # optical axes (OpenCV: +z forward)
    for q in range(n_out):
        j = int(np.argmax(axes_in @ queries[q, :3, 2]))
        rgb = cv2.resize(images[j], (W, H), interpolation=cv2.INTER_AREA)
        alpha = cv2.resize(masks[j], (W, H), interpolation=cv2.INTER_NEAREST)
        cv2.imwrite(str(out_dir / "images" / f"{q:03d}.png"), np.dstack([rgb, alpha]))
    return 0


if __name__ == "__main__":
    sys.exit(main())

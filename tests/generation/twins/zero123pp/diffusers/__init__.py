"""A test twin of Zero123++'s diffusers entry point: `DiffusionPipeline.from_pretrained(model,
custom_pipeline=...)(image, ...).images[0]` returns its 640 x 960 grid, rendered from the true object.

Put this folder first on PYTHONPATH (with its `torch` stand-in) and `opgen_jax/generation/zero123pp_run.py`
runs unchanged. The pipeline takes the condition image as Zero123++'s does (RGBA pasted on grey
127, `to_rgb_image`), then does what a perfect Zero123++ v1.2 would: finds the input camera's
azimuth and elevation about the object (silhouette and colour match against renders of the true
object, bounding box at the origin, upright), and renders the six tiles of its README's "Camera
Parameters": azimuths 30, 90, ..., 330 degrees from the input's (counter-clockwise about +z seen
from above), elevations 20, -10, ... absolute, 30-degree field of view, the object at one fixed
("normalized") size: its bounding sphere at 80 % of the half field of view, on grey 127, 3 x 2
tiles of 320 px row by row. The "model" argument is the object (`tests/generation/twins/true_object.py`).
"""

from types import SimpleNamespace

import cv2
import numpy as np
from PIL import Image

GREY = 127
FOV_DEG = 30.0
AZIMUTHS_DEG = (30.0, 90.0, 150.0, 210.0, 270.0, 330.0)
ELEVATIONS_DEG = (20.0, -10.0, 20.0, -10.0, 20.0, -10.0)
TILE = 320
FIT, CROP = 48, 32  # candidate renders, and the bounding-box crops compared


def to_rgb_image(maybe_rgba: Image.Image) -> Image.Image:
    # Zero123++ diffusers-support/pipeline.py
    if maybe_rgba.mode == "RGB":
        return maybe_rgba
    if maybe_rgba.mode == "RGBA":
        img = Image.fromarray(np.full((maybe_rgba.size[1], maybe_rgba.size[0], 3), GREY, np.uint8), "RGB")
        img.paste(maybe_rgba, mask=maybe_rgba.getchannel("A"))
        return img
    raise ValueError("Unsupported image type.", maybe_rgba.mode)


def _crop(rgb: np.ndarray, mask: np.ndarray):
    v, u = np.nonzero(mask)
    if not len(u):
        return np.zeros((CROP, CROP, 3), np.float32), np.zeros((CROP, CROP), bool)
    sl = (slice(v.min(), v.max() + 1), slice(u.min(), u.max() + 1))
    c = cv2.resize(rgb[sl].astype(np.float32), (CROP, CROP), interpolation=cv2.INTER_AREA)
    m = cv2.resize(mask[sl].astype(np.float32), (CROP, CROP), interpolation=cv2.INTER_AREA) >= 0.5
    return c, m


class EulerAncestralDiscreteScheduler:
    @classmethod
    def from_config(cls, config, **kwargs):
        return cls()


class Zero123ppTwin:
    def __init__(self, model: str):
        import sys as _sys
        from pathlib import Path as _Path

        from opgen_jax.world.render import build_scene

        # a test fixture run as a script by another interpreter: the repository root holds `tests`
        _sys.path.insert(0, str(_Path(__file__).resolve().parents[5]))
        from tests.generation.twins.true_object import load_object

        mesh = load_object(model)
        self.scene = build_scene(mesh, table=False)
        radius = float(np.linalg.norm(np.asarray(mesh.vertices), axis=1).max())
        self.distance = radius / np.sin(0.8 * np.deg2rad(FOV_DEG / 2))
        self.scheduler = SimpleNamespace(config={})
        self.device = "cpu"

    def to(self, device):
        self.device = device
        return self

    def _render(self, az, el, size, background=(1.0, 1.0, 1.0)):
        import sys as _sys
        from pathlib import Path as _Path

        from opgen_jax.world.render import render

        # a test fixture run as a script by another interpreter: the repository root holds `tests`
        _sys.path.insert(0, str(_Path(__file__).resolve().parents[5]))
        from tests.generation.twins.true_object import orbit_cameras

        return render(self.scene, orbit_cameras(az, el, self.distance, FOV_DEG, size), background=background)

    def _input_pose(self, rgb: np.ndarray) -> tuple[float, float]:
        """Azimuth and elevation (radians) of the condition view about the object."""
        mask = ~np.all(np.abs(rgb.astype(np.int16) - GREY) <= 6, axis=-1)
        c_in, m_in = _crop(rgb, mask)

        def best(az, el):
            out = self._render(az, el, FIT)
            scores = []
            for img, m in zip(out.rgb, out.mask, strict=True):
                c, mm = _crop(img, m)
                both = mm & m_in
                iou = both.sum() / max((mm | m_in).sum(), 1)
                colour = 1.0 - (np.abs(c - c_in)[both].mean() / 255.0 if both.any() else 1.0)
                scores.append(iou + colour)
            i = int(np.argmax(scores))
            return az[i], el[i]

        a, e = 0.0, np.deg2rad(25.0)
        # coarse to fine: 12 x 10 degrees over the sphere, then 3 x 2.5, then 1 x 1 about the best
        for (da, de), (na, ne) in (((12.0, 10.0), (15, 6)), ((3.0, 2.5), (4, 4)), ((1.0, 1.0), (3, 3))):
            A, E = np.meshgrid(a + np.deg2rad(da * np.arange(-na, na + 1)), e + np.deg2rad(de * np.arange(-ne, ne + 1)))
            a, e = best(A.ravel(), np.clip(E.ravel(), -np.deg2rad(60), np.deg2rad(85)))
        return a, e

    def __call__(self, image=None, prompt="", num_inference_steps=28, guidance_scale=4.0, generator=None,
                 width=640, height=960, **kwargs):
        rgb = np.asarray(to_rgb_image(image).convert("RGB"))
        az_in, _ = self._input_pose(rgb)
        az = az_in + np.deg2rad(np.asarray(AZIMUTHS_DEG))
        el = np.deg2rad(np.asarray(ELEVATIONS_DEG))
        tiles = self._render(az, el, TILE, background=(GREY / 255.0,) * 3).rgb
        grid = np.concatenate([np.concatenate(tiles[r * 2:(r + 1) * 2], axis=1) for r in range(3)], axis=0)
        assert grid.shape == (height, width, 3)
        return SimpleNamespace(images=[Image.fromarray(grid)])


class DiffusionPipeline:
    @classmethod
    def from_pretrained(cls, model, custom_pipeline=None, torch_dtype=None, **kwargs):
        return Zero123ppTwin(model)

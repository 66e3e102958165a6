"""The random crop's hidden sideways offsets: shifted-image oracles, then the real GT renderer."""

from __future__ import annotations

import numpy as np
import pytest

from opgen_jax.errors import OpgenError
from opgen_jax.report.crop_ambiguity import crop_ambiguity, crop_match, main


@pytest.fixture(scope="module")
def texture():
    return np.random.default_rng(0).integers(0, 256, (64, 64, 3)).astype(np.uint8)


def test_a_shift_inside_the_crop_range_is_matched_exactly_and_one_outside_is_not(texture):
    shifts = [(0, 0), (1, -2), (-3, 3), (2, 0), (5, 0), (0, -6)]
    views = np.stack([np.roll(texture, s, axis=(0, 1)) for s in shifts])
    m = crop_match(texture, views, 58)  # random_crop's placements: +-3 px about the centre
    for k, (sy, sx) in enumerate(shifts):
        if max(abs(sy), abs(sx)) <= 3:
            assert m["after"][k] == 0.0, (sy, sx)
            np.testing.assert_array_equal(m["shift"][k], (-sy, -sx))
        else:
            assert m["after"][k] > 20.0, (sy, sx)  # random texture: no placement reaches it
        assert (m["signal"][k] == 0.0) == ((sy, sx) == (0, 0))
    # without a crop there is one placement, so nothing is hidden
    m64 = crop_match(texture, views, 64)
    np.testing.assert_array_equal(m64["after"], m64["signal"])
    assert not m64["shift"].any()


def test_bad_shapes_and_crops_are_errors(texture):
    with pytest.raises(OpgenError, match="views must be"):
        crop_match(texture, texture, 58)
    with pytest.raises(OpgenError, match="crop 65"):
        crop_match(texture, texture[None], 65)


def test_at_the_mugs_bottleneck_the_crop_hides_a_centimetre_sideways(tmp_path):
    import cv2

    res = crop_ambiguity("mug", offsets_cm=(0.5, 1.0, 1.5), n_dirs=4, grid=tmp_path / "g.png")
    rows = {r["d_cm"]: r for r in res["rows"]}
    assert 15.0 < res["depth_m"] * 100 < 35.0  # the wrist camera some 20-30 cm from the mug
    assert res["crop_range_cm"] > 1.0  # +-3 px stand for more than the 1 cm criterion
    assert rows[1.0]["hidden"] > 0.5 and res["hidden_at_1cm"] == rows[1.0]["hidden"]
    assert rows[0.5]["signal"] < rows[1.0]["signal"] < rows[1.5]["signal"]
    for r in res["rows"]:  # the best placement is the pinhole's shift, to a pixel
        assert abs(r["shift_px"] - r["pinhole_px"]) <= 1.0, r
    assert cv2.imread(str(tmp_path / "g.png")).shape == (2 * 62 * 4, 3 * 62 * 4, 3)
    plain = crop_ambiguity("mug", crop=64, offsets_cm=(1.0,), n_dirs=4)
    assert plain["rows"][0]["hidden"] == 0.0 and plain["crop_range_cm"] == 0.0
    assert plain["rows"][0]["after"] == plain["rows"][0]["signal"] > 0.0


def test_an_unknown_task_exits_2(capsys):
    assert main(["--task", "teapot"]) == 2
    assert "unknown task 'teapot'" in capsys.readouterr().err

"""`rung=<name>`: issue 15's ladder as one config choice that sets method, generator and options."""

import pytest

from opgen_jax.compose import compose_config
from opgen_jax.errors import ConfigError
from opgen_jax.methods import generator_name


@pytest.mark.parametrize("rung, method, generator, jitter, texture", [
    ("ub_truth", "ub", "scan", 0.0, False),
    ("ub", "ub", "scan", 0.0, False),
    ("ub_nocrop", "ub", "scan", 0.0, False),
    ("ub_crop", "ub", "scan", 0.0, False),
    ("ub_turned", "ub", "scan", 0.0, False),
    ("oracle", "op_gen", "oracle", 0.0, False),
    ("hull", "op_gen", "hull", 0.0, False),
    ("hull_jitter", "op_gen", "hull", 0.3, False),
    ("hull_tex", "op_gen", "hull", 0.0, True),
    ("no_aug", "no_aug", None, 0.0, False),
])
def test_each_rung_composes_its_method(rung, method, generator, jitter, texture):
    cfg = compose_config([f"rung={rung}", "preset=smoke"])
    assert cfg.method == method
    # every rung trains on the whole image (the default since 2026-12-21) but ub_crop, which crops 58 of 64
    assert (cfg.policy.crop_size, cfg.policy.input_size) == ((58, 58) if rung == "ub_crop" else (0, 64))
    # only ub_turned starts its approaches turned
    assert cfg.atg.approach_rot_deg == (15.0 if rung == "ub_turned" else compose_config(["preset=smoke"]).atg.approach_rot_deg)
    assert generator_name(cfg) == generator
    assert cfg.policy.colour_jitter == jitter
    assert cfg.atg.centre == ("truth" if rung == "ub_truth" else "estimate")  # only ub_truth reads the true centre
    assert cfg.generator.hull.view_texture is texture
    assert cfg.generator.hull.view_silhouette is texture  # hull_tex's outline from the input masks
    # hull_tex renders its dataset with the generator; the smoke preset's mesh renderer elsewhere
    assert (cfg.augment.renderer == "generator") is texture
    # ... and meshes the hull sharper; every other rung keeps the defaults
    default_hull = compose_config(["preset=smoke"]).generator.hull
    sharp = (cfg.generator.hull.smooth_sigma, cfg.generator.hull.mask_margin_px)
    assert sharp == ((0.5, -1.6) if texture else (default_hull.smooth_sigma, default_hull.mask_margin_px))


def test_without_a_rung_nothing_changes_and_an_unknown_rung_is_a_config_error():
    assert compose_config(["preset=smoke"]) == compose_config(["preset=smoke", "method=op_gen", "generator=hull"])
    with pytest.raises(ConfigError, match="rung"):
        compose_config(["rung=top"])

"""Every pair of ATG variants is told apart on the same starts, from their outputs alone (issue 16).

Four observable features, each tied to one ingredient of the paper's Table II variants:
straight (no planner: `linear`), SLERP between the anchors (`op`, `no_vrf`, `linear`), focused
(re-focus: `op`, `mp_vrf`, `linear`) and jittery (per-point perturbation: `mp_vrf`). The five
signatures differ pairwise, so no variant can silently collapse into another.
"""

import dataclasses

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np
import pytest

from opgen_jax.atg import VARIANTS, ATGConfig, generate_trajectories, refocus, sample_starts
from opgen_jax.atg.curves import anchor_positions, batch_curves, geodesic_rotation, uses_arm
from opgen_jax.atg.planner import PlanContext, linear_paths
from opgen_jax.collision import WarpMesh, bake_sdf, eef_spheres
from opgen_jax.world.task import default_T_eef_cam

from .scene import box_task

CFG = ATGConfig(num_points=240, num_trajectories=4, num_seeds=3, num_waypoints=12, num_iters=50, num_anchors=4,
                check_points=24, azimuth_range_deg=(60.0, 120.0))
T_EC = jaxlie.SE3(jnp.asarray(default_T_eef_cam(), jnp.float32))
# Feature thresholds. Re-focused poses miss the centre by the perturbation's lever arm (5 deg at
# ~0.3 m: ~3 cm at most, ~1 cm typical); un-focused ones by the geodesic's or the arm's drift.
FOCUSED_M = 0.02
GEODESIC_DEG = 0.1  # float32 SLERP of the same rotations
STRAIGHT_M = 1e-4
JITTER_DEG = 0.5  # smooth profiles: second order in a ~1 deg step; perturbed: ~2 deg


@pytest.fixture(scope="module")
def scene():
    task = box_task()
    handle = WarpMesh(task.mesh, device="cpu")
    return task, handle, bake_sdf(handle, voxel_size=0.01, padding=0.05)


@pytest.fixture(scope="module")
def runs(scene):
    task, handle, sdf = scene
    return {v: generate_trajectories(jax.random.key(3), task, sdf, handle, dataclasses.replace(CFG, variant=v))
            for v in VARIANTS}


def _pre_grasp(task):
    g = np.asarray(task.bottleneck, np.float64).copy()
    g[4:7] -= CFG.approach_m * np.asarray(jaxlie.SO3(jnp.asarray(g[:4])).as_matrix())[:, 2]
    return g


def _straight(traj, task, n_app) -> bool:
    """Every planned position (the straight approach excluded) lies on the line from its start to the
    pre-grasp pose."""
    goal = _pre_grasp(task)[4:7]
    worst = 0.0
    for j in range(traj.num_trajectories):
        p = traj.episode(j)[: -n_app or None, 4:7].astype(np.float64)
        d = (goal - p[0]) / np.linalg.norm(goal - p[0])
        off = (p - p[0]) - ((p - p[0]) @ d)[:, None] * d
        worst = max(worst, float(np.abs(off).max()))
    return worst < STRAIGHT_M


def _slerp_deviation_deg(traj, n_app) -> float:
    """Largest angle of a planned pose from the SLERP through its episode's start, anchors and
    pre-grasp pose, the keys uniform in arc length (the resampled points are too: point m of n sits
    at fraction m / (n - 1))."""
    A = CFG.num_anchors
    u_key = np.linspace(0.0, 1.0, A + 2)
    worst = 0.0
    for j in range(traj.num_trajectories):
        ep = traj.episode(j)[: -n_app or None]
        keys = jnp.asarray(np.concatenate([ep[:1, :4], traj.anchors[j, :, :4], ep[-1:, :4]]), jnp.float32)
        u = np.arange(len(ep)) / (len(ep) - 1)
        a = np.clip(np.searchsorted(u_key, u, side="right") - 1, 0, A)
        f = jnp.asarray((u - u_key[a]) / (u_key[a + 1] - u_key[a]), jnp.float32)[:, None]
        R0, R1 = jaxlie.SO3(keys[a]), jaxlie.SO3(keys[a + 1])
        R = R0 @ jaxlie.SO3.exp(f * (R0.inverse() @ R1).log())
        dev = jnp.linalg.norm((R.inverse() @ jaxlie.SO3(jnp.asarray(ep[:, :4]))).log(), axis=-1)
        worst = max(worst, float(np.rad2deg(np.asarray(dev)).max()))
    return worst


def _signature(variant, runs, task):
    traj, st = runs[variant]
    n_app = st["approach_points"]
    return (_straight(traj, task, n_app), _slerp_deviation_deg(traj, n_app) < GEODESIC_DEG,
            st["axis_miss_median_m"] < FOCUSED_M, st["rot_jitter_median_deg"] > JITTER_DEG)


EXPECTED = {  # straight, SLERP between the anchors, focused, jittery
    "op": (False, True, True, False),
    "no_vrf": (False, True, False, False),
    "mp_only": (False, False, False, False),
    "mp_vrf": (False, False, True, True),
    "linear": (True, True, True, False),
}


@pytest.mark.parametrize("variant", sorted(EXPECTED))
def test_variant_signature(runs, scene, variant):
    assert _signature(variant, runs, scene[0]) == EXPECTED[variant], runs[variant][1]


def test_signatures_differ_pairwise(runs, scene):
    sigs = {v: _signature(v, runs, scene[0]) for v in VARIANTS}
    assert len(set(sigs.values())) == len(VARIANTS), sigs


def test_every_variant_starts_from_the_same_starts(scene, runs):
    task = scene[0]
    starts = np.asarray(sample_starts(jax.random.split(jax.random.key(3), 3)[0], task, CFG.num_trajectories,
                                      azimuth_range_deg=CFG.azimuth_range_deg, perturb_deg=CFG.start_perturb_deg))
    for v, (traj, _) in runs.items():
        # kept trajectories are a subset of the same sampled starts, in order
        idx = [int(np.argmin(np.abs(starts - s).sum(-1))) for s in traj.starts]
        np.testing.assert_allclose(traj.starts, starts[idx], atol=1e-6, err_msg=v)
        assert idx == sorted(set(idx)), v


def _curves(scene, variant, **kw):
    """The curves of `variant` on one fixed set of straight paths (same starts, same positions for
    every variant), so their anchors can be compared key for key."""
    task = scene[0]
    cfg = dataclasses.replace(CFG, variant=variant, **kw)
    starts = sample_starts(jax.random.key(5), task, 6, azimuth_range_deg=CFG.azimuth_range_deg)
    goal = jnp.asarray(_pre_grasp(task), jnp.float32)
    ctx = PlanContext(spheres=eef_spheres(), T_eef_cam=T_EC.wxyz_xyz, target=jnp.asarray(task.object_center, jnp.float32))
    keys = jax.random.split(jax.random.key(6), starts.shape[0])
    curves = batch_curves(linear_paths(starts, goal, cfg), starts, goal, keys, ctx, cfg, VARIANTS[variant]._replace(plan=True))
    return curves, starts, goal


def _angle_deg(a, b):
    return np.rad2deg(np.asarray(jnp.linalg.norm((jaxlie.SO3(a).inverse() @ jaxlie.SO3(b)).log(), axis=-1)))


@pytest.mark.parametrize("source", ["arm", "geodesic"])
def test_anchor_orientations_before_and_after_refocus(scene, source):
    """`no_vrf`'s anchors are the pre-re-focus orientation: the arm's (`mp_only`'s at the same arc
    lengths) or the start-goal geodesic's; `op`'s are those re-focused, then perturbed by at most
    `vrf_perturb_deg` (and not by nothing)."""
    target = jnp.asarray(scene[0].object_center, jnp.float32)
    no_vrf, starts, goal = _curves(scene, "no_vrf", anchor_orientation=source)
    if source == "arm":
        ref = _curves(scene, "mp_only")[0].key_rot[:, 1:-1]  # the arm's orientations at the anchors
    else:
        u = jnp.linspace(0.0, 1.0, CFG.num_anchors + 2)[1:-1]
        ref = geodesic_rotation(starts[:, None], goal, u[None, :, None]).wxyz
    assert _angle_deg(no_vrf.key_rot[:, 1:-1], ref).max() < GEODESIC_DEG
    pos = jnp.asarray(anchor_positions(no_vrf))
    exact = refocus(jaxlie.SE3.from_rotation_and_translation(jaxlie.SO3(no_vrf.key_rot[:, 1:-1]), pos), target, T_EC)
    op0 = _curves(scene, "op", anchor_orientation=source, vrf_perturb_deg=0.0)[0]
    assert _angle_deg(op0.key_rot[:, 1:-1], exact.rotation().wxyz).max() < GEODESIC_DEG  # re-focused ...
    assert _angle_deg(op0.key_rot[:, 1:-1], no_vrf.key_rot[:, 1:-1]).min() > 1.0  # ... away from the source
    pert = _angle_deg(_curves(scene, "op", anchor_orientation=source)[0].key_rot[:, 1:-1], exact.rotation().wxyz)
    assert pert.max() <= CFG.vrf_perturb_deg + 1e-3  # the perturbation is bounded ...
    assert pert.mean() > 0.2 * CFG.vrf_perturb_deg  # ... and present (uniform in [0, 5] deg)


def test_mp_only_follows_the_arm_not_the_geodesic(runs):
    _, st = runs["mp_only"]
    assert st["geodesic_deviation_mean_deg"] > 5.0
    assert st["axis_miss_median_m"] > 2 * runs["op"][1]["axis_miss_median_m"]
    assert np.isfinite(st["arm_position_error_max_m"]) and np.isfinite(st["arm_endpoint_fix_max_deg"])


def test_refocus_error_ordering(runs):
    miss = {v: runs[v][1]["axis_miss_median_m"] for v in VARIANTS}
    assert max(miss["op"], miss["mp_vrf"]) < min(miss["no_vrf"], miss["mp_only"]), miss


def test_linear_keeps_every_path(runs):
    # no collision avoidance: nothing is dropped (test_generate.py shows it colliding)
    assert runs["linear"][1]["dropped"] == 0


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_stats_are_complete_and_in_range(runs, variant):
    st = runs[variant][1]
    for k in ("in_view_fraction", "object_in_view_fraction"):
        assert 0.0 <= st[k] <= 1.0
    assert 0.0 <= st["axis_miss_median_m"] <= st["axis_miss_p95_m"]
    assert st["rot_steps_near_goal"] > 0 and st["rot_step_near_goal_mean_deg"] <= st["rot_step_near_goal_p95_deg"] + 1e-9
    # the arm's residuals wherever its joints ran: every variant under the default anchor rule
    assert ("arm_position_error_max_m" in st) == uses_arm(VARIANTS[variant], CFG)
    if uses_arm(VARIANTS[variant], CFG):
        # the arm reaches its path (before 2026-12-21: one start missed by 5.6 cm on this box)
        assert 0.0 <= st["arm_position_error_max_m"] < 0.01 and 0.0 <= st["arm_endpoint_fix_max_deg"] < 5.0


def test_anchor_orientation_arm_keeps_the_focus_and_changes_only_the_roll(scene):
    """`atg.anchor_orientation`: `op`'s anchors start from the arm's orientation (the default) or
    from the start-goal geodesic before re-focus. Both re-focus exactly (no perturbation
    here), so the two anchors at one position differ only by a roll about the line to the target,
    and that roll is not zero."""
    task, handle, sdf = scene
    target = np.asarray(task.object_center, np.float64)
    out = {}
    for source in ("geodesic", "arm"):
        cfg = dataclasses.replace(CFG, variant="op", vrf_perturb_deg=0.0, anchor_orientation=source)
        traj, st = generate_trajectories(jax.random.key(3), task, sdf, handle, cfg)
        assert ("arm_position_error_max_m" in st) == (source == "arm")  # the arm ran only for "arm"
        out[source] = {tuple(np.round(s, 6)): a for s, a in zip(traj.starts, traj.anchors, strict=True)}
    common = sorted(set(out["geodesic"]) & set(out["arm"]))
    assert common, "no start kept by both"
    rolls = []
    for s in common:
        a, b = (jaxlie.SE3(jnp.asarray(out[k][s], jnp.float32)) for k in ("geodesic", "arm"))
        np.testing.assert_allclose(np.asarray(a.translation()), np.asarray(b.translation()), atol=1e-6)
        rel = (b.rotation() @ a.rotation().inverse()).log()  # (A, 3): rotation vector, world frame
        w = target - np.asarray(a.translation(), np.float64)
        w /= np.linalg.norm(w, axis=-1, keepdims=True)
        rel = np.asarray(rel, np.float64)
        along = np.sum(rel * w, axis=-1)
        # the relative rotation is about the line to the target (float32 tolerance) ...
        np.testing.assert_allclose(rel, along[:, None] * w, atol=2e-3)
        rolls.append(np.abs(np.rad2deg(along)))
    assert np.max(rolls) > 2.0  # ... and the arm's roll is not the geodesic's


def test_anchor_orientation_is_checked():
    from opgen_jax.compose import compose_config
    from opgen_jax.errors import ConfigError
    from opgen_jax.validate import validate_config

    with pytest.raises(ConfigError, match="anchor_orientation"):
        validate_config(compose_config(["preset=smoke", "atg.anchor_orientation=arms"]))
    with pytest.raises(ConfigError, match="arm_base"):
        validate_config(compose_config(["preset=smoke", "atg.arm_base=moving"]))
    with pytest.raises(ConfigError, match="arm_base_distance"):
        validate_config(compose_config(["preset=smoke", "atg.arm_base_distance=0"]))
    with pytest.raises(ConfigError, match="arm_base_azimuths_deg"):
        validate_config(compose_config(["preset=smoke", "atg.arm_base_azimuths_deg=[]"]))
    validate_config(compose_config(["preset=smoke", "atg.arm_base=fixed"]))  # the fixed base is valid


def test_retired_arm_blend_reads_back_and_keeps_the_keys_of_runs_without_the_arm(tmp_path):
    """`atg.arm_blend` (the arm's blend into the goal, retired 2026-12-21): a run folder that wrote
    it still loads; a config whose trajectories never ran the arm keeps the cache key it had (the
    key carried arm_blend=0.3 and no base options); one that ran the arm gets a new key."""
    import yaml

    from opgen_jax.compose import compose_config
    from opgen_jax.rundir import RunDir, config_key, load_config

    cfg = compose_config(["preset=smoke", "atg.anchor_orientation=geodesic"])
    RunDir(tmp_path).write_config(cfg)
    raw = yaml.safe_load((tmp_path / "config.yaml").read_text())
    raw["atg"]["arm_blend"] = 0.3
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(raw))
    assert load_config(tmp_path).atg == cfg.atg
    part = cfg.atg.cache_key_part()
    assert part["arm_blend"] == 0.3 and not {"arm_base", "arm_base_distance", "arm_base_azimuths_deg"} & set(part)
    arm = compose_config(["preset=smoke"]).atg.cache_key_part()
    assert "arm_blend" not in arm and arm["arm_base"] == "auto"
    mp = compose_config(["preset=smoke", "atg.anchor_orientation=geodesic", "atg.variant=mp_only"]).atg
    assert "arm_blend" not in mp.cache_key_part()  # mp_only runs the arm whatever the anchors' rule
    # where the arm does not run, its options do not touch the key
    assert config_key(part) == config_key(dataclasses.replace(cfg.atg, arm_base="fixed").cache_key_part())

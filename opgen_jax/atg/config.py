"""Typed config of anchored trajectory generation (paper §III-C, Table II)."""

from __future__ import annotations

import dataclasses

__all__ = ["ATGConfig", "ANCHOR_ORIENTATIONS", "ARM_BASES"]

ANCHOR_ORIENTATIONS = ("arm", "geodesic")  # `ATGConfig.anchor_orientation`'s values
ARM_BASES = ("auto", "fixed")  # `ATGConfig.arm_base`'s values


@dataclasses.dataclass(frozen=True)
class ATGConfig:
    """Anchored trajectory generation. Defaults are the paper's scale (K = 20000 points).

    Frozen (hashable) because it is a static argument of the jitted planner. Smoke-sized values:
    `num_points=600, num_trajectories=8, num_seeds=4, num_waypoints=16, num_iters=80,
    check_points=48`.

    Attributes:
      variant: one of `atg.VARIANTS`: "op", "no_vrf", "mp_only", "mp_vrf", "linear".
      num_points: K, total poses over all trajectories (the paper's 20000).
      num_trajectories: start poses sampled (n); dropped ones give their points to the others.
      num_seeds: optimiser initialisations per start (straight line + lateral bows).
      num_waypoints: k, waypoints of a planned path, endpoints included.
      num_iters: Adam steps of the planner.
      learning_rate: Adam step size (m per step, roughly), cosine-decayed to 10 %.
      w_vel, w_acc: smoothness weights on the path's squared velocity / acceleration integrals.
      w_collision: weight of the squared collision hinge on the SDF at the EEF spheres.
      w_table: weight of the squared keep-above-table hinge.
      w_rot: weight keeping the planner's rotation residuals small and smooth.
      collision_margin: clearance (m) every EEF sphere must keep from the mesh.
      plan_buffer: extra clearance (m) the optimiser aims for beyond the margin, so the exact
        check of the resampled, re-oriented path passes.
      table_height, table_margin: spheres must stay `table_margin` above `table_height` (m).
      goal_exempt_radius: points within this distance (m) of the bottleneck are not collision-
        checked: there the gripper is meant to be close to the object (pre-grasp).
      approach_m: every trajectory ends with a straight approach of this length (m) along the
        bottleneck's approach axis (EEF +z), orientation fixed: the planner aims at the pre-grasp
        pose `approach_m` back along that axis. A collision-free planner (CuRobo in the paper) can
        only reach a grasp pose with the fingers around the object that way; without it the
        trajectories cross the collision-exempt zone from every side (measured on mug: motion
        directions within 1.5 cm of the bottleneck as spread out as far away), which leaves the
        policy's last centimetres ambiguous. 0 plans to the bottleneck itself.
      approach_cone_deg: 0 (the default): every approach runs down the one approach axis, so
        all trajectories share their last `approach_m` pose for pose, and no dataset pose lies
        beside that line. An angle (deg): each trajectory's approach direction is drawn in the
        cone of this half-angle about the axis (uniform on the cone's cap), its pre-grasp
        `approach_m` back along it; the approaches still end on the bottleneck, so a pose
        beside the axis has a label that leads back to the bottleneck (docs/stops.md, "The
        approach line").
      approach_rot_deg: 0 (the default): the approach keeps the bottleneck's orientation. An
        angle (deg): each pre-grasp orientation is the bottleneck's turned by up to this angle
        about a random axis, and the approach turns back to it (SLERP) on its way in.
      bow_max: largest lateral bow (m) of the random initialisations.
      num_anchors: anchors S_ap per trajectory, uniform in arc length (endpoints excluded).
      vrf_perturb_deg: largest random rotation (deg) added after view re-focus.
      start_perturb_deg: largest random rotation (deg) of the start orientations.
      azimuth_range_deg: (lo, hi) azimuths of the starts, degrees about world +z from +x;
        (0, 360) is omnidirectional; a centre c and half-width w is (c - w, c + w).
      radius, elevation_deg: override the task's `Workspace` ranges when not None.
      reseed_rounds: extra planning rounds (fresh seeds) for starts that failed.
      check_points: poses per trajectory for the exact collision check before resampling.
      arm_base: where the Franka Panda's base stands, for the "arm" orientation rule (`mp_only`,
        `mp_vrf`, and the anchors under `anchor_orientation="arm"`): "auto" (the default) chooses,
        per trajectory, among bases `arm_base_distance` from the object centre at
        `arm_base_azimuths_deg` from the start's azimuth, the one that reaches the start and the
        goal and whose joint-space path between them runs nearest the planned path
        (`atg.arm.place_base`); "fixed" stands it at `arm_base_xy` for every trajectory.
      arm_base_xy: (x, y) offset (m, world) of the base from the object centre with
        `arm_base="fixed"`, on the table, facing the object (-y: the built-in tasks' demonstration
        side).
      arm_base_distance: the base's distance (m) from the object centre with `arm_base="auto"`.
      arm_base_azimuths_deg: the candidate bases' azimuths (deg) about the object centre, from
        the start's, with `arm_base="auto"`.
      arm_iters: damped-least-squares IK steps per waypoint (warm-started from the previous one).
      arm_start_iters: IK steps for the start and the goal configurations (from 8 seeds each).
      arm_damping: damping of the IK (rad-scale; larger moves the joints less per step).
      centre: the object centre the trajectories use (start shell, start look-at, re-focus target):
        "estimate" (the default, every method's: from the demo's masks, `generation.centre`) or
        "truth" (the task's bounding-box centre, which the evaluation's starts face). "truth" reads
        the true object, so only the methods whose generator does (`generation.stage.READS_TRUTH`:
        `ub`, and `op_gen generator=oracle`) may set it; it measures what the estimate's error
        costs (docs/stops.md, "The object centre").
      anchor_orientation: an anchor's orientation before re-focus, for the variants with anchors
        (`op`, `no_vrf`, `linear`); the re-focus is a minimal rotation, so it keeps this
        orientation's roll about the line to the object. "arm" (the default since 2026-12-21): the
        Franka Panda's orientation there as it follows the path (`atg.arm.joint_path`, the
        `mp_only` rule), i.e. the orientation of the planned trajectory the paper samples its
        anchors along ("anchor points are uniformly sampled along this trajectory", §III-C).
        "geodesic" (before): the start-goal geodesic at the anchor's arc-length fraction
        (docs/ablations.md, "The anchors' orientation").
    """

    variant: str = "op"
    num_points: int = 20000
    num_trajectories: int = 200
    num_seeds: int = 8
    num_waypoints: int = 32
    num_iters: int = 200
    learning_rate: float = 0.01
    w_vel: float = 1.0
    w_acc: float = 0.001
    w_collision: float = 1.0e4
    w_table: float = 1.0e4
    w_rot: float = 0.1
    collision_margin: float = 0.01
    plan_buffer: float = 0.01
    table_height: float = 0.0
    table_margin: float = 0.005
    goal_exempt_radius: float = 0.03
    approach_m: float = 0.03
    approach_cone_deg: float = 0.0
    approach_rot_deg: float = 0.0
    bow_max: float = 0.2
    num_anchors: int = 8
    vrf_perturb_deg: float = 5.0
    start_perturb_deg: float = 5.0
    azimuth_range_deg: tuple[float, float] = (0.0, 360.0)
    radius: tuple[float, float] | None = None
    elevation_deg: tuple[float, float] | None = None
    reseed_rounds: int = 1
    check_points: int = 128
    arm_base: str = "auto"
    arm_base_xy: tuple[float, float] = (0.0, -0.3)
    arm_base_distance: float = 0.4
    arm_base_azimuths_deg: tuple[float, ...] = (-90.0, 90.0, -45.0, 45.0, -135.0, 135.0, 0.0, 180.0)
    arm_iters: int = 6
    arm_start_iters: int = 100
    arm_damping: float = 0.05
    centre: str = "estimate"
    anchor_orientation: str = "arm"

    def cache_key_part(self) -> dict:
        """The fields that make the ATG stage's cache key (`rundir.config_key` of this dict equals
        that of the config itself). The approach options are left out while they are 0, the
        centre while it is the estimate and the anchors' orientation while it is the geodesic (the
        only one before the option), so a run folder made before they existed keeps its key:
        its trajectories are what those values make. Where the arm does not run (`atg.curves.uses_arm`), its
        base options are left out and the retired `arm_blend` stands at the value it had, for the
        same reason: those runs' trajectories did not change with the arm's joint path
        (2026-12-21)."""
        off = {f for f in ("approach_cone_deg", "approach_rot_deg") if getattr(self, f) == 0}
        off |= {"centre"} if self.centre == "estimate" else set()
        off |= {"anchor_orientation"} if self.anchor_orientation == "geodesic" else set()
        arm = _runs_arm(self)
        off |= set() if arm else {"arm_base", "arm_base_distance", "arm_base_azimuths_deg"}
        part = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in off}
        return part if arm else {**part, "arm_blend": 0.3}


def _runs_arm(cfg: ATGConfig) -> bool:
    """`atg.curves.uses_arm` for the config's own variant (an unknown one, which the stage refuses,
    counts as running it)."""
    from opgen_jax.atg.curves import uses_arm
    from opgen_jax.atg.variants import VARIANTS

    return cfg.variant not in VARIANTS or uses_arm(VARIANTS[cfg.variant], cfg)

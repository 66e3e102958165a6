"""The six built-in tasks of the paper (drill, mug, plane, coffee pot, bin, air fryer), the task
registry and the import of a user's own mesh as a grasp-and-lift task.

Every object is built procedurally (see `assets`): primitives unioned into one watertight mesh,
10-25 cm, standing on the table (min z = 0), with vertex colours that differ clearly between the
demo side (the workspace's `demo_azimuth_deg`, always the -y half here) and the far side: logos,
stripes and a light colour in front, darker plain colours at the back.

EEF frame (task.py): origin at the tool centre point (TCP), +z approach, +y finger opening. Each
task fixes a *grasp pose* (TCP where the gripper closes, or releases for "place"); the bottleneck
is that pose backed off along its own -z by `approach` metres, and the skill replays
approach -> close -> lift / pull / (open, retreat) at 20 Hz with minimum-jerk timing.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from opgen_jax.errors import AssetError, ConfigError
from opgen_jax.world import assets as A
from opgen_jax.world.mesh_check import check_custom_mesh
from opgen_jax.world.task import PhysicsPart, Skill, Task, Workspace

__all__ = ["TASK_NAMES", "get_task", "load_custom_task", "skill_from_grasp", "eef_quat", "contact_sheet"]

TASK_NAMES = ("drill", "mug", "plane", "coffee_pot", "bin", "fryer")

FPS = 20.0
THRESHOLD_MARGIN = 0.002  # bottleneck_threshold - (largest skill distance to the centre), m
WORKSPACE_GAP = 0.10  # workspace radius min - bottleneck_threshold, at least, m
APPROACH_SPEED = 0.10  # m/s over the last centimetres before the grasp
FINGER_MAX_OPENING = 0.08  # Franka hand


# --------------------------------------------------------------------------------------------
# Poses and skills


def eef_quat(approach, opening) -> np.ndarray:
    """wxyz quaternion of an EEF frame with +z along `approach` and +y along `opening`.

    Args:
      approach: `(3,)` world direction of the EEF +z.
      opening: `(3,)` world direction of the finger opening (+y); its component along `approach`
        is removed.

    Returns:
      `(4,)` unit quaternion, w >= 0.
    """
    z = np.asarray(approach, np.float64)
    z = z / np.linalg.norm(z)
    y = np.asarray(opening, np.float64)
    y = y - np.dot(y, z) * z
    y = y / np.linalg.norm(y)
    x = np.cross(y, z)
    q = Rotation.from_matrix(np.stack([x, y, z], axis=1)).as_quat(scalar_first=True)
    return q if q[0] >= 0 else -q


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def _move(p0: np.ndarray, p1: np.ndarray, seconds: float, fps: float) -> np.ndarray:
    """Positions from p0 (excluded) to p1 (included) with minimum-jerk timing, `(n, 3)`."""
    n = max(1, int(round(seconds * fps)))
    s = _min_jerk(np.arange(1, n + 1) / n)[:, None]
    return p0 + s * (p1 - p0)


def skill_from_grasp(kind: str, grasp: np.ndarray, *, approach: float, motion: float,
                     fps: float = FPS) -> tuple[np.ndarray, Skill]:
    """The bottleneck and the skill from the grasp (or release) pose.

    grasp / drawer: approach `approach` m along +z (1 s per 10 cm), close (0.5 s), then lift
    `motion` m along world +z ("grasp") or pull it back along the EEF -z ("drawer") in 1 s, hold
    0.25 s. place: descend `approach` m onto the release pose holding (gripper 1), open (0.5 s),
    retreat `motion` m along -z (1 s).

    Args:
      kind: "grasp", "place" or "drawer".
      grasp: `(7,)` wxyz_xyz T_world_eef at the grasp / release point.
      approach: bottleneck-to-grasp distance along the EEF z, m.
      motion: lift height, pull distance or retreat distance, m.
      fps: control rate.

    Returns:
      bottleneck `(7,)` and the `Skill` (eef_poses `(S, 7)` from the bottleneck, gripper `(S,)`).
    """
    q = np.asarray(grasp[:4], np.float64)
    p_grasp = np.asarray(grasp[4:], np.float64)
    z = Rotation.from_quat(q, scalar_first=True).as_matrix()[:, 2]
    p_b = p_grasp - approach * z
    t_app = max(0.5, approach / APPROACH_SPEED)
    segs, grips = [p_b[None]], [np.array([1.0 if kind == "place" else 0.0])]
    a = _move(p_b, p_grasp, t_app, fps)
    segs.append(a)
    grips.append(np.full(len(a), 1.0 if kind == "place" else 0.0))
    hold = np.repeat(p_grasp[None], int(round(0.5 * fps)), axis=0)
    segs.append(hold)
    grips.append(np.full(len(hold), 0.0 if kind == "place" else 1.0))
    if kind == "grasp":
        end = p_grasp + np.array([0.0, 0.0, motion])
    elif kind == "drawer":
        end = p_grasp - motion * z
    elif kind == "place":
        end = p_grasp - motion * z
    else:
        raise ValueError(f"unknown task kind {kind!r}")
    m = _move(p_grasp, end, 1.0, fps)
    segs.append(m)
    segs.append(np.repeat(end[None], int(round(0.25 * fps)), axis=0))
    g_after = 0.0 if kind == "place" else 1.0
    grips.extend([np.full(len(m), g_after), np.full(int(round(0.25 * fps)), g_after)])
    pos = np.concatenate(segs)
    poses = np.concatenate([np.broadcast_to(q, (len(pos), 4)), pos], axis=1)
    bottleneck = poses[0].copy()
    return bottleneck, Skill(eef_poses=poses, gripper=np.concatenate(grips))


@dataclasses.dataclass(frozen=True)
class _Spec:
    """What a builder returns; `_finish` turns it into a Task."""

    name: str
    kind: str
    mesh: trimesh.Trimesh
    grasp: np.ndarray  # (7,) wxyz_xyz
    approach: float
    motion: float
    physics_parts: tuple[PhysicsPart, ...]
    success: dict
    demo_azimuth_deg: float


def _finish(spec: _Spec) -> Task:
    center = np.asarray(spec.mesh.bounds, np.float64).mean(axis=0)
    bottleneck, skill = skill_from_grasp(spec.kind, spec.grasp, approach=spec.approach,
                                         motion=spec.motion)
    d_b = float(np.linalg.norm(bottleneck[4:] - center))
    d_skill = float(np.linalg.norm(skill.eef_poses[:, 4:] - center, axis=1).max())
    threshold = max(d_b, d_skill) + THRESHOLD_MARGIN
    r_min = max(0.28, float(np.ceil((threshold + WORKSPACE_GAP) * 100.0) / 100.0))
    return Task(
        name=spec.name,
        kind=spec.kind,
        mesh=spec.mesh,
        object_center=center,
        bottleneck=bottleneck,
        skill=skill,
        workspace=Workspace(radius=(r_min, r_min + 0.14), elevation_deg=(25.0, 55.0),
                            demo_azimuth_deg=spec.demo_azimuth_deg),
        bottleneck_threshold=threshold,
        physics_parts=spec.physics_parts,
        success=spec.success,
    )


def _pose(approach, opening, tcp) -> np.ndarray:
    return np.concatenate([eef_quat(approach, opening), np.asarray(tcp, np.float64)])


# --------------------------------------------------------------------------------------------
# Painting helpers (points and normals in the part frame)


def _az_deg(p: np.ndarray) -> np.ndarray:
    return np.degrees(np.arctan2(p[:, 1], p[:, 0]))


def _ang_dist(a: np.ndarray, b: float) -> np.ndarray:
    return np.abs((a - b + 180.0) % 360.0 - 180.0)


def _front(p: np.ndarray) -> np.ndarray:
    """Demo side of an object: the -y half (azimuth -90 +- 90)."""
    return p[:, 1] < 0.0


def _mix(mask: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.where(mask[:, None], a, b)


def _rgb(code: str, n: int) -> np.ndarray:
    return np.broadcast_to(A.hex_rgb(code), (n, 3)).copy()


def _rot(axis, deg) -> tuple[tuple[float, float, float], float]:
    return (tuple(float(a) for a in axis), float(np.radians(deg)))


QUAT_Z_TO_X = (float(np.cos(np.pi / 4)), 0.0, float(np.sin(np.pi / 4)), 0.0)  # +90 deg about y
QUAT_Z_TO_Y = (float(np.cos(np.pi / 4)), -float(np.sin(np.pi / 4)), 0.0, 0.0)  # -90 deg about x


def _scaled_parts(parts: list[PhysicsPart], s: float) -> tuple[PhysicsPart, ...]:
    return tuple(dataclasses.replace(p, size=tuple(s * v for v in p.size),
                                     pos=tuple(s * v for v in p.pos)) for p in parts)


def _ring_walls(r_mid: float, thickness: float, z0: float, z1: float, n: int,
                body: str) -> list[PhysicsPart]:
    """`n` boxes on a circle approximating a thin vertical cylindrical wall (MuJoCo has no tube)."""
    half_w = r_mid * np.tan(np.pi / n) * 1.05
    out = []
    for k in range(n):
        phi = 2.0 * np.pi * k / n
        out.append(PhysicsPart(
            "box", (thickness / 2, float(half_w), (z1 - z0) / 2),
            pos=(float(r_mid * np.cos(phi)), float(r_mid * np.sin(phi)), (z0 + z1) / 2),
            quat=(float(np.cos(phi / 2)), 0.0, 0.0, float(np.sin(phi / 2))), body=body))
    return out


# --------------------------------------------------------------------------------------------
# The six objects. Dimensions in metres at scale 1; `s` scales the object (not the approach and
# lift distances, which belong to the gripper).


def _drill(s: float, seed: int) -> _Spec:
    """Cordless drill: battery on the table, vertical handle, horizontal motor body along +x."""
    yellow, teal, black = "#f2b705", "#2f5d62", "#1b1b1b"

    def body_paint(p, n):
        # Front (-y): yellow, black logo panel with yellow text bars, red stripe; back: dark teal.
        x, z = p[:, 0] / s, p[:, 2] / s  # part frame = world, translated to the body axis
        c = _rgb(teal, len(p))
        front = _front(p)
        c[front] = A.hex_rgb(yellow)
        logo = front & (np.abs(x - 0.01) < 0.035) & (np.abs(z) < 0.016) & (p[:, 1] / s < -0.015)
        c[logo] = A.hex_rgb(black)
        text = logo & (np.abs(z) < 0.006) & (((x - 0.01) * 180.0 % 2.0) < 1.3)
        c[text] = A.hex_rgb(yellow)
        stripe = front & (np.abs(z + 0.022) < 0.004)
        c[stripe] = A.hex_rgb("#c0392b")
        return c

    def handle_paint(p, n):
        z = p[:, 2] / s
        c = _rgb(black, len(p))
        grip = _front(p) & (p[:, 1] / s < -0.012) & ((z * 100.0 % 1.5) < 0.6)
        c[grip] = A.hex_rgb("#8a8a8a")
        return c

    def battery_paint(p, n):
        x, z = p[:, 0] / s, p[:, 2] / s
        c = _rgb("#2b2b2b", len(p))
        led = _front(p) & (p[:, 1] / s < -0.03) & (np.abs(z - 0.03) < 0.005) & (np.abs(x) < 0.03)
        c[led] = A.hex_rgb("#e74c3c")
        back_label = (p[:, 1] / s > 0.03) & (np.abs(z - 0.022) < 0.012)
        c[back_label] = A.hex_rgb("#4a4a4a")
        return c

    z_body = 0.165
    T_body = A.transform(translation=(0, 0, s * z_body))
    T_x = A.transform(_rot((0, 1, 0), 90), (0, 0, 0))
    parts = [
        A.Part(A.grid_box([s * 0.036, s * 0.030, s * 0.115], A.transform(translation=(0, 0, s * 0.0925))),
               handle_paint),
        A.Part(A.grid_box([s * 0.014, s * 0.012, s * 0.016], A.transform(translation=(s * 0.024, 0, s * 0.125))),
               A.solid("#c0392b")),
        A.Part(A.grid_box([s * 0.095, s * 0.070, s * 0.045], A.transform(translation=(0, 0, s * 0.0225))),
               battery_paint),
        A.Part(A.capsule(s * 0.030, s * 0.12, T_body @ A.transform(translation=(s * 0.015, 0, 0)) @ T_x),
               body_paint, T_body),
        A.Part(A.revolve([[0, 0], [s * 0.020, 0], [s * 0.014, s * 0.035], [0, s * 0.035]],
                         A.transform(translation=(s * 0.09, 0, s * z_body)) @ T_x), A.solid("#3a3a3a")),
        A.Part(A.cylinder(s * 0.004, s * 0.045, A.transform(translation=(s * 0.1425, 0, s * z_body)) @ T_x),
               A.solid("#c8c8c8")),
    ]
    mesh = A.build_mesh(parts, seed=seed)
    z_grasp = 0.095 * s
    grasp = _pose(approach=(0, 1, 0), opening=(1, 0, 0), tcp=(0, 0, z_grasp))
    physics = _scaled_parts([
        PhysicsPart("box", (0.018, 0.015, 0.0575), pos=(0, 0, 0.0925)),
        PhysicsPart("box", (0.0475, 0.035, 0.0225), pos=(0, 0, 0.0225)),
        PhysicsPart("capsule", (0.030, 0.060), pos=(0.015, 0, z_body), quat=QUAT_Z_TO_X),
        PhysicsPart("cylinder", (0.017, 0.0175), pos=(0.1075, 0, z_body), quat=QUAT_Z_TO_X),
    ], s)
    return _Spec("drill", "grasp", mesh, grasp, 0.10, 0.10, physics,
                 {"lift_height": 0.05, "hold_s": 5.0}, -90.0)


def _mug(s: float, seed: int) -> _Spec:
    """Mug with a torus handle at +x; grasped top-down at the front rim, fingers across the wall."""
    r_out, wall, h, bottom = 0.040 * s, 0.005 * s, 0.095 * s, 0.008 * s

    def body_paint(p, n):
        az, z, r = _az_deg(p), p[:, 2] / s, np.hypot(p[:, 0], p[:, 1])
        c = _rgb("#3b6e8f", len(p))  # back: steel blue
        outer = r > r_out - wall / 2
        front = _front(p)
        c[front & outer] = A.hex_rgb("#f4efe6")  # front: cream
        logo = front & outer & (_ang_dist(az, -90.0) < 28.0) & (np.abs(z - 0.045) < 0.022)
        c[logo] = A.hex_rgb("#c0392b")
        heart = logo & (_ang_dist(az, -90.0) < 12.0) & (np.abs(z - 0.045) < 0.009)
        c[heart] = A.hex_rgb("#f4efe6")
        stripes = front & outer & ((np.abs(z - 0.082) < 0.003) | (np.abs(z - 0.074) < 0.003))
        c[stripes] = A.hex_rgb("#1f4e9c")
        c[~outer] = A.hex_rgb("#d9d9d9")  # inside
        c[z < 0.001] = A.hex_rgb("#7a7a7a")  # foot
        return c

    body = A.revolve([[0, 0], [r_out, 0], [r_out, h], [r_out - wall, h], [r_out - wall, bottom],
                      [0, bottom]])
    cx = r_out + 0.006 * s
    ring = A.torus(0.027 * s, 0.0065 * s, A.transform(_rot((1, 0, 0), 90), (cx, 0, 0.050 * s)))
    handle = A.difference(ring, A.cylinder(r_out - wall / 2, h * 2, A.transform(translation=(0, 0, h))))
    parts = [A.Part(handle, A.solid("#2d2420")), A.Part(body, body_paint)]
    mesh = A.build_mesh(parts, seed=seed)
    r_rim = r_out - wall / 2
    grasp = _pose(approach=(0, 0, -1), opening=(0, 1, 0), tcp=(0, -r_rim, h - 0.015 * s))
    physics = [PhysicsPart("cylinder", (0.040, 0.004), pos=(0, 0, 0.004))]
    physics += _ring_walls(0.0375, 0.005, 0.0, 0.095, 16, "object")
    physics += [PhysicsPart("capsule", (0.0065, 0.022), pos=(0.073, 0, 0.050))]
    return _Spec("mug", "grasp", mesh, grasp, 0.10, 0.10, _scaled_parts(physics, s),
                 {"lift_height": 0.05, "hold_s": 5.0}, -60.0)


def _plane(s: float, seed: int) -> _Spec:
    """Toy airplane on its landing gear, nose +x; grasped top-down at the rear fuselage."""
    zf, rf = 0.040, 0.018

    def fuselage_paint(p, n):
        x, z = p[:, 0] / s, p[:, 2] / s  # frame at the fuselage axis
        c = _rgb("#5d6d7e", len(p))  # back (+y): slate grey
        front = _front(p)
        c[front] = A.hex_rgb("#f7f7f7")
        c[front & (np.abs(z) < 0.004)] = A.hex_rgb("#d62828")  # cheat line
        win = front & (np.abs(z - 0.009) < 0.0035) & (x > -0.06) & (x < 0.07) & ((x * 100 % 1.6) < 0.8)
        c[win] = A.hex_rgb("#1d3557")
        c[x > 0.105] = A.hex_rgb("#f4a261")  # nose cone
        return c

    def wing_paint(p, n):
        x, y = p[:, 0] / s, p[:, 1] / s
        c = _rgb("#f4a261", len(p))  # +y wing: orange
        c[y < 0] = A.hex_rgb("#1d7bd1")  # -y wing: blue
        c[(y < -0.05) & (np.abs(x - 0.02) < 0.014) & (n[:, 2] > 0.5)] = A.hex_rgb("#ffffff")  # roundel
        return c

    def tail_paint(p, n):
        c = _rgb("#5d6d7e", len(p))
        c[p[:, 1] < 0.0] = A.hex_rgb("#d62828")
        return c

    T_f = A.transform(translation=(0, 0, s * zf))
    T_x = A.transform(_rot((0, 1, 0), 90))
    T_y = A.transform(_rot((1, 0, 0), 90))
    parts = [
        A.Part(A.grid_box([s * 0.060, s * 0.22, s * 0.008], A.transform(translation=(s * 0.02, 0, s * 0.034))),
               wing_paint),
        A.Part(A.grid_box([s * 0.028, s * 0.09, s * 0.006], A.transform(translation=(s * -0.092, 0, s * 0.046))),
               tail_paint),
        A.Part(A.grid_box([s * 0.028, s * 0.006, s * 0.040], A.transform(translation=(s * -0.094, 0, s * 0.062))),
               tail_paint),
        A.Part(A.grid_box([s * 0.006, s * 0.070, s * 0.010], A.transform(translation=(s * 0.123, 0, s * zf))),
               A.solid("#2b2b2b")),
        A.Part(A.capsule(s * rf, s * 0.19, T_f @ T_x), fuselage_paint, T_f),
    ]
    for y in (-0.04, 0.04):
        parts.append(A.Part(A.cylinder(s * 0.011, s * 0.008, A.transform(translation=(s * 0.02, s * y, s * 0.011)) @ T_y),
                            A.solid("#1b1b1b")))
        parts.append(A.Part(A.grid_box([s * 0.006, s * 0.004, s * 0.024], A.transform(translation=(s * 0.02, s * y, s * 0.021))),
                            A.solid("#9a9a9a")))
    parts.append(A.Part(A.grid_box([s * 0.006, s * 0.006, s * 0.026], A.transform(translation=(s * -0.085, 0, s * 0.013))),
                        A.solid("#9a9a9a")))
    mesh = A.build_mesh(parts, seed=seed)
    grasp = _pose(approach=(0, 0, -1), opening=(0, 1, 0), tcp=(-0.045 * s, 0, zf * s))
    physics = _scaled_parts([
        PhysicsPart("capsule", (rf, 0.095), pos=(0, 0, zf), quat=QUAT_Z_TO_X),
        PhysicsPart("box", (0.030, 0.11, 0.004), pos=(0.02, 0, 0.034)),
        PhysicsPart("box", (0.014, 0.045, 0.003), pos=(-0.092, 0, 0.046)),
        PhysicsPart("box", (0.014, 0.003, 0.020), pos=(-0.094, 0, 0.062)),
        PhysicsPart("cylinder", (0.011, 0.004), pos=(0.02, -0.04, 0.011), quat=QUAT_Z_TO_Y),
        PhysicsPart("cylinder", (0.011, 0.004), pos=(0.02, 0.04, 0.011), quat=QUAT_Z_TO_Y),
        PhysicsPart("box", (0.003, 0.003, 0.013), pos=(-0.085, 0, 0.013)),
    ], s)
    return _Spec("plane", "grasp", mesh, grasp, 0.10, 0.10, physics,
                 {"lift_height": 0.05, "hold_s": 5.0}, -90.0)


def _coffee_pot(s: float, seed: int) -> _Spec:
    """Coffee pot: bulged body, domed lid with knob, spout at +x, loop handle at -x (grasped)."""
    profile = np.array([[0, 0], [0.055, 0], [0.060, 0.03], [0.060, 0.06], [0.052, 0.11],
                        [0.044, 0.145], [0.046, 0.150], [0.040, 0.160], [0.025, 0.168],
                        [0.010, 0.170], [0.010, 0.180], [0.0, 0.182]]) * s

    def body_paint(p, n):
        az, z = _az_deg(p), p[:, 2] / s
        c = _rgb("#1c1c1c", len(p))  # back: black enamel
        front = _front(p) & (z < 0.146)
        c[front] = A.hex_rgb("#b22222")  # front: red enamel
        label = front & (_ang_dist(az, -90.0) < 32.0) & (np.abs(z - 0.065) < 0.025)
        c[label] = A.hex_rgb("#fdf6e3")
        c[label & (np.abs(z - 0.065) < 0.004)] = A.hex_rgb("#b22222")
        bands = front & ((np.abs(z - 0.115) < 0.003) | (np.abs(z - 0.125) < 0.003))
        c[bands] = A.hex_rgb("#fdf6e3")
        c[(z >= 0.146) & (z < 0.169)] = A.hex_rgb("#b8b8b8")  # lid
        return c

    T_x = A.transform(_rot((0, 1, 0), 90))
    spout_T = A.transform(_rot((0, 1, 0), 55), (s * 0.045, 0, s * 0.07))
    parts = [
        A.Part(A.revolve(np.array([[0, 0], [0.016, 0], [0.008, 0.075], [0, 0.075]]) * s, spout_T),
               A.solid("#b22222")),
        A.Part(A.capsule(s * 0.011, s * 0.080, A.transform(translation=(s * -0.095, 0, s * 0.095))),
               A.solid("#262626")),
        A.Part(A.capsule(s * 0.009, s * 0.050, A.transform(translation=(s * -0.070, 0, s * 0.055)) @ T_x),
               A.solid("#262626")),
        A.Part(A.capsule(s * 0.009, s * 0.050, A.transform(translation=(s * -0.068, 0, s * 0.135)) @ T_x),
               A.solid("#262626")),
        A.Part(A.revolve(profile), body_paint),
    ]
    mesh = A.build_mesh(parts, seed=seed)
    grasp = _pose(approach=(1, 0, 0), opening=(0, -1, 0), tcp=(-0.095 * s, 0, 0.095 * s))
    physics = _scaled_parts([
        PhysicsPart("cylinder", (0.056, 0.075), pos=(0, 0, 0.075)),
        PhysicsPart("cylinder", (0.042, 0.016), pos=(0, 0, 0.166)),
        PhysicsPart("capsule", (0.011, 0.040), pos=(-0.095, 0, 0.095)),
        PhysicsPart("capsule", (0.009, 0.025), pos=(-0.070, 0, 0.055), quat=QUAT_Z_TO_X),
        PhysicsPart("capsule", (0.009, 0.025), pos=(-0.068, 0, 0.135), quat=QUAT_Z_TO_X),
        PhysicsPart("capsule", (0.010, 0.035), pos=(0.075, 0, 0.092),
                    quat=(float(np.cos(np.radians(27.5))), 0.0, float(np.sin(np.radians(27.5))), 0.0)),
    ], s)
    return _Spec("coffee_pot", "grasp", mesh, grasp, 0.10, 0.10, physics,
                 {"lift_height": 0.05, "hold_s": 5.0}, -120.0)


def _bin(s: float, seed: int) -> _Spec:
    """Pedal trash bin, open top; the gripper holds a paper ball and releases it over the opening."""
    r0, r1, h, wall = 0.075 * s, 0.090 * s, 0.195 * s, 0.004 * s
    lip = 0.008 * s
    profile = [[0, 0], [r0, 0], [r1, h], [r1 + 0.004 * s, h], [r1 + 0.004 * s, h + lip],
               [r1 - wall, h + lip], [r0 - wall, 0.006 * s], [0, 0.006 * s]]

    def body_paint(p, n):
        az, z = _az_deg(p), p[:, 2] / s
        r = np.hypot(p[:, 0], p[:, 1]) / s
        r_wall = 0.075 + (0.090 - 0.075) * np.clip(z / 0.195, 0, 1)
        outer = r > r_wall - 0.0025
        c = _rgb("#3d3d3d", len(p))  # back: dark grey
        front = _front(p) & outer
        c[front] = A.hex_rgb("#2e8b57")  # front: green
        band = front & (np.abs(z - 0.165) < 0.008)
        c[band] = A.hex_rgb("#f0f0f0")
        da = _ang_dist(az, -90.0) * np.pi / 180.0 * 0.08  # arc length around the logo centre
        rho = np.hypot(da, z - 0.095)
        logo = front & (rho < 0.032) & (rho > 0.020)
        c[logo] = A.hex_rgb("#f0f0f0")
        c[front & (rho < 0.010)] = A.hex_rgb("#f0f0f0")
        c[~outer & (z > 0.001)] = A.hex_rgb("#111111")  # inside
        c[z > 0.1945] = A.hex_rgb("#bdbdbd")  # lip
        return c

    parts = [
        A.Part(A.grid_box([s * 0.06, s * 0.04, s * 0.014], A.transform(translation=(0, -s * 0.088, s * 0.007))),
               A.solid("#c0c0c0")),
        A.Part(A.revolve(profile, edge=0.008), body_paint),
    ]
    mesh = A.build_mesh(parts, seed=seed)
    z_top = h + lip
    release = _pose(approach=(0, 0, -1), opening=(1, 0, 0), tcp=(0, 0, z_top + 0.02))
    r_mid = (r0 + r1) / 2 / s
    physics = [PhysicsPart("cylinder", (0.075, 0.003), pos=(0, 0, 0.003), body="fixed")]
    physics += _ring_walls(r_mid, 0.006, 0.0, 0.203, 16, "fixed")
    physics = list(_scaled_parts(physics, s))
    # The trash is held from the start: its pose is given in the EEF frame (at the TCP).
    physics.append(PhysicsPart("sphere", (0.025,), pos=(0.0, 0.0, 0.0), body="trash"))
    inner = 0.070 * s
    success = {"bin_min": (-inner, -inner, 0.0), "bin_max": (inner, inner, float(z_top)),
               "trash_radius": 0.025, "trash_frame": "eef"}
    return _Spec("bin", "place", mesh, release, 0.08, 0.06, tuple(physics), success, -90.0)


def _fryer(s: float, seed: int) -> _Spec:
    """Air fryer: housing, drawer front at -y with a protruding grip, display on the top front."""
    W, D, H = 0.20, 0.20, 0.25  # x, y, z of the housing
    y_front = -0.10

    def housing_paint(p, n):
        x, y, z = p[:, 0] / s, p[:, 1] / s, p[:, 2] / s
        c = _rgb("#1a1a1a", len(p))  # back, sides: matte black
        front = y < y_front + 0.002
        c[front] = A.hex_rgb("#b9bec4")  # front: brushed silver
        vents = (y > 0.095) & (np.abs(x) < 0.07) & (z > 0.15) & (z < 0.22) & ((z * 100 % 1.2) < 0.45)
        c[vents] = A.hex_rgb("#5a5a5a")
        top = z > H - 0.001
        c[top] = A.hex_rgb("#2c2c2c")
        c[top & (y < -0.03) & (np.hypot(x, y + 0.065) < 0.025)] = A.hex_rgb("#b9bec4")  # dial
        return c

    def drawer_paint(p, n):
        y, z = p[:, 1] / s, p[:, 2] / s
        c = _rgb("#202020", len(p))
        trim = (np.abs(z - 0.123) < 0.003) | (np.abs(z - 0.027) < 0.003)
        c[trim & (y < y_front - 0.005)] = A.hex_rgb("#d4d4d4")
        return c

    def display_paint(p, n):
        x, z = p[:, 0] / s, p[:, 2] / s
        c = _rgb("#0b1d3a", len(p))
        digits = (np.abs(z - 0.20) < 0.008) & (np.abs(x) < 0.025) & ((x * 100 % 1.2) < 0.7)
        c[digits] = A.hex_rgb("#40e0ff")
        return c

    parts = [
        A.Part(A.grid_box([s * 0.032, s * 0.040, s * 0.060], A.transform(translation=(0, s * -0.128, s * 0.08))),
               A.solid("#111111")),
        A.Part(A.grid_box([s * 0.10, s * 0.006, s * 0.045], A.transform(translation=(0, s * (y_front - 0.0015), s * 0.20))),
               display_paint),
        A.Part(A.grid_box([s * 0.17, s * 0.014, s * 0.11], A.transform(translation=(0, s * (y_front - 0.005), s * 0.075))),
               drawer_paint),
        A.Part(A.grid_box([s * W, s * D, s * H], A.transform(translation=(0, s * (y_front + D / 2), s * H / 2)),
                          edge=0.008), housing_paint),
    ]
    mesh = A.build_mesh(parts, seed=seed, max_faces=20000)
    grasp = _pose(approach=(0, 1, 0), opening=(1, 0, 0), tcp=(0, -0.136 * s, 0.08 * s))
    yb = y_front + D  # back face
    physics = _scaled_parts([
        PhysicsPart("box", (W / 2, D / 2, 0.06), pos=(0, y_front + D / 2, 0.19), body="fixed"),
        PhysicsPart("box", (W / 2, (yb - 0.0) / 2, 0.065), pos=(0, yb / 2, 0.065), body="fixed"),
        PhysicsPart("box", (W / 2, 0.05, 0.01), pos=(0, -0.05, 0.01), body="fixed"),
        PhysicsPart("box", (0.0075, 0.05, 0.055), pos=(-0.0925, -0.05, 0.075), body="fixed"),
        PhysicsPart("box", (0.0075, 0.05, 0.055), pos=(0.0925, -0.05, 0.075), body="fixed"),
        PhysicsPart("box", (0.085, 0.056, 0.055), pos=(0, -0.056, 0.075), body="drawer"),
        PhysicsPart("box", (0.016, 0.020, 0.030), pos=(0, -0.128, 0.08), body="drawer"),
    ], s)
    success = {"drawer_open": 0.06, "drawer_axis": (0.0, -1.0, 0.0), "drawer_range": 0.12}
    return _Spec("fryer", "drawer", mesh, grasp, 0.10, 0.10, physics, success, -90.0)


_BUILDERS = {
    "drill": _drill,
    "mug": _mug,
    "plane": _plane,
    "coffee_pot": _coffee_pot,
    "bin": _bin,
    "fryer": _fryer,
}


def get_task(name: str, *, mesh_path: str | None = None, scale: float | None = None,
             seed: int = 0, up: str = "z") -> Task:
    """Builds a task by name.

    Args:
      name: one of `TASK_NAMES`, or "custom" (needs `mesh_path`).
      mesh_path: the mesh file of a custom task (OBJ+MTL+texture, GLB/GLTF, PLY, ...).
      scale: built-in tasks: uniform size factor of the object (default 1; the approach and lift
        distances stay as they are). Custom: metres per mesh unit (default: fit 0.18 m).
      seed: seed of the colour grain (geometry and poses do not depend on it).
      up: custom only: the mesh file's up axis, "z" or "y" (see `load_custom_task`).

    Returns:
      The `Task`; the same arguments give identical arrays.

    Raises:
      ConfigError: unknown name, a missing `mesh_path` for "custom", or a bad `scale`.
      AssetError: an unreadable custom mesh (see `load_custom_task`).
    """
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        raise ConfigError(f"task.scale must be a positive number, got {scale!r}")
    if name == "custom":
        if not mesh_path:
            raise ConfigError("task=custom needs a mesh file: add task.mesh=<path to .obj/.glb/.ply>")
        return load_custom_task(mesh_path, scale=scale, up=up)
    if name not in _BUILDERS:
        valid = ", ".join(TASK_NAMES + ("custom",))
        raise ConfigError(f"unknown task {name!r}; valid task names: {valid}")
    if mesh_path:
        raise ConfigError(f"task.mesh is only used with task=custom, not task={name}")
    s = 1.0 if scale is None else float(scale)
    return _finish(_BUILDERS[name](s, int(seed)))


# --------------------------------------------------------------------------------------------
# Custom mesh import


def _load_mesh(path: str) -> trimesh.Trimesh:
    hint = "export it as a textured OBJ (+MTL + image), GLB or PLY with vertex colours"
    if not os.path.isfile(path):
        raise AssetError(f"task.mesh: file not found: {path!r}; give the path to a mesh file ({hint})")
    try:
        loaded = trimesh.load(path, process=True)
    except Exception as e:  # trimesh raises many types for unreadable files
        raise AssetError(f"task.mesh: cannot read {path!r} as a mesh ({type(e).__name__}: {e}); {hint}") from e
    if isinstance(loaded, trimesh.Scene):
        geoms = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh) and len(g.faces) > 0]
        if not geoms:
            raise AssetError(f"task.mesh: {path!r} contains no triangle geometry; {hint}")
        mesh = geoms[0] if len(geoms) == 1 else trimesh.util.concatenate(geoms)
    elif isinstance(loaded, trimesh.Trimesh):
        mesh = loaded
    else:
        raise AssetError(f"task.mesh: {path!r} holds a {type(loaded).__name__}, not a triangle mesh; {hint}")
    if len(mesh.faces) == 0 or len(mesh.vertices) < 3:
        raise AssetError(f"task.mesh: {path!r} has no faces; {hint}")
    ext = mesh.extents
    if not np.all(np.isfinite(mesh.vertices)) or float(np.max(ext)) <= 0.0:
        raise AssetError(f"task.mesh: {path!r} is degenerate (extents {ext.tolist()}); {hint}")
    return mesh


def load_custom_task(path: str, *, target_size: float = 0.18, up: str = "z",
                     scale: float | None = None, seed: int = 0) -> Task:
    """Imports a user's mesh as a grasp-and-lift task.

    The mesh is rotated so that `up` is world +z, scaled so its largest extent is `target_size`
    (or by `scale` metres per unit), and placed with its bounding-box centre over the origin and
    its lowest point on the table. Its texture or vertex colours are kept.

    Grasp rule: top-down, over the bounding-box centre. The fingers open along the narrowest
    horizontal direction of the object (the short side of the minimum-area rectangle around its
    footprint), so the gripper closes across its thinnest width. The TCP closes `min(2.5 cm, h/2)`
    below the top (h = height); the bottleneck is 10 cm above the top along the vertical, and the
    skill descends, closes and lifts 10 cm. It is a geometric default: objects wider than the
    gripper (8 cm) in every direction, or hollow at the centre, need a hand-made task.

    Args:
      path: mesh file (anything trimesh reads: OBJ+MTL+image, GLB/GLTF, PLY, STL, OFF).
      target_size: largest extent after scaling, metres (ignored when `scale` is given).
      up: the mesh's up axis, "z" or "y" (GLB/GLTF files are y-up by convention).
      scale: metres per mesh unit, overriding `target_size`.
      seed: unused by the geometry; kept for a uniform signature.

    Returns:
      A `Task` named "custom", kind "grasp".

    Raises:
      AssetError: a missing, unreadable, empty or non-mesh file.
      ConfigError: a bad `up` or size.
    """
    del seed
    if up not in ("z", "y"):
        raise ConfigError(f"task.up must be 'z' or 'y', got {up!r}")
    if not (np.isfinite(target_size) and target_size > 0):
        raise ConfigError(f"task.target_size must be a positive number of metres, got {target_size!r}")
    mesh = _load_mesh(os.fspath(path)).copy()
    if up == "y":
        mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    factor = float(scale) if scale is not None else target_size / float(np.max(mesh.extents))
    mesh.apply_scale(factor)
    mesh = check_custom_mesh(mesh, os.fspath(path), scale=scale)  # opgen_jax/world/mesh_check.py
    lo, hi = mesh.bounds
    mesh.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    lo, hi = np.asarray(mesh.bounds)
    height = float(hi[2] - lo[2])
    footprint = np.asarray(mesh.convex_hull.vertices)[:, :2] if len(mesh.vertices) > 3 else mesh.vertices[:, :2]
    T2, rect = trimesh.bounds.oriented_bounds_2D(footprint)
    # T2 maps footprint points into the rectangle's frame; its inverse's columns are the axes.
    axes = np.linalg.inv(T2)[:2, :2]
    narrow = axes[:, int(np.argmin(rect))]
    opening = np.array([narrow[0], narrow[1], 0.0])
    depth = min(0.025, height / 2.0)
    grasp = _pose(approach=(0, 0, -1), opening=opening, tcp=(0.0, 0.0, hi[2] - depth))
    approach = 0.10 + depth
    width = float(np.min(rect))
    ext = hi - lo
    physics = (PhysicsPart("box", tuple(float(v) for v in (ext[0] / 2, ext[1] / 2, ext[2] / 2)),
                           pos=tuple(float(v) for v in (lo + hi) / 2)),)
    success = {"lift_height": 0.05, "hold_s": 5.0, "grasp_width": width,
               "graspable": bool(width <= FINGER_MAX_OPENING)}
    return _finish(_Spec("custom", "grasp", mesh, grasp, approach, 0.10, physics, success, -90.0))


def contact_sheet(names=TASK_NAMES, *, size: int = 128, elevation_deg: float = 35.0,
                  distance: float = 0.5, device: str | None = None) -> np.ndarray:
    """GT renders of tasks for a visual check: one row per task, four views 90 degrees apart
    starting at the demo azimuth, then the wrist camera at the bottleneck.

    Args:
      names: task names.
      size: tile side in pixels.
      elevation_deg: elevation of the four orbit views.
      distance: orbit radius around the object centre, m.
      device: warp device (default: CUDA if available).

    Returns:
      `(len(names) * size, 5 * size, 3)` uint8 image.
    """
    import jax.numpy as jnp
    import jaxlie

    from opgen_jax.geometry import Cameras, Intrinsics, look_at
    from opgen_jax.world.render import build_scene, render
    from opgen_jax.world.task import default_T_eef_cam

    rows = []
    for name in names:
        task = get_task(name)
        c = np.asarray(task.object_center)
        el = np.radians(elevation_deg)
        az = np.radians(task.workspace.demo_azimuth_deg + 90.0 * np.arange(4))
        eyes = c + distance * np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az),
                                        np.full(4, np.sin(el))], axis=1)
        orbit = look_at(jnp.asarray(eyes), jnp.asarray(np.broadcast_to(c, (4, 3)))).wxyz_xyz
        wrist = (jaxlie.SE3(jnp.asarray(task.bottleneck, jnp.float32))
                 @ jaxlie.SE3(jnp.asarray(default_T_eef_cam(), jnp.float32))).wxyz_xyz[None]
        scene = build_scene(task.mesh, device=device)
        a = render(scene, Cameras(poses=orbit, intrinsics=Intrinsics.from_fov(40.0, size, size))).rgb
        b = render(scene, Cameras(poses=wrist, intrinsics=Intrinsics.from_fov(70.0, size, size))).rgb
        rows.append(np.concatenate([*a, b[0]], axis=1))
    return np.concatenate(rows, axis=0)

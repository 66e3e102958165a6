"""MJCF text of the physics-check scene: table, the task's primitives and a mocap-driven parallel-jaw gripper.

Gripper geometry (EEF frame = the `hand` body frame: origin at the TCP, +z approach, +y finger
opening; see `opgen_jax.world.task`): two box pads, 8 cm apart when open (Franka hand), 2.4 cm
wide, 5.2 cm long from z = -4.5 cm to a tip 7 mm beyond the TCP (as the collision spheres of
`opgen_jax.collision.config`), on slide joints coupled like the Franka's mimic joint; a palm behind
them. The hand is welded to a mocap body that the replay drives; gravity compensation keeps the
weld from sagging under the hand's own weight.
"""

from __future__ import annotations

import numpy as np

from opgen_jax.world.task import PhysicsPart, Task

__all__ = ["build_mjcf", "FINGER_TRAVEL", "PAD_HALF", "PAD_CENTRE_Z", "CLOSE_TARGET"]

FINGER_TRAVEL = 0.04  # each finger closes this far from open (pads meet at the centre)
PAD_HALF = (0.012, 0.005, 0.026)  # half-extents of a pad box (x, y thickness, z length)
PAD_CENTRE_Z = -0.019  # pads span z in [-0.045, 0.007]
CLOSE_TARGET = 0.06  # position target past the travel, so the grip force does not fade on contact
_KP = 1000.0  # N/m of the finger position actuators
# Finger damping, N s/m: caps the closing speed near grip_force / damping (0.2 m/s), so a pad moves
# under 0.5 mm a step and cannot tunnel through a 5 mm mug wall.
_FINGER_DAMPING = 200.0


def _f(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.atleast_1d(v))


def _geom(p: PhysicsPart, name: str, extra: str = "") -> str:
    if p.kind not in ("box", "cylinder", "capsule", "sphere"):
        raise ValueError(f"physics part {name}: kind {p.kind!r} is not box/cylinder/capsule/sphere")
    return (f'<geom name="{name}" type="{p.kind}" size="{_f(p.size)}" pos="{_f(p.pos)}" '
            f'quat="{_f(p.quat)}" {extra}/>')


def build_mjcf(task: Task, *, timestep: float, friction: float, grip_force: float,
               object_density: float, trash_density: float) -> str:
    """The scene as MJCF text (bodies: "object" free, "drawer" on a slide joint, "trash" free,
    "fixed" parts welded to the world, "hand" welded to the mocap body "hand_target").

    Args:
      task: the task; `physics_parts` in the world frame, except "trash" parts in the EEF frame
        (placed at reset by the caller).
      timestep: MuJoCo step, s.
      friction: sliding friction of pads and objects.
      grip_force: force limit of each finger actuator, N.
      object_density, trash_density: kg/m^3.

    Returns:
      The MJCF XML string.
    """
    parts = {"object": [], "drawer": [], "trash": [], "fixed": []}
    for i, p in enumerate(task.physics_parts):
        if p.body not in parts:
            raise ValueError(f"task {task.name}: physics part {i} has body {p.body!r}; use one of {tuple(parts)}")
        parts[p.body].append((i, p))
    fr = f'friction="{friction:.6g} 0.01 0.0002"'
    world = []
    for i, p in parts["fixed"]:
        world.append(_geom(p, f"fixed_{i}", fr))
    bodies = []
    if parts["object"]:
        geoms = "\n      ".join(_geom(p, f"object_{i}", f'{fr} density="{object_density:.6g}"') for i, p in parts["object"])
        bodies.append(f'<body name="object" pos="0 0 0">\n      <freejoint name="object_free"/>\n      {geoms}\n    </body>')
    if parts["drawer"]:
        axis = np.asarray(task.success.get("drawer_axis", (0.0, -1.0, 0.0)), np.float64)
        axis = axis / np.linalg.norm(axis)
        rng = float(task.success.get("drawer_range", 0.15))
        geoms = "\n      ".join(_geom(p, f"drawer_{i}", f'{fr} density="{object_density:.6g}"') for i, p in parts["drawer"])
        bodies.append(
            f'<body name="drawer" pos="0 0 0">\n      <joint name="drawer_slide" type="slide" axis="{_f(axis)}" '
            f'range="0 {rng:.6g}" limited="true" damping="5" frictionloss="0.5"/>\n      {geoms}\n    </body>')
    if parts["trash"]:
        geoms = "\n      ".join(_geom(p, f"trash_{i}", f'{fr} density="{trash_density:.6g}"') for i, p in parts["trash"])
        bodies.append(f'<body name="trash" pos="0 0 1">\n      <freejoint name="trash_free"/>\n      {geoms}\n    </body>')
    px, py, pz = PAD_HALF
    y_open = FINGER_TRAVEL + py
    hand = f"""<body name="hand_target" mocap="true" pos="0 0 0.5"/>
    <body name="hand" pos="0 0 0.5" gravcomp="1">
      <freejoint name="hand_free"/>
      <geom name="palm" type="box" size="0.02 0.055 0.015" pos="0 0 -0.06" mass="0.5" {fr}/>
      <body name="finger_pos" gravcomp="1">
        <joint name="finger_pos" type="slide" axis="0 -1 0" range="0 {FINGER_TRAVEL}" limited="true" damping="{_FINGER_DAMPING:g}"/>
        <geom name="pad_pos" type="box" size="{px} {py} {pz}" pos="0 {y_open} {PAD_CENTRE_Z}" mass="0.05" condim="4" {fr}/>
      </body>
      <body name="finger_neg" gravcomp="1">
        <joint name="finger_neg" type="slide" axis="0 1 0" range="0 {FINGER_TRAVEL}" limited="true" damping="{_FINGER_DAMPING:g}"/>
        <geom name="pad_neg" type="box" size="{px} {py} {pz}" pos="0 {-y_open} {PAD_CENTRE_Z}" mass="0.05" condim="4" {fr}/>
      </body>
    </body>"""
    excludes = ['<exclude body1="finger_pos" body2="finger_neg"/>']
    if parts["drawer"]:
        # the slide joint already holds the drawer in its housing; flush contacts would jam it
        excludes.append('<exclude body1="world" body2="drawer"/>')
    nl = "\n    "
    return f"""<mujoco model="opgen_physics_{task.name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep:.6g}" gravity="0 0 -9.81" cone="elliptic" impratio="10" integrator="implicitfast"/>
  <default>
    <geom condim="4" solref="0.004 1" solimp="0.95 0.99 0.001"/>
  </default>
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1"/>
    <geom name="table" type="plane" size="2 2 0.1" {fr}/>
    {nl.join(world)}
    {nl.join(bodies)}
    {hand}
  </worldbody>
  <contact>
    {nl.join(excludes)}
  </contact>
  <equality>
    <weld body1="hand_target" body2="hand" relpose="0 0 0 1 0 0 0" solref="0.01 1"/>
    <joint joint1="finger_pos" joint2="finger_neg"/>
  </equality>
  <actuator>
    <position name="act_pos" joint="finger_pos" kp="{_KP}" ctrlrange="0 {CLOSE_TARGET}" forcerange="-{grip_force:.6g} {grip_force:.6g}"/>
    <position name="act_neg" joint="finger_neg" kp="{_KP}" ctrlrange="0 {CLOSE_TARGET}" forcerange="-{grip_force:.6g} {grip_force:.6g}"/>
  </actuator>
</mujoco>
"""

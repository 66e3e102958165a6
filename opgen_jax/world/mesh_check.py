"""Sanity of a custom task's mesh: finite, solid enough, not flat, a graspable size, standing upright.

`load_custom_task` used to check only that the file is readable, so a NaN vertex (which trimesh
drops with its faces, leaving an open box), a single triangle, a flat sheet, `task.scale=1000`
(the camera inside the object) or `task.scale=0.001` (an invisible object) all gave a
"successful" demo. `check_custom_mesh` refuses those with one message naming the file, what is
wrong and how to fix it; small holes are filled, and that repair is stated on stderr.
"""

from __future__ import annotations

import sys

import numpy as np
import trimesh

from opgen_jax.errors import AssetError, ConfigError

__all__ = ["check_custom_mesh", "MIN_SIZE_M", "MAX_SIZE_M", "MAX_HOLE_FRACTION"]

MIN_SIZE_M, MAX_SIZE_M = 0.03, 0.50  # largest extent: what the wrist camera and the gripper handle
MAX_HOLE_FRACTION = 0.02  # hole area / surface area left after filling the small holes (scans have a few)
MIN_THICKNESS = 0.02  # smallest extent / largest extent: below this the mesh is a sheet
_AXES = {"+x": (0, 1.0), "-x": (0, -1.0), "+y": (1, 1.0), "-y": (1, -1.0), "+z": (2, 1.0), "-z": (2, -1.0)}


def _hole_fraction(mesh: trimesh.Trimesh) -> float:
    """Area of the mesh's holes (each boundary loop closed by a fan) over its surface area."""
    if mesh.is_watertight:
        return 0.0
    try:
        loops = mesh.outline().discrete
    except Exception:  # noqa: BLE001 - boundary edges that form no loop: count them as one big hole
        return 1.0
    area = 0.0
    for loop in loops:
        c = loop.mean(axis=0)
        area += 0.5 * float(np.linalg.norm(np.cross(loop[:-1] - c, loop[1:] - c), axis=1).sum())
    return area / max(float(mesh.area), 1e-12)


def _base_share(mesh: trimesh.Trimesh, axis: str) -> float:
    """Share of the footprint (normal to `axis` as up) covered by flat, downward faces at the bottom."""
    i, sign = _AXES[axis]
    up = np.zeros(3)
    up[i] = sign
    height = mesh.vertices @ up
    lo, span = float(height.min()), float(np.ptp(height))
    centroid_h = mesh.triangles_center @ up
    down = (mesh.face_normals @ up) < -0.985  # within 10 degrees of straight down
    bottom = centroid_h < lo + 0.01 * max(span, 1e-9)
    base = float(np.sum(mesh.area_faces[down & bottom]))
    others = [j for j in range(3) if j != i]
    ext = np.ptp(mesh.vertices[:, others], axis=0)
    footprint = float(ext[0] * ext[1])
    return base / footprint if footprint > 0 else 0.0


def check_custom_mesh(mesh: trimesh.Trimesh, path: str, *, scale: float | None = None) -> trimesh.Trimesh:
    """Checks (and where safe repairs) a custom mesh already rotated z-up and scaled to metres.

    Args:
      mesh: the loaded mesh, after `load_custom_task`'s rotation and scaling.
      path: its file (re-read without trimesh's clean-up to find non-finite vertices).
      scale: the user's `task.scale` (None: fitted to the default size), for the size message.

    Returns:
      The mesh, with small holes filled (stated on stderr) when that closes it.

    Raises:
      AssetError: non-finite vertices, too few faces, a flat or open mesh, or an object lying on
        its side (the up axis it seems to have is named).
      ConfigError: a `task.scale` giving an object outside 3-50 cm.
    """
    try:
        raw = trimesh.load(path, process=False, force="mesh")
        raw_v = np.asarray(raw.vertices, np.float64)
    except Exception:  # noqa: BLE001 - the file was read once already; a scene that won't flatten is skipped
        raw_v = np.zeros((0, 3))
    bad = ~np.all(np.isfinite(raw_v), axis=1)
    if bad.any():
        raise AssetError(f"task.mesh: {path!r} has {int(bad.sum())} vertex(es) with NaN or infinite coordinates "
                         f"(first: vertex {int(np.argmax(bad))}); they would be dropped with their faces, leaving "
                         "a hole: fix or re-export the mesh")
    if len(mesh.faces) < 4:
        raise AssetError(f"task.mesh: {path!r} has {len(mesh.faces)} face(s); an object needs a closed surface "
                         "(at least a tetrahedron's 4)")
    ext = np.asarray(mesh.extents, np.float64)
    largest = float(ext.max())
    if not largest > 0 or float(ext.min()) / largest < MIN_THICKNESS:
        raise AssetError(f"task.mesh: {path!r} is flat (extents {np.round(ext, 4).tolist()} m): a sheet has no "
                         "volume to grasp; give a solid mesh")
    if not MIN_SIZE_M <= largest <= MAX_SIZE_M:
        if scale is not None:
            fit = 0.18 * float(scale) / largest
            raise ConfigError(f"task.scale={scale} makes {path!r} {largest * 100:.3g} cm across; objects of "
                              f"{MIN_SIZE_M * 100:.0f}-{MAX_SIZE_M * 100:.0f} cm fit the gripper and the wrist camera: "
                              f"use task.scale={fit:.3g} (18 cm), or leave task.scale unset to fit 18 cm")
        raise AssetError(f"task.mesh: {path!r} is {largest * 100:.3g} cm across after fitting; expected "
                         f"{MIN_SIZE_M * 100:.0f}-{MAX_SIZE_M * 100:.0f} cm")
    frac = _hole_fraction(mesh)
    if frac > 0:
        fixed = mesh.copy()
        trimesh.repair.fill_holes(fixed)
        after = _hole_fraction(fixed)
        if after < frac:
            print(f"task.mesh: {path!r} has holes ({frac * 100:.2g}% of its area); filled the small ones "
                  f"({after * 100:.2g}% left)", file=sys.stderr)
            mesh, frac = fixed, after
        if frac > MAX_HOLE_FRACTION:
            raise AssetError(f"task.mesh: {path!r} is open: its holes are {frac * 100:.2g}% of its surface (at most "
                             f"{MAX_HOLE_FRACTION * 100:.0f}%), so it has no inside for collision checks; close it "
                             "(MeshLab/Blender 'fill holes') and re-export")
    shares = {a: _base_share(mesh, a) for a in _AXES}
    best = max(shares, key=shares.get)
    if best != "+z" and shares[best] > 0.3 and shares["+z"] < 0.4 * shares[best]:
        base = ("-" if best[0] == "+" else "+") + best[1]
        how = ", or load it with up=\"y\" (get_task/load_custom_task)" if best == "+y" else ""
        raise AssetError(f"task.mesh: {path!r} would lie on its side: its flat base faces {base}, so the file "
                         f"looks {best}-up ({shares[best] * 100:.0f}% of the footprint rests flat that way, "
                         f"{shares['+z'] * 100:.0f}% with z up); rotate it so that {best} points up (z-up) and "
                         f"re-export{how}")
    return mesh

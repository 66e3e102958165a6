"""Custom meshes that would give a "successful" but meaningless demo are refused before any stage."""

import numpy as np
import pytest
import trimesh

from opgen_jax.world.tasks import get_task

from .conftest import assert_one_line_error, opgen_in_process


def _nan_vertex(path):
    trimesh.creation.box((0.1, 0.06, 0.12)).export(path)
    lines = path.read_text().splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith("v "))
    lines[i] = "v nan 0 0"
    path.write_text("\n".join(lines) + "\n")


def _triangle(path):
    trimesh.Trimesh([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], [[0, 1, 2]], process=False).export(path)


def _flat(path):
    v = [[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0.1, 0.1, 0]]
    trimesh.Trimesh(v, [[0, 1, 2], [1, 3, 2], [0, 2, 1], [1, 2, 3]], process=False).export(path)


def _dome(path):  # a hemisphere without its floor: half of its surface is missing
    m = trimesh.creation.icosphere(3, 0.05)
    m.update_faces(m.triangles_center[:, 2] > 0.0)
    m.export(path)


def _on_its_side(path):  # a cylinder (a can) saved y-up
    m = trimesh.creation.cylinder(0.04, 0.1, sections=32)
    m.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    m.export(path)


def _box(path):
    trimesh.creation.box((0.1, 0.06, 0.12)).export(path)


CASES = {
    "nan_vertex": (_nan_vertex, [], "NaN"),
    "single_triangle": (_triangle, [], "1 face"),
    "zero_height": (_flat, [], "flat"),
    "open_dome": (_dome, [], "open"),
    "lying_on_its_side": (_on_its_side, [], "+y-up"),
    "scale_1000": (_box, ["task.scale=1000"], "task.scale=1000"),
    "scale_0.001": (_box, ["task.scale=0.001"], "task.scale=0.001"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_custom_mesh(capsys, tmp_path, case):
    make, extra, needle = CASES[case]
    path = tmp_path / f"{case}.obj"
    make(path)
    run = tmp_path / "run"
    rc, _, err = opgen_in_process(capsys, "demo", "task=custom", f"task.mesh={path}", *extra, "device=cpu",
                                  f"run_dir={run}")
    assert_one_line_error(rc, err, str(path) if "scale" not in case else "cm", needle)
    assert not run.exists()


def test_small_holes_are_filled_and_said(capsys, tmp_path):
    m = trimesh.creation.box((0.1, 0.1, 0.1))
    m.update_faces(np.arange(len(m.faces))[2:])  # one triangle pair (a side) missing
    path = tmp_path / "open_box.obj"
    m.export(path)
    task = get_task("custom", mesh_path=str(path))
    assert "filled" in capsys.readouterr().err
    assert task.mesh.is_watertight


@pytest.mark.parametrize("name", ["mug", "drill", "bin", "fryer", "coffee_pot", "plane"])
def test_the_built_in_objects_pass_as_custom_meshes(tmp_path, name):
    path = tmp_path / f"{name}.obj"
    get_task(name).mesh.export(path)
    task = get_task("custom", mesh_path=str(path))
    assert 0.17 < float(np.max(task.mesh.extents)) < 0.19

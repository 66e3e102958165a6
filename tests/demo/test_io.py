"""Demo save/load round trips and one validation error per malformed field."""

import jax.numpy as jnp
import numpy as np
import pytest
import zarr

from opgen_jax.demo import (
    Demo,
    compose_actions,
    label_actions,
    load_demo,
    save_demo,
    segment_bottleneck,
)
from opgen_jax.errors import DemoError
from opgen_jax.geometry import Intrinsics, look_at

T_FRAMES, HW = 12, 8


def make_demo() -> Demo:
    """A small synthetic demo: the EEF moves straight at the object centre, camera = EEF."""
    center = np.array([0.0, 0.0, 0.05])
    pos = np.linspace([0.4, 0.0, 0.3], [0.08, 0.0, 0.1], T_FRAMES)
    eef = np.asarray(look_at(jnp.asarray(pos), jnp.asarray(center)).wxyz_xyz, np.float64)
    rng = np.random.default_rng(0)
    grip = np.zeros(T_FRAMES, np.float32)
    grip[-3:] = 1
    return Demo(
        images=rng.integers(0, 255, (T_FRAMES, HW, HW, 3), dtype=np.uint8),
        masks=rng.random((T_FRAMES, HW, HW)) > 0.5,
        depth=rng.random((T_FRAMES, HW, HW)).astype(np.float32),
        eef_poses=eef.astype(np.float32),
        cam_poses=eef.astype(np.float32),
        actions=label_actions(eef, grip),
        gripper=grip,
        intrinsics=Intrinsics.from_fov(60.0, HW, HW),
        T_eef_cam=np.array([1.0, 0, 0, 0, 0, 0, 0]),
        object_center=center,
        bottleneck_index=segment_bottleneck(eef, center, 0.1),
        bottleneck_threshold=0.1,
        fps=20.0,
        task="synthetic",
    )


@pytest.mark.parametrize("suffix", [".zarr", ".npz"])
def test_round_trip(tmp_path, suffix):
    demo = make_demo()
    path = save_demo(demo, tmp_path / f"demo{suffix}")
    back = load_demo(path)
    for field in ("images", "masks", "depth", "eef_poses", "cam_poses", "actions", "gripper"):
        np.testing.assert_array_equal(np.asarray(getattr(back, field)), np.asarray(getattr(demo, field)), err_msg=field)
    assert back.intrinsics == demo.intrinsics
    assert back.bottleneck_index == demo.bottleneck_index and back.task == "synthetic"
    np.testing.assert_allclose(back.T_eef_cam, demo.T_eef_cam)


def test_zarr_layout_is_replay_buffer(tmp_path):
    path = save_demo(make_demo(), tmp_path / "demo.zarr")
    root = zarr.open_group(str(path), mode="r")
    assert set(root["data"].array_keys()) == {"img", "mask", "depth", "eef_pose", "cam_pose", "action", "gripper"}
    assert list(root["meta"]["episode_ends"][...]) == [T_FRAMES]
    assert root.metadata.zarr_format == 2
    assert "intrinsics" in root.attrs and "T_eef_cam" in root.attrs


def test_segmentation_and_actions():
    demo = make_demo()
    d = np.linalg.norm(demo.eef_poses[:, 4:7] - demo.object_center, axis=-1)
    b = demo.bottleneck_index
    assert d[b] < 0.1 and np.all(d[:b] >= 0.1)
    composed = compose_actions(demo.eef_poses[0], demo.actions[:-1])
    np.testing.assert_allclose(composed[:, 4:], demo.eef_poses[:, 4:], atol=1e-5)


def _write_modified(tmp_path, mutate):
    """Saves a valid demo, then edits the arrays/attrs in place with `mutate(data, attrs)`."""
    demo = make_demo()
    from opgen_jax.io import read_replay_buffer, write_replay_buffer

    path = save_demo(demo, tmp_path / "demo.npz")
    data, ends, attrs = read_replay_buffer(path)
    n = len(data["img"])
    mutate(data, attrs)
    if len(data.get("img", ())) != n:  # the frame count changed: episode_ends follows
        ends = np.array([len(data["img"])])
    write_replay_buffer(path, data, ends, attrs)
    return path


CASES = {
    "missing_key": (lambda d, a: d.pop("eef_pose"), "data/eef_pose"),
    "wrong_shape": (lambda d, a: d.__setitem__("action", d["action"][:, :6]), "data/action has shape"),
    "wrong_dtype": (lambda d, a: d.__setitem__("img", d["img"].astype(np.float32)), "data/img has dtype"),
    "nan_pose": (lambda d, a: d["eef_pose"].__setitem__((4, 5), np.nan), "data/eef_pose has NaN"),
    "non_unit_quaternion": (lambda d, a: d["cam_pose"].__setitem__((2, 0), 3.0), "data/cam_pose frame 2"),
    "too_few_frames": (lambda d, a: [d.__setitem__(k, v[:1]) for k, v in list(d.items())], "at least 2"),
    "no_bottleneck": (lambda d, a: a.__setitem__("bottleneck_threshold", 0.001), "no frame lies within"),
    "missing_attr": (lambda d, a: a.pop("intrinsics"), "intrinsics"),
    "size_mismatch": (lambda d, a: a["intrinsics"].__setitem__("width", 16), "intrinsics are 16x8"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_validation_names_the_bad_field(tmp_path, case):
    mutate, needle = CASES[case]
    if case == "too_few_frames":
        def mutate(d, a):  # noqa: F811 - also shrink episode_ends' consistency via the data
            for k in list(d):
                d[k] = d[k][:1]
            a.pop("bottleneck_index")
    path = _write_modified(tmp_path, mutate)
    with pytest.raises(DemoError, match=needle.replace("(", r"\(")):
        load_demo(path)


def test_missing_path_and_garbage(tmp_path):
    with pytest.raises(DemoError, match="demo not found"):
        load_demo(tmp_path / "nope.zarr")
    bad = tmp_path / "bad.npz"
    bad.write_text("not a zip")
    with pytest.raises(DemoError, match="not a readable demo store"):
        load_demo(bad)

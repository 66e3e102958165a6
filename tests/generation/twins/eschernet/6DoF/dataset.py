"""The twin's `6DoF/dataset.py`: EscherNet's `get_pose` (the identity on a 4x4 pose), imported from `./6DoF/`."""


def get_pose(transformation):
    # transformation: 4x4 (EscherNet 6DoF/dataset.py)
    return transformation

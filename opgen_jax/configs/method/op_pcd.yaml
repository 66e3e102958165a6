# @package _global_
# OP-PCD: the demo's RGB-D point cloud, outliers removed, splatted at the augmented poses.
method: op_pcd
method_spec:
  generator: pcd
  renderer: generator
  policy: true

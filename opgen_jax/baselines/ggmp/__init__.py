"""GGMP baseline: render-and-compare start-pose estimation on the generated model, ATG plan, open loop.

The paper's GGMP (§IV, Table I) estimates the wrist camera's pose relative to the bottleneck
(VGGT), plans to the bottleneck on the generated geometry (CuRobo) and executes the plan blind.
Here the pose comes from render-and-compare against the GENERATED model: candidate wrist cameras
on a shell around the object, aimed at it, are rendered with the generated model's renderer and
scored against the first observed image (mask IoU + blurred-mask + colour distance); the best few
are refined by a shrinking local random search over (azimuth, elevation, log radius, roll, pan,
tilt). The ATG planner then plans a collision-free path on the generated mesh from the estimated
EEF pose to the bottleneck, and the policy replays its relative steps `pose6(E_i^-1 E_{i+1})` with
the gripper open, then commands close. The simulator applies these relative actions to the TRUE
pose, so any pose-estimation error (a wrong scale of the generated model above all) becomes final
error, as in the paper.

Episodes. The evaluator (`evaluate.rollout`) calls the policy once per control cycle for the whole
batch and keeps finished rollouts in the batch. A new episode (pose estimation + planning) starts
on the first call, after `reset()`, when the batch size changes, when every rollout had finished
at the previous call (the rollout loop would have ended: the next call belongs to a new start
set), or when a rollout that had finished sees a different image (finished rollouts are frozen, so
their images cannot change within an episode). Pass `max_steps` (the evaluator's step limit) so
that rollouts stopped by the step limit count as finished.
"""

from opgen_jax.baselines.ggmp.estimate import camera_from_params, params_from_camera, pose_scores
from opgen_jax.baselines.ggmp.policy import GGMPPolicy, make_ggmp_policy

__all__ = ["GGMPPolicy", "make_ggmp_policy", "camera_from_params", "params_from_camera", "pose_scores"]

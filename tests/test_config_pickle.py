"""The hydra schema's mirror classes survive pickling: hydra's joblib launcher sends the composed
configs to its workers and back with cloudpickle, after which the same process composes again
(`opgen run -m ... policy.group=auto hydra/launcher=joblib`)."""

import pickle

import cloudpickle
from omegaconf import OmegaConf

from opgen_jax.compose import compose_config
from opgen_jax.config import OpgenConfig, _config_classes, _mirror, schema


def test_mirrors_pickle_by_reference():
    for cls in _config_classes(OpgenConfig):
        m = _mirror(cls)
        assert pickle.loads(pickle.dumps(m)) is m
        assert cloudpickle.loads(cloudpickle.dumps(m)) is m


def test_compose_after_a_cloudpickle_round_trip():
    cfg = compose_config(["task=drill", "preset=smoke"])
    node = OmegaConf.to_object(OmegaConf.merge(schema(), {"task": {"name": "drill"}}))
    back = cloudpickle.loads(cloudpickle.dumps(node))  # as a joblib worker's return value comes back
    assert type(back) is type(node)
    again = compose_config(["task=drill", "preset=smoke"])
    assert again == cfg and again.task.name == "drill"

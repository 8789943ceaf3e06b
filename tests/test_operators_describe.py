"""A plug-in's ``describe()`` with a value that cannot go into the episode files: the error
names the key (it used to name a numpy float32 beside it, which the files write fine)."""

import json
import sys

import numpy as np
import pytest

from sa_arm.errors import OperatorError
from sa_arm.operators.base import describe
from sa_arm.rollout import OperatorSpec, make_jobs, run_rollouts
from sa_arm.scene import sample_scenes
from sa_arm.study import episode_specs

sys.path.insert(0, __file__.rsplit("/", 1)[0])

import _bad_operator


def _run(factory: str, corruption: str | None = None):
    op = OperatorSpec(factory=f"_bad_operator:{factory}", corruption=corruption)
    specs = episode_specs(sample_scenes("open", 1, 2), 1, 0, "train")
    jobs = make_jobs("planar", "direct", specs, op, max_steps=5)
    return run_rollouts(jobs, backend="serial", progress=False)


@pytest.mark.parametrize("corruption", [None, "laggy:0.2"])
def test_a_describe_value_that_is_not_json_is_named_by_its_key(corruption):
    with pytest.raises(OperatorError, match=r"Returns\.describe\(\) returned 'net': object") as e:
        _run("describe_object", corruption)
    assert "float32" not in str(e.value)


def test_numpy_values_in_describe_are_accepted():
    params = describe(_bad_operator.describe_numpy(0))
    (result,) = _run("describe_numpy")
    recorded = result.attrs["operator"]
    assert set(recorded) == set(params) == {"gain", "k", "w"}
    as_json = json.loads(json.dumps(recorded, default=lambda o: np.asarray(o).tolist()))
    assert as_json == {"gain": 2.0, "k": 3, "w": [1.0, 1.0]}

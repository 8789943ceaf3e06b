"""A plug-in whose ``reset``, ``act`` or ``describe`` cannot take the protocol's arguments:
one line naming the method, exit code 2 (it was a TypeError traceback from inside sa_arm,
exit code 1, since the call fails before any frame of the plug-in runs)."""

import sys

import pytest

from sa_arm.cli import main
from sa_arm.errors import OperatorError
from sa_arm.rollout import OperatorSpec, make_jobs, run_rollouts
from sa_arm.scene import sample_scenes
from sa_arm.study import episode_specs

sys.path.insert(0, __file__.rsplit("/", 1)[0])


def _run(factory: str):
    specs = episode_specs(sample_scenes("open", 1, 2), 1, 0, "train")
    op = OperatorSpec(f"_bad_operator:{factory}")
    jobs = make_jobs("planar", "direct", specs, op, max_steps=5)
    return run_rollouts(jobs, backend="serial", progress=False)


@pytest.mark.parametrize(
    ("factory", "message"),
    [
        ("act_no_view", r"ActNoView\.act\(\) cannot be called as act\(view\)"),
        ("reset_no_scene", r"ResetNoScene\.reset\(\) cannot be called as reset\(scene\)"),
        ("describe_takes_argument", r"\.describe\(verbose\) cannot be called as describe\(\)"),
    ],
)
def test_a_method_with_the_wrong_arguments_is_named(factory, message):
    with pytest.raises(OperatorError, match=message):
        _run(factory)


def test_the_cli_exits_2_without_a_traceback(tmp_path, capsys):
    out = tmp_path / "o.json"
    argv = ["evaluate", "--operator", "_bad_operator:act_no_view", "--episodes", "1"]
    assert main([*argv, "--backend", "serial", "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert "ActNoView.act() cannot be called as act(view)" in err


def test_signatures_that_accept_the_calls_run():
    (result,) = _run("with_defaults")
    assert result.attrs["operator"] == {"verbose": False}

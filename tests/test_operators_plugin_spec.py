"""``--operator`` given as a file path instead of ``module:factory``: a one-line error with
exit code 2 that says which module name to give (``./my_op.py:factory`` used to end in a bare
TypeError traceback from importlib, exit code 1)."""

import re
import sys

import pytest

from sa_arm.cli import main
from sa_arm.rollout import load_factory

OPERATOR = """
import numpy as np
from sa_arm.operators.base import OperatorCommand

class Still:
    def reset(self, scene):
        pass

    def act(self, view):
        return OperatorCommand(np.zeros(2), False)

def factory(seed):
    return Still()
"""


@pytest.fixture
def module_dir(tmp_path, monkeypatch):
    (tmp_path / "spec_probe_op.py").write_text(OPERATOR)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", list(sys.path))
    yield tmp_path
    sys.modules.pop("spec_probe_op", None)


@pytest.mark.parametrize(
    "spec", ["./spec_probe_op.py:factory", "spec_probe_op.py:factory", ".spec_probe_op:factory"]
)
def test_a_file_path_spec_is_named_and_the_hint_loads(module_dir, spec):
    with pytest.raises(ValueError, match=r"^--operator '\.?/?spec_probe_op") as err:
        load_factory(spec)
    hint = re.search(r"e\.g\. '([^']+)'", str(err.value))
    if spec.endswith(".py:factory"):  # a path: the suggested module name is the one that loads
        assert hint is not None
        assert load_factory(hint.group(1))(0).act(None).grasp is False


def test_the_cli_exits_2_with_one_line(module_dir, capsys):
    out = module_dir / "out.json"
    argv = ["evaluate", "--operator", "./spec_probe_op.py:factory", "--episodes", "1"]
    assert main([*argv, "--backend", "serial", "--json", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("sa-arm evaluate: error: --operator './spec_probe_op.py:factory'")
    assert "Traceback" not in "\n".join(err)
    assert not out.exists()


def test_a_plug_in_named_like_a_standard_module_is_told_to_rename(module_dir):
    import operator

    (module_dir / "operator.py").write_text(OPERATOR)
    assert not operator.__file__.startswith(str(module_dir))  # the standard library's
    with pytest.raises(ValueError, match=r"hides \./operator\.py: rename your file"):
        load_factory("operator:factory")
    (module_dir / "operator.py").rename(module_dir / "renamed_probe_op.py")
    assert load_factory("renamed_probe_op:factory")(0).act(None).grasp is False
    sys.modules.pop("renamed_probe_op", None)


def test_a_module_that_fails_to_import_gets_no_rename_hint(module_dir):
    (module_dir / "broken_probe_op.py").write_text("import no_such_module_xyz\n")
    with pytest.raises(ValueError, match="no_such_module_xyz") as err:
        load_factory("broken_probe_op:factory")
    assert "rename" not in str(err.value)

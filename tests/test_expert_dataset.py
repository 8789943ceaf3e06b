"""Expert dataset generation and its reader's validation."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from sa_arm.errors import DataFileError, SceneError
from sa_arm.expert import ExpertDatasetConfig, generate_expert_dataset, load_expert_dataset
from sa_arm.geometry import scene_sdf
from sa_arm.scene import Scene


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("expert") / "obs.h5"
    cfg = ExpertDatasetConfig(
        scenes="obstacles",
        trajectories=12,
        out=str(out),
        seed=3,
        per_scene=4,
        backend="serial",
        progress=False,
    )
    summary = generate_expert_dataset(cfg)
    return out, summary


def test_layout_and_content(small):
    out, summary = small
    ds = load_expert_dataset(out)
    a = ds.arrays
    assert len(ds) == 12 and summary["trajectories"] == 12
    assert len(ds.scenes) == 3  # 4 trajectories per scene
    assert not list(out.parent.glob("*.tmp"))
    for i in range(len(ds)):
        scene = Scene.from_json(ds.scenes[a["scene_index"][i]])
        np.testing.assert_allclose(a["obstacles"][i], scene.obstacle_array())
        np.testing.assert_allclose(a["positions"][i, 0], a["starts"][i, :2], atol=1e-6)
        np.testing.assert_allclose(a["positions"][i, -1], a["goals"][i], atol=1e-6)
        goals = np.vstack([scene.objects, scene.place])
        np.testing.assert_allclose(a["goals"][i], goals[a["goal_index"][i]])
        if a["converged"][i]:
            assert np.min(scene_sdf(a["positions"][i].astype(float), scene.obstacle_array())) > 0
    assert a["converged"].any()  # the clearance check above ran


def test_starts_cover_the_workspace_not_only_home(small):
    out, _ = small
    a = load_expert_dataset(out).arrays
    assert np.ptp(a["starts"][:, 1]) > 0.1  # home positions lie in a 5 cm band near y = 0


def test_same_seed_same_data_any_backend(small, tmp_path):
    out, _ = small
    cfg = ExpertDatasetConfig(
        scenes="obstacles",
        trajectories=12,
        out=str(tmp_path / "b.h5"),
        seed=3,
        per_scene=4,
        backend="process",
        workers=2,
        progress=False,
    )
    generate_expert_dataset(cfg)
    a = load_expert_dataset(out).arrays
    b = load_expert_dataset(tmp_path / "b.h5").arrays
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])


def test_eval_seed_is_refused(tmp_path):
    with pytest.raises(SceneError, match="evaluation"):
        generate_expert_dataset(
            ExpertDatasetConfig(
                out=str(tmp_path / "x.h5"), seed=7000, trajectories=1, progress=False
            )
        )


def test_reader_names_what_is_wrong(small, tmp_path):
    out, _ = small
    bad = tmp_path / "bad.h5"
    with h5py.File(out, "r") as src, h5py.File(bad, "w") as dst:
        for k in src:
            if k != "commands":
                src.copy(k, dst)
        dst.attrs.update(src.attrs)
    with pytest.raises(DataFileError, match="commands"):
        load_expert_dataset(bad)
    with h5py.File(bad, "a") as f:
        f.attrs["format_version"] = 99
    with pytest.raises(DataFileError, match="format_version"):
        load_expert_dataset(bad)
    with pytest.raises(DataFileError, match="no such"):
        load_expert_dataset(tmp_path / "missing.h5")
    junk = tmp_path / "junk.h5"
    junk.write_text("x")
    with pytest.raises(DataFileError, match="HDF5"):
        load_expert_dataset(junk)


def test_solver_settings_the_optimizer_cannot_run_with_are_refused_naming_the_flag():
    import dataclasses

    import pytest

    from sa_arm.expert.optimizer import SolverConfig
    from sa_arm.expert.problem import ProblemConfig

    assert SolverConfig().check() == SolverConfig()
    bad = [
        (
            SolverConfig(problem=ProblemConfig(horizon=0)),
            "--solver.problem.horizon: expected at least 2",
        ),
        (  # no free position x_1 .. x_(T-1): crashed in a worker on an empty array
            SolverConfig(problem=ProblemConfig(horizon=1)),
            "--solver.problem.horizon: expected at least 2",
        ),
        (SolverConfig(problem=ProblemConfig(max_speed=-1.0)), "--solver.problem.max-speed"),
        (SolverConfig(problem=ProblemConfig(w_clear=float("nan"))), "--solver.problem.w-clear"),
        (dataclasses.replace(SolverConfig(), damping=0.0), "--solver.damping: expected a finite"),
    ]
    for cfg, message in bad:
        with pytest.raises(ValueError, match=message):
            cfg.check()


def _edited_copy(src_path, dst_path, edit):
    """A copy of an expert file with ``edit(h5file)`` applied."""
    import shutil

    shutil.copy(src_path, dst_path)
    with h5py.File(dst_path, "a") as f:
        edit(f)
    return dst_path


def _replace(name, value):
    def edit(f):
        del f[name]
        f[name] = value

    return edit


def test_reader_refuses_non_finite_samples_wrong_dtypes_and_metadata(small, tmp_path):
    """NaN in a converged trajectory, a dataset of another dtype kind, a horizon that is not
    a positive integer and another step than the package's are each named."""
    out, _ = small
    with h5py.File(out, "r") as f:
        positions, goals = f["positions"][()], f["goals"][()]
        conv = f["converged"][()]
    first = int(np.flatnonzero(conv)[0])
    nan = positions.copy()
    nan[first, 3, 0] = np.nan
    cases = [
        (
            _replace("positions", nan),
            rf"'positions' holds NaN or inf in 1 converged .*first: {first}",
        ),
        (_replace("goals", goals.astype("S8")), r"'goals' has dtype \|S8, expected floating point"),
        (
            _replace("converged", conv.astype(np.int32)),
            r"'converged' has dtype int32, expected bool",
        ),
        (lambda f: f.attrs.__setitem__("horizon", "sixty"), r"'horizon' is 'sixty'"),
        (lambda f: f.attrs.__setitem__("horizon", 0), r"'horizon' is 0"),
        (lambda f: f.attrs.__setitem__("dt", 0.5), r"'dt' is 0.5 s, this package's step is 0.05"),
    ]
    for i, (edit, message) in enumerate(cases):
        bad = _edited_copy(out, tmp_path / f"bad{i}.h5", edit)
        with pytest.raises(DataFileError, match=message):
            load_expert_dataset(bad)
    # NaN in a trajectory that did not converge is not a training sample: still readable.
    if not conv.all():
        other = positions.copy()
        other[int(np.flatnonzero(~conv)[0])] = np.nan
        ok = _edited_copy(out, tmp_path / "ok.h5", _replace("positions", other))
        assert load_expert_dataset(ok).arrays["positions"].shape == positions.shape

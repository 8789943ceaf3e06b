"""The shared checkpoint helper: round trip, and refusal of every kind of mismatch."""

from __future__ import annotations

import collections

import pytest
import torch

from sa_arm import __version__
from sa_arm.errors import CheckpointError
from sa_arm.policy.checkpoint import FORMAT, FORMAT_VERSION, load_checkpoint, save_checkpoint


def _save(path, **kw):
    args = dict(
        kind="motion",
        config={"hidden": [4, 4]},
        state_dict={"w": torch.ones(2, 3)},
        extras={"mean": torch.zeros(3)},
        data_hash="abc",
    )
    args.update(kw)
    save_checkpoint(path, **args)


def test_round_trip(tmp_path):
    p = tmp_path / "m.pt"
    _save(p)
    ck = load_checkpoint(p, "motion", {"hidden": [4, 4]})
    assert torch.equal(ck.state_dict["w"], torch.ones(2, 3))
    assert torch.equal(ck.extras["mean"], torch.zeros(3))
    assert ck.data_hash == "abc" and ck.package_version == __version__
    assert not list(tmp_path.glob("*.tmp"))


def test_wrong_kind_is_named(tmp_path):
    p = tmp_path / "m.pt"
    _save(p)
    with pytest.raises(CheckpointError, match=r"'motion'.*expected 'intent'"):
        load_checkpoint(p, "intent")


def test_wrong_config_value_is_named(tmp_path):
    p = tmp_path / "m.pt"
    _save(p)
    with pytest.raises(CheckpointError, match="hidden"):
        load_checkpoint(p, "motion", {"hidden": [8, 8]})


def _raw(path, **over):
    payload = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "kind": "motion",
        "package_version": __version__,
        "config": "{}",
        "data_hash": "",
        "state_dict": {},
        "extras": {},
    }
    payload.update(over)
    torch.save(payload, path)


def test_other_package_version_is_refused(tmp_path):
    p = tmp_path / "m.pt"
    _raw(p, package_version="9.3.0")
    with pytest.raises(CheckpointError, match=r"9\.3\.0"):
        load_checkpoint(p, "motion")


def test_other_format_version_is_refused(tmp_path):
    p = tmp_path / "m.pt"
    _raw(p, format_version=FORMAT_VERSION + 1)
    with pytest.raises(CheckpointError, match="format version"):
        load_checkpoint(p, "motion")


def test_missing_and_corrupt_files(tmp_path):
    with pytest.raises(CheckpointError, match="no such"):
        load_checkpoint(tmp_path / "none.pt", "motion")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="readable"):
        load_checkpoint(bad, "motion")


def test_a_truncated_checkpoint_is_named_as_unreadable(tmp_path):
    good = tmp_path / "good.pt"
    _save(good)
    cut = tmp_path / "cut.pt"
    cut.write_bytes(good.read_bytes()[:100])  # a copy killed mid-write
    with pytest.raises(CheckpointError, match=r"cut\.pt: not a readable checkpoint.*zip archive"):
        load_checkpoint(cut, "motion")


class _Evil:
    pass


def test_pickled_objects_are_never_unpickled(tmp_path):
    p = tmp_path / "evil.pt"
    torch.save({"format": FORMAT, "obj": _Evil(), "od": collections.Counter()}, p)
    with pytest.raises(CheckpointError, match="readable") as refused:
        load_checkpoint(p, "motion")
    # the reason is kept; torch's advice to load it as code (or allow-list it) is not
    message = str(refused.value)
    assert "Unsupported global" in message
    assert "weights_only" not in message and "add_safe_globals" not in message


def test_a_checkpoint_s_bytes_depend_only_on_its_contents(tmp_path) -> None:
    """torch.save names its zip archive after the file: saved through a unique temporary name,
    the same network would hash differently on every run (and an arbiter's recorded
    intent/motion hashes would never match a retrained identical file)."""
    import zipfile

    import torch

    from sa_arm.policy.checkpoint import file_hash, save_checkpoint

    paths = [tmp_path / d / "motion.pt" for d in ("a", "b")]
    for p in paths:
        p.parent.mkdir()
        save_checkpoint(p, "motion", {"hidden": [4]}, {"w": torch.arange(3.0)})
    assert file_hash(paths[0]) == file_hash(paths[1])
    assert zipfile.ZipFile(paths[0]).namelist()[0] == "motion.pt/data.pkl"
    assert sorted(p.name for p in paths[0].parent.iterdir()) == ["motion.pt"]


def test_learned_at_r_names_the_shipped_checkpoint_of_round_r():
    """``learned@R`` / ``learned-linear@R`` run the arbiter after aggregation round R, shipped
    as ``arbitration_<scenes>[_linear]_r<R>.pt`` (training/); ``learned`` the final one."""
    from sa_arm.modes import ModeConfig
    from sa_arm.policy.arbiter_files import arbitration_path

    for scenes in ("open", "obstacles"):
        cfg = ModeConfig(scenes=scenes)
        assert arbitration_path(cfg, "learned").name == f"arbitration_{scenes}.pt"
        assert arbitration_path(cfg, "learned@2").name == f"arbitration_{scenes}_r2.pt"
        assert arbitration_path(cfg, "learned-linear@4").name == (
            f"arbitration_{scenes}_linear_r4.pt"
        )


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_weights_are_refused_naming_the_tensor(tmp_path, bad):
    """A diverged run's weights (one NaN or inf) never load: the tensor is named."""
    w = torch.ones(2, 3)
    w[1, 2] = bad
    p = tmp_path / "m.pt"
    _raw(p, state_dict={"lstm.w": w})
    with pytest.raises(CheckpointError, match=r"state_dict tensor 'lstm.w' holds 1 NaN or inf"):
        load_checkpoint(p, "motion")
    _raw(p, extras={"mean": torch.tensor([0.0, bad])})
    with pytest.raises(CheckpointError, match=r"extras tensor 'mean' holds 1 NaN or inf"):
        load_checkpoint(p, "motion")


def test_non_finite_weights_are_never_written(tmp_path):
    """Saving a diverged network raises before the file is touched: the old one is kept."""
    p = tmp_path / "m.pt"
    p.write_bytes(b"old")
    with pytest.raises(CheckpointError, match=r"not written, state_dict tensor 'w' holds NaN"):
        _save(p, state_dict={"w": torch.tensor([1.0, float("nan")])})
    assert p.read_bytes() == b"old" and not list(tmp_path.glob("*.tmp"))


def test_integer_weights_are_refused(tmp_path):
    """``load_state_dict`` would copy integers into float parameters (truncated weights)."""
    p = tmp_path / "m.pt"
    _raw(p, state_dict={"w": torch.ones(2, 3, dtype=torch.int32)})
    with pytest.raises(CheckpointError, match=r"'w' has dtype torch.int32, expected floating"):
        load_checkpoint(p, "motion")
    _save(p, extras={"index": torch.arange(3)})  # extras may hold integers
    assert load_checkpoint(p, "motion").extras["index"].tolist() == [0, 1, 2]


def _shipped_with(tmp_path, name: str, edit) -> str:
    """A shipped checkpoint re-saved with its payload edited by ``edit(payload)``."""
    from sa_arm.policy.defaults import checkpoint_dir

    payload = torch.load(checkpoint_dir() / name, weights_only=True)
    edit(payload)
    out = tmp_path / name
    torch.save(payload, out)
    return str(out)


def _set_config(key_path: list[str], value):
    import json

    def edit(payload):
        config = json.loads(payload["config"])
        node = config
        for key in key_path[:-1]:
            node = node[key]
        node[key_path[-1]] = value
        payload["config"] = json.dumps(config)

    return edit


@pytest.mark.parametrize(
    "name, key_path, value, message",
    [
        ("arbitration_open.pt", ["trained_with"], "geometric", r"'trained_with' is a str"),
        ("arbitration_open.pt", ["hidden"], 0, r"does not build from its config"),
        ("arbitration_open.pt", ["hidden"], "abc", r"does not build from its config"),
        ("intent.pt", ["train"], [1, 2], r"train window None"),
        ("intent.pt", ["train", "window"], "abc", r"train window 'abc'"),
        ("intent.pt", ["train", "window"], 0, r"train window 0"),
        ("intent.pt", ["net", "hidden"], "abc", r"malformed intent config"),
    ],
)
def test_malformed_config_values_are_named_with_the_file(tmp_path, name, key_path, value, message):
    """A config value of the wrong type or range is a CheckpointError naming the file."""
    from sa_arm.policy.arbitration import ArbitrationNet
    from sa_arm.policy.intent import IntentNet

    path = _shipped_with(tmp_path, name, _set_config(key_path, value))
    load = ArbitrationNet.load if name.startswith("arbitration") else IntentNet.load
    with pytest.raises(CheckpointError, match=message) as info:
        load(path)
    assert path in str(info.value)


def test_the_same_weights_saved_with_other_recorded_paths_are_the_same_network(tmp_path) -> None:
    """Two trainings that differ only in --out record other configs (their paths): other file
    bytes, one weights hash, so an arbiter aggregated with one accepts the other (before, it
    warned that it was aggregated with another checkpoint). Other weights are another network;
    the file hash that arbiters recorded before is still accepted."""
    import torch

    from sa_arm.policy.checkpoint import file_hash, same_network, save_checkpoint, weights_hash

    w = {"w": torch.arange(3.0)}
    a, b, c = (tmp_path / f"{n}.pt" for n in "abc")
    save_checkpoint(a, "motion", {"hidden": [4], "out": str(a)}, w)
    save_checkpoint(b, "motion", {"hidden": [4], "out": str(b)}, w)
    save_checkpoint(c, "motion", {"hidden": [4], "out": str(a)}, {"w": torch.arange(3.0) + 1e-6})
    assert file_hash(a) != file_hash(b) and weights_hash(a) == weights_hash(b)
    assert same_network(b, weights_hash(a)) and same_network(a, file_hash(a))
    assert not same_network(c, weights_hash(a)) and not same_network(b, file_hash(a))


class _Payload:
    """Unpickled, it would create the file ``marker`` (``open(marker, "w")``)."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


@pytest.mark.parametrize("writer", ["torch", "pickle"])
def test_a_malicious_reduce_is_refused_and_never_runs(tmp_path, writer):
    import pickle

    marker = tmp_path / "ran"
    p = tmp_path / "evil.pt"
    payload = {"format": FORMAT, "format_version": FORMAT_VERSION, "kind": "motion"}
    payload["x"] = _Payload(marker)
    if writer == "torch":
        torch.save(payload, p)
    else:
        p.write_bytes(pickle.dumps(payload, protocol=2))
    assert not marker.exists()
    with pytest.raises(CheckpointError, match=r"evil\.pt: not a readable checkpoint"):
        load_checkpoint(p, "motion")
    assert not marker.exists()


def test_an_empty_file_and_an_episode_file_are_named_as_such(tmp_path):
    import h5py

    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    episodes = tmp_path / "episodes.h5"
    with h5py.File(episodes, "w") as f:
        f.create_group("data")
    with pytest.raises(CheckpointError, match=r"empty\.pt: an empty file \(0 bytes\)"):
        load_checkpoint(empty, "intent")
    with pytest.raises(CheckpointError, match=r"episodes\.h5: an HDF5 file"):
        load_checkpoint(episodes, "intent")

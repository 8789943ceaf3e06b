"""Episode files: schema, round trip, writer buffering and resume, reader validation."""

from __future__ import annotations

import json
import re
import tempfile
from pathlib import Path

import h5py
import numpy as np
import pytest
from _data_writer_proc import ENV_ARGS, make_episode
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sa_arm.data.writer as writer_module
from sa_arm import __version__
from sa_arm.data import (
    REQUIRED_FIELDS,
    STEP_FIELDS,
    DataFileError,
    DuplicateEpisodeError,
    EnvArgsMismatchError,
    Episode,
    EpisodeError,
    EpisodeFile,
    EpisodeWriter,
    Problem,
    WriterBusyError,
    write_episodes,
)
from sa_arm.data.schema import describe
from sa_arm.errors import UnknownNameError
from sa_arm.worlds.base import Outcome


def _write(path: Path, n: int = 3, steps: int = 20) -> list[Episode]:
    eps = [make_episode(i, steps + i) for i in range(n)]
    write_episodes(path, eps, ENV_ARGS)
    return eps


# --- schema and Episode ---------------------------------------------------------------------
def test_schema_documents_every_field() -> None:
    text = describe()
    for name, spec in STEP_FIELDS.items():
        assert name in text and spec.doc and spec.dtype.kind in "bif"
    assert {"time", "a_u", "a_r", "a_s", "alpha", "goal_index"} <= set(REQUIRED_FIELDS)
    assert not STEP_FIELDS["intent_scores"].required and not STEP_FIELDS["joint_q"].required


def test_from_steps_equals_from_arrays() -> None:
    ep = make_episode(3, 7, arm=True)
    rebuilt = Episode.from_steps([ep.step(i) for i in range(len(ep))], **ep.attrs)
    assert rebuilt == ep
    assert rebuilt.attrs["sa_arm_version"] == __version__


def test_from_arrays_casts_losslessly() -> None:
    ep = make_episode(0, 5)
    arrays = {k: v for k, v in ep.steps.items()}
    arrays["grasp"] = arrays["grasp"].astype(int)  # 0/1 ints are flags
    arrays["alpha"] = arrays["alpha"].astype(np.float32)
    out = Episode.from_arrays(arrays, **ep.attrs)
    assert out.steps["grasp"].dtype == np.bool_ and out.steps["alpha"].dtype == np.float64


def test_scene_object_becomes_its_dict() -> None:
    class FakeScene:
        def to_dict(self) -> dict:
            return {"objects": (1, 2)}

    ep = make_episode(0, 3)
    out = Episode.from_arrays(
        ep.steps, **{**ep.attrs, "scene": FakeScene(), "outcome": Outcome.TIMEOUT}
    )
    assert out.attrs["scene"] == {"objects": [1, 2]} and out.attrs["outcome"] == "TIMEOUT"


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (lambda s, a: s.pop("a_u"), "missing required fields ['a_u']"),
        (lambda s, a: s.__setitem__("alpha", s["alpha"][:-1]), "'alpha': 4 rows, expected 5"),
        (lambda s, a: s.__setitem__("a_s", s["a_s"][:, :1]), "'a_s': per-step shape (1,)"),
        (lambda s, a: s["position"].__setitem__((2, 0), np.nan), "'position': NaN or inf"),
        (lambda s, a: s["alpha"].__setitem__(1, 1.5), "'alpha': values in"),
        (lambda s, a: s["time"].__setitem__(3, 0.0), "'time': not strictly increasing"),
        (lambda s, a: s.__setitem__("phase", s["phase"] + 0.5), "'phase': dtype float64"),
        (lambda s, a: s.__setitem__("note", np.array(list("abcde"))), "extra field 'note'"),
        (lambda s, a: a.pop("mode"), "missing attrs ['mode']"),
        (lambda s, a: a.__setitem__("seed", "7"), "attr 'seed': expected int"),
        (lambda s, a: a.__setitem__("tags", [1, 2]), "extra attr 'tags'"),
    ],
)
def test_validate_names_the_problem(change, expected: str) -> None:  # type: ignore[no-untyped-def]
    ep = make_episode(0, 5)
    steps = {k: v.copy() for k, v in ep.steps.items()}
    attrs = dict(ep.attrs)
    change(steps, attrs)
    bad = Episode(steps, attrs)
    with pytest.raises(EpisodeError, match=None) as info:
        bad.validate(name="demo_9")
    assert any(expected in p for p in info.value.problems), info.value.problems
    assert "demo_9" in str(info.value)


def test_from_steps_rejects_steps_with_different_fields() -> None:
    ep = make_episode(0, 3)
    steps = [ep.step(i) for i in range(3)]
    del steps[1]["alpha"]
    with pytest.raises(EpisodeError, match="step 1: fields differ"):
        Episode.from_steps(steps, **ep.attrs)


# --- round trip -----------------------------------------------------------------------------
def test_round_trip_is_exact(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    eps = [make_episode(0, 30), make_episode(1, 12, arm=True), make_episode(2, 5, extra=True)]
    names = write_episodes(path, eps, ENV_ARGS, masks={"train": ["demo_0", "demo_2"]})
    assert names == ["demo_0", "demo_1", "demo_2"]
    with EpisodeFile(path) as f:
        assert len(f) == 3 and f.names == names and f.env_args == ENV_ARGS
        assert f.total == 47 and f.format_version == 1 and f.sa_arm_version == __version__
        assert f.masks == {"train": ["demo_0", "demo_2"]}
        assert [f.load(i) for i in range(3)] == eps
        assert f.load("demo_1").attrs == eps[1].attrs
        assert f.load(1).steps["joint_q"].shape == (12, 7)
        assert f.load(2).steps["heatmap"].dtype == np.float32  # extra field kept as-is
        assert f.episode_attrs(0)["scene"] == eps[0].attrs["scene"]
        assert f.validate() == []


def test_on_disk_layout_is_robomimic_like(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    eps = _write(path, n=2)
    with h5py.File(path, "r") as f:
        assert json.loads(f["data"].attrs["env_args"]) == ENV_ARGS
        assert f["data"].attrs["total"] == sum(len(e) for e in eps)
        g = f["data/demo_1"]
        assert g.attrs["num_samples"] == len(eps[1])
        assert json.loads(g.attrs["scene"]) == eps[1].attrs["scene"]
        assert g["a_u"].shape == (len(eps[1]), 2)


_extra_dtypes = st.sampled_from([np.float32, np.float64, np.int8, np.int64, np.uint16, np.bool_])


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    lengths=st.lists(st.integers(1, 40), min_size=1, max_size=5),
    extra_shape=st.lists(st.integers(1, 4), max_size=3).map(tuple),
    extra_dtype=_extra_dtypes,
    arm=st.booleans(),
    commit_every=st.integers(1, 4),
)
def test_round_trip_random_shapes(lengths, extra_shape, extra_dtype, arm, commit_every) -> None:  # type: ignore[no-untyped-def]
    eps = []
    for i, n in enumerate(lengths):
        base = make_episode(i, n, arm=arm)
        rng = np.random.default_rng(i)
        extra = (rng.normal(size=(n, *extra_shape)) * 100).astype(extra_dtype)
        eps.append(
            Episode.from_arrays({**base.steps, "extra": extra}, **base.attrs, weight=0.5 * i)
        )
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "e.hdf5"
        with EpisodeWriter(path, ENV_ARGS, commit_every=commit_every) as w:
            w.extend(eps)
        with EpisodeFile(path) as f:
            assert list(f) == eps
            assert f.total == sum(lengths)


_attr_values = st.one_of(
    # NUL and lone surrogates are refused (test_unstorable_strings_are_refused)
    st.text(st.characters(blacklist_characters="\x00", blacklist_categories=("Cs",)), max_size=30),
    st.integers(-(2**63), 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
)


@settings(max_examples=40, deadline=None)
@given(extra=st.dictionaries(st.from_regex(r"[a-z][a-z0-9_]{0,10}", fullmatch=True), _attr_values))
def test_round_trip_random_extra_attrs(extra: dict) -> None:
    extra = {k: v for k, v in extra.items() if k not in make_episode(0, 2).attrs}
    ep = Episode.from_arrays(make_episode(0, 2).steps, **{**make_episode(0, 2).attrs, **extra})
    with tempfile.TemporaryDirectory() as d:
        write_episodes(Path(d) / "e.hdf5", [ep], ENV_ARGS, fsync=False)
        with EpisodeFile(Path(d) / "e.hdf5") as f:
            assert f.load(0) == ep


def test_unstorable_strings_are_refused_naming_the_attr() -> None:
    base = make_episode(0, 2)
    for bad, reason in (
        ("a\x00b", "contains a NUL character"),
        ("\ud800", "not encodable as UTF-8"),
    ):
        with pytest.raises(EpisodeError, match=f"attr 'note': {reason}"):
            Episode.from_arrays(base.steps, **{**base.attrs, "note": bad})


# --- writer ---------------------------------------------------------------------------------
def test_writer_buffers_until_commit_every(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    with EpisodeWriter(path, ENV_ARGS, commit_every=3, commit_seconds=None) as w:
        w.append(make_episode(0, 5))
        w.append(make_episode(1, 5))
        assert not path.exists() and w.num_pending == 2
        w.append(make_episode(2, 5))
        assert w.num_pending == 0 and len(EpisodeFile(path)) == 3
        w.append(make_episode(3, 5))
        assert len(EpisodeFile(path)) == 3
        assert w.commit() == 1 and len(EpisodeFile(path)) == 4
    assert not list(tmp_path.glob(".*"))  # no temp or lock file left


def test_writer_commits_after_commit_seconds(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    with EpisodeWriter(path, ENV_ARGS, commit_every=100, commit_seconds=0.0) as w:
        w.append(make_episode(0, 5))
        assert w.num_committed == 1


def test_writer_commits_buffered_episodes_when_the_caller_fails(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    with pytest.raises(RuntimeError), EpisodeWriter(path, ENV_ARGS) as w:
        w.append(make_episode(0, 5))
        raise RuntimeError("rollout crashed")
    assert len(EpisodeFile(path)) == 1


def test_open_reader_keeps_its_snapshot_while_a_writer_commits(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    eps = _write(path, n=2)
    with EpisodeFile(path) as old, EpisodeWriter(path, ENV_ARGS, commit_every=1) as w:
        w.append(make_episode(2, 5))
        assert len(old) == 2 and list(old) == eps
        assert len(EpisodeFile(path)) == 3


def test_empty_writer_creates_a_valid_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    EpisodeWriter(path, ENV_ARGS).close()
    with EpisodeFile(path) as f:
        assert len(f) == 0 and f.total == 0 and f.validate() == []
        assert f.padded("alpha")[1].shape == (0,)


def test_resume_neither_loses_nor_duplicates(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    with EpisodeWriter(path, ENV_ARGS) as w:
        w.extend(make_episode(i, 10) for i in range(3))
    with EpisodeWriter(path, ENV_ARGS) as w:
        assert w.num_committed == 3 and w.names == ["demo_0", "demo_1", "demo_2"]
        assert w.existing_keys("seed") == {0, 1, 2}
        assert ("learned@2", 1) in w.existing_keys("mode", "seed")
        assert w.has("planar/learned@2/2") and not w.has("planar/learned@2/3")
        with pytest.raises(DuplicateEpisodeError, match="planar/learned@2/1"):
            w.append(make_episode(1, 10))
        for i in range(5):
            if not w.has(i, attr="seed"):
                assert w.append(make_episode(i, 10)) == f"demo_{i}"
    with EpisodeFile(path) as f:
        assert [ep.attrs["seed"] for ep in f] == [0, 1, 2, 3, 4]
        assert f.total == 50


def test_resume_after_a_gap_in_the_names_continues_after_the_highest(tmp_path: Path) -> None:
    """A file whose names have a gap (demo_0, demo_2: demo_1 deleted by another tool, with
    ``total`` kept consistent, 20 + 22 steps) is appended to as demo_3, after the highest name,
    not as demo_2 (the number of episodes), which would collide."""
    path = tmp_path / "e.hdf5"
    _write(path, n=3)  # demo_0 .. demo_2, 20, 21, 22 steps
    with h5py.File(path, "a") as f:
        del f["data/demo_1"]
        f["data"].attrs["total"] = 20 + 22
    with EpisodeWriter(path, ENV_ARGS) as w:
        assert w.names == ["demo_0", "demo_2"]
        assert w.append(make_episode(5, 7)) == "demo_3"
    with EpisodeFile(path) as f:
        assert f.validate() == []
        assert [name for name, _ in f.items()] == ["demo_0", "demo_2", "demo_3"]
        assert [ep.attrs["seed"] for ep in f] == [0, 2, 5]
        assert f.total == 20 + 22 + 7


def test_env_args_mismatch_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    _write(path, n=1)
    other = {**ENV_ARGS, "world": "arm"}
    with pytest.raises(EnvArgsMismatchError) as info:
        EpisodeWriter(path, other)
    message = str(info.value)
    assert str(path) in message and '"world": "planar"' in message and '"world": "arm"' in message
    with EpisodeWriter(path, other, allow_env_args_mismatch=True) as w:
        w.append(make_episode(5, 4))
    assert EpisodeFile(path).env_args == ENV_ARGS  # the file keeps its own


def test_second_writer_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    with EpisodeWriter(path, ENV_ARGS), pytest.raises(WriterBusyError, match=re.escape("e.hdf5")):
        EpisodeWriter(path, ENV_ARGS)
    EpisodeWriter(path, ENV_ARGS).close()  # free again once the first is closed


def test_failed_commit_leaves_the_file_and_buffer_intact(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "e.hdf5"
    _write(path, n=2)
    before = path.read_bytes()
    w = EpisodeWriter(path, ENV_ARGS, commit_every=10)
    w.append(make_episode(2, 5))

    def boom(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise OSError("disk full")

    monkeypatch.setattr(writer_module, "write_episode", boom)
    with pytest.raises(OSError, match="disk full"):
        w.commit()
    assert path.read_bytes() == before and not list(tmp_path.glob(".*.tmp"))
    monkeypatch.undo()
    assert w.num_pending == 1 and w.commit() == 1
    w.close()
    assert len(EpisodeFile(path)) == 3


def test_invalid_episode_is_refused_on_append(tmp_path: Path) -> None:
    ep = make_episode(0, 5)
    bad = Episode({k: v for k, v in ep.steps.items() if k != "alpha"}, ep.attrs)
    with (
        EpisodeWriter(tmp_path / "e.hdf5", ENV_ARGS) as w,
        pytest.raises(EpisodeError, match="alpha"),
    ):
        w.append(bad)


def test_masks_and_splits(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    with EpisodeWriter(path, ENV_ARGS) as w:
        w.extend(make_episode(i, 4 + i) for i in range(4))
        w.set_mask("train", ["demo_0", "demo_1", "demo_2"])
        w.set_mask("valid", ["demo_3"])
        with pytest.raises(KeyError, match="demo_9"):
            w.set_mask("test", ["demo_9"])
    with EpisodeFile(path) as f:
        assert f.masks == {"train": ["demo_0", "demo_1", "demo_2"], "valid": ["demo_3"]}
        assert [e.attrs["seed"] for e in f.episodes(split="valid")] == [3]
        with pytest.raises(UnknownNameError, match="valid names: train, valid"):
            list(f.episodes(split="test"))


def test_masks_of_a_mask_function_are_written_with_every_commit(tmp_path: Path) -> None:
    """A killed run's file has masks covering the episodes it holds (collect's were written
    only at the end, so a file cut after a mid-run commit had stale ones)."""
    path = tmp_path / "e.hdf5"

    def evens_odds(writer):
        names = sorted(writer.values_by_name("seed"), key=lambda n: int(n.split("_")[1]))
        return {"even": names[0::2], "odd": names[1::2]}

    with EpisodeWriter(path, ENV_ARGS, commit_every=2, masks=evens_odds) as w:
        w.extend(make_episode(i, 4) for i in range(3))  # commits demo_0, demo_1
        with EpisodeFile(path) as f:  # what a kill here would leave
            assert f.masks == {"even": ["demo_0"], "odd": ["demo_1"]}
    with EpisodeFile(path) as f:
        assert f.masks == {"even": ["demo_0", "demo_2"], "odd": ["demo_1"]}


def test_attr_values_reads_one_attribute_of_every_episode(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    eps = [make_episode(i, 4) for i in range(3)]
    eps[1].attrs["note"] = "only here"
    write_episodes(path, eps, ENV_ARGS)
    with EpisodeFile(path) as f:
        assert f.attr_values("seed") == [e.attrs["seed"] for e in eps]
        assert f.attr_values("note") == [None, "only here", None]


def test_field_access_for_training(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    eps = _write(path, n=3, steps=4)  # lengths 4, 5, 6
    with EpisodeFile(path) as f:
        arrays = f.field("a_u")
        assert [a.shape for a in arrays] == [(4, 2), (5, 2), (6, 2)]
        values, offsets = f.concatenated("alpha")
        assert offsets.tolist() == [0, 4, 9, 15]
        np.testing.assert_array_equal(values[4:9], eps[1].steps["alpha"])
        padded, lengths = f.padded("a_s", pad_value=np.nan)
        assert padded.shape == (3, 6, 2) and lengths.tolist() == [4, 5, 6]
        np.testing.assert_array_equal(padded[0, :4], eps[0].steps["a_s"])
        assert np.isnan(padded[0, 4:]).all()
        with pytest.raises(EpisodeError, match="no dataset 'joint_q'"):
            f.field("joint_q")


# --- reader: bad files ----------------------------------------------------------------------
def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match=re.escape("nope.hdf5: no such file")):
        EpisodeFile(tmp_path / "nope.hdf5")


def test_not_hdf5(tmp_path: Path) -> None:
    path = tmp_path / "notes.hdf5"
    path.write_text("hello")
    with pytest.raises(DataFileError, match=re.escape("notes.hdf5: not a readable HDF5 file")):
        EpisodeFile(path)


@pytest.mark.parametrize("keep", [0.3, 0.7, 0.99])
def test_truncated_file_names_the_file(tmp_path: Path, keep: float) -> None:
    path = tmp_path / "cut.hdf5"
    _write(path, n=4, steps=100)
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(DataFileError, match=re.escape("cut.hdf5")):
        EpisodeFile(path).check()


def test_missing_data_group(tmp_path: Path) -> None:
    path = tmp_path / "other.hdf5"
    with h5py.File(path, "w") as f:
        f.create_group("observations")
    with pytest.raises(DataFileError, match=re.escape("other.hdf5: no /data group")) as info:
        EpisodeFile(path)
    assert str(info.value).count("other.hdf5") == 1  # named once, not wrapped in itself
    assert "not an sa_arm episode file" in str(info.value)


def test_an_expert_dataset_given_for_episodes_is_named(tmp_path: Path) -> None:
    path = tmp_path / "expert.h5"
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "sa_arm.expert"
        f.create_dataset("positions", data=np.zeros((2, 3, 2)))
    with pytest.raises(DataFileError, match=re.escape("a 'sa_arm.expert' file; expected episodes")):
        EpisodeFile(path)


@pytest.mark.parametrize(
    ("attr", "value", "expected"),
    [
        ("env_args", "{not json", "env_args'] is not JSON"),
        ("env_args", "[1, 2]", r"env_args'\] is a JSON list, not an object"),
        ("format_version", 99, "format_version 99"),
    ],
)
def test_bad_file_attrs(tmp_path: Path, attr: str, value: object, expected: str) -> None:
    path = tmp_path / "e.hdf5"
    _write(path, n=1)
    with h5py.File(path, "a") as f:
        f["data"].attrs[attr] = value
    with pytest.raises(DataFileError, match=expected):
        EpisodeFile(path)


def test_total_mismatch_is_a_problem(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    _write(path, n=2)
    with h5py.File(path, "a") as f:
        f["data"].attrs["total"] = 1
    with EpisodeFile(path) as f:
        assert len(list(f)) == 2  # episodes still load
        assert "total'] = 1" in f.problems[0].reason
        with pytest.raises(DataFileError, match=r"e\.hdf5: .*total"):
            f.check()
    with pytest.raises(DataFileError, match="total"):
        EpisodeWriter(path, ENV_ARGS)


def _damage(path: Path, how: str) -> None:
    with h5py.File(path, "a") as f:
        g = f["data/demo_1"]
        if how == "short":
            del g["alpha"]
            g["alpha"] = np.zeros(3)
        elif how == "missing":
            del g["a_r"]
        elif how == "json":
            g.attrs["operator"] = "{oops"
        elif how == "nan":
            a = g["velocity"][()]
            a[0, 0] = np.inf
            g["velocity"][...] = a
        elif how == "num_samples":
            g.attrs["num_samples"] = 7


@pytest.mark.parametrize(
    ("how", "expected"),
    [
        ("short", "'alpha': 3 rows"),
        ("missing", "missing required fields ['a_r']"),
        ("json", "attr 'operator': not JSON"),
        ("nan", "'velocity': NaN or inf"),
        ("num_samples", "'num_samples': 7"),
    ],
)
def test_bad_episode_is_named_and_others_still_load(
    tmp_path: Path, how: str, expected: str
) -> None:
    path = tmp_path / "e.hdf5"
    eps = _write(path, n=3)
    _damage(path, how)
    with EpisodeFile(path) as f:
        assert f.load(0) == eps[0] and f.load(2) == eps[2]
        with pytest.raises(EpisodeError, match=re.escape(expected)) as info:
            f.load("demo_1")
        assert info.value.episode == "demo_1" and "e.hdf5" in str(info.value)
        with pytest.raises(EpisodeError, match="demo_1"):
            list(f)
        good = list(f.episodes(skip_bad=True))
        assert good == [eps[0], eps[2]]
        assert {p.episode for p in f.problems} <= {"demo_1", None}  # None: file level (total)
        assert any(expected in p.reason for p in f.problems)
        assert any(p.episode == "demo_1" for p in f.validate())


def test_corrupted_bytes_in_a_dataset_are_caught_by_the_checksum(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    eps = _write(path, n=3, steps=50)
    with h5py.File(path, "r") as f:
        offset = f["data/demo_1/a_u"].id.get_chunk_info(0).byte_offset
    with path.open("r+b") as fh:  # flip bytes in the raw data: still finite floats, but wrong
        fh.seek(offset + 16)
        fh.write(bytes([0x3F] * 8))
    with EpisodeFile(path) as f:
        with pytest.raises(EpisodeError, match=r"demo_1.*'a_u' unreadable"):
            f.load(1)
        assert list(f.episodes(skip_bad=True)) == [eps[0], eps[2]]
        assert [p.episode for p in f.problems] == ["demo_1"]
        with pytest.raises(EpisodeError, match="demo_1"):
            f.field("a_u")
        assert len(f.field("a_u", skip_bad=True)) == 2


_FUZZ_EPISODES = [make_episode(i, 30) for i in range(4)]
_FUZZ_MASKS = {"train": ["demo_0", "demo_1"]}


@pytest.fixture(scope="module")
def fuzz_bytes(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    path = tmp_path_factory.mktemp("fuzz") / "src.hdf5"
    write_episodes(path, _FUZZ_EPISODES, ENV_ARGS, masks=_FUZZ_MASKS, fsync=False)
    return path.read_bytes()


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(where=st.floats(0, 1, exclude_max=True), bit=st.integers(0, 7))
def test_a_flipped_bit_is_reported_never_read_back_silently(
    fuzz_bytes: bytes, where: float, bit: int
) -> None:
    data = bytearray(fuzz_bytes)
    data[int(where * len(data))] ^= 1 << bit
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "flipped.hdf5"
        path.write_bytes(bytes(data))
        try:
            f = EpisodeFile(path)
        except DataFileError as exc:
            assert "flipped.hdf5" in str(exc)
            return
        with f:
            for name, ep in f.items(skip_bad=True):
                assert ep == _FUZZ_EPISODES[int(name.removeprefix("demo_"))]
            assert f.env_args == ENV_ARGS and f.masks == _FUZZ_MASKS
            assert len(f.field("a_u", skip_bad=True)) <= len(_FUZZ_EPISODES)


def test_problem_prints_episode_and_reason() -> None:
    assert str(Problem("demo_3", "bad")) == "demo_3: bad" and str(Problem(None, "x")) == "x"


def test_a_writer_left_by_an_error_before_any_episode_leaves_no_file(tmp_path: Path) -> None:
    path = tmp_path / "e.hdf5"
    with pytest.raises(RuntimeError), EpisodeWriter(path, ENV_ARGS):
        raise RuntimeError("the run failed before its first episode")
    assert sorted(p.name for p in tmp_path.iterdir()) == []
    # with an episode buffered, the episode is kept
    with pytest.raises(RuntimeError), EpisodeWriter(path, ENV_ARGS) as w:
        w.append(make_episode(0, 3))
        raise RuntimeError("failed after one episode")
    assert len(EpisodeFile(path)) == 1


def test_the_content_hash_is_that_of_the_data_not_of_the_file_bytes(tmp_path):
    """The same six episodes committed one by one and all at once: other bytes (HDF5 places
    datasets by the commits), one content hash; one changed value or attribute changes it,
    the recording software's version does not."""
    from sa_arm.data import content_hash
    from sa_arm.policy.checkpoint import file_hash

    paths = [tmp_path / "each.h5", tmp_path / "once.h5"]
    for path, every in zip(paths, (1, 64)):
        with EpisodeWriter(path, ENV_ARGS, commit_every=every, commit_seconds=None) as w:
            for i in range(6):
                w.append(make_episode(i))
    assert file_hash(paths[0]) != file_hash(paths[1])
    same = content_hash(paths[0])
    assert content_hash(paths[1]) == same
    with h5py.File(paths[1], "r+") as f:
        f["data"].attrs["sa_arm_version"] = "9.9.9"
    assert content_hash(paths[1]) == same
    with h5py.File(paths[1], "r+") as f:
        f["data/demo_3/alpha"][7] = 0.5 + f["data/demo_3/alpha"][7] / 4
    assert content_hash(paths[1]) != same
    with h5py.File(paths[0], "r+") as f:
        f["data/demo_0"].attrs["seed"] = 12345
    assert content_hash(paths[0]) != same

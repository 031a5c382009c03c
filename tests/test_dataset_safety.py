"""Nothing is lost and nothing corrupt is used (issue 16): dataset overwrite, recorded keywords, corrupt datasets and
model files, file modes under the user's umask."""

from __future__ import annotations

import os
import shutil
import stat

import gymnasium as gym
import numpy as np
import pytest

import force_envs  # noqa: F401
from demos import recorder
from demos.recorder import load_dataset, recorded_keywords, write_dataset
from force_envs.atomic_file import write_json
from policies.models.serialization import load, register, save

DATASET = "force_envs/polish/safety-v0"


def _episodes(n: int):
    """``run_episodes`` for :func:`write_dataset`: ``n`` held-still episodes of 4 steps."""

    def run(env: gym.Env) -> None:
        for i in range(n):
            env.reset(seed=i)
            for _ in range(4):
                env.step(np.zeros(env.action_space.shape, dtype=np.float32))

    return run


def _env(robot: str = "floating") -> gym.Env:
    return gym.make("force_envs/Polish-v0", robot=robot, max_episode_seconds=1.0)


def _not_called(env: gym.Env) -> None:
    raise AssertionError("nothing may be recorded before the overwrite check")


@pytest.fixture
def dataset(tmp_path):
    write_dataset(_env(), _episodes(2), DATASET, tmp_path, description="test")
    return tmp_path


def test_existing_dataset_is_not_overwritten_unless_asked(dataset):
    with pytest.raises(FileExistsError, match="overwrite"):
        write_dataset(_env("jaco"), _not_called, DATASET, dataset, description="test")
    assert load_dataset(DATASET, dataset).total_episodes == 2
    write_dataset(_env(), _episodes(1), DATASET, dataset, description="test", overwrite=True)
    assert load_dataset(DATASET, dataset).total_episodes == 1


def test_robot_and_variant_are_checked_at_load(dataset):
    assert recorded_keywords(load_dataset(DATASET, dataset))["robot"] == "floating"
    assert load_dataset(DATASET, dataset, expect={"robot": "floating", "control": "delta_pose"}).total_episodes == 2
    with pytest.raises(ValueError, match=r"recorded with \{'robot': 'floating'\}, not \{'robot': 'jaco'\}"):
        load_dataset(DATASET, dataset, expect={"robot": "jaco"})
    with pytest.raises(ValueError, match=r"\['fit'\] are not keywords"):
        load_dataset(DATASET, dataset, expect={"fit": "peg1_hole1"})


@pytest.mark.parametrize("damage", ["truncated", "garbage"])
def test_corrupt_dataset_fails_at_open_with_path_and_reason(dataset, damage):
    data = dataset / DATASET / "data" / "main_data.hdf5"
    raw = data.read_bytes()
    data.write_bytes(raw[: len(raw) // 2] if damage == "truncated" else os.urandom(len(raw)))
    with pytest.raises(ValueError, match=rf"dataset .*{DATASET}.* (is )?unreadable"):
        load_dataset(DATASET, dataset)


def test_dataset_without_its_data_fails_at_open(dataset):
    shutil.rmtree(dataset / DATASET / "data")
    with pytest.raises(ValueError, match=str(dataset / DATASET)):
        load_dataset(DATASET, dataset)


def _contents(root) -> dict:
    """``name -> (attributes, array or None, compression)`` of every object in the dataset's HDF5 file."""
    import h5py

    with h5py.File(root / DATASET / "data" / "main_data.hdf5") as f:
        out = {"/": (dict(f.attrs), None, None)}

        def visit(name, item):
            array = item[()] if isinstance(item, h5py.Dataset) else None
            out[name] = (dict(item.attrs), array, getattr(item, "compression", None))

        f.visititems(visit)
    return out


def test_compressed_dataset_holds_exactly_what_minari_writes(tmp_path, monkeypatch):
    """Compression is lossless: every array (values, dtype), attribute and group of Minari's own uncompressed file."""
    packed = write_dataset(_env(), _episodes(2), DATASET, tmp_path / "packed", description="x")
    with monkeypatch.context() as m:
        m.setattr(recorder, "_compress_storage", lambda storage: None)
        write_dataset(_env(), _episodes(2), DATASET, tmp_path / "plain", description="x")
    packed_items, plain_items = _contents(tmp_path / "packed"), _contents(tmp_path / "plain")
    assert packed_items.keys() == plain_items.keys()
    for name, (attrs, array, compression) in plain_items.items():
        packed_attrs, packed_array, packed_compression = packed_items[name]
        assert repr(sorted(packed_attrs.items())) == repr(sorted(attrs.items())), name
        if array is not None:
            assert packed_array.dtype == array.dtype and np.array_equal(packed_array, array), name
            assert compression is None and packed_compression == "gzip", name
    size = lambda root: (root / DATASET / "data" / "main_data.hdf5").stat().st_size  # noqa: E731
    assert size(tmp_path / "packed") < 0.5 * size(tmp_path / "plain")  # the 32-point path repeats on every step
    assert packed.storage.metadata["dataset_size"] == packed.storage.get_size()
    old = load_dataset(DATASET, tmp_path / "plain")  # uncompressed datasets recorded before stay readable
    for a, b in zip(packed.iterate_episodes(), old.iterate_episodes(), strict=True):
        assert a.observations["path_points"].shape == (len(a.actions) + 1, 32, 3)  # the path, on every step
        for key in b.observations:
            np.testing.assert_array_equal(a.observations[key], b.observations[key])
        np.testing.assert_array_equal(a.actions, b.actions)


@register("test_safety_gain")
class _Gain:
    """A minimal registered model: a gain vector and a constant."""

    def __init__(self, gain: np.ndarray, constant: float) -> None:
        self.gain, self.constant = gain, constant

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"gain": self.gain, "constant": np.asarray(self.constant)}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> _Gain:
        return cls(arrays["gain"], float(arrays["constant"]))


@pytest.mark.parametrize(
    ("damage", "match"),
    [
        ("truncated", r"is not a force_envs model file \(BadZipFile"),
        ("empty", r"is not a force_envs model file \(EOFError"),
        ("missing_key", r"missing its entry 'constant'"),
        ("nan", r"non-finite values in \['gain'\]"),
    ],
)
def test_corrupt_model_file_is_one_value_error_naming_the_file(tmp_path, damage, match):
    path = tmp_path / "model.npz"
    if damage == "missing_key":
        np.savez(path, __kind__=np.asarray("test_safety_gain"), gain=np.ones(3))
    else:
        save(_Gain(np.full(3, np.nan) if damage == "nan" else np.ones(3), 2.0), path)
    raw = path.read_bytes()
    if damage in ("truncated", "empty"):
        path.write_bytes(raw[: len(raw) // 2] if damage == "truncated" else b"")
    with pytest.raises(ValueError, match=match) as err:
        load(path)
    assert str(path) in str(err.value)


@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_outputs_follow_the_umask(tmp_path, umask):
    old = os.umask(umask)
    try:
        model = save(_Gain(np.ones(3), 2.0), tmp_path / "model.npz")
        write_json(str(tmp_path / "out.json"), {"x": 1.0})
        write_dataset(_env(), _episodes(1), DATASET, tmp_path / "ds", description="test")
    finally:
        os.umask(old)
    files = [model, tmp_path / "out.json", *[p for p in (tmp_path / "ds").rglob("*") if p.is_file()]]
    folders = [p for p in (tmp_path / "ds").rglob("*") if p.is_dir()]
    assert len(files) > 2 and folders
    assert {p.name: stat.S_IMODE(p.stat().st_mode) for p in files} == {p.name: 0o666 & ~umask for p in files}
    assert {p.name: stat.S_IMODE(p.stat().st_mode) for p in folders} == {p.name: 0o777 & ~umask for p in folders}
    assert not [p for p in tmp_path.rglob(".*")]  # no temporary left behind

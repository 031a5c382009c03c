"""Recording teacher demonstrations to Minari datasets, atomically, with only what a robot logs.

:class:`RobotLogWrapper` sits between the teacher and Minari's ``DataCollector``. Observations are the env's
(privileged keys are refused: record with ``privileged=False``); the step ``info`` is replaced by a fixed set of
robot-side fields: ``is_success`` and the executed motion re-expressed in the RL action modes
(``action_delta_pose`` (6,), ``action_variable_impedance`` (12,): the step of the commanded target, and for
VICES the commanded stiffness clipped to its range) so a dataset can seed behaviour cloning and replay buffers of
a ``delta_pose`` or ``variable_impedance`` agent at the recording rate. When the env's tool has a gripper, the
gripper command (the action's trailing dimension, seed 004's foot pedal: +1 open, -1 closed) is stored as ``pedal``
(1,) and appended to both re-expressed actions, which then have the env's 7 and 13 dimensions of those modes.
They re-express the motion, not the force:
replayed at those modes' stiffness (1500 N/m, or at most 5000 N/m) the same targets press less than the
teacher's 50 kN/m replay did. Ground-truth fields such as
``contact_force_true`` never reach the file.

:func:`write_dataset` builds the dataset in a temporary folder next to the destination and renames it into place,
so an interrupted recording leaves no partial dataset behind; it refuses to replace an existing dataset unless
``overwrite=True``. Its numeric arrays are gzip-compressed, losslessly (:func:`_compress_storage`; Minari reads
them unchanged). The env's ``gym.make`` keywords (robot, action mode and rate, the task variant) are stored with
the dataset (Minari's ``env_spec``): :func:`recorded_keywords` reads them back, and :func:`load_dataset` checks the
ones a caller expects, so a fit cannot mix up datasets of different robots or variants. :func:`load_dataset` reads
every episode once when it opens a dataset and fails there, with the path and the reason, on a broken one.
Files and folders are created with the user's umask.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import json
import os
import shutil
import tempfile
import warnings
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from demos.provenance import physics_versions
from force_envs import TASKS, ForceEnv
from force_envs.control.action_modes import DeltaPose, VariableImpedance
from force_envs.control.command import IMPEDANCE_LAYOUT


class RobotLogWrapper(gym.Wrapper):
    """Keeps observations, replaces ``info`` with robot-side fields (see module docstring)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        base = env.unwrapped
        if not isinstance(base, ForceEnv):
            raise TypeError(f"RobotLogWrapper records force_envs envs (ForceEnv), got {type(base).__name__}")
        if base.privileged:
            raise ValueError("record demonstrations with privileged=False: datasets hold only what a robot logs")
        self._delta = DeltaPose(base.dt, base.mode.limits)
        self._vices = VariableImpedance(base.dt, base.mode.limits)
        self._gripper = base.gripper is not None

    def _info(self, success: bool, delta: np.ndarray, vices: np.ndarray, pedal: float = 1.0) -> dict:
        extra = [pedal] if self._gripper else []
        info = {
            "is_success": bool(success),
            "action_delta_pose": np.r_[delta, extra].astype(np.float32),
            "action_variable_impedance": np.r_[vices, extra].astype(np.float32),
        }
        if self._gripper:
            info["pedal"] = np.array([pedal], dtype=np.float32)
        return info

    def _target(self) -> tuple[np.ndarray, np.ndarray]:
        """The commanded target pose; in kinesthetic mode (no target) the TCP itself."""
        base = self.env.unwrapped
        if base.mode.kinesthetic:
            state = base.step_state
            return state.tcp_pos.copy(), state.tcp_quat.copy()
        return base.mode.target_pos.copy(), base.mode.target_quat.copy()

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._prev = self._target()
        return obs, self._info(False, np.zeros(6), np.zeros(12))

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        target = self._target()
        delta = self._delta.encode_delta(*self._prev, *target)
        a = np.asarray(action, dtype=float)
        arm = a[:-1] if self._gripper else a
        limits = self.env.unwrapped.mode.limits
        default = (np.full(3, limits.stiffness_pos), np.full(3, limits.stiffness_rot))
        at = IMPEDANCE_LAYOUT
        k_pos, k_rot = (arm[at.stiffness_pos], arm[at.stiffness_rot]) if arm.shape == (at.size,) else default
        vices = np.concatenate([delta, self._vices.normalise(k_pos, k_rot)])
        self._prev = target
        pedal = float(np.clip(a[-1], -1.0, 1.0)) if self._gripper else 1.0
        return obs, reward, terminated, truncated, self._info(info.get("is_success", False), delta, vices, pedal)


class EpisodeLog(gym.Wrapper):
    """Accumulates the episodes run through it as Minari ``EpisodeBuffer``s (observations stacked per key).

    Minari's own ``DataCollector`` needs jax; this does the same bookkeeping with numpy. Each episode's reset
    ``seed`` and ``options`` (those not ``None``) go into its Minari metadata, so an episode can be reset again
    (``dataset.storage.get_episode_metadata``; RL replays demos in the agent's env with them, ``policies.rl``).
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.episodes: list = []
        self._cur: dict | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._flush()
        obs, info = self.env.reset(seed=seed, options=options)
        kept = {k: v for k, v in (options or {}).items() if v is not None}  # HDF5 attributes cannot hold None
        self._cur = {
            "seed": seed,
            "options": kept or None,
            "obs": [obs],
            "act": [],
            "rew": [],
            "term": [],
            "trunc": [],
            "info": [info],
        }
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        cur = self._cur
        cur["obs"].append(obs)
        cur["act"].append(np.asarray(action, dtype=np.float32))
        cur["rew"].append(float(reward))
        cur["term"].append(bool(terminated))
        cur["trunc"].append(bool(truncated))
        cur["info"].append(info)
        return obs, reward, terminated, truncated, info

    def _flush(self) -> None:
        from minari.data_collector.episode_buffer import EpisodeBuffer

        cur, self._cur = self._cur, None
        if cur is None or not cur["act"]:
            return
        stack = lambda items: {k: np.stack([it[k] for it in items]) for k in items[0]}  # noqa: E731
        self.episodes.append(
            EpisodeBuffer(
                id=len(self.episodes),
                seed=cur["seed"],
                options=cur["options"],
                observations=stack(cur["obs"]),
                actions=np.stack(cur["act"]),
                rewards=cur["rew"],
                terminations=cur["term"],
                truncations=cur["trunc"],
                infos=stack(cur["info"]),
            )
        )

    def buffers(self) -> list:
        """All complete episodes recorded so far."""
        self._flush()
        return self.episodes


@contextmanager
def _datasets_root(root: Path):
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


_GZIP = {"compression": "gzip", "compression_opts": 4, "shuffle": True}  # lossless; plain h5py reads it


def _compress_storage(storage) -> None:
    """Rewrite a Minari HDF5 storage with its numeric arrays gzip-compressed, then update its recorded size.

    Lossless: the same groups, arrays (values, dtypes, shapes) and attributes; Minari's reader (h5py) decompresses
    transparently, and uncompressed datasets recorded before stay readable as they are. Each array is one chunk
    (Minari reads episodes whole), byte-shuffled before deflate. Measured on the default Polish job (90 demos,
    93k steps): 202.5 MB -> 37.3 MB; the float64 sensor columns shrink ~1.2x, the per-episode constant task inputs
    (Polish's 32-point path and its normals, repeated on every step) 120-240x, so they cost about one copy per
    episode while every reader still sees them per step. The file uses the HDF5 1.10 format (compact chunk
    indices; any h5py >= 3 reads it).
    """
    import h5py

    if storage.FORMAT != "hdf5":
        raise ValueError(f"only Minari's hdf5 storage is compressed, this one is {storage.FORMAT!r}")
    path = Path(storage.data_path) / "main_data.hdf5"
    tmp = path.with_name(f".{path.name}.tmp")
    with h5py.File(path, "r") as src, h5py.File(tmp, "w", libver=("v110", "latest"), track_order=True) as dst:
        _copy_compressed(src, dst)
    os.replace(tmp, path)
    storage.update_metadata({"dataset_size": storage.get_size()})


def _copy_compressed(src, dst) -> None:
    """Copy h5py group ``src`` into empty group ``dst``: attributes, subgroups, arrays (numeric ones compressed)."""
    import h5py

    dst.attrs.update(src.attrs)
    for name, item in src.items():
        if isinstance(item, h5py.Group):
            _copy_compressed(item, dst.create_group(name, track_order=True))
            continue
        data = item[()]
        numeric = data.ndim > 0 and data.size > 0 and data.dtype.kind in "biufc"
        copy = dst.create_dataset(name, data=data, **({"chunks": data.shape, **_GZIP} if numeric else {}))
        copy.attrs.update(item.attrs)


def recording_requirements() -> list[str]:
    """Pip-style pins of the physics a dataset was recorded with (Minari's ``requirements``: its
    ``recover_environment`` warns when the installed versions differ)."""
    return [f"{name}=={ver}" for name, ver in physics_versions().items()]


def write_dataset(
    env: gym.Env,
    run_episodes: Callable[[gym.Env], None],
    dataset_id: str,
    root: str | os.PathLike[str],
    description: str,
    overwrite: bool = False,
):
    """Record what ``run_episodes(wrapped_env)`` does on ``env`` into Minari dataset ``dataset_id`` under ``root``.

    Returns the loaded :class:`minari.MinariDataset`. ``root`` works like ``MINARI_DATASETS_PATH``. An existing
    dataset ``dataset_id`` raises ``FileExistsError`` before anything is recorded, unless ``overwrite``.
    """
    import minari

    root = Path(root).resolve()  # minari mis-joins relative dataset folders
    root.mkdir(parents=True, exist_ok=True)
    final = root / dataset_id
    if final.exists() and not overwrite:
        raise FileExistsError(
            f"dataset {dataset_id} already exists under {root}; pass overwrite=True "
            "(force-envs record --overwrite) to replace it, or record to another folder"
        )
    log = EpisodeLog(RobotLogWrapper(env))
    run_episodes(log)
    buffers = log.buffers()
    if not buffers:
        raise ValueError("no complete episode was recorded")
    tmp_root = Path(tempfile.mkdtemp(prefix=".recording-", dir=root))  # mode 0700; only its content is kept
    try:
        with _datasets_root(tmp_root), warnings.catch_warnings():
            # We have no e-mail address to give; the code permalink and the requirements say where a dataset is from.
            warnings.filterwarnings("ignore", message="`author_email` is set to None", category=UserWarning)
            recorded = minari.create_dataset_from_buffers(
                dataset_id=dataset_id,
                buffer=buffers,
                env=env.spec,
                eval_env=env.spec,  # the recording env; stated so Minari does not warn on every recording
                algorithm_name="scripted-human teacher",
                author="force_envs",
                code_permalink="demos/",
                description=description,
                action_space=env.action_space,
                observation_space=env.observation_space,
                requirements=recording_requirements(),
            )
            _compress_storage(recorded.storage)
        final.parent.mkdir(parents=True, exist_ok=True)
        if final.exists():
            shutil.rmtree(final)
        os.replace(tmp_root / dataset_id, final)
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    return load_dataset(dataset_id, root)


def load_dataset(dataset_id: str, root: str | os.PathLike[str], expect: Mapping[str, Any] | None = None):
    """``minari.load_dataset`` with ``root`` as the datasets folder, checked before any work is done on it.

    Raises ``FileNotFoundError`` when it is missing and ``ValueError`` naming the dataset's folder and the reason
    when it is unreadable (truncated or garbage files), empty, or its episodes do not match its spaces (keys,
    shapes, finite actions). ``expect``: ``gym.make`` keywords the dataset must have been recorded with (e.g.
    ``{"robot": "jaco", "fit": "peg1_hole1"}``; unset keywords count at their defaults, see
    :func:`recorded_keywords`); a mismatch raises ``ValueError``.
    """
    import minari

    root = Path(root).resolve()  # minari mis-joins relative dataset folders
    folder = root / dataset_id
    if not folder.is_dir():
        raise FileNotFoundError(f"no dataset {dataset_id} under {root}; record it with force-envs record")
    with _datasets_root(root):
        try:
            ds = minari.load_dataset(dataset_id)
        except Exception as exc:  # minari raises several types for corrupt folders
            raise ValueError(f"dataset {dataset_id} at {folder} is unreadable: {exc}") from exc
    _check_episodes(ds, folder)
    if expect:
        _check_keywords(ds, folder, expect)
    return ds


def _check_episodes(ds, folder: Path) -> None:
    """Read every episode once; ``ValueError`` naming ``folder`` and the first fault."""
    if ds.total_episodes < 1:
        raise ValueError(f"dataset at {folder} holds no episode")
    obs_spaces, act_shape = ds.observation_space.spaces, ds.action_space.shape
    episodes, steps = iter(ds.iterate_episodes()), 0
    for i in range(ds.total_episodes):
        try:
            ep = next(episodes)
        except Exception as exc:  # h5py raises OSError, KeyError, ValueError, ... on truncated or garbage files
            raise ValueError(f"dataset at {folder} is unreadable at episode {i}: {type(exc).__name__}: {exc}") from exc
        n = len(ep.actions)
        if set(ep.observations) != set(obs_spaces):
            raise ValueError(
                f"dataset at {folder}: episode {i} has observation keys {sorted(ep.observations)}, "
                f"its observation space {sorted(obs_spaces)}"
            )
        shapes = {k: (n + 1, *space.shape) for k, space in obs_spaces.items()}
        bad = [k for k, shape in shapes.items() if ep.observations[k].shape != shape]
        if n < 1 or ep.actions.shape != (n, *act_shape) or bad:
            raise ValueError(
                f"dataset at {folder}: episode {i} has {n} actions of shape {ep.actions.shape[1:]} (space "
                f"{act_shape}) and observations {[(k, ep.observations[k].shape) for k in bad]} (expected {n + 1} rows "
                "of the space's shape)"
            )
        if not np.isfinite(ep.actions).all():
            raise ValueError(f"dataset at {folder}: episode {i} has non-finite actions")
        steps += n
    if steps != ds.total_steps:
        raise ValueError(f"dataset at {folder}: its episodes hold {steps} steps, its metadata {ds.total_steps}")


def recorded_keywords(ds) -> dict[str, Any]:
    """The ``gym.make`` keywords dataset ``ds``'s env was made with, every unset one at its default (JSON types:
    lists for tuples, dicts for dataclasses such as ``FTNoise``)."""
    spec = ds.spec.env_spec
    name = spec.id.removeprefix("force_envs/").removesuffix("-v0")
    if name not in TASKS:
        raise ValueError(f"dataset {ds.spec.dataset_id} was not recorded on a force_envs env (env id {spec.id!r})")
    module, cls = TASKS[name].split(":")
    defaults: dict[str, Any] = {}
    for fn in (ForceEnv.__init__, getattr(importlib.import_module(module), cls).__init__):
        params = inspect.signature(fn).parameters.values()
        defaults.update({p.name: p.default for p in params if p.default is not inspect.Parameter.empty})
    return _plain({**defaults, **spec.kwargs})


def _plain(value: Any) -> Any:
    """``value`` as JSON stores it (tuples -> lists, dataclasses -> dicts), so stored and given values compare."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = dataclasses.asdict(value)
    return json.loads(json.dumps(value, default=repr))


def _check_keywords(ds, folder: Path, expect: Mapping[str, Any]) -> None:
    recorded = recorded_keywords(ds)
    unknown = sorted(set(expect) - set(recorded))
    if unknown:
        raise ValueError(f"expect: {unknown} are not keywords of {ds.spec.env_spec.id}; they are {sorted(recorded)}")
    wrong = {k: recorded[k] for k, v in expect.items() if recorded[k] != _plain(v)}
    if wrong:
        asked = {k: _plain(expect[k]) for k in wrong}
        raise ValueError(
            f"dataset at {folder} was recorded with {wrong}, not {asked}; record it again (with these keywords) or "
            "load the matching one"
        )

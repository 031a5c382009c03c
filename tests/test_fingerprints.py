"""Physics fingerprints: each teacher's first seeded demonstration matches the stored reference (demos/fingerprints.py).

A failure names the task and how far each quantity moved: the physics changed (another MuJoCo or dm-control, or a
change to a task, the controller or a teacher). After a deliberate change: ``force-envs fingerprint --write``, then
re-run the reproductions and update the README's tables (README, "Upgrading the physics").
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from demos import fingerprints as fp

VERSIONS, REFERENCES = fp.load_references()


def test_every_teacher_has_a_reference():
    assert sorted(REFERENCES) == sorted(fp.fingerprint_tasks())


@pytest.mark.parametrize("task", fp.fingerprint_tasks())
def test_teacher_demonstration_matches_its_physics_fingerprint(task):
    dev = fp.check(task, VERSIONS, REFERENCES[task])
    assert dev.ok, f"{task}: physics fingerprint: {'; '.join(dev.problems)} ({dev.describe()})"


def test_check_fails_on_other_physics_versions(monkeypatch):
    ref = REFERENCES["door_lever_handle"]
    monkeypatch.setattr(fp, "take", lambda task: ref)
    other = {**VERSIONS, "mujoco": "4.0.1"}
    dev = fp.check("door_lever_handle", other, ref)
    assert dev.identical and dev.problems == [
        f"the physics versions differ from the references' (mujoco 4.0.1 -> {VERSIONS['mujoco']})"
    ]


def _shifted(ref: fp.Fingerprint, **changes) -> fp.Fingerprint:
    return dataclasses.replace(ref, sha256="other", **changes)


def test_compare_names_each_quantity_over_the_tolerance():
    ref = REFERENCES["button"]
    same = fp.compare(ref, ref)
    assert same.ok and same.identical and same.describe() == "button: bit-identical"
    pos = ref.pos.copy()
    pos[5, 2] += 2e-7
    dev = fp.compare(ref, _shifted(ref, pos=pos))
    assert not dev.identical and dev.pos_m == pytest.approx(2e-7)
    assert len(dev.problems) == 1 and dev.problems[0].startswith("TCP position (m) changed by 2e-07")
    key = next(iter(ref.metrics))
    metrics = {**ref.metrics, key: ref.metrics[key] * 1.01 + 1e-3}
    dev = fp.compare(
        ref, _shifted(ref, metrics=metrics, steps=ref.steps + 3, force=ref.force + 10 * fp.TOLERANCE.force_n)
    )
    assert {p.split(" changed")[0] for p in dev.problems} == {
        "demonstration length (steps)",
        "true force (N)",
        f"end metric {key!r} (relative)",
    }
    assert "button: steps +3" in dev.describe()


def test_within_tolerance_is_the_same_physics():
    ref = REFERENCES["polish"]
    dev = fp.compare(
        ref, _shifted(ref, pos=ref.pos + 0.5 * fp.TOLERANCE.pos_m, force=ref.force - 0.5 * fp.TOLERANCE.force_n)
    )
    assert dev.ok and not dev.identical


def test_samples_span_the_demonstration():
    for task, ref in REFERENCES.items():
        assert ref.steps > fp.SAMPLES, task
        assert ref.pos.shape == (fp.SAMPLES, 3) and ref.quat.shape == (fp.SAMPLES, 4), task
        assert np.allclose(np.linalg.norm(ref.quat, axis=1), 1.0), task


def test_added_or_removed_metrics_are_listed_not_failed():
    ref = REFERENCES["iron"]
    key = next(iter(ref.metrics))
    metrics = {k: v for k, v in ref.metrics.items() if k != key} | {"reward_new_term": 1.0}
    dev = fp.compare(ref, dataclasses.replace(ref, metrics=metrics))
    assert dev.ok and dev.identical
    assert (dev.metrics_added, dev.metrics_removed) == (["reward_new_term"], [key])
    assert dev.describe() == f"iron: bit-identical; metrics added: reward_new_term; metrics removed: {key}"

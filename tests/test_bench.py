"""``force-envs bench`` writes the DESIGN.md "Result files" bench contract (behaviour only: no timed asserts)."""

from __future__ import annotations

import json

import gymnasium as gym
import pytest

from force_envs.cli import bench

ROW_KEYS = {
    "task",
    "robot",
    "control_hz",
    "env_steps_per_s",
    "sim_s_per_wall_s",
    "raw_sim_s_per_wall_s",
    "ratio_env_to_raw",
}
VECTOR_KEYS = {"task", "num_envs", "mode", "steps_per_s", "speedup"}


def test_polish_rows_follow_the_contract(tmp_path):
    out = tmp_path / "bench.json"
    figures = bench.main(["--task", "polish", "--steps", "20", "--json", str(out)])
    saved = json.loads(out.read_text())
    assert set(saved) == {"rows", "vector"} and saved["vector"] == []
    assert [(r["robot"], r["control_hz"]) for r in saved["rows"]] == [
        ("jaco", 20.0),
        ("jaco", 125.0),
        ("floating", 20.0),
        ("floating", 125.0),
    ]
    for r in figures["rows"]:
        assert ROW_KEYS <= set(r) and r["task"] == "polish" and r["steps"] == 20
        assert r["ratio_env_to_raw"] > 1.0  # the env's wall time includes the mj_step time it is compared with


def test_vector_rows_run_every_mode():
    rows = bench.bench_vector(num_envs=2, steps=5, repeats=1)
    assert [(r["mode"], r["num_envs"]) for r in rows] == [
        ("single", 1),
        ("independent", 2),
        ("async", 2),
        ("sb3_subproc", 2),
        ("async_pinned", 2),
        ("sb3_subproc_pinned", 2),
    ]
    assert all(set(r) == VECTOR_KEYS and r["steps_per_s"] > 0 for r in rows)


def test_vector_rows_are_medians_of_interleaved_repeats(monkeypatch):
    calls = []
    rates = {"single": [100.0, 10.0, 40.0], "async": [150.0, 30.0, 90.0]}  # medians 40 and 90, means 50 and 90

    def fake(mode, num_envs, steps):
        calls.append(mode)
        series = rates.get(mode, [1.0, 2.0, 3.0])
        return series[sum(c == mode for c in calls) - 1]

    monkeypatch.setattr(bench, "_vector_mode_rate", fake)
    rows = {r["mode"]: r for r in bench.bench_vector(num_envs=2, steps=5, repeats=3)}
    assert calls == list(("single", *bench.VECTOR_MODES)) * 3  # modes interleaved, not one mode's repeats in a row
    assert rows["single"]["steps_per_s"] == 40.0 and rows["async"]["steps_per_s"] == 90.0
    assert rows["async"]["speedup"] == pytest.approx(90.0 / 40.0)


def test_teacher_and_replay_rows_count_the_steps_they_time():
    from demos.teachers import record

    run, env, _ = record("door_lever_handle", "jaco", 1, seed=0)
    lengths = []
    counter = gym.wrappers.RecordEpisodeStatistics(env)
    run(counter)
    lengths.append(int(counter.episode_count and counter.length_queue[-1]))
    rows = bench.main(["--task", "door_lever_handle", "--demos", "1"])["rows"]
    assert [(r["robot"], r["workload"], r["control_hz"]) for r in rows] == [
        ("jaco", "teacher", 100.0),
        ("jaco", "replay", 20.0),
        ("floating", "teacher", 100.0),
        ("floating", "replay", 20.0),
    ]
    assert rows[0]["steps"] == lengths[0]  # every step of the recorded demonstration, nothing else
    assert rows[1]["steps"] == int(lengths[0] * 20.0 / 100.0)  # the demonstration's duration at 20 Hz
    for r in rows:
        assert ROW_KEYS <= set(r) and r["ratio_env_to_raw"] > 1.0 and r["raw_sim_s_per_wall_s"] > 0


@pytest.mark.parametrize(("flag", "value"), [("--num-envs", "1"), ("--vector-repeats", "0")])
def test_too_few_vector_envs_or_repeats_are_refused(flag, value):
    with pytest.raises(SystemExit, match=flag.lstrip("-")):
        bench.main(["--all", flag, value])

"""``force-envs bench`` writes the DESIGN.md "Result files" bench contract (behaviour only: no timed asserts)."""

from __future__ import annotations

import json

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


def test_vector_rows_compare_two_workers_with_one_env():
    rows = bench.bench_vector(num_envs=2, steps=5, repeats=1)
    assert [(r["mode"], r["num_envs"]) for r in rows] == [
        ("single", 1),
        ("independent", 2),
        ("async", 2),
        ("sb3_subproc", 2),
        ("async_pinned", 2),
        ("sb3_subproc_pinned", 2),
    ]
    for r in rows:
        assert set(r) == VECTOR_KEYS and r["steps_per_s"] > 0
        assert r["speedup"] == pytest.approx(r["steps_per_s"] / rows[0]["steps_per_s"])


@pytest.mark.parametrize(("flag", "value"), [("--num-envs", "1"), ("--vector-repeats", "0")])
def test_too_few_vector_envs_or_repeats_are_refused(flag, value):
    with pytest.raises(SystemExit, match=flag.lstrip("-")):
        bench.main(["--all", flag, value])

"""The command-line scripts run end to end on a small task (smoke tests; the figures are the scripts' job)."""

from __future__ import annotations

import json

from scripts import bench, record_demos


def test_record_demos_writes_a_dataset_and_figures(tmp_path):
    out = tmp_path / "figures.json"
    figures = record_demos.main(
        [
            "--task",
            "door_lever_handle",
            "--robot",
            "floating",
            "--episodes",
            "2",
            "--out",
            str(tmp_path),
            "--json",
            str(out),
        ]
    )
    assert figures["episodes"] == 2 and 0.0 <= figures["teacher_success"] <= 1.0
    assert json.loads(out.read_text())["dataset_id"] == "force_envs/door_lever_handle/teacher-v0"


def test_bench_reports_teacher_and_20hz_replay_rows():
    rows = bench.main(["--task", "door_lever_handle", "--episodes", "1"])["rows"]
    assert [(r["robot"], r["workload"]) for r in rows] == [
        ("jaco", "teacher"),
        ("jaco", "replay"),
        ("floating", "teacher"),
        ("floating", "replay"),
    ]
    assert all(r["sim_s_per_wall_s"] > 0 and r["ratio_env_to_raw"] >= 1.0 for r in rows)

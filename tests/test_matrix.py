"""A 2-cell matrix gives the same cells on 2 local worker processes and on a local Ray cluster."""

from __future__ import annotations

import json

import pytest

from force_envs.cli import matrix

ray = pytest.importorskip("ray", reason="the [scale] extra (CI installs it)")


def _run(tmp_path, data, *backend: str) -> dict:
    out = tmp_path / f"matrix-{backend[0].strip('-')}.json"
    matrix.main(
        [
            "--tasks",
            "door_lever_handle",
            "--policies",
            "hsmm",
            "--seeds",
            "2",
            "--episodes",
            "1",
            "--robot",
            "floating",
            "--quick",
            "--data",
            str(data),
            "--work",
            str(tmp_path / backend[0].strip("-")),
            "--quiet",
            "--json",
            str(out),
            *backend,
        ]
    )
    table = out.with_suffix(".md").read_text()
    assert table.startswith("| task | policy | condition | seed |")
    assert "nan" not in table  # the RMSEs against the demonstrations: the cells get the task's reference
    return json.loads(out.read_text())


def test_local_workers_and_ray_give_identical_cells(tmp_path, shared_datasets):
    data = shared_datasets
    local = _run(tmp_path, data, "--workers", "2")
    on_ray = _run(tmp_path, data, "--ray")
    assert (local["backend"], on_ray["backend"]) == ("local", "ray")
    assert [(c["task"], c["policy"], c["seed"], c["episodes"]) for c in local["cells"]] == [
        ("door_lever_handle", "hsmm", 0, 1),
        ("door_lever_handle", "hsmm", 1, 1),
    ]
    assert local["cells"] == on_ray["cells"]
    assert local["cells"][0]["metrics"] != local["cells"][1]["metrics"]  # the seeds really differ

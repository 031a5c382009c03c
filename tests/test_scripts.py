"""The command-line verbs run end to end on small tasks (smoke tests of the plumbing; the figures are theirs)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from force_envs import cli
from force_envs.cli import evaluate, fit, record, reproduce


def test_record_demos_writes_a_dataset_and_refuses_to_overwrite_it(tmp_path):
    out = tmp_path / "figures.json"
    args = [
        "--task",
        "door_lever_handle",
        "--robot",
        "floating",
        "--demos",
        "2",
        "--data",
        str(tmp_path),
        "--quiet",
        "--json",
        str(out),
    ]
    figures = record.main(args)
    assert figures["episodes"] == 2 and figures["teacher_success"] == 1.0  # the lever teacher: 100 % (README)
    assert figures["control_hz"] == pytest.approx(100.0)
    assert json.loads(out.read_text())["dataset_id"] == "force_envs/door_lever_handle/teacher-v0"
    with pytest.raises(FileExistsError, match="overwrite"):
        record.main(args)


@pytest.fixture(scope="module")
def polish_quick(tmp_path_factory, shared_datasets):
    """The quick polish_fig12 run: records 4 paths x 2 demos (floating; the shared cache), fits, evaluates 2
    held-out paths."""
    root = tmp_path_factory.mktemp("repro")
    out = root / "r.json"
    result = reproduce.main(
        [
            "polish_fig12",
            "--quick",
            "--robot",
            "floating",
            "--data",
            str(shared_datasets),
            "--plots",
            str(root / "plots"),
            "--quiet",
            "--json",
            str(out),
        ]
    )
    return root, result, json.loads(out.read_text())


def test_reproduce_writes_the_result_contract(polish_quick):
    _, result, written = polish_quick
    assert set(written) == {"experiment", "seed_paper", "source", "quick", "wall_s", "plots", "rows"}
    assert (written["experiment"], written["seed_paper"], written["quick"]) == ("polish_fig12", "000", True)
    assert [r["label"] for r in written["rows"]] == ["lfd", "constant_force", "teacher"]
    lfd = written["rows"][0]
    assert set(lfd) == {"label", "variant", "episodes", "ours", "paper"}
    assert lfd["paper"] == {"in_3sigma_fraction": 0.903, "force_rmse_n": 1.58}
    assert set(lfd["ours"]) == {"in_3sigma_fraction", "force_in_band_fraction", "force_rmse_n", "success_rate"}
    assert all(
        0.0 <= r["ours"]["force_in_band_fraction"] <= 1.0 and r["ours"]["force_rmse_n"] > 0 for r in written["rows"]
    )
    assert len(written["plots"]) == 3


def test_fit_then_evaluate_any_registered_task_through_the_cli(polish_quick, shared_datasets, tmp_path):
    data = next(shared_datasets.glob("polish-floating-2ep-seed0-*/"))  # the quick recording polish_quick cached
    fitted = fit.main(["--task", "polish", "--data", str(data), "--out", str(tmp_path / "p")])
    assert fitted["policy_file"].endswith("p.npz")
    with pytest.raises(SystemExit, match="exists"):
        fit.main(["--task", "polish", "--data", str(data), "--out", str(tmp_path / "p")])
    out = tmp_path / "e.json"
    result = evaluate.main(
        [
            "--task",
            "polish",
            "--policy",
            str(tmp_path / "p"),
            "--episodes",
            "2",
            "--robot",
            "floating",
            "--no-teacher",
            "--quiet",
            "--json",
            str(out),
        ]
    )
    written = json.loads(out.read_text())
    assert {"task", "policy", "episodes", "seed", "success_rate", "metrics", "per_episode"} <= set(written)
    assert (written["task"], written["policy"], written["episodes"]) == ("polish", "lfd", 2)
    per = written["per_episode"]
    assert len(per) == len(result["per_episode"]) == 2
    # Two different episodes (seeds 100, 101: two held-out paths), so their mean is neither one of them.
    assert [k for k in per[0] if per[0][k] is not None and per[1].get(k) is not None and per[0][k] != per[1][k]]
    for k, v in written["metrics"].items():  # per key: the mean over the episodes with a finite value (JSON null)
        finite = [e[k] for e in per if e.get(k) is not None]
        assert v == (pytest.approx(np.mean(finite)) if finite else None), k
    assert written["success_rate"] == pytest.approx(np.mean([e["is_success"] for e in per]))
    assert np.isfinite(written["metrics"]["force_rmse"])


def test_cli_names_the_registered_tasks_for_a_task_without_policies(capsys):
    with pytest.raises(SystemExit):
        fit.main(["--task", "not_a_task", "--data", "x"])
    assert "tasks with registered policies: " in capsys.readouterr().err
    with pytest.raises(SystemExit, match="unknown verb"):
        cli.main(["frobnicate"])
    with pytest.raises(SystemExit, match="unknown experiment"):
        reproduce.main(["no_such_experiment"])

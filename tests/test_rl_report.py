"""force-envs rl-report on synthetic rl-compare files: the JSON contract, the tables, the figures, no overwriting."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from force_envs.cli import rl_report
from policies.rl.report import build_report, load_results, markdown

STEPS = (0, 5000, 10000, 25000)
BUDGET = STEPS[-1]
#: Success per curve point and seed. 80 % of the teachers' success (1.0) is first reached: residual at 5k, 10k, 10k
#: (median 10k); bc at 10k, 25k, never (median 25k); scratch never ("> 25000").
SUCCESS = {
    "scratch": ([0, 0, 0, 0.2], [0, 0, 0, 0], [0, 0, 0.2, 0.4]),
    "bc": ([0, 0.2, 0.8, 0.8], [0, 0.2, 0.4, 0.8], [0, 0, 0.2, 0.4]),
    "residual": ([0.6, 0.8, 1.0, 1.0], [0.6, 0.6, 0.8, 1.0], [0.6, 0.6, 0.8, 0.8]),
}
#: task -> main metric (its card's first), the metric as a function of success and seed, the lfd and teacher lines
TASKS = {
    "peg_in_hole": (
        "completion_time_s",
        lambda p, seed: 30.0 - 15.0 * p + seed,
        {"policy": "peg_in_hole/C", "success_rate": 0.6, "completion_time_s": 18.0},
        {"success_rate": 1.0, "completion_time_s": 12.0},
    ),
    "iron": (
        "pressed_fraction",
        lambda p, seed: 0.1 + 0.7 * p + 0.02 * seed,
        {"policy": "iron/position_force", "success_rate": 0.8, "pressed_fraction": 0.6},
        {"success_rate": 1.0, "pressed_fraction": 0.9},
    ),
}


def run(task: str, method: str, seed: int, demos: int | None = None) -> dict:
    """A train.py object whose learning curve follows SUCCESS."""
    metric, value, _, _ = TASKS[task]
    curve = [
        {
            "env_steps": s,
            "success_rate": p,
            metric: value(p, seed),
            "train_success_rate": None,
            "validation_success_rate": p,
            f"validation_{metric}": value(p, seed),
        }
        for s, p in zip(STEPS, SUCCESS[method][seed], strict=True)
    ]
    details = {"robot": "jaco", "selected_env_steps": BUDGET, **({} if demos is None else {"demos": demos})}
    return {
        "task": task,
        "method": method,
        "seed": seed,
        "steps": BUDGET,
        "agent_hz": 25.0,
        "wall_s": 1.0,
        "curve": curve,
        "final": {k: curve[-1][k] for k in ("success_rate", metric)},
        "details": details,
    }


def compare_file(folder: Path, task: str, methods=tuple(SUCCESS), **changes) -> Path:
    """One task's rl-compare JSON with 3 seeds of each of ``methods``; ``changes`` replace top-level keys."""
    _, _, lfd, teacher = TASKS[task]
    data = {
        "task": task,
        "runs": [run(task, m, s) for m in methods for s in range(3)],
        "lfd": lfd,
        "teacher": teacher,
        "summary": [],
        "wall_s": 1.0,
        **changes,
    }
    path = folder / f"rl_{task}.json"
    path.write_text(json.dumps(data))
    return path


@pytest.fixture(scope="module")
def outputs(tmp_path_factory) -> Path:
    """The verb on the two tasks' files (a folder of them), all outputs written."""
    root = tmp_path_factory.mktemp("rl_report")
    (root / "in").mkdir()
    for task in TASKS:
        compare_file(root / "in", task)
    rl_report.main(
        [
            str(root / "in"),
            "--json",
            str(root / "report.json"),
            "--markdown",
            str(root / "report.md"),
            "--plots",
            str(root / "plots"),
            "--resamples",
            "300",
        ]
    )
    return root


def test_the_json_has_exactly_the_contract_keys(outputs):
    report = json.loads((outputs / "report.json").read_text())
    assert set(report) == {"tasks", "aggregate"}
    assert [t["task"] for t in report["tasks"]] == ["iron", "peg_in_hole"]  # the folder's files, sorted
    for task in report["tasks"]:
        metric = TASKS[task["task"]][0]
        assert set(task) == {"task", "methods", "lfd", "teacher"}
        assert (task["lfd"], task["teacher"]) == TASKS[task["task"]][2:]
        assert [m["method"] for m in task["methods"]] == list(SUCCESS)
        for m in task["methods"]:
            assert set(m) == {"method", "demos", "seeds", "curve", "steps_to_80pct_teacher"}
            assert m["seeds"] == 3 and m["demos"] is None
            assert [p["env_steps"] for p in m["curve"]] == list(STEPS)
            for point in m["curve"]:
                assert set(point) == {
                    "env_steps",
                    "success_rate_mean",
                    "success_rate_ci",
                    f"{metric}_mean",
                    f"{metric}_ci",
                }
    assert [a["method"] for a in report["aggregate"]] == [*SUCCESS, "lfd"]
    for entry in report["aggregate"]:
        assert set(entry) == {"method", "iqm", "iqm_ci", "mean", "mean_ci", "p_beats_scratch", "p_beats_lfd"}


def test_intervals_contain_the_means(outputs):
    report = json.loads((outputs / "report.json").read_text())
    for task in report["tasks"]:
        metric = TASKS[task["task"]][0]
        for m in task["methods"]:
            for point in m["curve"]:
                for key in ("success_rate", metric):
                    low, high = point[f"{key}_ci"]
                    assert low <= point[f"{key}_mean"] <= high
        residual = next(m for m in task["methods"] if m["method"] == "residual")
        assert residual["curve"][0]["success_rate_mean"] == pytest.approx(0.6)
        assert residual["curve"][-1]["success_rate_mean"] == pytest.approx(2.8 / 3)
    for entry in report["aggregate"]:
        for key in ("iqm", "mean"):
            assert entry[f"{key}_ci"][0] <= entry[key] <= entry[f"{key}_ci"][1]


def test_normalised_scores_and_probabilities_of_improvement(outputs):
    agg = {a["method"]: a for a in json.loads((outputs / "report.json").read_text())["aggregate"]}
    assert agg["scratch"]["mean"] == pytest.approx(0.0, abs=1e-12)  # scratch's mean is the scale's zero
    assert agg["scratch"]["p_beats_scratch"] is None and agg["lfd"]["p_beats_lfd"] is None  # the references
    # residual beats scratch on both tasks, in both directions (time: lower is better; fraction: higher)
    assert agg["residual"]["p_beats_scratch"] == 1.0 and agg["residual"]["iqm"] > 0.5
    assert agg["scratch"]["p_beats_lfd"] == 0.0
    assert agg["lfd"]["iqm_ci"][0] == agg["lfd"]["iqm_ci"][1] == agg["lfd"]["iqm"]  # one value per task: a point


def test_steps_to_80pct_of_the_teacher(outputs):
    report = json.loads((outputs / "report.json").read_text())
    for task in report["tasks"]:
        steps = {m["method"]: m["steps_to_80pct_teacher"] for m in task["methods"]}
        assert steps == {"residual": 10000, "bc": 25000, "scratch": f"> {BUDGET}"}
    assert "| > 25k |" in (outputs / "report.md").read_text()


def test_the_markdown_has_a_row_per_task_and_method(outputs):
    text = (outputs / "report.md").read_text()
    for task in TASKS:
        rows = [line for line in text.splitlines() if line.startswith(f"| {task} |")]
        assert [r.split(" | ")[2] for r in rows] == [*SUCCESS, "lfd", "teacher"]
        assert all(len(r.split(" | ")) == 13 for r in rows)  # 4 label cells, 2 x 4 steps, steps to 80 %
    residual = next(line for line in text.splitlines() if line.startswith("| iron | ") and "| residual |" in line)
    assert "| 0.60 [0.60, 0.60] |" in residual  # success at 0 steps
    assert residual.count("| - |") == 2  # success and main metric at 50k: past the 25k budget
    assert "### Aggregate" in text and "| residual | 2 | 6 |" in text


def test_the_figures_are_written(outputs):
    for name in ("rl_report_peg_in_hole.png", "rl_report_iron.png", "rl_report_profile.png"):
        assert (outputs / "plots" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_verb_refuses_to_overwrite(tmp_path):
    files = [str(compare_file(tmp_path, task)) for task in TASKS]
    out = tmp_path / "report.json"
    out.write_text("{}")
    with pytest.raises(SystemExit, match="--overwrite"):
        rl_report.main([*files, "--json", str(out), "--resamples", "50"])
    assert out.read_text() == "{}"
    with pytest.raises(SystemExit, match="rl_report_iron.png"):
        (tmp_path / "plots").mkdir()
        (tmp_path / "plots" / "rl_report_iron.png").write_text("")
        rl_report.main([*files, "--plots", str(tmp_path / "plots"), "--resamples", "50"])
    rl_report.main([*files, "--json", str(out), "--resamples", "50", "--overwrite"])
    assert set(json.loads(out.read_text())) == {"tasks", "aggregate"}


def test_the_same_seed_gives_the_same_report(tmp_path):
    files = [compare_file(tmp_path, task) for task in TASKS]
    first, again, other = (build_report(load_results(files), n_resamples=100, seed=s).contract for s in (0, 0, 1))
    assert first == again and first != other


def test_missing_methods_and_an_undefined_scale(tmp_path):
    # iron without bc; peg_in_hole's teacher takes no more time than scratch's mean: no scale, not aggregated
    peg_scratch = sum(run("peg_in_hole", "scratch", s)["final"]["completion_time_s"] for s in range(3)) / 3
    files = [
        compare_file(tmp_path, "peg_in_hole", teacher={"success_rate": 1.0, "completion_time_s": peg_scratch}),
        compare_file(tmp_path, "iron", methods=("scratch", "residual")),
    ]
    report = build_report(load_results(files), n_resamples=100)
    text = markdown(report)
    assert "| iron | pressed_fraction (higher is better) | bc | - | - |" in text
    assert any(n.startswith("peg_in_hole: not in the aggregate (cannot normalise") for n in report.notes)
    agg = {a["method"]: a for a in report.contract["aggregate"]}
    assert agg["bc"]["iqm"] is None and agg["bc"]["iqm_ci"] == [None, None] and "| bc | 0 | 0 | - | - | - | - |" in text
    assert report.intervals["residual"]["tasks"] == 1


def test_demos_counts_are_methods_of_their_own(tmp_path):
    data = json.loads(compare_file(tmp_path, "iron").read_text())
    data["runs"] += [run("iron", "bc", s, demos=10) for s in range(3)]
    path = tmp_path / "rl_iron.json"
    path.write_text(json.dumps(data))
    report = build_report(load_results([path]), n_resamples=100)
    assert [(m["method"], m["demos"]) for m in report.contract["tasks"][0]["methods"]] == [
        ("scratch", None),
        ("bc", None),
        ("residual", None),
        ("bc", 10),
    ]
    assert [a["method"] for a in report.contract["aggregate"]] == ["scratch", "bc", "residual", "bc@10", "lfd"]


def test_files_of_one_task_merge_unless_they_overlap(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first = compare_file(tmp_path / "a", "iron", methods=("scratch",))
    second = compare_file(tmp_path / "b", "iron", methods=("residual",))
    merged = load_results([first, second])
    assert len(merged) == 1 and len(merged[0].runs) == 6
    with pytest.raises(ValueError, match="two comparisons"):
        load_results([first, compare_file(tmp_path / "b", "iron", methods=("scratch",))])


def test_runs_without_the_cards_metric_use_their_own_with_a_note(tmp_path):
    # older files: button's runs carry force_rmse_n, its card's main metric is now rmse_force_n
    data = json.loads(compare_file(tmp_path, "iron").read_text())
    for r in data["runs"]:
        r["task"] = "button"
        for row in (*r["curve"], r["final"]):
            row["force_rmse_n"] = row.pop("pressed_fraction", None)
    data.update(task="button", lfd={"success_rate": 1.0, "force_rmse_n": 5.0}, teacher={"success_rate": 1.0})
    path = tmp_path / "rl_button.json"
    path.write_text(json.dumps(data))
    report = build_report(load_results([path]), n_resamples=100)
    assert report.metrics == {"button": "force_rmse_n"}
    assert any("rmse_force_n" in n for n in report.notes)
    assert any("the teacher reports no force_rmse_n" in n for n in report.notes)


def test_the_verb_is_registered_and_names_a_missing_file(tmp_path, capsys):
    from force_envs import cli

    with pytest.raises(SystemExit) as exit_info:
        cli.main(["rl-report", str(tmp_path / "none.json")])
    assert exit_info.value.code == 1
    err = capsys.readouterr().err
    assert "force-envs rl-report: error:" in err and "none.json: no such file" in err

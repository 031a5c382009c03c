"""Sensing conditions reach every env an experiment builds; the ``robustness`` experiment's rows follow the
reproduce contract; the Wilson interval; the matrix's condition axis (issue 24). Floating robot, quick sizes."""

from __future__ import annotations

import ast
import json
import math
from pathlib import Path

import gymnasium as gym
import pytest

from force_envs.cli import reproduce
from policies.experiments import Context, result
from policies.matrix import LocalBackend, Sweep, markdown_table, run_sweep
from policies.robustness import CONDITIONS, ROBUSTNESS, run_robustness, wilson_interval
from policies.tasks.registry import card, cards, experiments

ROOT = Path(__file__).resolve().parents[1]
TASK = "door_lever_handle"  # the cheapest task: one policy, 2 quick demos, 100 Hz
PAPER = {"ft_noise": "paper"}


@pytest.fixture(scope="module")
def data_root(tmp_path_factory) -> Path:
    """This file's own dataset cache (the conditioned recordings are shared by its tests, not by other files)."""
    return tmp_path_factory.mktemp("robustness-data")


@pytest.fixture
def made(monkeypatch) -> list[tuple[str, dict]]:
    """Every ``gym.make`` call's (id, keywords) while the test runs (the env is made as usual)."""
    calls: list[tuple[str, dict]] = []
    real = gym.make

    def spy(env_id, *args, **kwargs):
        spec_kwargs = getattr(env_id, "kwargs", {})  # an EnvSpec (Minari re-makes its env from one) holds its own
        calls.append((str(getattr(env_id, "id", env_id)), {**spec_kwargs, **kwargs}))
        return real(env_id, *args, **kwargs)

    monkeypatch.setattr(gym, "make", spy)
    return calls


def test_wilson_interval_matches_the_closed_form_and_scipy():
    assert wilson_interval(0, 20) == (0.0, pytest.approx(0.16113, abs=1e-5))  # z^2/n / (1 + z^2/n), z = 1.96
    assert wilson_interval(20, 20) == (pytest.approx(1 - 0.16113, abs=1e-5), 1.0)
    assert wilson_interval(10, 20) == (pytest.approx(0.29929, abs=1e-5), pytest.approx(0.70071, abs=1e-5))
    stats = pytest.importorskip("scipy.stats")
    for k, n in [(0, 1), (1, 2), (3, 20), (17, 20), (5, 7)]:
        ci = stats.binomtest(k, n).proportion_ci(0.95, method="wilson")
        assert wilson_interval(k, n) == (pytest.approx(ci.low, abs=1e-9), pytest.approx(ci.high, abs=1e-9))
    for bad in [(1, 0), (-1, 5), (6, 5)]:
        with pytest.raises(ValueError):
            wilson_interval(*bad)


def test_a_condition_reaches_the_recording_and_every_evaluation_env(data_root, tmp_path, made):
    out = tmp_path / "r.json"
    reproduce.main(
        [
            "door_handle_table1",
            "--quick",
            "--robot",
            "floating",
            "--ft-noise",
            "paper",
            "--data",
            str(data_root),
            "--quiet",
            "--json",
            str(out),
        ]
    )
    kinds = {kw.get("control") for _, kw in made}
    assert {"kinesthetic", "impedance"} <= kinds  # the teacher's recording and the policy's evaluation envs
    assert made and all(kw.get("ft_noise") == "paper" for _, kw in made), made
    (row,) = json.loads(out.read_text())["rows"]
    assert row["variant"] == {"mechanism": "lever_handle", "ft_noise": "paper"}
    (folder,) = [p for p in data_root.iterdir() if p.is_dir()]
    spec = json.loads(next(folder.rglob("metadata.json")).read_text())["env_spec"]
    assert '"ft_noise": "paper"' in spec  # the recorded dataset's env spec carries the condition


def test_the_cli_validates_the_condition_flags(capsys):
    with pytest.raises(SystemExit):
        reproduce.main(["door_handle_table1", "--ft-noise", "no_such_sensor"])
    assert "not a sensor" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        reproduce.main(["door_handle_table1", "--ft-noise", "paper", "--ft-noise-scale", "-1"])
    assert ">= 0" in capsys.readouterr().err
    with pytest.raises(SystemExit, match="--ft-noise-scale scales"):
        reproduce.main(["door_handle_table1", "--ft-noise-scale", "2"])
    with pytest.raises(SystemExit, match="own sensing conditions"):
        reproduce.main(["robustness", "--randomize-dynamics"])
    with pytest.raises(SystemExit, match="narrows a cross-task experiment"):
        reproduce.main(["door_handle_table1", "--tasks", "button"])
    with pytest.raises(KeyError, match="no_such_task"):
        reproduce.main(["robustness", "--tasks", "no_such_task", "--quick", "--quiet"])
    assert "robustness" in reproduce.main(["--list"])["experiments"]
    args = reproduce.parser().parse_args(["x", "--ft-noise", "ideal"])
    assert reproduce.condition(args) == {}  # the ideal sensor is the default: the same run as no flag


def test_every_experiment_passes_its_env_keywords_through_the_context():
    """Each ``gym.make``, ``evaluate_policy``, ``evaluate_teacher`` and teacher ``record`` call of an experiment gets
    its keywords from ``Context.variant`` (directly, through a local name bound to it, or as a parameter handed in
    by a checked caller, e.g. a teacher callback's ``env_kwargs``); none records around ``Context.dataset``."""
    files = [
        *ROOT.glob("policies/tasks/**/experiments.py"),
        *ROOT.glob("policies/skills/*/reproduction.py"),
        ROOT / "policies/robustness.py",
    ]
    targets = {"make", "evaluate_policy", "evaluate_teacher", "record", "record_polish_demos"}

    def uses_variant(node: ast.AST) -> bool:
        return any(
            isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute) and n.func.attr == "variant"
            for n in ast.walk(node)
        )

    functions = (ast.FunctionDef, ast.Lambda)

    def own_nodes(fn: ast.AST):
        """The nodes of ``fn``'s body, not those of a function nested in it (checked as its own)."""
        stack = list(ast.iter_child_nodes(fn))
        while stack:
            node = stack.pop()
            yield node
            if not isinstance(node, functions):
                stack.extend(ast.iter_child_nodes(node))

    checked, missing = 0, []
    for path in files:
        tree = ast.parse(path.read_text())
        for fn in [n for n in ast.walk(tree) if isinstance(n, functions)]:
            params = {a.arg for a in [*fn.args.args, *fn.args.kwonlyargs]}
            bound = {
                t.id
                for n in own_nodes(fn)
                if isinstance(n, ast.Assign) and uses_variant(n.value)
                for t in n.targets
                if isinstance(t, ast.Name)
            }
            for call in [n for n in own_nodes(fn) if isinstance(n, ast.Call)]:
                name = getattr(call.func, "attr", getattr(call.func, "id", None))
                assert name != "cached_dataset", f"{path}: record through Context.dataset"
                if name not in targets:
                    continue
                checked += 1
                values = [*call.args, *(k.value for k in call.keywords)]
                names = {n.id for v in values for n in ast.walk(v) if isinstance(n, ast.Name)}
                if not (any(uses_variant(v) for v in values) or names & (bound | (params & {"kw", "env_kwargs"}))):
                    missing.append(f"{path.relative_to(ROOT)}:{call.lineno} {name}()")
    assert checked >= 15 and not missing, missing


def test_robustness_rows_follow_the_contract(data_root):
    ctx = Context(quick=True, data_root=data_root, robot="floating", quiet=True)
    rows = run_robustness(ctx, tasks=(TASK,))
    assert [r.label for r in rows] == [f"{TASK}/{p}|{c}" for c in CONDITIONS for p in ("hsmm", "teacher")]
    out = json.loads(json.dumps(result(ROBUSTNESS, rows, ctx, 1.0)))
    assert set(out) == {"experiment", "seed_paper", "source", "quick", "wall_s", "plots", "rows"}
    metric = next(iter(card(TASK).metrics))
    for row, r in zip(out["rows"], rows, strict=True):
        assert set(row) == {"label", "variant", "episodes", "ours", "paper"} and row["paper"] == {}
        assert row["variant"] == CONDITIONS[r.label.rpartition("|")[2]] and row["episodes"] == 2
        ours = r.ours
        assert list(ours) == ["success_rate", "success_ci_low", "success_ci_high", metric]
        assert 0.0 <= ours["success_ci_low"] <= ours["success_rate"] <= ours["success_ci_high"] <= 1.0
        assert (ours["success_ci_low"], ours["success_ci_high"]) == wilson_interval(round(2 * ours["success_rate"]), 2)
    assert all(math.isfinite(r.ours[metric]) for r in rows if "/hsmm|" in r.label)
    assert rows[0].ours != rows[2].ours  # the paper sensor changes the run
    table = ROBUSTNESS.table(rows)
    assert f"{TASK}/hsmm" in table and all(c in table for c in CONDITIONS)
    assert experiments()["robustness"] is ROBUSTNESS
    assert card("peg_in_hole").main_policies == ("A", "B", "C", "D")
    assert card("button").main_policies == ("condition_3", "condition_4a", "condition_4b")
    assert all(
        c.main_policies == (c.policies[0].name,) for k, c in cards().items() if k not in ("peg_in_hole", "button")
    )
    with pytest.raises(ValueError, match="own sensing conditions"):
        run_robustness(Context(quick=True, data_root=data_root, env_kwargs=PAPER))


def test_the_matrix_has_a_condition_axis(data_root, tmp_path, made):
    sweep = Sweep(
        (TASK,), ("hsmm",), 1, 1, "floating", data_root, tmp_path, quick=True, conditions=("ideal", "paper_sensor")
    )
    cells = run_sweep(sweep, LocalBackend(1), quiet=True)
    assert [(c["task"], c["policy"], c["condition"], c["seed"]) for c in cells] == [
        (TASK, "hsmm", "ideal", 0),
        (TASK, "hsmm", "paper_sensor", 0),
    ]
    assert cells[0]["metrics"] != cells[1]["metrics"]
    evaluated = [kw for _, kw in made if kw.get("control") == "impedance"]
    assert [kw.get("ft_noise") for kw in evaluated] == [None, "paper"]  # each cell's env has its condition
    table = markdown_table(cells)
    assert table.startswith("| task | policy | condition | seed |") and "| paper_sensor |" in table
    with pytest.raises(ValueError, match="unknown sensing condition"):
        run_sweep(Sweep((TASK,), None, 1, 1, "floating", data_root, tmp_path, conditions=("noisy",)), LocalBackend(1))


def test_a_fit_that_refuses_its_recordings_is_a_failed_cell_not_a_crash(data_root, monkeypatch):
    import dataclasses as dc

    from policies.robustness import task_rows

    door = card(TASK)

    def refuse(datasets, seed=0):
        raise ValueError("no contact threshold separates them")

    broken = dc.replace(door, policies=tuple(dc.replace(p, fit=refuse) for p in door.policies))
    ctx = Context(quick=True, data_root=data_root, robot="floating", quiet=True)
    failed, teacher = task_rows(ctx, broken, "ideal", 1)
    assert failed.label == f"{TASK}/hsmm|ideal" and failed.ours["success_rate"] == 0.0
    assert math.isnan(failed.ours["rmse_force_n"]) and "separates" in failed.extra["fit_error"]
    assert teacher.label == f"{TASK}/teacher|ideal" and teacher.ours["success_rate"] == 1.0

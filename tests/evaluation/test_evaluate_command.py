"""`asv-agent evaluate` and `asv-agent benchmark` end to end, through the CLI entry point."""

import json

import numpy as np
import pytest

from asv_agent.cli.main import main
from asv_agent.lake.catalog import load_scenario
from benchmarks.naive_model import naive_metrics


def test_evaluate_json_reports_every_metric_with_mean_and_std(capsys):
    assert main(["evaluate", "--scenario", "ypacarai-homogeneous", "--policy", "greedy",
                 "--episodes", "3", "--format", "json"]) == 0  # fmt: skip
    record = json.loads(capsys.readouterr().out)
    assert record["episodes"] == 3 and record["episode_steps"] == 300
    for name in ("coverage", "t_eff", "h_eff", "reward", "avg_idleness", "worst_idleness"):
        values = record["per_episode"][name]
        assert record["metrics"][name]["mean"] == pytest.approx(np.mean(values))
        assert record["metrics"][name]["std"] == pytest.approx(np.std(values))


def test_trajectories_file_lets_anyone_recompute_the_metrics(tmp_path, capsys):
    out = tmp_path / "traj.json"
    args = ["--policy", "random", "--episodes", "2", "--format", "json", "--trajectories", str(out)]
    assert main(["evaluate", "--scenario", "ypacarai-nonhomogeneous", *args]) == 0
    record = json.loads(capsys.readouterr().out)
    trajectories = json.loads(out.read_text())
    assert trajectories["scenario"] == "ypacarai-nonhomogeneous"
    assert [len(e) for e in trajectories["episodes"]] == [301, 301]
    scenario = load_scenario("ypacarai-nonhomogeneous")
    for k, episode in enumerate(trajectories["episodes"]):
        expected = naive_metrics(scenario.grid.visitable, scenario.importance, episode)
        for name, value in expected.items():
            assert record["per_episode"][name][k] == pytest.approx(value), name


def test_paired_seeds_start_every_policy_on_the_same_cells(tmp_path):
    starts = []
    for policy in ("random", "lawnmower"):
        path = tmp_path / f"{policy}.json"
        main(["evaluate", "--scenario", "ypacarai-homogeneous", "--policy", policy,
              "--episodes", "4", "--trajectories", str(path)])  # fmt: skip
        starts.append([e[0] for e in json.loads(path.read_text())["episodes"]])
    assert starts[0] == starts[1]


def test_evaluate_accepts_csv_grids(tmp_path, capsys):
    grid = tmp_path / "grid.csv"
    grid.write_text("0,1,1,0\n1,1,1,1\n1,1,1,1\n0,1,1,0\n")
    importance = tmp_path / "imp.csv"
    importance.write_text("0,51,255,0\n51,102,255,255\n51,51,102,255\n0,51,51,0\n")
    assert main(["evaluate", "--grid-csv", str(grid), "--importance-csv", str(importance),
                 "--policy", "lawnmower", "--episodes", "2", "--format", "csv"]) == 0  # fmt: skip
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("episode,start_row,start_col,coverage")
    assert len(lines) == 3
    assert float(lines[1].split(",")[3]) == pytest.approx(1.0)  # the lawnmower covers it all


def test_unknown_policy_is_a_clear_input_error(capsys):
    assert main(["evaluate", "--scenario", "ypacarai-homogeneous", "--policy", "nope"]) == 2
    assert "unknown policy 'nope'" in capsys.readouterr().err


def test_missing_scenario_is_a_clear_input_error(capsys):
    assert main(["evaluate", "--policy", "greedy"]) == 2
    assert "--scenario" in capsys.readouterr().err


def test_benchmark_writes_tables_relative_to_lawnmower_and_heat_maps(tmp_path, capsys):
    assert main(["benchmark", "--scenario", "ypacarai-homogeneous", "--policies",
                 "lawnmower,greedy", "--episodes", "2", "--out", str(tmp_path)]) == 0  # fmt: skip
    record = json.loads((tmp_path / "ypacarai-homogeneous-table.json").read_text())
    assert [p["policy"] for p in record["policies"]] == ["lawnmower", "greedy"]
    base, greedy = (p["metrics"]["t_eff"]["mean"] for p in record["policies"])
    assert record["t_eff_vs_baseline_pct"]["greedy"] == pytest.approx(100 * (greedy - base) / base)
    table = (tmp_path / "ypacarai-homogeneous-table.md").read_text()
    assert "| metric | lawnmower | greedy |" in table
    for kind in ("visits", "final-r"):
        assert (tmp_path / f"ypacarai-homogeneous-{kind}.png").read_bytes()[:4] == b"\x89PNG"


def test_two_models_with_one_name_get_their_own_columns_and_figures(tmp_path):
    from asv_agent.evaluation.benchmark import comparison_record, run_benchmark
    from asv_agent.policy.factory import make_policy

    scenario = load_scenario("ypacarai-homogeneous")
    greedy, same_name = make_policy("greedy"), make_policy("random")
    same_name.name = "greedy"  # as two model files of one algorithm would be
    results = run_benchmark(scenario, [make_policy("lawnmower"), greedy, same_name], 2, 0)
    assert [r.policy_name for r in results] == ["lawnmower", "greedy", "greedy #2"]
    relative = comparison_record(results)["t_eff_vs_baseline_pct"]
    base, first, second = (r.metrics.t_eff.mean() for r in results)
    assert relative["greedy"] == pytest.approx(100 * (first - base) / base)
    assert relative["greedy #2"] == pytest.approx(100 * (second - base) / base)
    assert relative["greedy"] != relative["greedy #2"]

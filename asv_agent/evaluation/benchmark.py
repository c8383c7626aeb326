"""The comparison of every policy on paired seeds, in the shape of the paper's Tables 9–10."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

from asv_agent.evaluation.formats import JSON_SCHEMA_VERSION, result_record
from asv_agent.evaluation.runner import EvaluationResult, evaluate_policy
from asv_agent.lake.scenario import Scenario
from asv_agent.policy.base import Policy

TABLE_ROWS = (
    ("coverage", "Coverage κ", 3),
    ("t_eff", "T_eff (mean time between visits / κ)", 2),
    ("h_eff", "H_eff", 2),
    ("reward", "Reward", 1),
    ("avg_idleness", "Average idleness", 2),
    ("worst_idleness", "Worst idleness", 0),
)
BASELINE = "lawnmower"


def run_benchmark(
    scenario: Scenario,
    policies: Sequence[Policy],
    n_episodes: int = 20,
    seed: int = 0,
    progress: Callable[[str], Callable[[int, int], None] | None] | None = None,
) -> list[EvaluationResult]:
    """Every policy on the same paired seeds; a repeated name gets ` #2`, ` #3`… in order.

    The table's columns and the relative figures are keyed by name, so two models with the
    same name (two `ddqn` files, say) must not share one.
    """
    results, seen = [], {}
    for policy in policies:
        seen[policy.name] = seen.get(policy.name, 0) + 1
        result = evaluate_policy(
            scenario, policy, n_episodes, seed, progress(policy.name) if progress else None
        )
        if seen[policy.name] > 1:
            result = dataclasses.replace(result, policy_name=f"{policy.name} #{seen[policy.name]}")
        results.append(result)
    return results


def relative_to_baseline(results: Sequence[EvaluationResult], metric: str) -> dict[str, float]:
    """Each policy's mean `metric` as a % change from the lawnmower's (negative = lower)."""
    means = {r.policy_name: r.metrics.summary()[metric]["mean"] for r in results}
    if BASELINE not in means:
        return {}
    base = means[BASELINE]
    return {name: 100.0 * (value - base) / base for name, value in means.items()}


def comparison_markdown(results: Sequence[EvaluationResult]) -> str:
    """Metrics as rows, policies as columns: mean ± std (population std over the episodes)."""
    first = results[0]
    n_episodes, n_points = first.trajectories.shape
    header = "| metric | " + " | ".join(r.policy_name for r in results) + " |"
    lines = [
        f"Scenario `{first.scenario.name}`, {n_episodes} paired episodes × {n_points - 1} steps, "
        f"seed {first.seed}. Lower is better except for coverage and reward.",
        "",
        header,
        "|---|" + "---:|" * len(results),
    ]
    summaries = [r.metrics.summary() for r in results]
    for key, label, digits in TABLE_ROWS:
        cells = [f"{s[key]['mean']:.{digits}f} ± {s[key]['std']:.{digits}f}" for s in summaries]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    for key, label in (("t_eff", "T_eff vs lawnmower"), ("avg_idleness", "idleness vs lawnmower")):
        relative = relative_to_baseline(results, key)
        if relative:
            cells = [f"{relative[r.policy_name]:+.1f} %" for r in results]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def comparison_record(results: Sequence[EvaluationResult]) -> dict:
    return {
        "schema_version": JSON_SCHEMA_VERSION,
        "scenario": results[0].scenario.name,
        "scenario_hash": results[0].scenario.hash,
        "baseline": BASELINE,
        "t_eff_vs_baseline_pct": relative_to_baseline(results, "t_eff"),
        "avg_idleness_vs_baseline_pct": relative_to_baseline(results, "avg_idleness"),
        "policies": [result_record(r) for r in results],
    }

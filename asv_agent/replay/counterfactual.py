"""`replay --policy P`: what another policy would have done, on the flight and in simulation.

Agreement: the other policy is asked at every recorded state, in order, exactly as `verify`
asks the recorded one (its tie-breaks seeded with the mission's policy seed). Its first choice
is compared with the action the boat was sent on (the accepted upload) and with the recorded
policy's own first choice; a decision whose every upload was rejected has no action sent and
counts only for the second.

Simulation: the other policy then flies, in the batched simulator, from the recorded start
cell for as many steps as the mission had, with the same seed. Its metrics sit next to the
flown trajectory's. They differ for two reasons, the policy and the water (rejections, GPS,
operators), and only the simulation of the recorded policy itself tells them apart; run
`--policy` with the recorded policy for that row.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from asv_agent.lake.scenario import Scenario
from asv_agent.patrol.batch import BatchedPatrol
from asv_agent.patrol.metrics import episode_metrics
from asv_agent.policy.base import Policy
from asv_agent.replay.decisions import DecisionContext, one_torch_thread, replay_decisions
from asv_agent.replay.recorded import RecordedMission
from asv_agent.replay.track import trajectory_metrics


@dataclass(frozen=True)
class Counterfactual:
    policy_name: str
    decisions: int
    first_choices: tuple[int, ...]  # the other policy's first choice at each recorded state
    agreed_with_sent: int  # first choice == the action the boat was sent on
    sent: int  # decisions where an upload was accepted
    agreed_with_recorded: int  # first choice == the recorded policy's first choice
    flown: dict[str, float]  # metrics of the recorded trajectory
    simulated: dict[str, float]  # metrics of the other policy from the recorded start
    simulated_cells: np.ndarray  # its trajectory (flat cells, start first)

    @property
    def agreement(self) -> float:
        """Share of the actions sent that the other policy would have chosen first."""
        return self.agreed_with_sent / self.sent if self.sent else float("nan")

    @property
    def agreement_with_recorded(self) -> float:
        return self.agreed_with_recorded / self.decisions if self.decisions else float("nan")


def counterfactual(recorded: RecordedMission, scenario: Scenario, policy: Policy) -> Counterfactual:
    context = DecisionContext(scenario, recorded.start.geofence_margin_m)
    replayed = replay_decisions(recorded, context, policy)
    firsts = tuple(r.ranking[0] for r in replayed)
    sent = [(d.chosen, first) for d, first in zip(recorded.decisions, firsts, strict=True)]
    cells = np.array(recorded.trajectory(scenario.grid.shape[1]), dtype=np.intp)
    simulated_cells, simulated = simulate(scenario, policy, cells, recorded.start.policy_seed)
    return Counterfactual(
        policy_name=policy.name,
        decisions=len(replayed),
        first_choices=firsts,
        agreed_with_sent=sum(chosen == first for chosen, first in sent if chosen is not None),
        sent=sum(chosen is not None for chosen, _ in sent),
        agreed_with_recorded=sum(
            d.ranking[0] == first for d, first in zip(recorded.decisions, firsts, strict=True)
        ),
        flown=trajectory_metrics(scenario, cells),
        simulated=simulated,
        simulated_cells=simulated_cells,
    )


def simulate(
    scenario: Scenario, policy: Policy, flown_cells: np.ndarray, seed: int
) -> tuple[np.ndarray, dict[str, float]]:
    """`policy` in the batched simulator from the flight's start, for the flight's steps."""
    steps = int(flown_cells.size) - 1
    if steps < 1:
        return flown_cells[:1].copy(), trajectory_metrics(scenario, flown_cells[:1])
    episode = replace(scenario, episode_steps=steps)  # the same grid: the same hash
    batch = BatchedPatrol(episode, 1, state_format="position")
    start = flown_cells[:1]
    batch.reset(start)
    policy.reset(episode, start, seed)
    with one_torch_thread():
        for _ in range(steps):
            batch.step(policy.rank(batch.history, batch.legal_actions()).ranking[:, 0])
    cells = batch.trajectory[0].copy()
    metrics = episode_metrics(episode, batch.trajectory, batch.episode_reward)
    names = ("coverage", "t_eff", "h_eff", "avg_idleness", "worst_idleness", "reward")
    values = {"steps": steps, **{name: float(getattr(metrics, name)[0]) for name in names}}
    return cells, values

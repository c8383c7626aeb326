"""Policies by name: the built-in planners, and model files (`*.pt`, TorchScript + card)."""

from __future__ import annotations

from asv_agent.errors import InputError
from asv_agent.lake.scenario import Scenario
from asv_agent.policy.base import Policy

BUILTIN_POLICY_NAMES = ("lawnmower", "random", "greedy", "lookahead", "tour")
MODEL_SUFFIX = ".pt"
# `models/x.pt+lookahead2`: the model's Q with a depth-2 search on top (a labelled variant).
SEARCH_MARK = "+lookahead"


def make_policy(name: str, scenario: Scenario | None = None) -> Policy:
    """A fresh policy for a built-in name, or a model file checked against `scenario`.

    A name ending in `.pt` is a model file, opened by `asv_agent.policy.dqn.load_model`, which
    needs the scenario to check the model's grid hash; `FILE.pt+lookahead<k>` adds a depth-k
    search with the model's Q at the leaves. Bad names are input errors.
    """
    path, mark, depth = name.partition(SEARCH_MARK)
    if mark and path.endswith(MODEL_SUFFIX):
        if not depth.isdigit() or int(depth) < 1:
            raise InputError(name, f"expected FILE.pt{SEARCH_MARK}<depth ≥ 1>")
        from asv_agent.policy.dqn import QLookaheadPolicy

        return QLookaheadPolicy(make_policy(path, scenario), int(depth))
    if name.endswith(MODEL_SUFFIX):
        if scenario is None:
            raise InputError(name, "a model file needs the scenario it is used on")
        from asv_agent.policy.dqn import load_model

        return load_model(name, scenario)
    if name == "lawnmower":
        from asv_agent.policy.lawnmower import LawnmowerPolicy

        return LawnmowerPolicy()
    if name == "random":
        from asv_agent.policy.simple import RandomPolicy

        return RandomPolicy()
    if name == "greedy":
        from asv_agent.policy.simple import GreedyPolicy

        return GreedyPolicy()
    if name == "lookahead":
        from asv_agent.policy.lookahead import LookaheadPolicy

        return LookaheadPolicy()
    if name == "tour":
        from asv_agent.policy.tour import TourPolicy

        return TourPolicy()
    raise InputError(
        "--policy",
        f"unknown policy {name!r}; built-in: {', '.join(BUILTIN_POLICY_NAMES)}, "
        f"or a model file (*{MODEL_SUFFIX}, optionally *{MODEL_SUFFIX}{SEARCH_MARK}<depth>)",
    )

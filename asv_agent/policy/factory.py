"""Policies by name: the built-in planners (and, with the learning issue, model files)."""

from __future__ import annotations

from asv_agent.errors import InputError
from asv_agent.policy.base import Policy

BUILTIN_POLICY_NAMES = ("lawnmower", "random", "greedy", "lookahead", "tour")


def make_policy(name: str) -> Policy:
    """A fresh policy for a built-in name; bad names are an input error."""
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
        "--policy", f"unknown policy {name!r}; built-in: {', '.join(BUILTIN_POLICY_NAMES)}"
    )

"""`asv-agent model info FILE`: print a model file's card."""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    parser = subparsers.add_parser("model", help="inspect model files")
    commands = parser.add_subparsers(dest="model_command", metavar="COMMAND", required=True)
    info = commands.add_parser(
        "info",
        help="print the model card of a TorchScript model file",
        description="Prints the model card embedded in a model file: scenario and grid hash, "
        "state format, actions, network, hyperparameters, training budget and evaluation.",
    )
    info.add_argument("file", help="a .pt model written by `asv-agent export`")
    info.add_argument("--json", action="store_true", help="print the whole card as JSON")
    info.set_defaults(func=run_info)


def format_card(card: dict) -> str:
    """The card as readable text: the facts first, then every hyperparameter."""
    scenario, state, net = card["scenario"], card["state"], card.get("network", {})
    training = card.get("training", {})
    lines = [
        f"policy        {card.get('policy_name')} ({card.get('algorithm')}, output "
        f"{card.get('output')})",
        f"scenario      {scenario.get('name')}  grid {scenario.get('grid_shape')}  "
        f"{scenario.get('n_visitable')} visitable cells",
        f"grid hash     {scenario['hash']}",
        f"state         {state['format']} {state.get('dtype')} {state.get('shape')} "
        f"{state.get('layout', '')}".rstrip(),
        f"actions       {' '.join(card['actions'])}",
        f"network       {net.get('name')}  {net.get('n_parameters', 0):,} parameters  "
        f"input {net.get('input')}",
    ]
    if training:
        machine = training.get("machine", {})
        lines.append(
            f"training      {training.get('epochs')} epochs, {training.get('env_steps'):,} "
            f"environment steps, {training.get('updates'):,} updates, "
            f"{training.get('wall_s', 0) / 60:.1f} min on {machine.get('device')} "
            f"({machine.get('cpu_count')} CPUs, {machine.get('threads')} threads, "
            f"torch {machine.get('torch')})"
        )
        weights = training.get("weights", {})
        if weights.get("weights") == "best":
            lines.append(
                f"weights       best of epoch {weights.get('epoch')} by {weights.get('metric')} "
                f"on seed {weights.get('seed')} ({weights.get('episodes')} episodes)"
            )
        else:
            lines.append(f"weights       final (epoch {weights.get('epoch')})")
    evaluation = card.get("evaluation")
    if evaluation:
        lines.append(
            f"evaluation    {evaluation['episodes']} paired episodes, seed {evaluation['seed']}"
        )
        for name, value in evaluation["metrics"].items():
            lines.append(f"  {name:<14}{value['mean']:10.2f} ± {value['std']:.2f}")
    lines.append("hyperparameters")
    for name, value in card.get("hyperparameters", {}).items():
        lines.append(f"  {name:<22}{value}")
    return "\n".join(lines)


def run_info(args: argparse.Namespace) -> int:
    import json

    from asv_agent.policy.dqn import read_model_card

    card = read_model_card(args.file)
    print(json.dumps(card, indent=2) if args.json else format_card(card))
    return 0

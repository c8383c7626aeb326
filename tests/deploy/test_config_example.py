"""deploy/config.example.yaml: it loads, it names every key, and it shows the defaults."""

import dataclasses
from pathlib import Path

import yaml

from asv_agent.mission.config import DaemonConfig, load_config

EXAMPLE = Path(__file__).resolve().parents[2] / "deploy" / "config.example.yaml"


def keys_of(cls) -> dict[str, object]:
    """The config's keys as nested dicts, from the dataclasses themselves."""
    tree: dict[str, object] = {}
    for f in dataclasses.fields(cls):
        if cls is DaemonConfig and f.name == "source":
            continue  # where a config was read from, not a key to write in one
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else None
        tree[f.name] = keys_of(type(default)) if dataclasses.is_dataclass(default) else None
    return tree


def keys_in(mapping: dict) -> dict[str, object]:
    return {k: keys_in(v) if isinstance(v, dict) else None for k, v in mapping.items()}


def test_example_config_loads_without_error():
    config = load_config(EXAMPLE)
    assert config.source == str(EXAMPLE)


def test_example_config_names_every_key_of_the_daemon_config():
    assert keys_in(yaml.safe_load(EXAMPLE.read_text())) == keys_of(DaemonConfig)


def test_example_config_values_are_the_defaults():
    # The example documents the defaults: leaving a key out must mean the value shown.
    assert dataclasses.replace(load_config(EXAMPLE), source="<defaults>") == DaemonConfig()


def test_every_value_in_the_example_has_a_comment_just_above_it():
    lines = EXAMPLE.read_text().splitlines()
    for i, line in enumerate(lines):
        text = line.strip()
        if text and not text.startswith("#") and not text.endswith(":"):  # headers need none
            assert any(above.lstrip().startswith("#") for above in lines[max(0, i - 3) : i]), line

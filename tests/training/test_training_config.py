import dataclasses
import json

import pytest

from asv_agent.errors import InputError
from asv_agent.training.config import (
    PRESETS,
    TrainConfig,
    apply_overrides,
    load_config,
    preset,
    save_config,
)


def test_paper_table8_preset_holds_the_tuned_values():
    config = preset("paper-table8")
    assert (config.learning_rate, config.batch_size, config.memory_size) == (1e-4, 128, 10_000)
    assert (config.eps_decay_per_epoch, config.gamma, config.epochs) == (2e-3, 0.99, 1500)
    assert config.n_envs == 1 and config.update_every == 1  # Algorithm 1: a step per step


def test_paper_table6_preset_holds_the_nominal_values():
    config = preset("paper-table6")
    assert (config.learning_rate, config.batch_size, config.eps_decay_per_epoch) == (
        1e-3,
        250,
        7e-4,
    )
    assert config.network == "paper-cnn" and not config.action_mask


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_preset_round_trips_through_json(name, tmp_path):
    save_config(PRESETS[name], tmp_path / "config.json")
    assert load_config(tmp_path / "config.json") == PRESETS[name]


def test_epsilon_decays_linearly_per_epoch_to_its_floor():
    config = TrainConfig(eps_start=1.0, eps_floor=0.1, eps_decay_per_epoch=0.25)
    assert [config.epsilon(e) for e in range(6)] == [1.0, 0.75, 0.5, 0.25, 0.1, 0.1]


def test_a_step_budget_becomes_whole_epochs_of_all_environments():
    config = TrainConfig(n_envs=4).with_budget_steps(2_500, episode_steps=300)
    assert config.epochs == 3  # 1 200 steps per epoch


def test_overrides_are_parsed_with_the_fields_types():
    config = apply_overrides(
        TrainConfig(), ["batch_size=64", "action_mask=true", "eps_decay_per_epoch=1/80", "algo=dqn"]
    )
    assert config.batch_size == 64 and config.action_mask is True and config.algo == "dqn"
    assert config.eps_decay_per_epoch == pytest.approx(1 / 80)


@pytest.mark.parametrize(
    "override", ["batch_size=many", "no_such_field=1", "algo=sarsa", "gamma=1.5", "batch_size"]
)
def test_bad_overrides_are_input_errors(override):
    with pytest.raises(InputError):
        apply_overrides(TrainConfig(), [override])


def test_a_config_file_with_unknown_settings_names_them(tmp_path):
    path = tmp_path / "config.json"
    path.write_text(json.dumps({**dataclasses.asdict(TrainConfig()), "learning_rat": 0.1}))
    with pytest.raises(InputError, match="learning_rat"):
        load_config(path)


def test_the_positional_network_needs_positional_states():
    with pytest.raises(ValueError, match="positional"):
        TrainConfig(network="positional", state_format="rgb2")
    assert TrainConfig(network="positional", state_format="position").network == "positional"

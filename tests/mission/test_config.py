"""The daemon's config: every bad input is one clear line and exit status 2."""

import subprocess
import sys
from pathlib import Path

import pytest

from asv_agent.cli.main import main
from asv_agent.mission.config import DaemonConfig, load_config


def run_with(tmp_path, text: str, capsys) -> tuple[int, str]:
    path = tmp_path / "config.yaml"
    path.write_text(text)
    code = main(["run", "--config", str(path)])
    return code, capsys.readouterr().err


def test_defaults_apply_to_an_empty_config(tmp_path):
    path = tmp_path / "config.yaml"
    path.write_text("")
    config = load_config(path)
    assert config.mission == DaemonConfig().mission
    assert config.autopilot.url.startswith("serial://")


def test_relative_paths_are_taken_from_the_config_folder(tmp_path):
    path = tmp_path / "config.yaml"
    path.write_text("data_dir: data\npolicy: models/m.pt\n")
    config = load_config(path)
    assert config.data_dir == tmp_path / "data"
    assert config.policy == str(tmp_path / "models" / "m.pt")


@pytest.mark.parametrize(
    ("text", "field", "problem"),
    [
        ("mission:\n  stepz: 3\n", "mission.stepz", "unknown field"),
        ("colour: red\n", "colour", "unknown field"),
        ("mission:\n  steps: many\n", "mission.steps", "must be an integer"),
        ("mission:\n  loiter_s: -1\n", "mission.loiter_s", "must be within"),
        ("mission:\n  end_action: sink\n", "mission.end_action", "must be one of"),
        ("autopilot:\n  url: http://boat\n", "autopilot.url", "is not a MAVSDK URL"),
        ("autopilot:\n  url: udpin://127.0.0.1:99999\n", "autopilot.url", "port"),
        ("sensors:\n  names: [PH, DISSOLVED_OXYGEN]\n", "sensors.names[1]", "≤ 10"),
        ("policy: nowhere.pt\n", "policy", "no such model file"),
        ("policy: dance\n", "policy", "unknown policy"),
        ("scenario: atlantis\n", "scenario", "neither a built-in scenario"),
        ("mission: [1, 2\n", None, "not valid YAML"),
    ],
)
def test_bad_config_names_file_and_field_and_exits_2(tmp_path, capsys, text, field, problem):
    code, err = run_with(tmp_path, text, capsys)
    assert code == 2
    assert str(tmp_path / "config.yaml") in err
    if field:
        assert f": {field}:" in err
    assert problem in err
    assert "Traceback" not in err


def test_model_made_for_another_scenario_is_refused(tmp_path, capsys):
    model = Path(__file__).resolve().parents[2] / "models" / "ddqn-ypacarai-homogeneous.pt"
    code, err = run_with(tmp_path, f"scenario: ypacarai-nonhomogeneous\npolicy: {model}\n", capsys)
    assert code == 2 and ": policy:" in err and "was trained for scenario" in err


def test_bad_config_through_the_installed_command_has_no_traceback(tmp_path):
    path = tmp_path / "config.yaml"
    path.write_text("mission:\n  steps: -3\n")
    result = subprocess.run(
        [sys.executable, "-m", "asv_agent", "run", "--config", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert "mission.steps" in result.stderr and "Traceback" not in result.stderr

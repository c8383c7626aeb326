"""systemd/asv-agent.service: systemd's own checks, and agreement with the installer, the
example config and the udev rule."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from asv_agent.mission.config import load_config

REPO = Path(__file__).resolve().parents[2]
UNIT = REPO / "systemd" / "asv-agent.service"
MAX_EXPOSURE = 2.5
EXPOSURE_LINE = re.compile(r"Overall exposure level for \S+: (\d+(?:\.\d+)?)")
needs_analyze = pytest.mark.skipif(
    shutil.which("systemd-analyze") is None,
    reason="systemd-analyze is not installed (apt-get install systemd)",
)


def directives(text: str) -> dict[str, list[str]]:
    """Every `Key=value` of a unit file, all values of a repeated key in order."""
    found: dict[str, list[str]] = {}
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith(("#", ";", "[")):
            key, _, value = line.partition("=")
            found.setdefault(key.strip(), []).append(value.strip())
    return found


UNIT_KEYS = directives(UNIT.read_text())


def one(key: str) -> str:
    (value,) = UNIT_KEYS[key]
    return value


def installed_agent() -> Path:
    beside = Path(sys.executable).with_name("asv-agent")
    found = beside if beside.exists() else shutil.which("asv-agent")
    if not found:
        pytest.skip("no asv-agent entry point in this environment (pip install -e .)")
    return Path(found)


@needs_analyze
def test_unit_passes_systemd_analyze_verify(tmp_path):
    # verify insists that ExecStart exists: check a copy that starts this environment's command.
    unit = tmp_path / "asv-agent.service"
    unit.write_text(UNIT.read_text().replace(one("ExecStart").split()[0], str(installed_agent())))
    done = subprocess.run(["systemd-analyze", "verify", str(unit)], capture_output=True, text=True)
    assert done.returncode == 0 and done.stderr == "", done.stderr


def measured_exposure() -> float:
    done = subprocess.run(
        ["systemd-analyze", "security", "--offline=true", "--no-pager", str(UNIT)],
        capture_output=True,
        text=True,
    )
    match = EXPOSURE_LINE.search(done.stdout + done.stderr)
    assert match, done.stdout + done.stderr
    return float(match.group(1))


@needs_analyze
def test_unit_exposure_is_at_most_2_5():
    assert measured_exposure() <= MAX_EXPOSURE


@needs_analyze
def test_the_exposure_in_the_deployment_notes_is_the_measured_one():
    match = EXPOSURE_LINE.search((REPO / "docs" / "deploying.md").read_text())
    assert match, "docs/deploying.md quotes systemd-analyze's 'Overall exposure level' line"
    assert float(match.group(1)) == measured_exposure()


def test_unit_starts_what_the_installer_installs_with_the_config_it_writes():
    installer = (REPO / "deploy" / "install.sh").read_text()
    name = re.search(r"^readonly NAME=(\S+)$", installer, re.MULTILINE).group(1)
    command = one("ExecStart").split()
    assert command[0] == f"/opt/{name}/venv/bin/asv-agent"
    assert command[1:] == ["run", "--config", f"/etc/{one('ConfigurationDirectory')}/config.yaml"]
    assert one("User") == name
    assert one("Type") == "notify" and one("NotifyAccess") == "main"


def test_unit_gives_write_access_to_the_example_configs_data_dir():
    config = load_config(REPO / "deploy" / "config.example.yaml")
    assert config.data_dir == Path("/var/lib") / one("StateDirectory")
    assert one("ProtectSystem") == "strict"  # so the data dir is the one writable place


def test_unit_sandbox_leaves_the_serial_ports_reachable():
    # PrivateDevices=yes would hide /dev/pixhawk; DeviceAllow= opens the serial majors only.
    assert UNIT_KEYS.get("PrivateDevices", ["no"]) == ["no"]
    assert one("DevicePolicy") == "closed"
    allowed = {value.split()[0] for value in UNIT_KEYS["DeviceAllow"]}
    assert {"char-ttyACM", "char-ttyUSB"} <= allowed
    assert one("SupplementaryGroups") == "dialout"


def test_udev_rule_names_the_device_that_the_example_config_opens():
    url = load_config(REPO / "deploy" / "config.example.yaml").autopilot.url
    device = url.removeprefix("serial://").rsplit(":", 1)[0]
    rules = (REPO / "deploy" / "99-pixhawk.rules").read_text()
    lines = [line for line in rules.splitlines() if line and not line.startswith("#")]
    assert lines and all(f'SYMLINK+="{Path(device).name}"' in line for line in lines)
    assert all('GROUP="dialout"' in line and 'MODE="0660"' in line for line in lines)

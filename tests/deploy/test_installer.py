"""deploy/install.sh into a scratch root (--root): what it lays down, what an upgrade keeps and
what an uninstall leaves."""

import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
INSTALLER = REPO / "deploy" / "install.sh"
AS_ROOT = os.geteuid() == 0
needs_root = pytest.mark.skipif(not AS_ROOT, reason="creating the user and chown need root")


def make_root(path: Path) -> Path:
    """A scratch root with just the account files that useradd --root needs."""
    (path / "etc").mkdir(parents=True)
    (path / "etc" / "passwd").write_text("root:x:0:0:root:/root:/bin/bash\n")
    (path / "etc" / "group").write_text("root:x:0:\ndialout:x:20:\n")
    (path / "usr" / "sbin").mkdir(parents=True)
    (path / "usr" / "sbin" / "nologin").symlink_to("/bin/false")
    return path


def install(root: Path, *args: str) -> subprocess.CompletedProcess:
    command = ["bash", str(INSTALLER), "--root", str(root), "--python", sys.executable, *args]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    return done


def mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def account(root: Path, database: str, name: str) -> list[str]:
    for line in (root / "etc" / database).read_text().splitlines():
        fields = line.split(":")
        if fields[0] == name:
            return fields
    raise AssertionError(f"no {name} in {database}")


@pytest.fixture
def root(tmp_path):
    return make_root(tmp_path / "root")


def test_install_lays_down_the_venv_unit_rule_config_and_directories(root):
    install(root, "--skip-pip")
    assert (root / "opt/asv-agent/venv/bin/python").exists()
    unit = root / "etc/systemd/system/asv-agent.service"
    assert unit.read_text() == (REPO / "systemd/asv-agent.service").read_text()
    rule = root / "etc/udev/rules.d/99-pixhawk.rules"
    assert rule.read_text() == (REPO / "deploy/99-pixhawk.rules").read_text()
    example = (REPO / "deploy/config.example.yaml").read_text()
    assert (root / "etc/asv-agent/config.yaml").read_text() == example
    for path in ("var/lib/asv-agent", "var/log/asv-agent"):
        assert (root / path).is_dir()


def test_config_and_data_are_not_readable_by_other_users(root):
    install(root, "--skip-pip")
    assert mode(root / "etc/asv-agent") == 0o750
    assert mode(root / "etc/asv-agent/config.yaml") == 0o640
    assert mode(root / "var/lib/asv-agent") == 0o750
    assert mode(root / "var/log/asv-agent") == 0o750
    assert mode(root / "etc/systemd/system/asv-agent.service") == 0o644


@needs_root
def test_the_service_user_is_a_system_account_in_dialout_owning_the_data(root):
    install(root, "--skip-pip")
    user = account(root, "passwd", "asv-agent")
    uid, gid, home, shell = int(user[2]), int(user[3]), user[5], user[6]
    assert uid < 1000 and home == "/var/lib/asv-agent" and shell == "/usr/sbin/nologin"
    assert "asv-agent" in account(root, "group", "dialout")[3].split(",")
    state = (root / "var/lib/asv-agent").stat()
    assert (state.st_uid, state.st_gid) == (uid, gid)
    config = (root / "etc/asv-agent/config.yaml").stat()
    assert (config.st_uid, config.st_gid) == (0, gid)  # root's file, the service may read it


@needs_root
def test_running_it_again_adds_no_second_user(root):
    install(root, "--skip-pip")
    install(root, "--skip-pip")
    passwd = (root / "etc/passwd").read_text()
    assert passwd.count("\nasv-agent:") == 1
    assert account(root, "group", "dialout")[3] == "asv-agent"


def test_upgrade_keeps_the_edited_config_the_data_and_the_logs(root):
    install(root, "--skip-pip")
    config = root / "etc/asv-agent/config.yaml"
    config.write_text("policy: greedy\n")
    mission = root / "var/lib/asv-agent/missions/20260101T000000-abcdef.jsonl"
    mission.parent.mkdir()
    mission.write_text('{"event": "start"}\n')
    (root / "var/lib/asv-agent/samples.sqlite").write_bytes(b"SQLite format 3\0")
    (root / "var/log/asv-agent/old.log").write_text("kept\n")
    done = install(root, "--skip-pip")
    assert "kept" in done.stdout
    assert config.read_text() == "policy: greedy\n"
    assert mission.read_text() == '{"event": "start"}\n'
    assert (root / "var/lib/asv-agent/samples.sqlite").read_bytes() == b"SQLite format 3\0"
    assert (root / "var/log/asv-agent/old.log").read_text() == "kept\n"
    # The new release's example lands beside the operator's file, for a diff.
    example = (root / "etc/asv-agent/config.example.yaml").read_text()
    assert example == (REPO / "deploy/config.example.yaml").read_text()


def test_uninstall_removes_the_program_and_keeps_config_and_data(root):
    install(root, "--skip-pip")
    (root / "var/lib/asv-agent/samples.sqlite").write_bytes(b"data")
    (root / "var/cache/asv-agent/.cache").mkdir(parents=True)  # what systemd and MAVSDK make
    install(root, "--uninstall")
    assert not (root / "opt/asv-agent").exists()
    assert not (root / "var/cache/asv-agent").exists()
    assert not (root / "etc/systemd/system/asv-agent.service").exists()
    assert not (root / "etc/udev/rules.d/99-pixhawk.rules").exists()
    assert (root / "etc/asv-agent/config.yaml").exists()
    assert (root / "var/lib/asv-agent/samples.sqlite").read_bytes() == b"data"


def test_uninstall_purge_removes_config_data_logs_and_the_user(root):
    install(root, "--skip-pip")
    (root / "var/lib/asv-agent/samples.sqlite").write_bytes(b"data")
    install(root, "--uninstall", "--purge")
    for path in ("opt/asv-agent", "etc/asv-agent", "var/lib/asv-agent", "var/log/asv-agent"):
        assert not (root / path).exists(), path
    if AS_ROOT:
        assert "asv-agent" not in (root / "etc/passwd").read_text()


def test_bad_arguments_are_refused_before_anything_is_written(root):
    for args in (["--purge"], ["--frobnicate"], ["--source", str(root)]):
        done = subprocess.run(
            ["bash", str(INSTALLER), "--root", str(root), *args], capture_output=True, text=True
        )
        assert done.returncode != 0 and "install.sh:" in done.stderr, args
    assert not (root / "opt").exists()


TORCH_WHEELS = os.environ.get("ASV_AGENT_TORCH_WHEELS")


@pytest.mark.skipif(
    not (TORCH_WHEELS and list(Path(TORCH_WHEELS).glob("torch-2.13.0+cpu-*.whl"))),
    reason="set ASV_AGENT_TORCH_WHEELS to a folder with the torch 2.13.0 CPU wheel (without "
    "one, pip would download a CUDA build of several GB); .ci/run does where it has one",
)
def test_a_real_install_gives_a_working_asv_agent_that_flies_a_dry_run(root, tmp_path):
    # The one test that installs the packages for real (about a minute).
    install(root, "--torch-index", "none", "--pip-args", f"--find-links {TORCH_WHEELS}")
    agent = root / "opt/asv-agent/venv/bin/asv-agent"
    command = [str(agent), "--dry-run", "--steps", "3", "--data-dir", str(tmp_path / "dry")]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "dry run: 3 steps" in done.stdout
    if shutil.which("systemd-analyze"):
        # The unit as installed, with ExecStart pointing into the scratch root.
        unit = (root / "etc/systemd/system/asv-agent.service").read_text()
        checked = tmp_path / "asv-agent.service"
        checked.write_text(unit.replace("/opt/asv-agent/venv/bin/asv-agent", str(agent)))
        verify = subprocess.run(["systemd-analyze", "verify", str(checked)], capture_output=True)
        assert verify.returncode == 0, verify.stderr

"""Fixtures of the resilience suite: a small filesystem to fill up."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

SMALL_DISK = "4m"


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "slow: takes a minute of wall clock (deselect with -m 'not slow')"
    )


@pytest.fixture
def small_disk(tmp_path: Path):
    """A 4 MiB tmpfs mounted on tmp_path/data, to be filled; skips where mounting is not
    allowed (it needs root, or CAP_SYS_ADMIN in a container)."""
    if shutil.which("mount") is None:
        pytest.skip("no mount command here")
    mount_point = tmp_path / "data"
    mount_point.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={SMALL_DISK},mode=0750", "tmpfs", str(mount_point)],
        capture_output=True,
        text=True,
    )
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.strip() or 'not permitted'}")
    try:
        yield mount_point
    finally:
        if subprocess.run(["umount", str(mount_point)], capture_output=True).returncode != 0:
            subprocess.run(["umount", "--lazy", str(mount_point)], capture_output=True)

"""Tests of the autopilot link (a package, so that its conftest does not shadow tests/conftest)."""

"""Shared fixtures: scenario paths and short runs."""

from __future__ import annotations

from pathlib import Path

import pytest

from teleop_mj.config import PROJECT_ROOT

SCENARIOS = PROJECT_ROOT / "scenarios"


@pytest.fixture(scope="session")
def scenarios_dir() -> Path:
    return SCENARIOS

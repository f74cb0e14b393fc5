"""Fixtures for the sim tests (helpers live in simtest_support)."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from simtest_support import items_for, load_layout, nominal_plan


@pytest.fixture(scope="session")
def layout():
    return load_layout()


@pytest.fixture(scope="session")
def nominal_items():
    return items_for(nominal_plan())

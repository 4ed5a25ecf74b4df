"""Shared fixtures for the stand tests: paths of the copied real stand files."""
from pathlib import Path

import pytest

STANDS = Path(__file__).resolve().parent.parent / "data" / "stands"


@pytest.fixture(scope="session")
def rcb_dir() -> Path:
    return STANDS / "rcbenchmark"


@pytest.fixture(scope="session")
def bitcraze_dir() -> Path:
    return STANDS / "bitcraze"

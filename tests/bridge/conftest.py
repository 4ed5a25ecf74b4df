"""Fixtures for the bridge tests (helpers live in bridge_rig.py, since every test
folder's conftest shares the module name ``conftest``)."""
import pytest

from bridge_rig import Rig


@pytest.fixture
def rig() -> Rig:
    return Rig()

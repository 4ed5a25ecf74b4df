"""Fixtures of the fault-injection tests (helpers in tests/faults/rig.py)."""
import pytest

from tests.faults.rig import SitlRig


@pytest.fixture
def rig():
    r = SitlRig()
    yield r
    r.close()

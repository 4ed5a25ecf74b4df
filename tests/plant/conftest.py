"""Fixtures for the plant tests: the seed vehicle in both variants."""
from __future__ import annotations

import pytest
from plant_helpers import VARIANTS, with_variant

from fcsim.config import VehicleConfig, load_vehicle


@pytest.fixture(scope="session")
def cfg() -> VehicleConfig:
    return load_vehicle()


@pytest.fixture(params=VARIANTS)
def variant_cfg(request, cfg) -> VehicleConfig:
    return with_variant(cfg, request.param)

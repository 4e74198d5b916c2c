"""Shared fixtures: the shipped robots, built once per session."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import settings

import loopdyn

settings.register_profile("ci", max_examples=20, deadline=None, derandomize=True)
settings.register_profile("thorough", max_examples=500, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))  # thorough: bug hunts

SHIPPED = ("flight-simulator", "seed-sru", "servo-rus")


@pytest.fixture(scope="session", params=SHIPPED)
def shipped(request: pytest.FixtureRequest) -> loopdyn.ParallelRobot:
    """Each shipped robot in turn."""
    return loopdyn.load(request.param)


@pytest.fixture(scope="session")
def robots() -> dict[str, loopdyn.ParallelRobot]:
    return {name: loopdyn.load(name) for name in SHIPPED}


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)

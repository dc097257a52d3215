"""Shared fixtures: small worlds and problems, the paper problems."""

from __future__ import annotations

import importlib.util
import os

import numpy as np
import pytest
from hypothesis import settings

from planners import Box, Problem, World

# CI (CI=true) draws the same property-test examples every run, so a submission's result does
# not depend on the draw; locally every run explores new examples.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI", "").lower() == "true":
    settings.load_profile("ci")


def pytest_collection_modifyitems(config, items):
    skip = {
        "ompl": importlib.util.find_spec("ompl") is None,
        "dask": importlib.util.find_spec("distributed") is None,
    }
    for item in items:
        for mark, missing in skip.items():
            if missing and mark in item.keywords:
                item.add_marker(pytest.mark.skip(reason=f"optional extra '{mark}' not installed"))


@pytest.fixture
def empty_world() -> World:
    return World(((0, 1000), (0, 1000), (0, 600)))


@pytest.fixture
def one_box_world() -> World:
    return World(((0, 1000), (0, 1000), (0, 600)), [Box.from_footprint(500, 500, 200, 200, 400)])


@pytest.fixture
def one_box_problem(one_box_world) -> Problem:
    return Problem(one_box_world, (50, 500, 60), (950, 500, 60))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)

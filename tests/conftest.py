"""Shared fixtures: seeded random numbers and small, real simulators."""

# Toy notebooks for the grading tests (some hostile on purpose) are inputs, not tests to run.
collect_ignore_glob = ["fixtures/*"]

import matplotlib

matplotlib.use("Agg")  # headless: figures are drawn, never shown

import numpy as np
import pytest

import ivrkit
from ivrkit import geometry


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


def random_joints(rng, n):
    """``(n, 4)`` joint angles drawn uniformly within the limits."""
    return rng.uniform(geometry.JOINT_LIMITS[:, 0], geometry.JOINT_LIMITS[:, 1], size=(n, 4))


@pytest.fixture
def small_sim():
    with ivrkit.Sim(image_size=96) as sim:
        yield sim

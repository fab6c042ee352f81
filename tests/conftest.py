"""Shared fixtures. Numba compiles the analytic right-hand side once per process."""

import numpy as np
import pytest


@pytest.fixture
def rng():
    """A seeded generator: random test states are reproducible."""
    return np.random.default_rng(20261214)

"""Shared fixtures. Numba compiles the analytic right-hand side once per process."""

import numpy as np
import pytest


@pytest.fixture
def rng():
    """A seeded generator: random test states are reproducible."""
    return np.random.default_rng(20261214)


@pytest.fixture
def no_callback_leak():
    """No MuJoCo passive callback and no registered damping model before and after the
    test (the callback is process-global: a leak would change other tests' physics)."""
    import mujoco

    from amaps_mj import damping

    assert mujoco.get_mjcb_passive() is None
    yield
    assert mujoco.get_mjcb_passive() is None
    assert damping.registered_models() == []
